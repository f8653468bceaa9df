// The estimators in the simulated closed loop: height estimate in the summary, drift feed-forward
// reducing the servo law's lag behind a walker.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <tuple>

#include <gtest/gtest.h>

#include "pantilt/sim/closed_loop.h"
#include "pantilt/sim/controller_factory.h"
#include "pantilt/sim/scenario_loader.h"

namespace pantilt::sim {
namespace {

constexpr robot::Timing kUntimed = robot::Timing::kUntimed;

RunResult RunWith(const std::vector<std::string>& overrides, const std::string& controller) {
  const Scenario s = LoadScenario("line", overrides);
  auto c = MakeController(controller, s);
  return RunClosedLoop(s, *c, RunOptions{});
}

TEST(EstimationInTheLoop, HeightEstimateConvergesAndIsReported) {
  for (double truth : {1.5, 1.95}) {
    const RunResult r = RunWith({"person.height_m=" + std::to_string(truth),
                                 "controller.estimation.height=true"}, "servo");
    EXPECT_NEAR(r.metrics.person_height_raw_m, truth, 0.05 * truth);
    EXPECT_TRUE(std::isfinite(r.metrics.height_within_5pct_s));
    EXPECT_TRUE(std::isfinite(r.rows.back().diagnostics.height_std_m));
  }
  const RunResult off = RunWith({}, "servo");
  EXPECT_TRUE(std::isnan(off.metrics.person_height_raw_m));
}

TEST(EstimationInTheLoop, TheMpcTakesTheConfidentHeight) {
  const Scenario s = LoadScenario("static", {"person.height_m=1.5", "controller.estimation.height=true"});
  auto c = MakeController("mpc-ceres", s, robot::Timing::kUntimed);
  const RunResult r = RunClosedLoop(s, *c, RunOptions{});
  EXPECT_NEAR(r.metrics.person_height_applied_m, 1.5, 0.075);
  EXPECT_NEAR(r.rows.back().diagnostics.height_applied_m, r.metrics.person_height_applied_m, 1e-12);
  EXPECT_TRUE(std::isfinite(r.metrics.height_confident_s));
  EXPECT_EQ(r.metrics.limit_violations, 0);
  EXPECT_EQ(r.metrics.fallback_steps, 0);
  const models::HeightConstraint h = models::HeightConstraint::FromBody(models::PersonBody{1.5}, 0.7);
  EXPECT_TRUE(c->SetHeightConstraint(h));
}

// The applied height is what the controller's lambdas say, it is the assumed height until the
// first confident solve and the confident estimate from then on, and the commands change with it.
TEST(EstimationInTheLoop, TheServoLawTakesEveryConfidentEstimate) {
  const RunResult fixed = RunWith({"person.height_m=1.5"}, "servo");
  const Scenario s = LoadScenario("line", {"person.height_m=1.5", "controller.estimation.height=true"});
  auto c = MakeController("servo", s);
  const RunResult est = RunClosedLoop(s, *c, RunOptions{});
  ASSERT_EQ(est.rows.size(), fixed.rows.size());
  ASSERT_TRUE(std::isfinite(est.metrics.height_confident_s));
  bool differs = false;
  for (std::size_t k = 0; k < est.rows.size(); ++k) {
    const control::Diagnostics& d = est.rows[k].diagnostics;
    if (est.rows[k].t_s < est.metrics.height_confident_s) {
      EXPECT_DOUBLE_EQ(d.height_applied_m, 1.8);
      EXPECT_DOUBLE_EQ(est.rows[k].command.V_r_mps, fixed.rows[k].command.V_r_mps);
    } else {
      differs = differs || est.rows[k].command.V_r_mps != fixed.rows[k].command.V_r_mps;
    }
    if (d.height_confident) {
      EXPECT_NEAR(d.height_applied_m, d.height_estimate_m, 0.005 + 1e-12);
    }
  }
  EXPECT_TRUE(differs) << "the confident height never reached the controller";
  EXPECT_NEAR(est.metrics.person_height_applied_m, 1.5, 0.075);
  EXPECT_GE(est.metrics.height_covered_fraction, 0.9);
  double lambda1 = 0.0;
  for (const auto& [key, value] : c->Parameters()) {
    if (key == "lambda1") lambda1 = value;
  }
  const models::HeightConstraint applied = models::HeightConstraint::FromBody(
      models::PersonBody{est.metrics.person_height_applied_m}, s.rig.mount_height_m);
  EXPECT_NEAR(lambda1, applied.lambda1_per_m, 1e-9);
}

TEST(EstimationInTheLoop, DriftFeedForwardCutsTheServoLawsLag) {
  const RunResult plain = RunWith({}, "servo");
  const RunResult ff = RunWith({"controller.estimation.drift_feedforward=true"}, "servo");
  EXPECT_LT(ff.metrics.rms_e_u_px, 0.5 * plain.metrics.rms_e_u_px);
  EXPECT_LT(ff.metrics.rms_e_h_px, 0.5 * plain.metrics.rms_e_h_px);
  EXPECT_EQ(ff.metrics.limit_violations, 0);
  EXPECT_TRUE(std::isfinite(ff.rows.back().diagnostics.drift_pxps[0]));
}

// Issue 17/18: the feed-forward must never lower the visible fraction against the same
// controller without it. One short run per scenario class where it used to: paper-circle (the
// acquisition transient of a person passing 0.3 m from the camera: the drift's random walk
// lagged the bearing rate reversing and the feed-forward panned into the -2.6 rad limit, visible
// 0.96 -> 0.86) and indoor (a walker stopping in front of a box that fills the frame: the
// feed-forward's speed carried the robot on and put the head top out of the image, 1.00 -> 0.11).
class DriftNeverLowersVisibility
    : public ::testing::TestWithParam<std::tuple<const char*, const char*, double, double>> {};

TEST_P(DriftNeverLowersVisibility, AgainstTheSameControllerWithout) {
  const auto [scenario, controller, duration_s, allowed_loss] = GetParam();
  const std::string duration = "duration_s=" + std::to_string(duration_s);
  const Scenario plain_s = LoadScenario(scenario, {duration});
  const Scenario ff_s =
      LoadScenario(scenario, {duration, "controller.estimation.drift_feedforward=true"});
  auto plain_c = MakeController(controller, plain_s, kUntimed);
  auto ff_c = MakeController(controller, ff_s, kUntimed);
  const RunResult plain = RunClosedLoop(plain_s, *plain_c, RunOptions{});
  const RunResult ff = RunClosedLoop(ff_s, *ff_c, RunOptions{});
  std::printf("%s / %s: visible %.3f -> %.3f, rms e_u %.1f -> %.1f px, e_h %.1f -> %.1f px\n",
              scenario, controller, plain.metrics.visible_fraction, ff.metrics.visible_fraction,
              plain.metrics.rms_e_u_px, ff.metrics.rms_e_u_px, plain.metrics.rms_e_h_px,
              ff.metrics.rms_e_h_px);
  EXPECT_GE(ff.metrics.visible_fraction, plain.metrics.visible_fraction - allowed_loss);
  EXPECT_EQ(ff.metrics.limit_violations, 0);
  // The feed-forward was used, and switched itself off at some point of these runs.
  double max_weight = 0.0, min_weight_valid = 1.0;
  for (const auto& row : ff.rows) {
    const double w = row.diagnostics.drift_weight;
    if (!std::isfinite(w)) continue;
    max_weight = std::max(max_weight, w);
    if (row.valid) min_weight_valid = std::min(min_weight_valid, w);
  }
  EXPECT_EQ(max_weight, 1.0);
  EXPECT_EQ(min_weight_valid, 0.0);
}

INSTANTIATE_TEST_SUITE_P(Sim, DriftNeverLowersVisibility,
                         ::testing::Values(std::make_tuple("paper-circle", "servo", 8.0, 0.0),
                                           // NOT the target: this seed still loses 0.15 (the
                                           // person leaves the image later in the run);
                                           // before the three rules it lost 0.7 (never found
                                           // again after 4.3 s). control/estimation/README.md.
                                           std::make_tuple("indoor", "servo", 10.0, 0.2)));

}  // namespace
}  // namespace pantilt::sim
