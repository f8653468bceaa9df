// The joint-limit check measures what was commanded, not where the hard stop left the joint: a
// controller that drives the pan into its stop is flagged, in pure and in hardware-in-the-loop
// runs, and the motor's hard stop is counted apart.
#include <algorithm>
#include <cmath>
#include <limits>
#include <memory>
#include <vector>

#include <gtest/gtest.h>

#include "pantilt/control/command_limiter.h"
#include "pantilt/sim/closed_loop.h"
#include "pantilt/sim/scenario_loader.h"

namespace pantilt::sim {
namespace {

// Pans at a fixed rate whatever it sees: a deliberately bad controller.
class PushPan final : public control::Controller {
 public:
  explicit PushPan(double rate_radps) : rate_radps_(rate_radps) {}
  control::Command Compute(const control::Observation&) override {
    return control::Command{0.0, 0.0, rate_radps_, 0.0};
  }
  void Reset() override {}
  std::string name() const override { return "push-pan"; }
  control::ParameterList Parameters() const override { return {}; }
  control::Diagnostics diagnostics() const override { return {}; }

 private:
  double rate_radps_;
};

// The pan starts 0.2 rad short of a 0.3 rad limit and is pushed at 1 rad/s; the person stays in
// view all the way (the limit layer only asks the inner controller while it sees them).
Scenario NearThePanLimit() {
  return LoadScenario("static",
                      {"duration_s=1.5", "robot.pan.max_rad=0.3", "robot.initial.pan_rad=0.1"});
}

RunOptions HardwareInTheLoop() {
  RunOptions o;
  o.make_actuation = [](const Scenario& s) {
    return MakeDynamixelActuation(s, DynamixelActuationOptions{});
  };
  return o;
}

double MaxAlpha(const RunResult& r) {
  double m = -std::numeric_limits<double>::infinity();
  for (const TraceRow& row : r.rows) m = std::max(m, row.alpha_rad);
  return m;
}

TEST(LimitCheck, ACommandIntoThePanStopIsFlaggedAndTheHardStopReported) {
  const Scenario s = NearThePanLimit();
  PushPan bad(1.0);
  const RunResult r = RunClosedLoop(s, bad, RunOptions{});
  // The motor model clamps the joint to the limit: its position alone says nothing is wrong.
  EXPECT_LE(MaxAlpha(r), s.rig.pan.max_position);
  EXPECT_GT(r.metrics.joint_limit_violations, 20);
  EXPECT_GE(r.metrics.limit_violations, r.metrics.joint_limit_violations);
  EXPECT_GT(r.metrics.hard_stop_steps, 20);
}

// The limit layer aims the joint at the limit itself, from a reading rounded to the encoder
// tick, so a pushed pan ends within half a tick past it: on the motor model's stop, which sits
// at the limit (hard_stop_steps counts that; through the drivers, whose own stopping distance
// adds the servo's dead time and lag, it stays inside). What it commanded is clean.
TEST(LimitCheck, TheLimitLayerCommandsTheSameControllerNoFurtherThanTheLimit) {
  const Scenario s = NearThePanLimit();
  control::SafeController safe(std::make_unique<PushPan>(1.0), CommandLimitsFor(s), s.camera);
  const RunResult r = RunClosedLoop(s, safe, RunOptions{});
  EXPECT_EQ(r.metrics.joint_limit_violations, 0);
  EXPECT_EQ(r.metrics.limit_violations, 0);
  EXPECT_GT(MaxAlpha(r), s.rig.pan.max_position - 0.01);  // it did get there
}

// Through the drivers and the emulated servos (velocity mode: no position limit in the servo),
// the same bad command is flagged too; the joint past the rig's limit is the hard-stop event.
TEST(LimitCheck, HardwareInTheLoopFlagsTheBadCommandToo) {
  const Scenario s = NearThePanLimit();
  PushPan bad(1.0);
  const RunResult r = RunClosedLoop(s, bad, HardwareInTheLoop());
  EXPECT_GT(r.metrics.joint_limit_violations, 0);
  EXPECT_GE(r.metrics.limit_violations, r.metrics.joint_limit_violations);
}

TEST(LimitCheck, HardwareInTheLoopLimitLayerStaysInside) {
  const Scenario s = NearThePanLimit();
  control::SafeController safe(std::make_unique<PushPan>(1.0), CommandLimitsFor(s), s.camera);
  const RunResult r = RunClosedLoop(s, safe, HardwareInTheLoop());
  EXPECT_EQ(r.metrics.limit_violations, 0);
  EXPECT_EQ(r.metrics.hard_stop_steps, 0);
}

// One row whose pan reading and rate are given; everything else at rest.
TraceRow PanRow(double read_rad, double rate_radps) {
  TraceRow r;
  r.alpha_read_rad = r.alpha_rad = read_rad;
  r.command.omega_alpha_radps = rate_radps;
  return r;
}

int JointViolations(const Scenario& s, const std::vector<TraceRow>& rows) {
  return ComputeMetrics(s, rows, false).joint_limit_violations;
}

TEST(LimitCheck, ToleranceIsOneEncoderTick) {
  const Scenario s = LoadScenario("static", {});
  const double tick = s.rig.pan.encoder_resolution;
  const double max = s.rig.pan.max_position, min = s.rig.pan.min_position;
  const double period = 1.0 / s.control_hz;
  ASSERT_GT(tick, 0.0);
  // Resting on the tick just past the limit (2.600097 rad in the issue) is no violation.
  EXPECT_EQ(JointViolations(s, {PanRow(max + 0.9 * tick, 0.0)}), 0);
  // A command that ends within a tick past the limit is not either; one that ends beyond is.
  EXPECT_EQ(JointViolations(s, {PanRow(max, 0.9 * tick / period)}), 0);
  EXPECT_EQ(JointViolations(s, {PanRow(max, 1.1 * tick / period)}), 1);
  EXPECT_EQ(JointViolations(s, {PanRow(min, -1.1 * tick / period)}), 1);
  // Beyond the limit, moving back in is fine; pushing further is not.
  EXPECT_EQ(JointViolations(s, {PanRow(max + 3 * tick, -0.1)}), 0);
  EXPECT_EQ(JointViolations(s, {PanRow(max + 3 * tick, 0.01)}), 1);
  // An unreadable encoder: the joint must stand still.
  const double nan = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(JointViolations(s, {PanRow(nan, 0.0)}), 0);
  EXPECT_EQ(JointViolations(s, {PanRow(nan, 0.01)}), 1);
}

}  // namespace
}  // namespace pantilt::sim
