#include "pantilt/drivers/dxl_emulator.h"

#include <fcntl.h>
#include <limits.h>
#include <sys/stat.h>
#include <poll.h>
#include <termios.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstring>
#include <optional>
#include <stdexcept>

#include "errno_text.h"
#include "pantilt/drivers/transport.h"

namespace pantilt::drivers {
namespace {

namespace xs = xseries;
using dxl::Bytes;
using dxl::ErrorCode;
using dxl::Instruction;

constexpr uint8_t kFirmware = 45;

uint8_t Code(ErrorCode code) { return static_cast<uint8_t>(code); }

bool IsGoalAddress(uint16_t address) {
  return address == xs::kGoalVelocity || address == xs::kGoalPosition ||
         address == xs::kProfileVelocity;
}

int32_t DecodeField(const xs::Field& field, const uint8_t* data) {
  const uint32_t raw = dxl::ReadLe(data, field.size);
  return xs::IsSigned(field) ? dxl::SignExtend(raw, field.size) : static_cast<int32_t>(raw);
}

}  // namespace

struct DxlEmulator::Servo {
  ServoConfig config;
  uint8_t table[xs::kTableSize] = {};
  std::unique_ptr<models::MotorModel> motor;
  double last_comm_t_s = 0.0;
  double motor_offset_rad = 0.0;  // CLEAR (multi-turn) moves the reported turn count, not the joint
  bool stopping_after_trip = false;  // the Bus Watchdog tripped: braking, then holding
  struct Registered {
    uint16_t address = 0;
    Bytes data;
  };
  std::optional<Registered> registered;  // REG_WRITE waiting for ACTION

  uint16_t model() const { return config.model_number; }
  uint8_t id() const { return table[xs::kId]; }
  std::optional<xs::Field> FieldAt(uint16_t address) const { return xs::FieldAt(model(), address); }
  int32_t Get(uint16_t address) const {
    const auto field = FieldAt(address);
    return DecodeField(*field, &table[address]);
  }
  void Set(uint16_t address, int32_t value) {
    const auto field = FieldAt(address);
    for (size_t i = 0; i < field->size; ++i) {
      table[address + i] = static_cast<uint8_t>(static_cast<uint32_t>(value) >> (8 * i));
    }
  }
  bool PositionMode() const {
    const int32_t mode = Get(xs::kOperatingMode);
    return mode == xs::kModePosition || mode == xs::kModeExtendedPosition || mode == 5;
  }
  bool torque() const { return table[xs::kTorqueEnable] != 0; }
  bool watchdog_tripped() const {
    return static_cast<int8_t>(table[xs::kBusWatchdog]) == xs::kBusWatchdogTripped;
  }
  int32_t homing_offset() const { return Get(xs::kHomingOffset); }

  // Power-up values of the RAM area (e-manual defaults), then the present state.
  void ResetRam(double t_s) {
    std::fill(table + xs::kTorqueEnable, table + xs::kTableSize, 0);
    for (const xs::Field& f : xs::FieldsOf(model())) {
      if (f.area == xs::Area::kRam && f.initial != 0) Set(f.address, static_cast<int32_t>(f.initial));
    }
    registered.reset();
    stopping_after_trip = false;
    UpdatePresent(t_s);
    Set(xs::kGoalPosition, Get(xs::kPresentPosition));
  }
  // The e-manual's factory defaults of the EEPROM area; `keep_id` / `keep_baud` as FACTORY_RESET
  // 0x01 / 0x02 ask.
  void FactoryDefaults(bool keep_id, bool keep_baud) {
    const uint8_t id_now = table[xs::kId], baud_now = table[xs::kBaudRate];
    for (const xs::Field& f : xs::FieldsOf(model())) {
      if (f.area == xs::Area::kEeprom) Set(f.address, static_cast<int32_t>(f.initial));
    }
    Set(xs::kModelNumber, model());
    Set(xs::kFirmwareVersion, kFirmware);
    if (keep_id) table[xs::kId] = id_now;
    if (keep_baud) table[xs::kBaudRate] = baud_now;
  }
  // What the emulated servo was set up as (its id, mode and baud before the test or program).
  void Configure() {
    FactoryDefaults(false, false);
    Set(xs::kId, config.id);
    Set(xs::kBaudRate, config.baud_bps > 0 ? xs::CodeOfBaud(config.baud_bps) : 1);
    Set(xs::kOperatingMode, config.operating_mode);
  }
  double JointToRegisterRad() const { return xs::TickDeltaToRad(homing_offset()) + motor_offset_rad; }
  // The joint's physics follow the EEPROM limits; rebuilt when they change (torque is off then).
  void RebuildMotor(double position_rad) {
    models::MotorModel::Options motor_options = config.motor;
    const double limit_radps = xs::VelocityUnitsToRadps(Get(xs::kVelocityLimit));
    motor_options.max_rate = std::max(std::min(motor_options.max_rate, limit_radps), 1e-6);
    if (Get(xs::kOperatingMode) == xs::kModePosition) {
      // The limits are in the reported frame (Present Position, Homing Offset included).
      motor_options.min_position = xs::TicksToRad(Get(xs::kMinPositionLimit)) - JointToRegisterRad();
      motor_options.max_position = xs::TicksToRad(Get(xs::kMaxPositionLimit)) - JointToRegisterRad();
      if (motor_options.min_position >= motor_options.max_position) {
        motor_options.max_position = motor_options.min_position + 1e-6;
      }
      position_rad =
          std::clamp(position_rad, motor_options.min_position, motor_options.max_position);
    } else {
      motor_options.min_position = -std::numeric_limits<double>::infinity();
      motor_options.max_position = std::numeric_limits<double>::infinity();
    }
    motor = std::make_unique<models::MotorModel>(motor_options, position_rad);
  }
  void UpdatePresent(double t_s) {
    Set(xs::kPresentPosition, xs::RadToTicks(motor->position() + JointToRegisterRad()));
    Set(xs::kPresentVelocity, xs::RadpsToVelocityUnitsNearest(motor->rate()));
    Set(xs::kMoving, std::fabs(motor->rate()) > 1e-3 ? 1 : 0);
    Set(xs::kRealtimeTick, static_cast<int32_t>(std::llround(t_s * 1000.0) % 32768));
  }
  double CommandedRate() const {
    if (!torque()) return 0.0;
    // A tripped watchdog stops the joint where it is: it brakes, then holds there.
    if (stopping_after_trip) return 0.0;
    if (!PositionMode()) return xs::VelocityUnitsToRadps(Get(xs::kGoalVelocity));
    const double goal_rad = xs::TicksToRad(Get(xs::kGoalPosition)) - JointToRegisterRad();
    const double error_rad = goal_rad - motor->position();
    const int32_t profile = Get(xs::kProfileVelocity);
    const int32_t cap_units = profile == 0 ? Get(xs::kVelocityLimit) : profile;
    const double cap_radps = xs::VelocityUnitsToRadps(cap_units);
    return std::clamp(config.position_gain_per_s * error_rad, -cap_radps, cap_radps);
  }
  void Step(double t_s, double dt_s) {
    motor->Command(t_s, CommandedRate());
    motor->Step(t_s, dt_s);
    UpdatePresent(t_s + dt_s);
    if (stopping_after_trip && std::fabs(motor->rate()) < 1e-3) {
      stopping_after_trip = false;
      if (PositionMode()) Set(xs::kGoalPosition, Get(xs::kPresentPosition));
    }
    CheckWatchdog(t_s + dt_s);
  }
  void CheckWatchdog(double t_s) {
    const auto value = static_cast<int8_t>(table[xs::kBusWatchdog]);
    if (value <= 0 || !torque()) return;
    if (t_s - last_comm_t_s <= value * xs::kBusWatchdogUnit_s) return;
    table[xs::kBusWatchdog] = static_cast<uint8_t>(xs::kBusWatchdogTripped);
    if (PositionMode()) {
      stopping_after_trip = true;
    } else {
      Set(xs::kGoalVelocity, 0);
    }
  }

  uint8_t Alert() const { return table[xs::kHardwareErrorStatus] != 0 ? dxl::kAlertBit : 0; }

  // Indirect Data n reads and writes the byte that Indirect Address n names.
  static bool IsIndirectData(uint16_t address) {
    return address >= xs::kIndirectData1 && address < xs::kIndirectData1 + xs::kIndirectCount;
  }
  uint16_t IndirectTarget(uint16_t data_address) const {
    return static_cast<uint16_t>(Get(xs::kIndirectAddress1 + 2 * (data_address - xs::kIndirectData1)));
  }
  std::optional<xs::Field> FieldContaining(uint16_t address) const {
    for (const xs::Field& f : xs::FieldsOf(model())) {
      if (address >= f.address && address < f.address + f.size) return f;
    }
    return std::nullopt;
  }
  // A READ: every byte must belong to a defined item (Access Error otherwise, as the e-manual
  // says of undefined addresses), and the range must lie in the table (Data Range).
  uint8_t ReadBytes(uint16_t address, uint16_t size, Bytes* out) const {
    if (size == 0) return Code(ErrorCode::kDataLength);
    if (address + size > xs::kTableSize) return Code(ErrorCode::kDataRange);
    for (uint16_t a = address; a < address + size; ++a) {
      if (!FieldContaining(a)) return Code(ErrorCode::kAccess);
    }
    out->clear();
    for (uint16_t a = address; a < address + size; ++a) {
      const uint16_t from = IsIndirectData(a) ? IndirectTarget(a) : a;
      out->push_back(from < xs::kTableSize ? table[from] : 0);
    }
    return 0;
  }

  // Validates a whole write first: a refused write changes nothing.
  uint8_t CheckWrite(uint16_t address, const uint8_t* data, size_t size) const {
    if (size == 0) return Code(ErrorCode::kDataLength);
    size_t offset = 0;
    while (offset < size) {
      const auto field = FieldAt(static_cast<uint16_t>(address + offset));
      if (!field) return Code(ErrorCode::kAccess);
      if (offset + field->size > size) return Code(ErrorCode::kDataLength);
      if (field->access == xs::Access::kRead) return Code(ErrorCode::kAccess);
      if (field->area == xs::Area::kEeprom && torque()) return Code(ErrorCode::kAccess);
      if (IsIndirectData(field->address)) {
        const auto target = FieldContaining(IndirectTarget(field->address));
        if (!target || target->access == xs::Access::kRead || IsIndirectData(target->address) ||
            (target->area == xs::Area::kEeprom && torque())) {
          return Code(ErrorCode::kAccess);
        }
        offset += field->size;
        continue;
      }
      const uint32_t raw = dxl::ReadLe(data + offset, field->size);
      // Range checks read the raw bytes the way the field's own range is written.
      const int32_t value = field->min < 0 ? dxl::SignExtend(raw, field->size) : static_cast<int32_t>(raw);
      if (value < field->min || value > field->max) return Code(ErrorCode::kDataRange);
      if (field->address == xs::kOperatingMode && !xs::IsDefinedMode(model(), value)) {
        return Code(ErrorCode::kDataRange);
      }
      if (field->address == xs::kSecondaryId && value > dxl::kMaxId && value != 255) {
        return Code(ErrorCode::kDataRange);
      }
      const uint8_t limit = CheckGoalLimit(field->address, value);
      if (limit != 0) return limit;
      offset += field->size;
    }
    return 0;
  }
  uint8_t CheckGoalLimit(uint16_t address, int32_t value) const {
    if (IsGoalAddress(address) && watchdog_tripped()) return Code(ErrorCode::kDataRange);
    if (address == xs::kGoalVelocity && std::abs(value) > Get(xs::kVelocityLimit)) {
      return Code(ErrorCode::kDataLimit);
    }
    if (address == xs::kGoalPosition && Get(xs::kOperatingMode) == xs::kModePosition &&
        (value < Get(xs::kMinPositionLimit) || value > Get(xs::kMaxPositionLimit))) {
      return Code(ErrorCode::kDataLimit);
    }
    if (address == xs::kGoalPwm && std::abs(value) > Get(xs::kPwmLimit)) return Code(ErrorCode::kDataLimit);
    if (address == xs::kGoalCurrent && std::abs(value) > Get(xs::kCurrentLimit)) {
      return Code(ErrorCode::kDataLimit);
    }
    if (address == xs::kTorqueEnable && value == 1 && Alert() != 0) {
      return Code(ErrorCode::kResultFail);
    }
    return 0;
  }
  void ApplyWrite(uint16_t address, const uint8_t* data, size_t size, double t_s,
                  std::vector<GoalRecord>* goals) {
    bool eeprom_changed = false;
    size_t offset = 0;
    while (offset < size) {
      const auto field = FieldAt(static_cast<uint16_t>(address + offset));
      if (IsIndirectData(field->address)) {
        const uint16_t target = IndirectTarget(field->address);
        table[target] = data[offset];
        eeprom_changed = eeprom_changed || target < xs::kTorqueEnable;
        offset += field->size;
        continue;
      }
      const int32_t value = DecodeField(*field, data + offset);
      const bool enabling = field->address == xs::kTorqueEnable && value == 1 && !torque();
      std::memcpy(&table[field->address], data + offset, field->size);
      eeprom_changed = eeprom_changed || field->area == xs::Area::kEeprom;
      // Enabling torque holds the joint where it is, as the servos do.
      if (enabling) Set(xs::kGoalPosition, Get(xs::kPresentPosition));
      if (IsGoalAddress(field->address)) goals->push_back({t_s, id(), field->address, value});
      offset += field->size;
    }
    if (eeprom_changed) {
      RebuildMotor(motor->position());
      UpdatePresent(t_s);
    }
  }
};

bool DxlEmulator::Options::IsValid(std::string* error) const {
  auto fail = [error](const std::string& why) {
    if (error != nullptr) *error = why;
    return false;
  };
  if (servos.empty()) return fail("no servos");
  for (size_t i = 0; i < servos.size(); ++i) {
    if (servos[i].id > dxl::kMaxId) return fail("servo id above 252");
    if (servos[i].baud_bps != 0 && xs::CodeOfBaud(servos[i].baud_bps) < 0) {
      return fail("servo baud rate " + std::to_string(servos[i].baud_bps) + " is not an X-series rate");
    }
    for (size_t j = 0; j < i; ++j) {
      if (servos[j].id == servos[i].id) return fail("duplicate servo id " + std::to_string(servos[i].id));
    }
    std::string motor_error;
    if (!servos[i].motor.IsValid(&motor_error)) return fail("servo motor: " + motor_error);
  }
  if (!(physics_step_s > 0.0)) return fail("physics step must be positive");
  if (wire_baud_bps < 0) return fail("wire baud rate must be >= 0");
  const Faults& f = faults;
  if (!(f.corrupt_byte_rate >= 0.0 && f.corrupt_byte_rate <= 1.0)) return fail("corrupt rate must be in [0, 1]");
  if (!(f.drop_reply_rate >= 0.0 && f.drop_reply_rate <= 1.0)) return fail("drop rate must be in [0, 1]");
  if (!(f.reply_delay_s >= 0.0)) return fail("reply delay must be >= 0");
  if (!(f.request_corrupt_byte_rate >= 0.0 && f.request_corrupt_byte_rate <= 1.0)) {
    return fail("request corrupt rate must be in [0, 1]");
  }
  return true;
}

DxlEmulator::DxlEmulator(const Options& options)
    : options_(options), rng_(options.seed), request_rng_(options.seed ^ 0x9E3779B9u) {
  std::string error;
  if (!options_.IsValid(&error)) throw std::invalid_argument("dxl emulator: " + error);
  for (const ServoConfig& config : options_.servos) {
    auto servo = std::make_unique<Servo>();
    servo->config = config;
    servo->Configure();
    servo->RebuildMotor(config.initial_position_rad);
    servo->ResetRam(0.0);
    servos_.push_back(std::move(servo));
  }
}

DxlEmulator::~DxlEmulator() { Vanish(); }

DxlEmulator::Servo* DxlEmulator::Find(uint8_t id) {
  for (auto& servo : servos_) {
    if (servo->id() == id) return servo.get();
  }
  return nullptr;
}
const DxlEmulator::Servo* DxlEmulator::Find(uint8_t id) const {
  return const_cast<DxlEmulator*>(this)->Find(id);
}

bool DxlEmulator::Hears(const Servo& servo) const {
  if (servo.config.baud_bps == 0 || host_baud_bps_ == 0) return true;
  return xs::BaudOfCode(servo.Get(xs::kBaudRate)) == host_baud_bps_;
}

void DxlEmulator::AdvanceTime(double dt_s) {
  std::lock_guard<std::mutex> lock(mutex_);
  StepLocked(dt_s);
  time_moved_ = true;
}

void DxlEmulator::StepLocked(double dt_s) {
  while (dt_s > 1e-12) {
    const double step_s = std::min(dt_s, options_.physics_step_s);
    for (auto& servo : servos_) servo->Step(t_s_, step_s);
    t_s_ += step_s;
    dt_s -= step_s;
  }
}

double DxlEmulator::time_s() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return t_s_;
}

dxl::Bytes DxlEmulator::Handle(const dxl::Packet& request) {
  std::lock_guard<std::mutex> lock(mutex_);
  Bytes reply = HandleLocked(request);
  if (goals_.size() > options_.max_goal_records) {
    counters_.goals_not_recorded += goals_.size() - options_.max_goal_records;
    goals_.resize(options_.max_goal_records);
  }
  return reply;
}

dxl::Bytes DxlEmulator::HandleLocked(const dxl::Packet& request) {
  ++counters_.packets;
  const Bytes& p = request.params;
  const bool broadcast = request.id == dxl::kBroadcastId;
  Bytes out;
  // Status Return Level (68): 0 answers PING only, 1 adds the reads, 2 answers everything.
  auto reply = [&out, &request](const Servo& s, uint8_t error, const Bytes& params) {
    const int32_t level = s.Get(xs::kStatusReturnLevel);
    const Instruction in = request.instruction;
    const bool is_read = in == Instruction::kRead || in == Instruction::kSyncRead || in == Instruction::kBulkRead;
    if (in != Instruction::kPing && level < (is_read ? 1 : 2)) return;
    const Bytes packet = dxl::EncodeStatus(s.id(), error | s.Alert(), params);
    out.insert(out.end(), packet.begin(), packet.end());
  };
  // One servo's part of a SYNC or BULK instruction: its read is answered, its write applied.
  auto serve = [&](Servo& s, bool is_read, uint16_t address, uint16_t size, const uint8_t* data) {
    s.last_comm_t_s = t_s_;
    if (is_read) {
      Bytes read;
      const uint8_t error = s.ReadBytes(address, size, &read);
      reply(s, error, error == 0 ? read : Bytes{});
    } else if (s.CheckWrite(address, data, size) == 0) {
      s.ApplyWrite(address, data, size, t_s_, &goals_);
    }
  };

  switch (request.instruction) {
    case Instruction::kSyncRead:
    case Instruction::kSyncWrite: {
      if (!broadcast || p.size() < 4) return out;
      const uint16_t address = static_cast<uint16_t>(dxl::ReadLe(&p[0], 2));
      const uint16_t size = static_cast<uint16_t>(dxl::ReadLe(&p[2], 2));
      const bool is_read = request.instruction == Instruction::kSyncRead;
      const size_t stride = is_read ? 1 : size + 1u;
      if (stride == 0 || (p.size() - 4) % stride != 0) return out;
      for (size_t at = 4; at < p.size(); at += stride) {
        Servo* s = Find(p[at]);
        if (s != nullptr && Hears(*s)) serve(*s, is_read, address, size, p.data() + at + 1);
      }
      return out;
    }
    case Instruction::kBulkRead:
    case Instruction::kBulkWrite: {
      // Per id: ID, ADDR_L, ADDR_H, LEN_L, LEN_H (and LEN data bytes for a write).
      if (!broadcast) return out;
      const bool is_read = request.instruction == Instruction::kBulkRead;
      for (size_t at = 0; at + 5 <= p.size();) {
        const uint8_t id = p[at];
        const auto address = static_cast<uint16_t>(dxl::ReadLe(&p[at + 1], 2));
        const auto size = static_cast<uint16_t>(dxl::ReadLe(&p[at + 3], 2));
        const size_t data_at = at + 5;
        at = data_at + (is_read ? 0 : size);
        if (at > p.size()) break;  // truncated: the rest is not trustworthy
        Servo* s = Find(id);
        if (s != nullptr && Hears(*s)) serve(*s, is_read, address, size, p.data() + data_at);
      }
      return out;
    }
    default: break;
  }

  for (auto& servo : servos_) {
    Servo& s = *servo;
    if (!broadcast && s.id() != request.id) continue;
    if (!Hears(s)) continue;
    s.last_comm_t_s = t_s_;
    // A broadcast gets no status packet except from PING.
    auto answer = [&](uint8_t error, const Bytes& params = {}) {
      if (!broadcast || request.instruction == Instruction::kPing) reply(s, error, params);
    };
    switch (request.instruction) {
      case Instruction::kPing: {
        Bytes params;
        dxl::AppendLe(&params, static_cast<uint32_t>(s.Get(xs::kModelNumber)), 2);
        params.push_back(kFirmware);
        answer(0, params);
        break;
      }
      case Instruction::kRead: {
        if (p.size() != 4) {
          answer(Code(ErrorCode::kDataLength));
          break;
        }
        Bytes data;
        const uint8_t error = s.ReadBytes(static_cast<uint16_t>(dxl::ReadLe(&p[0], 2)),
                                          static_cast<uint16_t>(dxl::ReadLe(&p[2], 2)), &data);
        answer(error, error == 0 ? data : Bytes{});
        break;
      }
      case Instruction::kWrite:
      case Instruction::kRegWrite: {
        uint8_t error = Code(ErrorCode::kDataLength);
        if (p.size() >= 3) {
          const auto address = static_cast<uint16_t>(dxl::ReadLe(&p[0], 2));
          error = s.CheckWrite(address, p.data() + 2, p.size() - 2);
          if (error == 0 && request.instruction == Instruction::kWrite) {
            s.ApplyWrite(address, p.data() + 2, p.size() - 2, t_s_, &goals_);
          } else if (error == 0) {
            s.registered = Servo::Registered{address, Bytes(p.begin() + 2, p.end())};
            s.table[xs::kRegisteredInstruction] = 1;
          }
        }
        answer(error);
        break;
      }
      case Instruction::kAction: {
        if (s.registered) {
          // Checked again: the servo may have changed since (torque on, a tripped watchdog).
          const Servo::Registered r = *s.registered;
          s.registered.reset();
          s.table[xs::kRegisteredInstruction] = 0;
          const uint8_t error = s.CheckWrite(r.address, r.data.data(), r.data.size());
          if (error == 0) s.ApplyWrite(r.address, r.data.data(), r.data.size(), t_s_, &goals_);
          answer(error);
        } else {
          answer(0);
        }
        break;
      }
      case Instruction::kFactoryReset: {
        const uint8_t scope = p.size() == 1 ? p[0] : 0;
        if (scope != 0xFF && scope != 0x01 && scope != 0x02) {
          answer(Code(ErrorCode::kDataRange));
          break;
        }
        // e-manual: a broadcast FACTORY_RESET with 0xFF is not executed (every servo would
        // become id 1).
        if (broadcast && scope == 0xFF) break;
        answer(0);
        s.FactoryDefaults(scope != 0xFF, scope == 0x02);
        s.motor_offset_rad = 0.0;
        s.RebuildMotor(s.motor->position());
        s.ResetRam(t_s_);
        break;
      }
      case Instruction::kClear: {
        const bool multi_turn = p.size() == 5 && p[0] == 0x01 &&
                                Bytes(p.begin() + 1, p.end()) == dxl::ClearKey(dxl::ClearWhat::kMultiTurn);
        const bool errors = p.size() == 5 && p[0] == 0x02 &&
                            Bytes(p.begin() + 1, p.end()) == dxl::ClearKey(dxl::ClearWhat::kErrors);
        if (!multi_turn && !errors) {
          answer(Code(ErrorCode::kDataRange));
        } else if (multi_turn && std::fabs(s.motor->rate()) > 1e-3) {
          answer(Code(ErrorCode::kResultFail));  // only while standing still
        } else if (multi_turn) {
          // The revolution count goes, the angle within the turn stays.
          const double shown = s.motor->position() + s.JointToRegisterRad();
          const double turn = 2.0 * M_PI;
          s.motor_offset_rad += std::remainder(shown, turn) - shown;
          s.UpdatePresent(t_s_);
          answer(0);
        } else {
          s.table[xs::kHardwareErrorStatus] = 0;
          answer(0);
        }
        break;
      }
      case Instruction::kReboot: {
        answer(0);
        s.RebuildMotor(s.motor->position());
        s.ResetRam(t_s_);
        break;
      }
      default:
        answer(Code(ErrorCode::kInstruction));
        break;
    }
  }
  return out;
}

void DxlEmulator::SetFaults(const Faults& faults) {
  Options probe = options_;
  probe.faults = faults;
  std::string error;
  if (!probe.IsValid(&error)) throw std::invalid_argument("dxl emulator faults: " + error);
  std::lock_guard<std::mutex> lock(mutex_);
  options_.faults = faults;
}

void DxlEmulator::InjectHardwareError(uint8_t id, uint8_t bits) {
  std::lock_guard<std::mutex> lock(mutex_);
  Servo* s = Find(id);
  if (s == nullptr) throw std::invalid_argument("dxl emulator: no servo " + std::to_string(id));
  s->table[xs::kHardwareErrorStatus] |= bits;
  s->table[xs::kTorqueEnable] = 0;  // the servo's shutdown reaction
}

std::vector<DxlEmulator::GoalRecord> DxlEmulator::goals() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return goals_;
}

int32_t DxlEmulator::RegisterValue(uint8_t id, uint16_t address) const {
  std::lock_guard<std::mutex> lock(mutex_);
  const Servo* s = Find(id);
  if (s == nullptr || !s->FieldAt(address)) throw std::invalid_argument("no such register");
  return s->Get(address);
}

double DxlEmulator::position_rad(uint8_t id) const {
  std::lock_guard<std::mutex> lock(mutex_);
  return Find(id)->motor->position();
}

double DxlEmulator::rate_radps(uint8_t id) const {
  std::lock_guard<std::mutex> lock(mutex_);
  return Find(id)->motor->rate();
}

bool DxlEmulator::at_hard_stop(uint8_t id) const {
  std::lock_guard<std::mutex> lock(mutex_);
  return Find(id)->motor->at_hard_stop();
}

DxlEmulator::Counters DxlEmulator::counters() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return counters_;
}

bool DxlEmulator::WaitForReplies(size_t n, double guard_timeout_s) const {
  std::unique_lock<std::mutex> lock(mutex_);
  return replies_cv_.wait_for(lock, std::chrono::duration<double>(guard_timeout_s), [&] {
    return counters_.replies_sent + counters_.replies_dropped >= n;
  });
}

std::string DxlEmulator::port_path() const {
  return options_.link_path.empty() ? slave_path_ : options_.link_path;
}

Status DxlEmulator::Start() {
  if (running_) return Status::Ok();
  master_fd_ = posix_openpt(O_RDWR | O_NOCTTY);
  if (master_fd_ < 0 || grantpt(master_fd_) != 0 || unlockpt(master_fd_) != 0) {
    ClosePty();
    return {ErrorKind::kPortLost, "posix_openpt: " + internal::ErrnoText(errno)};
  }
  char name[128];
  if (ptsname_r(master_fd_, name, sizeof(name)) != 0) {
    ClosePty();
    return {ErrorKind::kPortLost, "ptsname failed"};
  }
  slave_path_ = name;
  // Holding the slave open keeps the master readable across host reconnects, and raw mode
  // keeps the line discipline from translating bytes before the host configures the port.
  slave_fd_ = ::open(name, O_RDWR | O_NOCTTY | O_CLOEXEC);
  termios tio{};
  if (slave_fd_ < 0 || tcgetattr(slave_fd_, &tio) != 0) {
    ClosePty();
    return {ErrorKind::kPortLost, "cannot open pty slave"};
  }
  cfmakeraw(&tio);
  tcsetattr(slave_fd_, TCSANOW, &tio);
  fcntl(master_fd_, F_SETFL, fcntl(master_fd_, F_GETFL) | O_NONBLOCK);
  if (pipe(wake_pipe_) != 0) {
    ClosePty();
    return {ErrorKind::kPortLost, "pipe failed"};
  }
  if (!options_.link_path.empty()) {
    const Status linked = MakeLink();
    if (!linked.ok()) {
      ClosePty();
      return linked;
    }
  }
  running_ = true;
  thread_ = std::thread([this] { IoLoop(); });
  return Status::Ok();
}

void DxlEmulator::Vanish() {
  if (!running_) return;
  running_ = false;
  const char byte = 'x';
  if (::write(wake_pipe_[1], &byte, 1) < 0) { /* the loop also polls running_ */ }
  thread_.join();
  RemoveOwnLink();
  ClosePty();
}

namespace {
// What a symlink points at, or "" when `path` is not a symlink.
std::string LinkTarget(const std::string& path) {
  char target[PATH_MAX];
  const ssize_t n = ::readlink(path.c_str(), target, sizeof(target) - 1);
  return n < 0 ? std::string() : std::string(target, static_cast<size_t>(n));
}
}  // namespace

Status DxlEmulator::MakeLink() {
  const std::string& link = options_.link_path;
  struct stat info {};
  if (::lstat(link.c_str(), &info) == 0) {
    // Only the leftover of an emulator that died is ours to replace: a symlink into /dev/pts/
    // whose pty is gone. Anything else (a file, a directory, a live link) belongs to someone.
    const std::string target = LinkTarget(link);
    struct stat pointee {};
    const bool stale_emulator_link = S_ISLNK(info.st_mode) && target.rfind("/dev/pts/", 0) == 0 &&
                                     ::stat(link.c_str(), &pointee) != 0;
    if (!stale_emulator_link) {
      return {ErrorKind::kInvalidArgument,
              "link path " + link + " exists and is not a stale emulator link; refusing to replace it"};
    }
    if (::unlink(link.c_str()) != 0) {
      return {ErrorKind::kPortLost, "cannot remove stale link " + link + ": " + internal::ErrnoText(errno)};
    }
  }
  // symlink() never replaces: a path that appeared meanwhile makes it fail with EEXIST.
  if (::symlink(slave_path_.c_str(), link.c_str()) != 0) {
    return {ErrorKind::kPortLost, "cannot create link " + link + ": " + internal::ErrnoText(errno)};
  }
  own_link_ = true;
  return Status::Ok();
}

void DxlEmulator::RemoveOwnLink() {
  if (!own_link_) return;
  own_link_ = false;
  // Someone may have replaced the link since: remove it only while it is still ours.
  if (LinkTarget(options_.link_path) == slave_path_) ::unlink(options_.link_path.c_str());
}

void DxlEmulator::ClosePty() {
  for (int* fd : {&master_fd_, &slave_fd_, &wake_pipe_[0], &wake_pipe_[1]}) {
    if (*fd >= 0) ::close(*fd);
    *fd = -1;
  }
}

void DxlEmulator::IoLoop() {
  using Clock = std::chrono::steady_clock;
  auto last = Clock::now();
  auto wire_busy_until = last;
  dxl::PacketParser parser;
  // When the request's and the reply's bytes would have left a real bus.
  auto WireDue = [this](const dxl::Packet& request, size_t reply_bytes, Clock::time_point* busy) {
    const auto now = Clock::now();
    if (options_.wire_baud_bps <= 0) return now;
    const size_t request_bytes =
        dxl::EncodeInstruction(request.id, request.instruction, request.params).size();
    const double wire_s =
        static_cast<double>(request_bytes + reply_bytes) * 10.0 / options_.wire_baud_bps;
    *busy = std::max(now, *busy) +
            std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(wire_s));
    return *busy;
  };
  auto last_byte = last;
  while (running_) {
    pollfd fds[2] = {{master_fd_, POLLIN, 0}, {wake_pipe_[0], POLLIN, 0}};
    ::poll(fds, 2, options_.real_time || parser.buffered() > 0 ? 1 : 100);
    // A real servo's clock never stops; this thread's does when a loaded host deschedules it.
    // Bytes waiting after such a gap arrived during it, so they are handled before the time
    // moves: otherwise the emulator's own oversleep would trip the Bus Watchdog of a host that
    // never fell silent (seen at load 13: a watchdog tripped mid-move, unseen by the host).
    double overslept_s = 0.0;
    if (options_.real_time) {
      const auto now = Clock::now();
      const double gap_s = std::chrono::duration<double>(now - last).count();
      last = now;
      constexpr double kOversleep_s = 0.005;
      if (gap_s > kOversleep_s && (fds[0].revents & POLLIN) != 0) {
        overslept_s = gap_s;
      } else {
        AdvanceTime(gap_s);
      }
    }
    struct AdvanceAfter {
      DxlEmulator* emulator;
      double dt_s;
      ~AdvanceAfter() {
        if (dt_s > 0.0) emulator->AdvanceTime(dt_s);
      }
    } advance_after{this, overslept_s};
    // A packet whose LEN claimed more bytes than came: once the line has been quiet for longer
    // than a few bytes' wire time, what is buffered is dropped, as a servo's packet timeout
    // does, so that the next packet is read from its own header. In virtual time the wall clock
    // means nothing (and would make runs differ): there the gap is time moving (AdvanceTime)
    // between two bursts of bytes, checked below when the next burst arrives.
    if (options_.real_time && parser.buffered() > 0 && (fds[0].revents & POLLIN) == 0) {
      int baud = 0;
      {
        std::lock_guard<std::mutex> lock(mutex_);
        baud = host_baud_bps_;
      }
      const double gap_s = WireTime_s(16, baud > 0 ? baud : 57600) + 0.002;
      if (std::chrono::duration<double>(Clock::now() - last_byte).count() > gap_s) {
        parser.Clear();
        std::lock_guard<std::mutex> lock(mutex_);
        ++counters_.partial_packets_dropped;
      }
    }
    if ((fds[0].revents & POLLIN) == 0) continue;
    uint8_t buffer[1024];
    const ssize_t n = ::read(master_fd_, buffer, sizeof(buffer));
    if (n <= 0) continue;
    last_byte = Clock::now();
    {
      std::lock_guard<std::mutex> lock(mutex_);
      counters_.bytes_received += static_cast<size_t>(n);
      host_baud_bps_ = internal::ReadBaud(slave_fd_);
      if (!options_.real_time && time_moved_ && parser.buffered() > 0) {
        parser.Clear();
        ++counters_.partial_packets_dropped;
      }
      time_moved_ = false;
      CorruptRequestLocked(buffer, static_cast<size_t>(n));
    }
    parser.Feed(buffer, static_cast<size_t>(n));
    dxl::Packet packet;
    dxl::PacketParser::Event event;
    while ((event = parser.Next(&packet)) != dxl::PacketParser::Event::kNeedMore) {
      if (event != dxl::PacketParser::Event::kPacket) {
        std::lock_guard<std::mutex> lock(mutex_);
        ++counters_.parse_errors;
        continue;
      }
      if (packet.instruction == Instruction::kStatus) continue;
      const Bytes reply = Handle(packet);
      const auto due = WireDue(packet, reply.size(), &wire_busy_until);
      if (!reply.empty()) SendReply(reply, due);
    }
    std::lock_guard<std::mutex> lock(mutex_);
    counters_.bytes_handled += static_cast<size_t>(n);
  }
}

void DxlEmulator::CorruptRequestLocked(uint8_t* bytes, size_t n) {
  const double rate = options_.faults.request_corrupt_byte_rate;
  if (rate <= 0.0) return;
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  std::uniform_int_distribution<int> flip(1, 255);
  for (size_t i = 0; i < n; ++i) {
    if (unit(request_rng_) >= rate) continue;
    bytes[i] = static_cast<uint8_t>(bytes[i] ^ flip(request_rng_));
    ++counters_.request_bytes_corrupted;
  }
}

void DxlEmulator::SendReply(const dxl::Bytes& reply, std::chrono::steady_clock::time_point due) {
  // Busy-wait: sleeping cannot resolve the tens of microseconds a packet takes at 4 Mbps.
  while (std::chrono::steady_clock::now() < due) {
  }
  Bytes bytes = reply;
  double delay_s = 0.0;
  bool drop = false;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    const Faults& f = options_.faults;
    std::uniform_real_distribution<double> unit(0.0, 1.0);
    drop = f.drop_reply_rate > 0.0 && unit(rng_) < f.drop_reply_rate;
    if (f.corrupt_byte_rate > 0.0) {
      std::uniform_int_distribution<int> flip(1, 255);
      for (uint8_t& b : bytes) {
        if (unit(rng_) >= f.corrupt_byte_rate) continue;
        b = static_cast<uint8_t>(b ^ flip(rng_));
        ++counters_.reply_bytes_corrupted;
      }
    }
    delay_s = f.reply_delay_s;
  }
  if (delay_s > 0.0) std::this_thread::sleep_for(std::chrono::duration<double>(delay_s));
  if (!drop) {
    size_t done = 0;
    while (done < bytes.size() && running_) {
      const ssize_t n = ::write(master_fd_, bytes.data() + done, bytes.size() - done);
      if (n > 0) {
        done += static_cast<size_t>(n);
      } else if (n < 0 && errno == EAGAIN) {
        pollfd pfd{master_fd_, POLLOUT, 0};
        ::poll(&pfd, 1, 10);
      } else {
        break;
      }
    }
  }
  std::lock_guard<std::mutex> lock(mutex_);
  ++(drop ? counters_.replies_dropped : counters_.replies_sent);
  if (!drop) counters_.bytes_sent += bytes.size();
  replies_cv_.notify_all();
}

}  // namespace pantilt::drivers
