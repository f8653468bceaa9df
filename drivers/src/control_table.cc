#include "pantilt/drivers/control_table.h"

#include <algorithm>
#include <cmath>
#include <cstdio>

namespace pantilt::drivers::xseries {
namespace {
constexpr double kTwoPi = 6.283185307179586;
constexpr double kRadpsPerVelocityUnit = kVelocityUnit_rpm * kTwoPi / 60.0;
constexpr double kRadps2PerAccelUnit = kProfileAccelUnit_rpm2 * kTwoPi / 3600.0;
constexpr int64_t kI32Min = -2147483648LL;
constexpr int64_t kI32Max = 2147483647LL;
}  // namespace

std::string DescribeHardwareError(uint8_t bits) {
  struct Bit {
    uint8_t mask;
    const char* name;
  };
  static const Bit kBits[] = {{kHwInputVoltage, "input voltage"},
                              {kHwOverheating, "overheating"},
                              {kHwMotorEncoder, "motor encoder"},
                              {kHwElectricalShock, "electrical shock"},
                              {kHwOverload, "overload"}};
  std::string text;
  for (const Bit& bit : kBits) {
    if ((bits & bit.mask) == 0) continue;
    if (!text.empty()) text += ", ";
    text += bit.name;
  }
  const uint8_t unknown = bits & static_cast<uint8_t>(~(kHwInputVoltage | kHwOverheating |
                                                        kHwMotorEncoder | kHwElectricalShock |
                                                        kHwOverload));
  if (unknown != 0) text += (text.empty() ? "" : ", ") + std::string("unknown bits");
  return text.empty() ? "none" : text;
}

namespace {
constexpr int kBaudCodes[] = {9600, 57600, 115200, 1000000, 2000000, 3000000, 4000000, 4500000};
}  // namespace

int BaudOfCode(int code) {
  return code >= 0 && code < 8 ? kBaudCodes[code] : 0;
}

int CodeOfBaud(int baud_bps) {
  for (int code = 0; code < 8; ++code) {
    if (kBaudCodes[code] == baud_bps) return code;
  }
  return -1;
}

std::string ModelName(uint16_t model_number) {
  switch (model_number) {
    case kModelXM430W350: return "XM430-W350";
    case kModelXM430W210: return "XM430-W210";
    case kModelXL430W250: return "XL430-W250";
    default: return "model " + std::to_string(model_number);
  }
}

namespace {

std::vector<Field> BuildTable(bool xl430) {
  using A = Access;
  using R = Area;
  std::vector<Field> t = {
      {"model_number", kModelNumber, 2, R::kEeprom, A::kRead, 0, 65535, xl430 ? kModelXL430W250 : kModelXM430W350},
      {"model_information", 2, 4, R::kEeprom, A::kRead, 0, kI32Max, 0},
      {"firmware_version", kFirmwareVersion, 1, R::kEeprom, A::kRead, 0, 255, 45},
      {"id", kId, 1, R::kEeprom, A::kReadWrite, 0, 252, 1},
      {"baud_rate", kBaudRate, 1, R::kEeprom, A::kReadWrite, 0, 7, 1},
      {"return_delay_time", kReturnDelayTime, 1, R::kEeprom, A::kReadWrite, 0, 254, 250},
      {"drive_mode", kDriveMode, 1, R::kEeprom, A::kReadWrite, 0, 13, 0},
      {"operating_mode", kOperatingMode, 1, R::kEeprom, A::kReadWrite, 0, 16, kModePosition},
      {"secondary_id", kSecondaryId, 1, R::kEeprom, A::kReadWrite, 0, 255, 255},
      {"protocol_type", kProtocolType, 1, R::kEeprom, A::kReadWrite, 1, 2, 2},
      {"homing_offset", kHomingOffset, 4, R::kEeprom, A::kReadWrite, -1044479, 1044479, 0},
      {"moving_threshold", 24, 4, R::kEeprom, A::kReadWrite, 0, 1023, 10},
      {"temperature_limit", 31, 1, R::kEeprom, A::kReadWrite, 0, 100, xl430 ? 72 : 80},
      {"max_voltage_limit", 32, 2, R::kEeprom, A::kReadWrite, xl430 ? 60 : 95, xl430 ? 140 : 160, xl430 ? 140 : 160},
      {"min_voltage_limit", 34, 2, R::kEeprom, A::kReadWrite, xl430 ? 60 : 95, xl430 ? 140 : 160, xl430 ? 60 : 95},
      {"pwm_limit", kPwmLimit, 2, R::kEeprom, A::kReadWrite, 0, 885, 885},
      {"current_limit", kCurrentLimit, 2, R::kEeprom, A::kReadWrite, 0, 1193, 1193},
      {"velocity_limit", kVelocityLimit, 4, R::kEeprom, A::kReadWrite, 0, 1023, xl430 ? 265 : 200},
      {"max_position_limit", kMaxPositionLimit, 4, R::kEeprom, A::kReadWrite, 0, 4095, 4095},
      {"min_position_limit", kMinPositionLimit, 4, R::kEeprom, A::kReadWrite, 0, 4095, 0},
      {"shutdown", kShutdown, 1, R::kEeprom, A::kReadWrite, 0, 255, 52},
      {"torque_enable", kTorqueEnable, 1, R::kRam, A::kReadWrite, 0, 1, 0},
      {"led", kLed, 1, R::kRam, A::kReadWrite, 0, 1, 0},
      {"status_return_level", kStatusReturnLevel, 1, R::kRam, A::kReadWrite, 0, 2, 2},
      {"registered_instruction", kRegisteredInstruction, 1, R::kRam, A::kRead, 0, 1, 0},
      {"hardware_error_status", kHardwareErrorStatus, 1, R::kRam, A::kRead, 0, 255, 0},
      {"velocity_i_gain", 76, 2, R::kRam, A::kReadWrite, 0, 16383, xl430 ? 1000 : 1920},
      {"velocity_p_gain", 78, 2, R::kRam, A::kReadWrite, 0, 16383, 100},
      {"position_d_gain", 80, 2, R::kRam, A::kReadWrite, 0, 16383, 0},
      {"position_i_gain", 82, 2, R::kRam, A::kReadWrite, 0, 16383, 0},
      {"position_p_gain", 84, 2, R::kRam, A::kReadWrite, 0, 16383, xl430 ? 640 : 800},
      {"feedforward_2nd_gain", 88, 2, R::kRam, A::kReadWrite, 0, 16383, 0},
      {"feedforward_1st_gain", 90, 2, R::kRam, A::kReadWrite, 0, 16383, 0},
      {"bus_watchdog", kBusWatchdog, 1, R::kRam, A::kReadWrite, 0, 127, 0},
      {"goal_pwm", kGoalPwm, 2, R::kRam, A::kReadWrite, -885, 885, 0},
      {"goal_current", kGoalCurrent, 2, R::kRam, A::kReadWrite, -1193, 1193, 0},
      {"goal_velocity", kGoalVelocity, 4, R::kRam, A::kReadWrite, -1023, 1023, 0},
      {"profile_acceleration", kProfileAcceleration, 4, R::kRam, A::kReadWrite, 0, 32767, 0},
      {"profile_velocity", kProfileVelocity, 4, R::kRam, A::kReadWrite, 0, 32767, 0},
      {"goal_position", kGoalPosition, 4, R::kRam, A::kReadWrite, -1048575, 1048575, 0},
      {"realtime_tick", kRealtimeTick, 2, R::kRam, A::kRead, 0, 32767, 0},
      {"moving", kMoving, 1, R::kRam, A::kRead, 0, 1, 0},
      {"moving_status", 123, 1, R::kRam, A::kRead, 0, 255, 0},
      {"present_pwm", 124, 2, R::kRam, A::kRead, -885, 885, 0},
      {xl430 ? "present_load" : "present_current", 126, 2, R::kRam, A::kRead, -1193, 1193, 0},
      {"present_velocity", kPresentVelocity, 4, R::kRam, A::kRead, kI32Min, kI32Max, 0},
      {"present_position", kPresentPosition, 4, R::kRam, A::kRead, kI32Min, kI32Max, 0},
      {"velocity_trajectory", 136, 4, R::kRam, A::kRead, kI32Min, kI32Max, 0},
      {"position_trajectory", 140, 4, R::kRam, A::kRead, kI32Min, kI32Max, 0},
      {"present_input_voltage", kPresentInputVoltage, 2, R::kRam, A::kRead, 0, 65535, xl430 ? 111 : 120},
      {"present_temperature", kPresentTemperature, 1, R::kRam, A::kRead, 0, 255, 28},
  };
  if (xl430) {
    // The XL430-W250 has no current sensing: no Current Limit, no Goal Current.
    t.erase(std::remove_if(t.begin(), t.end(), [](const Field& f) {
              return f.address == kCurrentLimit || f.address == kGoalCurrent;
            }), t.end());
  }
  static const std::vector<std::string> kIndirectNames = [] {
    std::vector<std::string> names;
    for (int n = 1; n <= kIndirectCount; ++n) names.push_back("indirect_address_" + std::to_string(n));
    for (int n = 1; n <= kIndirectCount; ++n) names.push_back("indirect_data_" + std::to_string(n));
    return names;
  }();
  for (int n = 0; n < kIndirectCount; ++n) {
    t.push_back({kIndirectNames[n].c_str(), static_cast<uint16_t>(kIndirectAddress1 + 2 * n), 2, R::kRam,
                 A::kReadWrite, 64, 661, kIndirectData1 + n});
  }
  for (int n = 0; n < kIndirectCount; ++n) {
    t.push_back({kIndirectNames[kIndirectCount + n].c_str(), static_cast<uint16_t>(kIndirectData1 + n), 1,
                 R::kRam, A::kReadWrite, 0, 255, 0});
  }
  return t;
}

}  // namespace

const std::vector<Field>& Fields() { return FieldsOf(kModelXM430W350); }

const std::vector<Field>& FieldsOf(uint16_t model_number) {
  static const std::vector<Field> kXm = BuildTable(false);
  static const std::vector<Field> kXl = BuildTable(true);
  return model_number == kModelXL430W250 ? kXl : kXm;
}

std::optional<Field> FieldAt(uint16_t model_number, uint16_t address) {
  for (const Field& f : FieldsOf(model_number)) {
    if (f.address == address) return f;
  }
  return std::nullopt;
}

bool IsDefinedMode(uint16_t model_number, int32_t mode) {
  const bool xl430 = model_number == kModelXL430W250;
  switch (mode) {
    case 0: case 5: return !xl430;  // current control needs the XM430's current sensor
    case kModeVelocity: case kModePosition: case kModeExtendedPosition: case 16: return true;
    default: return false;
  }
}

std::optional<Field> FieldByName(const std::string& name) {
  for (const Field& f : Fields()) {
    if (name == f.name) return f;
  }
  return std::nullopt;
}

std::optional<Field> FieldAt(uint16_t address) { return FieldAt(kModelXM430W350, address); }

std::string OperatingModeName(int32_t mode) {
  switch (mode) {
    case 0: return "current";
    case kModeVelocity: return "velocity";
    case kModePosition: return "position";
    case kModeExtendedPosition: return "extended position";
    case 5: return "current-based position";
    case 16: return "PWM";
    default: return "undefined mode";
  }
}

std::string DescribeValue(const Field& field, int32_t value, bool radians) {
  char text[160];
  const std::string raw = std::to_string(value);
  auto angle = [&](double rad) {
    if (radians) {
      std::snprintf(text, sizeof(text), "%s (%.4f rad)", raw.c_str(), rad);
    } else {
      std::snprintf(text, sizeof(text), "%s (%.2f deg)", raw.c_str(), rad * 360.0 / kTwoPi);
    }
    return std::string(text);
  };
  auto rate = [&](double radps) {
    if (radians) {
      std::snprintf(text, sizeof(text), "%s (%.3f rpm, %.4f rad/s)", raw.c_str(), value * kVelocityUnit_rpm, radps);
    } else {
      std::snprintf(text, sizeof(text), "%s (%.3f rpm, %.2f deg/s)", raw.c_str(), value * kVelocityUnit_rpm,
                    radps * 360.0 / kTwoPi);
    }
    return std::string(text);
  };
  switch (field.address) {
    case kModelNumber: return raw + " (" + ModelName(static_cast<uint16_t>(value)) + ")";
    case kBaudRate: return raw + " (" + (BaudOfCode(value) > 0 ? std::to_string(BaudOfCode(value)) + " bd" : "undefined") + ")";
    case kReturnDelayTime: return raw + " (" + std::to_string(2 * value) + " us)";
    case kOperatingMode: return raw + " (" + OperatingModeName(value) + ")";
    case kHomingOffset: return angle(TickDeltaToRad(value));
    case kMaxPositionLimit:
    case kMinPositionLimit:
    case kGoalPosition:
    case kPresentPosition: return angle(TicksToRad(value));
    case kVelocityLimit:
    case kGoalVelocity:
    case kProfileVelocity:
    case kPresentVelocity: return rate(VelocityUnitsToRadps(value));
    case kProfileAcceleration:
      std::snprintf(text, sizeof(text), "%s (%.0f rev/min^2%s)", raw.c_str(), value * kProfileAccelUnit_rpm2,
                    value == 0 ? ", unlimited" : "");
      return text;
    case kShutdown:
    case kHardwareErrorStatus: return raw + " (" + DescribeHardwareError(static_cast<uint8_t>(value)) + ")";
    case kTorqueEnable:
    case kLed: return raw + (value != 0 ? " (on)" : " (off)");
    case kStatusReturnLevel:
      return raw + (value == 0 ? " (ping only)" : value == 1 ? " (ping and read)" : " (all)");
    case kBusWatchdog:
      if (value == kBusWatchdogTripped) return raw + " (tripped: goals refused until it is written 0)";
      if (value == 0) return raw + " (off)";
      return raw + " (" + std::to_string(20 * value) + " ms)";
    case kRealtimeTick: return raw + " (ms)";
    case kMoving: return raw + (value != 0 ? " (moving)" : " (still)");
    case kPresentTemperature: return raw + " (deg C)";
    case kPresentInputVoltage:
      std::snprintf(text, sizeof(text), "%s (%.1f V)", raw.c_str(), 0.1 * value);
      return text;
    default: return raw;
  }
}

bool IsSigned(const Field& field) { return field.min < 0 || field.address == kBusWatchdog; }

int32_t RadToTicksAtMost(double rad) {
  return static_cast<int32_t>(std::floor(rad * kTicksPerRev / kTwoPi + kCenterTick));
}

int32_t RadToTicksAtLeast(double rad) {
  return static_cast<int32_t>(std::ceil(rad * kTicksPerRev / kTwoPi + kCenterTick));
}

double TicksToRad(int32_t ticks) { return (ticks - kCenterTick) * kTwoPi / kTicksPerRev; }

int32_t RadToTicks(double rad) {
  return static_cast<int32_t>(std::lround(rad * kTicksPerRev / kTwoPi + kCenterTick));
}

double TickDeltaToRad(int64_t delta_ticks) {
  return static_cast<double>(delta_ticks) * kTwoPi / kTicksPerRev;
}

double VelocityUnitsToRadps(int32_t units) { return units * kRadpsPerVelocityUnit; }

int32_t RadpsToVelocityUnits(double radps) {
  // A whole number of units (the limit layer's output) stays it: k * unit / unit falls just
  // below k for some k (57 units, 1.37 rad/s), which trunc alone would cut by one.
  constexpr double kWholeUnitTol = 1e-9;
  const double units = radps / kRadpsPerVelocityUnit;
  return static_cast<int32_t>(std::trunc(units + std::copysign(kWholeUnitTol, units)));
}

int32_t RadpsToVelocityUnitsNearest(double radps) {
  return static_cast<int32_t>(std::lround(radps / kRadpsPerVelocityUnit));
}

double AccelUnitsToRadps2(int32_t units) { return units * kRadps2PerAccelUnit; }

int32_t Radps2ToAccelUnits(double radps2) {
  const double units = std::ceil(std::fabs(radps2) / kRadps2PerAccelUnit);
  return static_cast<int32_t>(std::clamp(units, 1.0, 32767.0));
}

}  // namespace pantilt::drivers::xseries
