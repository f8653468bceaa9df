// Bench tool for a Dynamixel X-series bus: scan, ping, read/write a register by name, move the
// pan-tilt head, spin a wheel, show live state. The tool owns the clock and hands its time to
// the drivers.
#include <CLI/CLI.hpp>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <iostream>
#include <thread>

#include "pantilt/drivers/control_table.h"
#include "pantilt/drivers/dxl_bus.h"
#include "pantilt/drivers/dynamixel.h"
#include "pantilt/drivers/transport.h"

namespace {

namespace drv = pantilt::drivers;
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

int Report(const drv::Status& status) {
  if (status.ok()) return 0;
  std::cerr << "dxl_tool: " << status.ToString() << "\n";
  return 1;
}

xs::Field FieldOrThrow(const std::string& name) {
  const auto field = xs::FieldByName(name);
  if (!field) {
    std::string known;
    for (const auto& f : xs::Fields()) known += std::string(" ") + f.name;
    throw std::invalid_argument("unknown register '" + name + "'; known:" + known);
  }
  return *field;
}

int Scan(drv::DxlBus& bus, int first, int last) {
  const auto found = bus.Scan(static_cast<uint8_t>(first), static_cast<uint8_t>(last));
  for (const auto& info : found) {
    std::printf("id %3d  %-12s firmware %d%s\n", info.id, xs::ModelName(info.model_number).c_str(),
                info.firmware, pantilt::drivers::dxl::HasAlert(info.error) ? "  ALERT" : "");
  }
  std::printf("%zu servo(s) found\n", found.size());
  return 0;
}

int Ping(drv::DxlBus& bus, int id) {
  drv::DxlBus::PingInfo info;
  const drv::Status status = bus.Ping(static_cast<uint8_t>(id), &info);
  if (status.ok()) {
    std::printf("id %d: %s firmware %d, status %s\n", id, xs::ModelName(info.model_number).c_str(),
                info.firmware, pantilt::drivers::dxl::DescribeErrorByte(info.error).c_str());
  }
  return Report(status);
}

int ReadRegister(drv::DxlBus& bus, int id, const std::string& name) {
  const xs::Field field = FieldOrThrow(name);
  int32_t value = 0;
  const drv::Status status = bus.ReadValue(static_cast<uint8_t>(id), field.address, field.size, &value);
  if (!status.ok()) return Report(status);
  if (!xs::IsSigned(field) && field.size < 4) value &= (1 << (8 * field.size)) - 1;
  std::printf("id %d %s (addr %d) = %d\n", id, field.name, field.address, value);
  return 0;
}

int WriteRegister(drv::DxlBus& bus, int id, const std::string& name, int value) {
  const xs::Field field = FieldOrThrow(name);
  if (field.access == xs::Access::kRead) throw std::invalid_argument(name + " is read-only");
  return Report(bus.WriteValue(static_cast<uint8_t>(id), field.address, field.size, value));
}

int MovePanTilt(drv::DxlBus& bus, const drv::DynamixelPanTilt::Options& options, double pan_deg,
                double tilt_deg, double timeout_s) {
  drv::DynamixelPanTilt head(&bus, options);
  drv::Status status = head.Start(Now_s());
  if (status.ok()) status = head.SetTorque(Now_s(), true);
  if (!status.ok()) return Report(status);
  const double pan = pan_deg / kDegPerRad, tilt = tilt_deg / kDegPerRad;
  const double t_end = Now_s() + timeout_s;
  drv::PanTiltState state;
  // NOLINTNEXTLINE(cert-flp30-c,clang-analyzer-security.FloatLoopCounter): t is the clock
  for (double t = Now_s(); t < t_end; t = Now_s()) {
    status = head.CommandPositions(t, pan, tilt);
    if (status.ok()) status = head.Read(t, &state);
    if (!status.ok()) break;
    if (std::fabs(state.pan_rad - pan) < 0.01 && std::fabs(state.tilt_rad - tilt) < 0.01) break;
    SleepUntil(t + 0.02);
  }
  std::printf("pan %.2f deg, tilt %.2f deg\n", state.pan_rad * kDegPerRad, state.tilt_rad * kDegPerRad);
  head.SetTorque(Now_s(), false);
  return Report(status);
}

int SpinWheel(drv::DxlBus& bus, int id, double radps, double duration_s) {
  const auto u8 = static_cast<uint8_t>(id);
  drv::Status status = bus.WriteValue(u8, xs::kTorqueEnable, 1, 0);
  if (status.ok()) status = bus.WriteValue(u8, xs::kOperatingMode, 1, xs::kModeVelocity);
  int32_t limit = 0;
  if (status.ok()) status = bus.ReadValue(u8, xs::kVelocityLimit, 4, &limit);
  if (!status.ok()) return Report(status);
  const double limit_radps = xs::VelocityUnitsToRadps(limit);
  if (!std::isfinite(radps) || std::fabs(radps) > limit_radps) {
    std::cerr << "dxl_tool: rate must be within the servo's velocity limit " << limit_radps << " rad/s\n";
    return 1;
  }
  status = bus.WriteValue(u8, xs::kTorqueEnable, 1, 1);
  if (status.ok()) status = bus.WriteValue(u8, xs::kGoalVelocity, 4, xs::RadpsToVelocityUnits(radps));
  const double t_end = Now_s() + duration_s;
  while (status.ok() && Now_s() < t_end) {
    int32_t velocity = 0;
    status = bus.ReadValue(u8, xs::kPresentVelocity, 4, &velocity);
    std::printf("\rid %d: %.3f rad/s   ", id, xs::VelocityUnitsToRadps(velocity));
    std::fflush(stdout);
    SleepUntil(Now_s() + 0.05);
  }
  std::printf("\n");
  // Stop whatever happened above.
  bus.WriteValue(u8, xs::kGoalVelocity, 4, 0);
  bus.WriteValue(u8, xs::kTorqueEnable, 1, 0);
  return Report(status);
}

int ShowState(drv::DxlBus& bus, const std::vector<int>& ids, int count, double rate_hz) {
  std::vector<uint8_t> u8(ids.begin(), ids.end());
  for (int n = 0; count <= 0 || n < count; ++n) {
    const double t = Now_s();
    std::vector<drv::DxlBus::Reply> replies;
    const drv::Status status = bus.SyncRead(xs::kPresentVelocity, 8, u8, &replies);
    for (const auto& r : replies) {
      const int32_t vel = pantilt::drivers::dxl::SignExtend(pantilt::drivers::dxl::ReadLe(r.data.data(), 4), 4);
      const int32_t pos = pantilt::drivers::dxl::SignExtend(pantilt::drivers::dxl::ReadLe(r.data.data() + 4, 4), 4);
      std::printf("id %d: %8.2f deg %7.3f rad/s%s   ", r.id, xs::TicksToRad(pos) * kDegPerRad,
                  xs::VelocityUnitsToRadps(vel), pantilt::drivers::dxl::HasAlert(r.error) ? " ALERT" : "");
    }
    std::printf("\n");
    if (!status.ok()) return Report(status);
    SleepUntil(t + 1.0 / rate_hz);
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"Dynamixel X-series bench tool (Protocol 2.0)"};
  app.require_subcommand(1);
  std::string port;
  int baud = 1000000;
  app.add_option("--port", port, "serial port, e.g. /dev/ttyUSB0 or the emulator's pty")->required();
  app.add_option("--baud", baud, "baud rate (57600 .. 4000000)");
  drv::DxlBus::Options bus_options;
  app.add_option("--timeout-margin", bus_options.timeout_margin_s,
                 "seconds added to the wire time of each transaction")->check(CLI::PositiveNumber);

  int first = 0, last = 252, id = 1, value = 0, count = 0;
  std::string reg;
  double pan_deg = 0.0, tilt_deg = 0.0, radps = 0.0, duration_s = 2.0, rate_hz = 10.0, timeout_s = 5.0;
  std::vector<int> ids = {1, 2};
  drv::DynamixelPanTilt::Options head;

  auto* scan = app.add_subcommand("scan", "list the servos on the bus");
  scan->add_option("--first", first)->check(CLI::Range(0, 252));
  scan->add_option("--last", last)->check(CLI::Range(0, 252));
  auto* ping = app.add_subcommand("ping", "ping one id");
  ping->add_option("id", id)->required();
  auto* read = app.add_subcommand("read", "read a register by name");
  read->add_option("id", id)->required();
  read->add_option("register", reg)->required();
  auto* write = app.add_subcommand("write", "write a register by name (raw units)");
  write->add_option("id", id)->required();
  write->add_option("register", reg)->required();
  write->add_option("value", value)->required();
  auto* move = app.add_subcommand("move", "move the pan-tilt head to angles in degrees");
  move->add_option("pan_deg", pan_deg)->required();
  move->add_option("tilt_deg", tilt_deg)->required();
  move->add_option("--pan-id", head.pan_id);
  move->add_option("--tilt-id", head.tilt_id);
  move->add_option("--timeout", timeout_s);
  auto* spin = app.add_subcommand("spin", "spin a wheel servo at a rate (rad/s) for a while");
  spin->add_option("id", id)->required();
  spin->add_option("radps", radps)->required();
  spin->add_option("--duration", duration_s);
  auto* state = app.add_subcommand("state", "show live position and velocity");
  state->add_option("ids", ids)->delimiter(',');
  state->add_option("--count", count, "lines to print (0: forever)");
  state->add_option("--rate", rate_hz)->check(CLI::PositiveNumber);
  CLI11_PARSE(app, argc, argv);

  try {
    drv::SerialPort serial({port, baud});
    const drv::Status opened = serial.Open();
    if (!opened.ok()) return Report(opened);
    drv::DxlBus bus(&serial, bus_options);
    if (*scan) return Scan(bus, first, last);
    if (*ping) return Ping(bus, id);
    if (*read) return ReadRegister(bus, id, reg);
    if (*write) return WriteRegister(bus, id, reg, value);
    if (*move) return MovePanTilt(bus, head, pan_deg, tilt_deg, timeout_s);
    if (*spin) return SpinWheel(bus, id, radps, duration_s);
    if (*state) return ShowState(bus, ids, count, rate_hz);
  } catch (const std::exception& e) {
    std::cerr << "dxl_tool: " << e.what() << "\n";
    return 1;
  }
  return 0;
}
