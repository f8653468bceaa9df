// Rates below the Dynamixel's 0.229 rpm quantum reach the joints as a mean (the limit layer's
// sigma-delta): on `static` every controller settles below 1 px, in the pure simulation and
// through the drivers and the emulated bus. Rounding towards zero alone left the pan standing
// under a commanded 0.023 rad/s, pixels off centre.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>
#include <tuple>

#include <gtest/gtest.h>

#include "pantilt/sim/closed_loop.h"
#include "pantilt/sim/controller_factory.h"
#include "pantilt/sim/scenario_loader.h"

namespace pantilt::sim {
namespace {

constexpr double kSteadyFrom_s = 8.0;

struct SteadyRms {
  double e_u_px, e_v_px;
};

// RMS of the true image errors from kSteadyFrom_s on: the settled loop, not its transient.
SteadyRms Steady(const Scenario& s, const RunResult& r) {
  double su = 0.0, sv = 0.0;
  int n = 0;
  for (const TraceRow& row : r.rows) {
    if (row.t_s < kSteadyFrom_s || !row.visible) continue;
    su += std::pow(row.true_u_px - s.camera.cx_px, 2);
    sv += std::pow(row.true_v_px - s.camera.cy_px, 2);
    ++n;
  }
  EXPECT_GT(n, 100);
  return {std::sqrt(su / n), std::sqrt(sv / n)};
}

Scenario Static() {
  const Scenario s = LoadScenario("static", {"duration_s=12"});
  EXPECT_GT(s.rig.pan.command_resolution, 0.02);  // the quantum is on
  EXPECT_GT(s.rig.tilt.command_resolution, 0.02);
  return s;
}

RunOptions Through(bool drivers) {
  RunOptions o;
  if (drivers) {
    o.make_actuation = [](const Scenario& sc) {
      return MakeDynamixelActuation(sc, DynamixelActuationOptions{});
    };
  }
  return o;
}

class SubQuantum : public ::testing::TestWithParam<std::tuple<const char*, bool>> {};

TEST_P(SubQuantum, StaticSettlesBelowOnePixel) {
  const auto& [name, drivers] = GetParam();
  const Scenario s = Static();
  auto controller = MakeController(name, s, robot::Timing::kUntimed);
  const RunResult r = RunClosedLoop(s, *controller, Through(drivers));
  const SteadyRms e = Steady(s, r);
  std::printf("%s %s: steady RMS e_u %.3f px, e_v %.3f px\n", name, drivers ? "hil" : "pure",
              e.e_u_px, e.e_v_px);
  EXPECT_LT(e.e_u_px, 1.0);
  EXPECT_LT(e.e_v_px, 1.0);
  EXPECT_EQ(r.metrics.limit_violations, 0);
}

INSTANTIATE_TEST_SUITE_P(Sim, SubQuantum,
                         ::testing::Combine(::testing::Values("servo", "mpc-ipopt", "mpc-ceres"),
                                            ::testing::Bool()));

// The same loop with the limit layer told there is no quantum (so it hands the motors the raw
// rate, which they round towards zero): the servo law stalls pixels off centre. Shows the test
// above can fail.
TEST(SubQuantum, WithoutTheResidualTheServoLawStallsOffCentre) {
  const Scenario s = Static();
  Scenario unquantized = s;
  unquantized.rig.pan.command_resolution = unquantized.rig.tilt.command_resolution = 0.0;
  auto controller = MakeController("servo", unquantized, robot::Timing::kUntimed);
  const SteadyRms e = Steady(s, RunClosedLoop(s, *controller, RunOptions{}));
  std::printf("servo pure, no residual: steady RMS e_u %.3f px, e_v %.3f px\n", e.e_u_px,
              e.e_v_px);
  EXPECT_GT(std::max(e.e_u_px, e.e_v_px), 2.0);
}

}  // namespace
}  // namespace pantilt::sim
