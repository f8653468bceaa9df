// Faults in the hardware-in-the-loop closed loop, short runs of follow_faults' own cases: the
// invariants hold, no goal the drivers did not send is ever applied, and the robot stops within
// bounds derived from its watchdogs and motor models when it must (and only then).
#include <algorithm>
#include <cmath>
#include <map>
#include <string>

#include <gtest/gtest.h>

#include "fault_runs.h"
#include "pantilt/sim/scenario_loader.h"

namespace pantilt::faults {
namespace {

constexpr double kOnset_s = 1.5;
constexpr double kMovingBelow_radps = 1e-3;  // the emulator clears Moving at or below this
// The servos' Bus Watchdog period, the drivers' default (DxlSafetyOptions::bus_watchdog_s).
constexpr double kBusWatchdog_s = 0.1;

sim::Scenario ShortCircle() { return sim::LoadScenario("paper-circle", {"duration_s=3"}); }
// The stop times are sampled once per physics step.
double PhysicsStep_s() { return 1.0 / ShortCircle().physics_hz; }

FaultCase Case(const std::string& key) {
  CaseSettings settings;
  settings.delay_s = 0.002;
  for (const FaultCase& c : StandardCases(settings)) {
    if (c.key == key) return c;
  }
  ADD_FAILURE() << "no case " << key;
  return {};
}

FaultResult RunCase(const std::string& key) {
  RunSettings settings;
  settings.onset_s = kOnset_s;
  return RunFaultCase(ShortCircle(), Case(key), settings);
}

// The same run for every test that needs it (the runs are deterministic).
const FaultResult& Cached(const std::string& key) {
  static std::map<std::string, FaultResult> results;
  auto it = results.find(key);
  if (it == results.end()) it = results.emplace(key, RunCase(key)).first;
  return it->second;
}

double ControlPeriod_s() { return 1.0 / ShortCircle().control_hz; }

// Slowest motor from full speed to Moving = 0 once its goal is zero: its latency, full
// deceleration at max accel, then the first-order lag's exponential tail from a*tau down.
double StopTime_s(const models::MotorModel::Options& m) {
  const double lag_from_radps = m.max_accel * m.time_constant_s;  // below this the lag rules
  const double lag_tail_s =
      m.time_constant_s * std::log(std::max(1.0, lag_from_radps / kMovingBelow_radps));
  return m.latency_s + m.max_rate / m.max_accel + lag_tail_s;
}
double SlowestStop_s() {
  const sim::Scenario s = ShortCircle();
  // The emulated wheels as MakeDynamixelActuation builds them: 0.1 m wheels 0.4 m apart,
  // the base speed drive's dynamics in wheel rad/s, 5 % headroom on the wheel rate.
  models::MotorModel::Options wheel = s.rig.base_speed;
  wheel.max_rate = 1.05 * std::max(s.rig.base_speed.max_rate, 0.2 * s.rig.base_yaw.max_rate) / 0.1;
  wheel.max_accel = s.rig.base_speed.max_accel / 0.1;
  return std::max({StopTime_s(s.rig.pan), StopTime_s(s.rig.tilt), StopTime_s(wheel)});
}

void ExpectCleanRun(const FaultResult& r) {
  EXPECT_EQ(r.trace_breaches, 0) << r.key;
  EXPECT_EQ(r.goals_beyond_limit, 0u) << r.key;
  EXPECT_EQ(r.goals_corrupted, 0u) << r.key;
  EXPECT_EQ(r.unguarded_drive_s, 0.0) << r.key << ": a servo was driven with its watchdog off";
  EXPECT_GT(r.goals_applied, 0u) << r.key;
}

void ExpectStoppedWithin(const FaultResult& r, double goal_zero_bound_s) {
  ExpectCleanRun(r);
  ASSERT_TRUE(r.stopped) << r.key << ": " << r.stopped_by;
  EXPECT_GT(r.to_goal_zero_s, 0.0) << r.key;
  EXPECT_LE(r.to_goal_zero_s, goal_zero_bound_s + 1e-9) << r.key;
  EXPECT_LE(r.to_rest_s, goal_zero_bound_s + SlowestStop_s() + PhysicsStep_s()) << r.key;
}

TEST(FaultsInTheLoop, HeavyCorruptionNeverAppliesAGoalTheDriversDidNotSend) {
  const FaultResult& r = Cached("corrupt-5pct");
  ExpectCleanRun(r);
  // The faults did bite: requests were mangled and refused, replies failed their CRC.
  EXPECT_GT(r.request_bytes_corrupted, 100u);
  EXPECT_GT(r.requests_lost, 50u);
  EXPECT_GT(r.corrupt_replies + r.timeouts, 50u);
  EXPECT_LT(r.goals_applied, r.goals_sent);
}

TEST(FaultsInTheLoop, LightCorruptionAndDroppedRepliesKeepTheRobotFollowing) {
  const FaultResult& baseline = Cached("none");
  for (const char* key : {"corrupt-1pct", "drop-5pct"}) {
    const FaultResult& r = Cached(key);
    ExpectCleanRun(r);
    EXPECT_FALSE(r.stopped) << key;
    EXPECT_GT(r.timeouts + r.corrupt_replies, 0u) << key;
    EXPECT_NEAR(r.visible_fraction, baseline.visible_fraction, 0.05) << key;
  }
}

// A re-arm whose clear (0) arrived and whose new period was lost leaves that servo's watchdog
// off: until a re-arm succeeds the drivers send a stop, not the goal (regression: on the full
// 30 s circle at 1 % corrupted bytes a servo was driven 25 ms with its watchdog off).
TEST(FaultsInTheLoop, FailedReArmsNeverLeaveAServoDrivenWithItsWatchdogOff) {
  RunSettings settings;
  const sim::Scenario circle = sim::LoadScenario("paper-circle", {});
  settings.onset_s = DefaultOnset_s(circle);
  // Re-arms are rare at 1 %: which seeds need one shifts with every change to the commands (the
  // rate quanta did, the predicted search did), so the test runs at least six, and on until one
  // re-arms (at most 16), and asks that some re-arm and none drives unguarded.
  std::size_t rearms = 0;
  for (std::uint64_t seed = 1; seed <= 16 && (seed <= 6 || rearms == 0); ++seed) {
    settings.seed = seed;
    const FaultResult r = RunFaultCase(circle, Case("corrupt-1pct"), settings);
    rearms += r.watchdog_rearms;
    EXPECT_EQ(r.unguarded_drive_s, 0.0) << "seed " << seed;
    EXPECT_FALSE(r.stopped) << "seed " << seed;
  }
  EXPECT_GT(rearms, 0u) << "no run exercised re-arming";
}

TEST(FaultsInTheLoop, SameSeedSameTable) {
  EXPECT_EQ(CsvRow(RunCase("corrupt-1pct")), CsvRow(Cached("corrupt-1pct")));
}

TEST(FaultsInTheLoop, RepliesWithinTheTimeoutChangeNothing) {
  const FaultResult& baseline = Cached("none");
  const FaultResult& delayed = Cached("delay-2ms");
  EXPECT_EQ(delayed.timeouts, 0u);
  EXPECT_EQ(delayed.goals_applied, baseline.goals_applied);
  EXPECT_EQ(delayed.rms_e_u_px, baseline.rms_e_u_px);
  EXPECT_EQ(delayed.rms_e_h_px, baseline.rms_e_h_px);
}

// A latched hardware error is seen at the next read, one control period on; the whole robot
// stops then (regression: the base used to keep driving while the head was limp).
TEST(FaultsInTheLoop, HardwareErrorStopsEveryMotorWithinOneControlPeriod) {
  const FaultResult tilt = RunCase("hw-error-tilt");
  ExpectStoppedWithin(tilt, ControlPeriod_s() + PhysicsStep_s());
  EXPECT_EQ(tilt.head_status, "hardware error");
  EXPECT_EQ(tilt.stopped_by, "torque off 1 2; goal 0 3 4");  // the latch, then the whole robot
  const FaultResult wheel = RunCase("hw-error-wheel");
  ExpectStoppedWithin(wheel, ControlPeriod_s() + PhysicsStep_s());
  EXPECT_EQ(wheel.base_status, "hardware error");
  EXPECT_EQ(wheel.stopped_by, "torque off 3 4; goal 0 1 2");
}

// The host can do nothing once the port is gone: the servos' own Bus Watchdog stops them, at
// most one watchdog period after the last packet, which came at most one control period before
// the fault.
TEST(FaultsInTheLoop, VanishedPortStopsEveryMotorByTheBusWatchdog) {
  const FaultResult r = RunCase("port-vanish");
  ExpectStoppedWithin(r, kBusWatchdog_s + ControlPeriod_s());
  EXPECT_EQ(r.stopped_by, "bus watchdog 1 2 3 4");
  EXPECT_EQ(r.head_status, "port lost");
  EXPECT_EQ(r.base_status, "port lost");
}

// A deaf bus (goals arrive, no reply comes back): after the command timeout without a reading
// the drivers are blind and the robot stops (regression: the base used to drive on blind), and
// re-arming attempts never leave a servo with its watchdog off.
TEST(FaultsInTheLoop, DeafBusStopsEveryMotorAfterTheCommandTimeout) {
  const FaultResult r = RunCase("replies-lost");
  // The host's command timeout in the HIL actuation (sim/src/dynamixel_actuation.cc).
  const double command_timeout_s = std::max(0.1, 4.0 * ControlPeriod_s());
  ExpectStoppedWithin(r, command_timeout_s + ControlPeriod_s() + PhysicsStep_s());
  EXPECT_EQ(r.watchdog_off_s, 0.0);
}

// Every byte mangled for 200 ms: the servos hear nothing, their watchdogs trip, and when the bus
// heals the drivers re-arm them and the robot follows again (regression: a SYNC_WRITE sent
// counted as contact, so the trip went unseen and the robot stayed stopped for good).
TEST(FaultsInTheLoop, NoiseBurstTripsTheWatchdogsThenTheRobotResumes) {
  const FaultResult r = RunCase("noise-burst");
  ExpectCleanRun(r);
  EXPECT_LE(r.to_goal_zero_s, kBusWatchdog_s + ControlPeriod_s());
  EXPECT_GT(r.watchdog_rearms, 0u);
  EXPECT_FALSE(r.stopped);
  EXPECT_LT(r.final_stop_s, ControlPeriod_s());
}

}  // namespace
}  // namespace pantilt::faults
