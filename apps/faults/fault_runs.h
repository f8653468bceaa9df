// Fault injection in the hardware-in-the-loop closed loop: one run of a scenario per fault case
// (the emulated Dynamixel bus corrupting bytes, dropping or delaying replies, going deaf, a servo
// raising a hardware error, the port vanishing), with what the run proves: invariant breaches,
// goals the emulator applied that the drivers never sent, the bus's error counts, and the time
// from the fault to the motors stopped, all in the simulator's virtual time.
#pragma once

#include <cstdint>
#include <limits>
#include <string>
#include <vector>

#include "pantilt/sim/scenario.h"

namespace pantilt::faults {

enum class FaultKind {
  kNone,
  kCorrupt,        // bytes flipped at `rate`, requests and replies alike, the whole run
  kDropReplies,    // replies dropped at `rate`, the whole run
  kDelayReplies,   // every reply `delay_s` late (wall clock, within the bus timeout)
  kRepliesLost,    // from the onset no servo answers (the bus goes deaf; goals still arrive)
  kHardwareError,  // at the onset servo `servo_id` latches `hw_bits` (and its torque goes off)
  kPortVanish,     // at the onset the port disappears
  kNoiseBurst,     // from the onset every byte is corrupted for `duration_s`, then the bus heals
};

struct FaultCase {
  std::string key;    // stable id in the CSV, e.g. corrupt-1pct
  std::string label;  // table row, e.g. "corrupt 1% of bytes"
  FaultKind kind = FaultKind::kNone;
  double rate = 0.0;
  double delay_s = 0.0;
  std::uint8_t servo_id = 0;
  std::uint8_t hw_bits = 0;
  double duration_s = 0.0;  // kNoiseBurst

  // Faults at a rate run for the whole loop; the others strike at the onset and last.
  bool StrikesAtOnset() const;
  // The robot must come to rest: after a hardware error, a lost port, a bus that went deaf.
  bool MustStop() const;
  // The robot may stop: corruption so dense that most reads fail (more than half the pan-tilt's
  // 52-byte read round trips), leaving the drivers blind, so the stop-when-blind rule may hold it.
  bool MayStop() const;
};

struct CaseSettings {
  std::vector<double> corrupt_rates = {0.001, 0.01, 0.05};
  double drop_rate = 0.05;
  double delay_s = 0.010;
  double burst_s = 0.2;
};
// The table's rows: none, corrupt at each rate, dropped, delayed, replies lost, hardware error
// on the tilt servo (id 2) and on the left wheel (id 3), port vanishing, a noise burst.
std::vector<FaultCase> StandardCases(const CaseSettings& settings);
// The names --cases accepts (none, corrupt, drop, delay, replies-lost, hw-error-tilt,
// hw-error-wheel, port-vanish, noise-burst), each selecting its rows of StandardCases.
std::vector<std::string> CaseFamilies();
bool InFamily(const FaultCase& fault, const std::string& family);

struct RunSettings {
  std::string controller = "servo";
  std::uint64_t seed = 1;
  double onset_s = 0.0;  // when the faults that strike at an onset strike
};
// Mid-run, on a control step.
double DefaultOnset_s(const sim::Scenario& scenario);

struct FaultResult {
  std::string controller, key, label;
  std::uint64_t seed = 0;
  std::size_t steps = 0;
  // Invariants: trace steps with a non-finite command, a command beyond a hard limit or a joint
  // beyond its limit; goals the emulator applied beyond the joint's rate limit.
  int trace_breaches = 0;
  std::size_t goals_beyond_limit = 0;
  // The emulator's record against what the drivers put on the wire.
  std::size_t goals_sent = 0, goals_applied = 0;
  std::size_t goals_corrupted = 0;  // applied but never sent (in order) by the drivers
  std::size_t goals_late = 0;       // applied when no such goal was sent at that instant
  double goals_late_max_s = 0.0;    // a lower bound: from the latest such goal sent before
  // Bus faults and the drivers' answers to them.
  std::size_t request_bytes_corrupted = 0, reply_bytes_corrupted = 0, replies_dropped = 0;
  std::size_t requests_lost = 0;  // packets the drivers sent that no servo took (CRC, framing)
  std::size_t transactions = 0, timeouts = 0, corrupt_replies = 0, servo_errors = 0;
  std::size_t watchdog_rearms = 0;  // Bus Watchdog re-armed after start-up (per servo)
  // Time some servo's Bus Watchdog was left disabled (0), and the part of it while that servo
  // was driven: then a host death would not have stopped it.
  double watchdog_off_s = 0.0, unguarded_drive_s = 0.0;
  std::string head_status, base_status;  // latched at the end ("ok" or the fault)
  // Stopping. Motors stopped = no servo is driven (torque off or goal velocity 0) and every
  // servo's Moving flag is 0 (|rate| <= 1e-3 rad/s), from then to the end of the run.
  bool must_stop = false;
  bool may_stop = false;
  // Stopped for good: to the end of the run; where it must not stop, for at least the last second.
  bool stopped = false;
  double onset_s = std::numeric_limits<double>::quiet_NaN();
  // From the onset to no servo driven, and to every servo at rest: for good where the robot must
  // stop; the first such moment for a noise burst (the robot stops in it, then resumes).
  double to_goal_zero_s = std::numeric_limits<double>::quiet_NaN();
  double to_rest_s = std::numeric_limits<double>::quiet_NaN();
  double longest_stop_s = 0.0;  // the longest stretch with no servo driven
  double final_stop_s = 0.0;    // how long no servo had been driven at the end
  std::string stopped_by;  // per servo at the end: torque off, bus watchdog, goal 0
  // Tracking, over the whole run (metrics of sim::ComputeMetrics).
  double visible_fraction = 0.0, rms_e_u_px = 0.0, rms_e_v_px = 0.0, rms_e_h_px = 0.0;

  // No breach, no corrupted goal, no servo left without its watchdog, stopped when it must
  // (and not for good when it must not).
  bool Passed() const;
};

// One closed-loop run of `scenario` through the Dynamixel drivers over the in-process emulated
// bus with `fault` injected. Deterministic for a seed: the bus's link waits for every reply that
// was sent, so neither wall-clock delays nor the host's load change an outcome.
FaultResult RunFaultCase(const sim::Scenario& scenario, const FaultCase& fault,
                         const RunSettings& settings);

std::string CsvHeader();
std::string CsvRow(const FaultResult& result);
// One markdown table for all results (apps/faults/README.md explains the columns).
std::string MarkdownTable(const std::vector<FaultResult>& results);

}  // namespace pantilt::faults
