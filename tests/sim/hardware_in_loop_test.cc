// Hardware in the loop: the closed loop through the Dynamixel drivers over an emulated bus on a
// real pty matches the pure simulation (same motor models, same command quantization).
#include <algorithm>
#include <cmath>

#include <gtest/gtest.h>

#include "pantilt/sim/closed_loop.h"
#include "pantilt/sim/controller_factory.h"
#include "pantilt/sim/scenario_loader.h"

namespace pantilt::sim {
namespace {

constexpr double kTick_rad = 2.0 * M_PI / 4096.0;

struct MaxDiff {
  double joint_rad = 0, pose_m = 0, image_px = 0;
};

// The lost-target policy is the sweep: the paper circle loses the person for 0.2 s at its start,
// and the predicted search (fed by velocities from quantized encoders) would amplify the
// drivers' tick-level differences into the whole trace; this compares the motor stacks.
MaxDiff Compare(const std::string& scenario_name, double duration_s) {
  const Scenario s = LoadScenario(scenario_name, {"duration_s=" + std::to_string(duration_s),
                                                  "controller.lost_target.policy=sweep"});
  auto pure_law = MakeController("servo", s);
  auto hil_law = MakeController("servo", s);
  const RunResult pure = RunClosedLoop(s, *pure_law, RunOptions{});
  RunOptions hil_options;
  hil_options.make_actuation = [](const Scenario& sc) {
    return MakeDynamixelActuation(sc, DynamixelActuationOptions{});
  };
  const RunResult hil = RunClosedLoop(s, *hil_law, hil_options);
  EXPECT_EQ(pure.rows.size(), hil.rows.size());
  MaxDiff d;
  for (std::size_t i = 0; i < std::min(pure.rows.size(), hil.rows.size()); ++i) {
    const TraceRow& a = pure.rows[i];
    const TraceRow& b = hil.rows[i];
    d.joint_rad = std::max({d.joint_rad, std::abs(a.alpha_rad - b.alpha_rad),
                            std::abs(a.beta_rad - b.beta_rad)});
    d.pose_m = std::max({d.pose_m, std::hypot(a.robot_x_m - b.robot_x_m, a.robot_y_m - b.robot_y_m)});
    d.image_px = std::max({d.image_px, std::abs(a.true_u_px - b.true_u_px),
                           std::abs(a.true_v_px - b.true_v_px),
                           std::abs(a.true_v2_px - b.true_v2_px)});
  }
  EXPECT_EQ(hil.metrics.limit_violations, 0);
  return d;
}

TEST(HardwareInTheLoop, StaticPersonTraceMatchesThePureSimulationWithinOneEncoderTick) {
  const MaxDiff d = Compare("static", 10.0);
  EXPECT_LE(d.joint_rad, kTick_rad);
  EXPECT_LE(d.pose_m, 0.005);
  EXPECT_LE(d.image_px, 0.5);
}

// On the circle the base turns and drives at once; its two emulated wheels and the simulator's
// speed and yaw drives then differ slightly (wheel-rate quantization), which the pan corrects.
// The limit layer's sigma-delta turns those small differences into a one-quantum difference in
// a period now and then (3.5 ticks, 0.011 m, 1.52 px at most, against 3 ticks, 0.01 m and
// 1.5 px when both sides rounded towards zero).
TEST(HardwareInTheLoop, PaperCircleTraceMatchesThePureSimulationWithinAFewTicks) {
  const MaxDiff d = Compare("paper-circle", 12.0);
  EXPECT_LE(d.joint_rad, 4.0 * kTick_rad);
  EXPECT_LE(d.pose_m, 0.012);
  EXPECT_LE(d.image_px, 1.7);
}

// The reference law runs the pan into its 1.5 rad limit here. An emulated servo in velocity
// mode has no stop of its own (the pure simulation's motor does), so only the drivers' braking,
// which allows for the control period and the servo's dead time and lag, keeps it inside
// (regression: it rested 0.014 rad past the limit).
TEST(HardwareInTheLoop, PanPressedAgainstItsLimitNeverPassesIt) {
  const Scenario s = LoadScenario("pan-limit", {"duration_s=10"});
  auto law = MakeController("servo", s);
  RunOptions hil_options;
  hil_options.make_actuation = [](const Scenario& sc) {
    return MakeDynamixelActuation(sc, DynamixelActuationOptions{});
  };
  const RunResult hil = RunClosedLoop(s, *law, hil_options);
  double furthest_rad = 0.0;
  for (const TraceRow& r : hil.rows) furthest_rad = std::max(furthest_rad, std::abs(r.alpha_rad));
  EXPECT_GT(furthest_rad, s.rig.pan.max_position - 0.02) << "the law did not reach the limit";
  EXPECT_LE(furthest_rad, s.rig.pan.max_position);
  EXPECT_EQ(hil.metrics.limit_violations, 0);
}

}  // namespace
}  // namespace pantilt::sim
