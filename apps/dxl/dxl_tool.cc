// Bench tool for a Dynamixel X-series bus: scan, ping, read/write a register, reboot or clear a
// servo, move the pan-tilt head, spin a wheel, show live state. The tool owns the clock and
// hands its time to the drivers. It refuses what could hurt a robot: ids outside 0-252, a spin
// of a joint servo (unless forced, and then within its limits, with its mode restored), and it
// holds the head where it moved it unless told to release it.
#include <CLI/CLI.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <iostream>
#include <set>
#include <thread>

#include "pantilt/drivers/control_table.h"
#include "pantilt/drivers/dxl_bus.h"
#include "pantilt/drivers/dynamixel.h"
#include "pantilt/drivers/transport.h"
#include "cli_common.h"

namespace {

namespace drv = pantilt::drivers;
namespace dxl = pantilt::drivers::dxl;
namespace xs = pantilt::drivers::xseries;
constexpr double kDegPerRad = 57.29577951308232;

double Now_s() {
  static const auto t0 = std::chrono::steady_clock::now();
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

void SleepUntil(double t_s) {
  const double left = t_s - Now_s();
  if (left > 0.0) std::this_thread::sleep_for(std::chrono::duration<double>(left));
}

// Degrees (default) or radians, the same in every subcommand.
struct Units {
  bool radians = false;
  double ToRad(double value) const { return radians ? value : value / kDegPerRad; }
  double FromRad(double rad) const { return radians ? rad : rad * kDegPerRad; }
  const char* angle() const { return radians ? "rad" : "deg"; }
  const char* rate() const { return radians ? "rad/s" : "deg/s"; }
  std::string Angle(double rad) const {
    char text[32];
    std::snprintf(text, sizeof(text), radians ? "%.4f rad" : "%.2f deg", FromRad(rad));
    return text;
  }
  std::string Rate(double radps) const {
    char text[32];
    std::snprintf(text, sizeof(text), radians ? "%.4f rad/s" : "%.2f deg/s", FromRad(radps));
    return text;
  }
};

int Report(const drv::Status& status) {
  if (status.ok()) return 0;
  std::cerr << "dxl_tool: " << status.ToString() << "\n";
  return 1;
}

int Fail(const std::string& why) {
  std::cerr << "dxl_tool: " << why << "\n";
  return 1;
}

// A register by name ("goal_position") or by address ("116").
xs::Field FieldOrThrow(const std::string& text) {
  const bool numeric = !text.empty() && text.find_first_not_of("0123456789") == std::string::npos;
  const auto field = numeric ? xs::FieldAt(static_cast<uint16_t>(std::min(std::stoul(text), 65535ul)))
                             : xs::FieldByName(text);
  if (!field) {
    std::string known;
    for (const auto& f : xs::Fields()) known += " " + std::string(f.name) + "(" + std::to_string(f.address) + ")";
    throw std::invalid_argument((numeric ? "no register at address " : "unknown register '") + text +
                                (numeric ? "" : "'") + "; known:" + known);
  }
  return *field;
}

int32_t Normalize(const xs::Field& field, int32_t value) {
  if (!xs::IsSigned(field) && field.size < 4) value &= (1 << (8 * field.size)) - 1;
  return value;
}

// Why a servo refused a write, from its error code and its own registers.
std::string ExplainRefusal(drv::DxlBus& bus, uint8_t id, const xs::Field& field, uint8_t error_byte) {
  const dxl::ErrorCode code = dxl::ErrorCodeOf(error_byte);
  int32_t value = 0;
  if (code == dxl::ErrorCode::kAccess && field.access == xs::Access::kRead) return field.name + std::string(" is read-only");
  if (code == dxl::ErrorCode::kAccess && field.area == xs::Area::kEeprom &&
      bus.ReadValue(id, xs::kTorqueEnable, 1, &value).ok() && value != 0) {
    return std::string(field.name) + " is an EEPROM item, writable only with torque off, and torque is on: " +
           "write " + std::to_string(id) + " torque_enable 0 first";
  }
  if (code == dxl::ErrorCode::kDataRange && bus.ReadValue(id, xs::kBusWatchdog, 1, &value).ok() &&
      value == xs::kBusWatchdogTripped) {
    return "the Bus Watchdog has tripped, so the servo refuses goals: write " + std::to_string(id) +
           " bus_watchdog 0 to clear it";
  }
  if (code == dxl::ErrorCode::kDataRange) {
    return "value outside " + std::string(field.name) + "'s range [" + std::to_string(field.min) + ", " +
           std::to_string(field.max) + "]";
  }
  if (code == dxl::ErrorCode::kDataLimit) {
    int32_t low = 0, high = 0;
    if (field.address == xs::kGoalPosition && bus.ReadValue(id, xs::kMinPositionLimit, 4, &low).ok() &&
        bus.ReadValue(id, xs::kMaxPositionLimit, 4, &high).ok()) {
      return "goal outside the servo's position limits [" + std::to_string(low) + ", " + std::to_string(high) +
             "] ticks (min/max_position_limit)";
    }
    if (field.address == xs::kGoalVelocity && bus.ReadValue(id, xs::kVelocityLimit, 4, &high).ok()) {
      return "goal beyond the servo's velocity_limit " + std::to_string(high);
    }
  }
  if (code == dxl::ErrorCode::kResultFail && field.address == xs::kTorqueEnable) {
    return "a hardware error is latched: reboot the servo first (dxl_tool reboot " + std::to_string(id) + ")";
  }
  return dxl::DescribeErrorByte(error_byte);
}

int Scan(const std::string& port, const std::vector<int>& bauds, double margin_s, int first, int last,
         bool each) {
  // A servo answers at one baud rate; the same id at several means one servo counted again (the
  // emulator without --baud answers at any rate), so servos are counted by id.
  std::set<int> ids;
  std::vector<int> answering_bauds;
  for (int baud : bauds) {
    drv::SerialPort serial({port, baud});
    const drv::Status opened = serial.Open();
    if (!opened.ok()) return Report(opened);
    drv::DxlBus bus(&serial, {margin_s});
    std::fprintf(stderr, "scanning at %d bd ...", baud);
    std::vector<drv::DxlBus::PingInfo> found;
    if (each) {
      found = bus.Scan(static_cast<uint8_t>(first), static_cast<uint8_t>(last), [&](uint8_t id) {
        // Redrawn in place on a terminal only: a log file gets the one line below per rate.
        if (pantilt::apps::StderrIsTerminal()) {
          std::fprintf(stderr, "\rscanning at %d bd: id %3d of %d-%d", baud, id, first, last);
        }
      });
    } else {
      found = bus.BroadcastPing();
      found.erase(std::remove_if(found.begin(), found.end(),
                                 [&](const auto& info) { return info.id < first || info.id > last; }),
                  found.end());
    }
    std::fprintf(stderr, " %zu found\n", found.size());
    for (const auto& info : found) {
      std::printf("%7d bd  id %3d  %-12s firmware %d%s\n", baud, info.id, xs::ModelName(info.model_number).c_str(),
                  info.firmware, dxl::HasAlert(info.error) ? "  ALERT (hardware error latched)" : "");
    }
    for (const auto& info : found) ids.insert(info.id);
    if (!found.empty()) answering_bauds.push_back(baud);
  }
  std::printf("%zu servo(s) found\n", ids.size());
  if (answering_bauds.size() > 1) {
    std::string rates;
    for (int b : answering_bauds) rates += (rates.empty() ? "" : ", ") + std::to_string(b);
    std::printf("note: servos answered at %zu baud rates (%s); a real servo answers at one (an "
                "emulator without --baud answers at any)\n",
                answering_bauds.size(), rates.c_str());
  }
  return 0;
}

int Ping(drv::DxlBus& bus, int id) {
  drv::DxlBus::PingInfo info;
  const drv::Status status = bus.Ping(static_cast<uint8_t>(id), &info);
  if (status.ok()) {
    std::printf("id %d: %s firmware %d, status %s\n", id, xs::ModelName(info.model_number).c_str(),
                info.firmware, dxl::DescribeErrorByte(info.error).c_str());
  }
  return Report(status);
}

int ReadRegister(drv::DxlBus& bus, int id, const std::string& name, const Units& units) {
  const xs::Field field = FieldOrThrow(name);
  int32_t value = 0;
  const drv::Status status = bus.ReadValue(static_cast<uint8_t>(id), field.address, field.size, &value);
  if (!status.ok()) return Report(status);
  std::printf("id %d %s (addr %d, %d byte%s) = %s\n", id, field.name, field.address, field.size,
              field.size > 1 ? "s" : "", xs::DescribeValue(field, Normalize(field, value), units.radians).c_str());
  return 0;
}

int WriteRegister(drv::DxlBus& bus, int id, const std::string& name, int64_t value, const Units& units) {
  const xs::Field field = FieldOrThrow(name);
  if (field.access == xs::Access::kRead) return Fail(std::string(field.name) + " is read-only");
  if (value < field.min || value > field.max) {
    return Fail("value " + std::to_string(value) + " outside " + field.name + "'s range [" +
                std::to_string(field.min) + ", " + std::to_string(field.max) + "]; nothing sent");
  }
  const auto u8 = static_cast<uint8_t>(id);
  dxl::Bytes data;
  dxl::AppendLe(&data, static_cast<uint32_t>(value), field.size);
  drv::DxlBus::Reply reply;
  const drv::Status status = bus.Write(u8, field.address, data, &reply);
  if (status.kind() == drv::ErrorKind::kServoError) {
    return Fail("servo " + std::to_string(id) + " refused " + field.name + " = " + std::to_string(value) + ": " +
                ExplainRefusal(bus, u8, field, reply.error));
  }
  if (!status.ok()) return Report(status);
  int32_t back = 0;
  const drv::Status read = bus.ReadValue(u8, field.address, field.size, &back);
  if (!read.ok()) return Fail("wrote " + std::string(field.name) + " but cannot read it back: " + read.ToString());
  back = Normalize(field, back);
  std::printf("id %d %s (addr %d) = %s%s\n", id, field.name, field.address,
              xs::DescribeValue(field, back, units.radians).c_str(),
              back == value ? ", written and read back" : ", read back differs from the value written");
  return back == value ? 0 : 1;
}

int Reboot(drv::DxlBus& bus, int id) {
  const auto u8 = static_cast<uint8_t>(id);
  const drv::Status status = bus.Reboot(u8);
  if (!status.ok()) return Report(status);
  // The reply comes before the restart; the servo answers again once it is up.
  drv::DxlBus::PingInfo info;
  drv::Status ping = drv::Status{drv::ErrorKind::kTimeout, "no answer"};
  for (double t_end = Now_s() + 3.0; Now_s() < t_end && !ping.ok(); SleepUntil(Now_s() + 0.05)) {
    ping = bus.Ping(u8, &info);
  }
  if (!ping.ok()) return Fail("servo " + std::to_string(id) + " did not answer after the reboot: " + ping.ToString());
  int32_t bits = 0;
  const drv::Status read = bus.ReadValue(u8, xs::kHardwareErrorStatus, 1, &bits);
  if (!read.ok()) return Report(read);
  std::printf("id %d rebooted; hardware error status %s; torque is off\n", id,
              xs::DescribeValue(*xs::FieldAt(xs::kHardwareErrorStatus), bits & 0xFF).c_str());
  return (bits & 0xFF) == 0 ? 0 : 1;
}

int Clear(drv::DxlBus& bus, int id, bool multi_turn) {
  const auto what = multi_turn ? dxl::ClearWhat::kMultiTurn : dxl::ClearWhat::kErrors;
  drv::DxlBus::Reply reply;
  const drv::Status status = bus.Clear(static_cast<uint8_t>(id), what, &reply);
  if (status.kind() == drv::ErrorKind::kServoError) {
    const dxl::ErrorCode code = dxl::ErrorCodeOf(reply.error);
    if (code == dxl::ErrorCode::kInstruction) {
      return Fail("servo " + std::to_string(id) + " does not know CLEAR (older firmware): use reboot");
    }
    if (code == dxl::ErrorCode::kResultFail) {
      return Fail("servo " + std::to_string(id) + " refused CLEAR: " +
                  (multi_turn ? "it must be standing still" : "the error's cause is still present; use reboot"));
    }
  }
  if (!status.ok()) return Report(status);
  std::printf("id %d: %s cleared\n", id, multi_turn ? "multi-turn count" : "latched errors");
  return 0;
}

std::string HeadLimits(const drv::PanTiltLimits& limits, const Units& units) {
  return "pan [" + units.Angle(limits.pan.min_rad) + ", " + units.Angle(limits.pan.max_rad) + "], tilt [" +
         units.Angle(limits.tilt.min_rad) + ", " + units.Angle(limits.tilt.max_rad) + "]";
}

struct MoveArgs {
  double pan = 0.0, tilt = 0.0;  // in Units
  double timeout_s = 5.0;
  double tolerance = 0.5;
  bool torque_off_on_exit = false;
};

int MovePanTilt(drv::DxlBus& bus, const drv::DynamixelPanTilt::Options& options, const MoveArgs& args,
                const Units& units) {
  const double pan = units.ToRad(args.pan), tilt = units.ToRad(args.tilt), tol = units.ToRad(args.tolerance);
  const drv::PanTiltLimits& l = options.limits;
  if (!(pan >= l.pan.min_rad && pan <= l.pan.max_rad && tilt >= l.tilt.min_rad && tilt <= l.tilt.max_rad)) {
    return Fail("target pan " + units.Angle(pan) + ", tilt " + units.Angle(tilt) + " is outside the limits " +
                HeadLimits(l, units) + "; nothing sent");
  }
  drv::DynamixelPanTilt head(&bus, options);
  drv::Status status = head.Start(Now_s());
  if (status.ok()) status = head.SetTorque(Now_s(), true);
  if (!status.ok()) return Report(status);
  const double t_end = Now_s() + args.timeout_s;
  drv::PanTiltState state;
  bool have_state = false, arrived = false;
  // NOLINTNEXTLINE(cert-flp30-c,clang-analyzer-security.FloatLoopCounter): t is the clock
  for (double t = Now_s(); t < t_end; t = Now_s()) {
    status = head.CommandPositions(t, pan, tilt);
    if (!status.ok()) break;
    status = head.Read(t, &state);
    if (!status.ok()) break;
    have_state = true;
    arrived = std::fabs(state.pan_rad - pan) <= tol && std::fabs(state.tilt_rad - tilt) <= tol;
    if (arrived) break;
    SleepUntil(t + 0.02);
  }
  if (have_state) std::printf("pan %s, tilt %s\n", units.Angle(state.pan_rad).c_str(), units.Angle(state.tilt_rad).c_str());
  int rc = Report(status);
  if (status.ok() && !arrived) {
    rc = Fail("did not arrive within " + std::to_string(args.timeout_s).substr(0, 5) + " s (target pan " +
              units.Angle(pan) + ", tilt " + units.Angle(tilt) + ", tolerance " + units.Angle(tol) + ")");
  }
  if (args.torque_off_on_exit) {
    const drv::Status off = head.SetTorque(Now_s(), false);
    if (!off.ok()) return Fail("torque off failed: " + off.ToString());
    std::printf("torque off: the joints are free\n");
  } else {
    std::printf("holding (torque on); the servos' Bus Watchdog stops them where they are once this tool "
                "has gone quiet; --torque-off-on-exit releases them\n");
  }
  return rc;
}

struct SpinArgs {
  int id = 3;
  double rate = 0.0;  // in Units per second
  double duration_s = 2.0;
  bool force = false;
};

// Stops a forced spin of a joint servo this far (at the present rate) before its limit.
constexpr double kLimitLookahead_s = 0.1;

int SpinWheel(drv::DxlBus& bus, const SpinArgs& args, const Units& units) {
  const auto u8 = static_cast<uint8_t>(args.id);
  int32_t mode = 0, torque = 0, low = 0, high = 4095;
  drv::Status status = bus.ReadValue(u8, xs::kOperatingMode, 1, &mode);
  if (status.ok()) status = bus.ReadValue(u8, xs::kTorqueEnable, 1, &torque);
  if (status.ok()) status = bus.ReadValue(u8, xs::kMinPositionLimit, 4, &low);
  if (status.ok()) status = bus.ReadValue(u8, xs::kMaxPositionLimit, 4, &high);
  if (!status.ok()) return Report(status);
  const bool wheel = mode == xs::kModeVelocity;
  if (!wheel && !args.force) {
    return Fail("servo " + std::to_string(args.id) + " is in " + xs::OperatingModeName(mode) +
                " mode (operating mode " + std::to_string(mode) +
                "), not a wheel: spinning it would rewrite its Operating Mode (EEPROM) and ignore its "
                "position limits. Use move, or --force (stops short of its limits [" + units.Angle(xs::TicksToRad(low)) +
                ", " + units.Angle(xs::TicksToRad(high)) + "] and restores its mode and torque)");
  }
  int32_t limit = 0;
  status = bus.ReadValue(u8, xs::kVelocityLimit, 4, &limit);
  if (!status.ok()) return Report(status);
  const double radps = units.ToRad(args.rate);
  const double limit_radps = xs::VelocityUnitsToRadps(limit);
  if (!std::isfinite(radps) || std::fabs(radps) > limit_radps) {
    return Fail("rate must be within the servo's velocity limit " + units.Rate(limit_radps));
  }
  const int32_t units_cmd = xs::RadpsToVelocityUnits(radps);
  std::printf("rate %s rounds to %d x 0.229 rpm = %s\n", units.Rate(radps).c_str(), units_cmd,
              units.Rate(xs::VelocityUnitsToRadps(units_cmd)).c_str());
  if (!wheel) {
    status = bus.WriteValue(u8, xs::kTorqueEnable, 1, 0);
    if (status.ok()) status = bus.WriteValue(u8, xs::kOperatingMode, 1, xs::kModeVelocity);
    if (!status.ok()) return Report(status);
  }
  // A Bus Watchdog left armed by another host (a move, the drivers) has tripped by now and
  // would refuse the goal; this tool polls the servo itself and clears it.
  int32_t watchdog = 0;
  status = bus.ReadValue(u8, xs::kBusWatchdog, 1, &watchdog);
  if (status.ok() && watchdog != 0) status = bus.WriteValue(u8, xs::kBusWatchdog, 1, 0);
  if (status.ok()) status = bus.WriteValue(u8, xs::kTorqueEnable, 1, 1);
  if (status.ok()) status = bus.WriteValue(u8, xs::kGoalVelocity, 4, units_cmd);
  const double t_end = Now_s() + args.duration_s;
  bool at_limit = false;
  while (status.ok() && Now_s() < t_end && !at_limit) {
    int32_t velocity = 0, position = 0;
    status = bus.ReadValue(u8, xs::kPresentVelocity, 4, &velocity);
    if (status.ok()) status = bus.ReadValue(u8, xs::kPresentPosition, 4, &position);
    if (!status.ok()) break;
    const double rate_now = xs::VelocityUnitsToRadps(velocity);
    const double ahead = xs::TicksToRad(position) + rate_now * kLimitLookahead_s;
    at_limit = !wheel && ((units_cmd > 0 && ahead >= xs::TicksToRad(high)) ||
                          (units_cmd < 0 && ahead <= xs::TicksToRad(low)));
    std::printf("\rid %d: %s at %s   ", args.id, units.Rate(rate_now).c_str(), units.Angle(xs::TicksToRad(position)).c_str());
    std::fflush(stdout);
    SleepUntil(Now_s() + 0.02);
  }
  std::printf("\n");
  if (at_limit) std::printf("stopped short of the position limit\n");
  // Stop whatever happened above, then leave the servo as it was found.
  drv::Status stop = bus.WriteValue(u8, xs::kGoalVelocity, 4, 0);
  if (!stop.ok()) stop = bus.WriteValue(u8, xs::kTorqueEnable, 1, 0);
  if (!wheel) {
    SleepUntil(Now_s() + 0.2);  // let it stop before torque goes off
    drv::Status restore = bus.WriteValue(u8, xs::kTorqueEnable, 1, 0);
    if (restore.ok()) restore = bus.WriteValue(u8, xs::kOperatingMode, 1, mode);
    if (restore.ok() && torque != 0) restore = bus.WriteValue(u8, xs::kTorqueEnable, 1, 1);
    if (!restore.ok()) return Fail("could not restore operating mode " + std::to_string(mode) + ": " + restore.ToString());
    std::printf("operating mode %d (%s) restored, torque %s\n", mode, xs::OperatingModeName(mode).c_str(),
                torque != 0 ? "on" : "off");
  } else if (torque == 0) {
    const drv::Status off = bus.WriteValue(u8, xs::kTorqueEnable, 1, 0);
    if (!off.ok()) return Fail("torque off failed: " + off.ToString());
  }
  if (!stop.ok()) return Fail("the stop did not reach the servo: " + stop.ToString());
  return Report(status);
}

int ShowState(drv::DxlBus& bus, const std::vector<int>& ids, int count, double rate_hz, const Units& units) {
  std::vector<uint8_t> u8(ids.begin(), ids.end());
  for (int n = 0; count <= 0 || n < count; ++n) {
    const double t = Now_s();
    std::vector<drv::DxlBus::Reply> replies;
    const drv::Status status = bus.SyncRead(xs::kPresentVelocity, 8, u8, &replies);
    for (const auto& r : replies) {
      const int32_t vel = dxl::SignExtend(dxl::ReadLe(r.data.data(), 4), 4);
      const int32_t pos = dxl::SignExtend(dxl::ReadLe(r.data.data() + 4, 4), 4);
      std::printf("id %d: %s %s%s   ", r.id, units.Angle(xs::TicksToRad(pos)).c_str(),
                  units.Rate(xs::VelocityUnitsToRadps(vel)).c_str(), dxl::HasAlert(r.error) ? " ALERT" : "");
    }
    std::printf("\n");
    if (!status.ok()) return Report(status);
    SleepUntil(t + 1.0 / rate_hz);
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"Dynamixel X-series bench tool (Protocol 2.0). Angles in degrees unless --rad."};
  pantilt::apps::StandardFlags(app);
  app.require_subcommand(1);
  app.fallthrough();  // global options (--baud, --rad, ...) may also follow the subcommand
  std::string port;
  int baud = 1000000;
  Units units;
  app.add_option("--port", port, "serial port, e.g. /dev/ttyUSB0 or the emulator's pty")->required();
  app.add_option("--baud", baud, "baud rate (57600 .. 4000000); scan without it tries 57600 (the factory "
                                 "default), 1M, 2M, 3M, 4M, 115200")
      ->capture_default_str();
  drv::DxlBus::Options bus_options;
  app.add_option("--timeout-margin", bus_options.timeout_margin_s,
                 "seconds added to the wire time of each transaction")
      ->check(pantilt::apps::PositiveSeconds())
      ->capture_default_str();
  app.add_flag("--rad", units.radians, "angles in radians (rates in rad/s) instead of degrees");

  const auto id_range = pantilt::apps::IntegerRange(0, 252);
  int first = 0, last = 252, id = 1, count = 0;
  int64_t value = 0;
  bool each = false, multi_turn = false;
  std::string reg;
  double rate_hz = 10.0;
  std::vector<int> ids = {1, 2};
  drv::DynamixelPanTilt::Options head;
  MoveArgs move_args;
  SpinArgs spin_args;

  auto* scan = app.add_subcommand("scan", "list the servos on the bus (one broadcast ping per baud rate)");
  scan->add_option("--first", first, "lowest id to list")->check(id_range)->capture_default_str();
  scan->add_option("--last", last, "highest id to list")->check(id_range)->capture_default_str();
  scan->add_flag("--each", each, "ping id by id instead of one broadcast ping (slow: about 20 ms per id)");
  auto* ping = app.add_subcommand("ping", "ping one id: model, firmware, error byte");
  ping->add_option("id", id, "servo id (0-252)")->required()->check(id_range);
  auto* read = app.add_subcommand("read", "read a register by name or address, shown with units");
  read->add_option("id", id, "servo id (0-252)")->required()->check(id_range);
  read->add_option("register", reg, "register name (e.g. present_position) or address (e.g. 132)")->required();
  auto* write = app.add_subcommand("write", "write a register by name or address (raw units), then read it back");
  write->add_option("id", id, "servo id (0-252)")->required()->check(id_range);
  write->add_option("register", reg, "register name (e.g. led) or address (e.g. 65)")->required();
  write->add_option("value", value, "raw register value")->required();
  auto* reboot = app.add_subcommand("reboot", "reboot a servo (clears a latched hardware error; torque comes up off)");
  reboot->add_option("id", id, "servo id (0-252)")->required()->check(id_range);
  auto* clear = app.add_subcommand("clear", "CLEAR instruction: latched errors, or the multi-turn count");
  clear->add_option("id", id, "servo id (0-252)")->required()->check(id_range);
  clear->add_flag("--multi-turn", multi_turn, "reset the multi-turn revolution count instead (servo standing still)");
  auto* move = app.add_subcommand("move", "move the pan-tilt head to angles; holds there unless --torque-off-on-exit");
  move->add_option("pan", move_args.pan, "pan angle (deg, or rad with --rad)")->required();
  move->add_option("tilt", move_args.tilt, "tilt angle (deg, or rad with --rad)")->required();
  move->add_option("--pan-id", head.pan_id, "pan servo id")->check(id_range)->capture_default_str();
  move->add_option("--tilt-id", head.tilt_id, "tilt servo id")->check(id_range)->capture_default_str();
  move->add_option("--timeout", move_args.timeout_s, "seconds to arrive before giving up (exit 1)")
      ->check(pantilt::apps::PositiveSeconds())->capture_default_str();
  move->add_option("--tolerance", move_args.tolerance, "how close counts as arrived (deg, or rad with --rad)")
      ->check(pantilt::apps::FiniteRange(1e-9, 1e9))->capture_default_str();
  move->add_flag("--torque-off-on-exit", move_args.torque_off_on_exit,
                 "switch torque off at the end (default: hold; a released tilt joint drops)");
  auto* spin = app.add_subcommand("spin", "spin a wheel servo (velocity mode) at a rate for a while");
  spin->add_option("id", spin_args.id, "servo id (0-252)")->required()->check(id_range);
  spin->add_option("rate", spin_args.rate, "rate (deg/s, or rad/s with --rad); rounded towards zero to the "
                                           "0.229 rpm quantum")->required();
  spin->add_option("--duration", spin_args.duration_s, "seconds")->check(pantilt::apps::SecondsOrZero())->capture_default_str();
  spin->add_flag("--force", spin_args.force,
                 "also spin a joint servo (not in velocity mode): it stops short of its position limits, "
                 "and its mode and torque are restored");
  auto* state = app.add_subcommand("state", "show live position and velocity");
  state->add_option("ids", ids, "servo ids, comma-separated (0-252)")->delimiter(',')->check(id_range)->capture_default_str();
  state->add_option("--count", count, "lines to print (0: forever)")->capture_default_str();
  state->add_option("--rate", rate_hz, "lines per second")->check(pantilt::apps::FiniteRange(1e-3, 1000.0))->capture_default_str();
  for (CLI::App* sub : app.get_subcommands({})) pantilt::apps::ListRequiredFlags(*sub);
  CLI11_PARSE(app, argc, argv);

  try {
    if (*scan) {
      const std::vector<int> bauds =
          app.count("--baud") > 0 ? std::vector<int>{baud} : drv::SerialPort::CommonBauds();
      return Scan(port, bauds, bus_options.timeout_margin_s, first, last, each || scan->count("--first") > 0 ||
                                                                             scan->count("--last") > 0);
    }
    drv::SerialPort serial({port, baud});
    const drv::Status opened = serial.Open();
    if (!opened.ok()) return Report(opened);
    drv::DxlBus bus(&serial, bus_options);
    if (*ping) return Ping(bus, id);
    if (*read) return ReadRegister(bus, id, reg, units);
    if (*write) return WriteRegister(bus, id, reg, value, units);
    if (*reboot) return Reboot(bus, id);
    if (*clear) return Clear(bus, id, multi_turn);
    if (*move) return MovePanTilt(bus, head, move_args, units);
    if (*spin) return SpinWheel(bus, spin_args, units);
    if (*state) return ShowState(bus, ids, count, rate_hz, units);
  } catch (const std::exception& e) {
    std::cerr << "dxl_tool: " << e.what() << "\n";
    return 1;
  }
  return 0;
}
