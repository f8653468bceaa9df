// Emulates a Dynamixel X-series bus on a pseudo-terminal; prints the port path on the first
// line of stdout, then serves until SIGINT/SIGTERM or --duration. Goals applied are written to
// --record as CSV on exit.
#include <CLI/CLI.hpp>

#include <atomic>
#include <chrono>
#include <cmath>
#include <csignal>
#include <fstream>
#include <iostream>
#include <limits>
#include <sstream>
#include <thread>

#include "pantilt/drivers/control_table.h"
#include "pantilt/drivers/dxl_emulator.h"
#include "cli_common.h"

namespace {

std::atomic<bool> g_stop{false};
void OnSignal(int) { g_stop = true; }

struct HardwareFault {
  bool pending = false;
  int id = 0;
  int bits = 0;
  double at_s = 0.0;
};

// "ID:BITS[:AT_S]", e.g. "2:32:1.5" raises overload on id 2 after 1.5 s.
HardwareFault ParseFault(const std::string& text) {
  HardwareFault fault;
  fault.pending = true;
  char colon1 = 0, colon2 = 0;
  std::istringstream in(text);
  in >> fault.id >> colon1 >> fault.bits;
  if (!in || colon1 != ':') throw std::invalid_argument("--hw-error wants ID:BITS[:AT_S], got " + text);
  if (in >> colon2 >> fault.at_s && colon2 != ':') throw std::invalid_argument("bad --hw-error " + text);
  return fault;
}

}  // namespace

int main(int argc, char** argv) {
  namespace xs = pantilt::drivers::xseries;
  CLI::App app{"Emulated Dynamixel X-series bus on a pseudo-terminal"};
  pantilt::apps::StandardFlags(app);
  std::vector<int> ids = {1, 2};
  std::vector<int> wheel_ids;
  std::string link, record, hw_error;
  double duration_s = 0.0, vanish_after_s = 0.0;
  pantilt::drivers::DxlEmulator::Faults faults;
  unsigned seed = 1;
  int baud_bps = 0;
  app.add_option("--ids", ids, "servo ids (0-252) in position mode (pan, tilt)")
      ->delimiter(',')->check(pantilt::apps::IntegerRange(0, 252));
  app.add_option("--wheel-ids", wheel_ids, "servo ids (0-252) in velocity mode (wheels)")
      ->delimiter(',')->check(pantilt::apps::IntegerRange(0, 252));
  app.add_option("--baud", baud_bps, "the servos' baud rate: they are deaf to a host at another one "
                                     "(0: answer at any; factory-fresh servos run at 57600)")
      ->check(pantilt::apps::IntegerRange(0, 10500000));
  app.add_option("--link", link, "also make the port reachable at this path (a symlink); an existing "
                                 "path is refused unless it is a dead emulator's link "
                                 "(default: none, the pty's own name is printed)");
  app.add_option("--corrupt-rate", faults.corrupt_byte_rate, "probability of flipping a reply byte")
      ->check(pantilt::apps::FiniteRange(0.0, 1.0));
  app.add_option("--drop-rate", faults.drop_reply_rate, "probability of dropping a reply")
      ->check(pantilt::apps::FiniteRange(0.0, 1.0));
  app.add_option("--delay", faults.reply_delay_s, "delay every reply by this many seconds")
      ->check(pantilt::apps::FiniteRange(0.0, 10.0));
  app.add_option("--hw-error", hw_error, "raise a hardware error: ID:BITS[:AT_S] (bits as in register 70; "
                                         "default: none)");
  app.add_option("--vanish-after", vanish_after_s, "close the port this many seconds after the first packet, so a client that starts slowly "
                                             "still gets its run (0: never)")
      ->check(pantilt::apps::SecondsOrZero());
  app.add_option("--duration", duration_s, "exit after this many seconds (0: until a signal)")
      ->check(pantilt::apps::SecondsOrZero());
  app.add_option("--record", record, "write every goal applied to this CSV file on exit (default: none)");
  app.add_option("--seed", seed, "random seed of the fault injection")
      ->check(pantilt::apps::IntegerRange(0, 4294967295LL));
  CLI11_PARSE(app, argc, argv);

  try {
    // Found out now, not after a whole session whose record would then be lost.
    if (!record.empty()) pantilt::apps::RequireWritableFile(record, "--record");
    pantilt::drivers::DxlEmulator::Options options;
    for (int id : ids) {
      pantilt::drivers::DxlEmulator::ServoConfig servo;
      servo.id = static_cast<uint8_t>(id);
      servo.baud_bps = baud_bps;
      options.servos.push_back(servo);
    }
    for (int id : wheel_ids) {
      pantilt::drivers::DxlEmulator::ServoConfig servo;
      servo.id = static_cast<uint8_t>(id);
      servo.model_number = xs::kModelXL430W250;
      servo.operating_mode = xs::kModeVelocity;
      servo.baud_bps = baud_bps;
      options.servos.push_back(servo);
    }
    options.link_path = link;
    options.real_time = true;
    options.faults = faults;
    options.seed = seed;
    HardwareFault fault;
    if (!hw_error.empty()) fault = ParseFault(hw_error);

    pantilt::drivers::DxlEmulator emulator(options);
    const auto started = emulator.Start();
    if (!started.ok()) {
      std::cerr << "dxl_bus_emulator: " << started.ToString() << "\n";
      return 1;
    }
    std::cout << emulator.port_path() << std::endl;
    std::signal(SIGINT, OnSignal);
    std::signal(SIGTERM, OnSignal);
    const auto t0 = std::chrono::steady_clock::now();
    double first_packet_t_s = std::numeric_limits<double>::quiet_NaN();
    while (!g_stop) {
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
      const double t = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      if (fault.pending && t >= fault.at_s) {
        emulator.InjectHardwareError(static_cast<uint8_t>(fault.id), static_cast<uint8_t>(fault.bits));
        std::cerr << "dxl_bus_emulator: hardware error 0x" << std::hex << fault.bits << std::dec
                  << " on id " << fault.id << "\n";
        fault.pending = false;
      }
      // The vanish clock starts with the client's first packet, not with this process: a
      // client slow to start (networks to load, a loaded machine) must still meet the bus.
      if (!std::isfinite(first_packet_t_s) && emulator.counters().packets > 0) first_packet_t_s = t;
      if (vanish_after_s > 0.0 && t - first_packet_t_s >= vanish_after_s && emulator.running()) {
        emulator.Vanish();
        std::cerr << "dxl_bus_emulator: port closed (vanish)\n";
      }
      if (duration_s > 0.0 && t >= duration_s) break;
    }
    emulator.Vanish();
    const auto counters = emulator.counters();
    std::cerr << "dxl_bus_emulator: " << counters.packets << " packets, " << counters.replies_sent
              << " replies, " << counters.replies_dropped << " dropped, " << counters.parse_errors
              << " parse errors\n";
    if (!record.empty()) {
      std::ostringstream out;
      out << "t_s,id,address,value\n";
      for (const auto& g : emulator.goals()) {
        out << g.t_s << ',' << int(g.id) << ',' << g.address << ',' << g.value << '\n';
      }
      pantilt::apps::WriteFileAtomically(record, out.str());  // never half a record
    }
  } catch (const std::exception& e) {
    std::cerr << "dxl_bus_emulator: " << e.what() << "\n";
    return 1;
  }
  return 0;
}
