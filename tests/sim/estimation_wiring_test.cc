// The estimators in the simulated closed loop: height estimate in the summary, drift feed-forward
// reducing the servo law's lag behind a walker.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <sstream>
#include <string>
#include <tuple>
#include <vector>

#include <gtest/gtest.h>

#include "pantilt/control/estimation/tilt_calibration.h"
#include "pantilt/robot/trace.h"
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

// The rig's tilt zero error (world.tilt_zero_error_rad) is what one view cannot tell from a
// taller person farther away; the height estimator's prior on it
// (controller.estimation.tilt_zero_std_rad) decides whether its std covers the error it causes.
// Outdoor, 2.9 m away, 1.5 m person, a camera pitched 0.01 rad: a tolerance that covers the
// error stays honest (with the box noise learnt at the tracker's 3 px its std stays at 0.045-0.055
// m, above the 3 % confidence bar, so it keeps 1.8 m); half of it is confident at once and 4 %
// low, and its std covers the error in 0.76 of the samples, short of the 0.9 target; 0.003 rad
// covers none.
TEST(EstimationInTheLoop, ATiltToleranceBelowTheRigsErrorIsOverconfident) {
  auto run = [](const std::string& tolerance_rad) {
    const Scenario s = LoadScenario(
        "outdoor", {"duration_s=20", "person.height_m=1.5", "world.tilt_zero_error_rad=0.01",
                    "controller.estimation.height=true",
                    "controller.estimation.tilt_zero_std_rad=" + tolerance_rad});
    auto c = MakeController("servo", s);
    return RunClosedLoop(s, *c, RunOptions{}).metrics;
  };
  const Metrics wide = run("0.01");
  if (std::isnan(wide.height_covered_fraction)) {  // never confident: the prior, untouched
    EXPECT_DOUBLE_EQ(wide.person_height_applied_m, 1.8);
  } else {
    EXPECT_GE(wide.height_covered_fraction, 0.9);
  }
  EXPECT_LT(run("0.005").height_covered_fraction, 0.9);
  EXPECT_LT(run("0.003").height_covered_fraction, 0.5);
}

// The tilt calibration procedure end to end, as calibrate_tilt runs it: the outdoor rig with its
// camera pitched 0.01 rad against the encoder watches a standing 1.7 m person; the trace gives
// the tilt zero; outdoor with that zero and its std as the rig's tilt tolerance is confident and
// right within a few seconds, where the hand-levelled tolerance (0.01 rad) keeps 1.8 m all run.
TEST(EstimationInTheLoop, ACalibratedTiltZeroGivesTheOutdoorHeight) {
  const Scenario bench = LoadScenario(
      "static", {"duration_s=10", "camera.width_px=1920", "camera.height_px=1080",
                 "camera.fx_px=1000", "target.H_px=300", "person.height_m=1.7",
                 "sensor.model=noisy", "sensor.noise_px=3", "sensor.latency_s=0.05",
                 "world.tilt_zero_error_rad=0.01"});
  auto servo = MakeController("servo", bench);
  std::stringstream csv;
  robot::WriteTraceCsv(RunClosedLoop(bench, *servo, RunOptions{}).rows, csv);
  control::estimation::TiltCalibrationOptions known;
  known.person_height_m = 1.7;
  const control::estimation::TiltCalibration c = control::estimation::CalibrateTiltZero(
      bench.controller.height, known, robot::ReadTraceObservations(csv, "trace.csv"));
  ASSERT_TRUE(c.ok) << c.why_not;
  EXPECT_NEAR(c.tilt_zero_rad, 0.01, 2.0 * c.tilt_zero_std_rad);

  auto outdoor = [](double tilt_zero_rad, double std_rad) {
    const Scenario s = LoadScenario(
        "outdoor", {"duration_s=20", "person.height_m=1.7", "world.tilt_zero_error_rad=0.01",
                    "controller.estimation.height=true",
                    "controller.estimation.tilt_zero_rad=" + std::to_string(tilt_zero_rad),
                    "controller.estimation.tilt_zero_std_rad=" + std::to_string(std_rad)});
    auto c = MakeController("servo", s);
    return RunClosedLoop(s, *c, RunOptions{}).metrics;
  };
  const Metrics calibrated = outdoor(c.tilt_zero_rad, c.tilt_zero_std_rad);
  EXPECT_LE(calibrated.height_within_5pct_s, 10.0);
  EXPECT_GE(calibrated.height_covered_fraction, 0.9);
  EXPECT_NEAR(calibrated.person_height_applied_m, 1.7, 0.05 * 1.7);
  const Metrics levelled = outdoor(0.0, 0.01);
  EXPECT_TRUE(std::isnan(levelled.height_within_5pct_s));
  EXPECT_DOUBLE_EQ(levelled.person_height_applied_m, 1.8);
}

// Issue 18: indoor with Ipopt, seed 2, a 1.7 m person was confident only at 11.55 s, with the
// estimate within 1 % from 5 s: the box noise learnt from the residuals alone came out at 2.0-2.3
// px for the tracker's 3 px (the walker's path deviations absorb part of it), and 12 % of the
// boxes then counted as outliers, above max_outlier_fraction. With the tracker's noise as the
// floor (the scenario loader's rule) it is confident and right at 2.05 s; with the residuals
// corrected for their leverage the learnt noise is the tracker's, and a 2 px floor gets there at
// 2.55 s.
TEST(EstimationInTheLoop, IndoorIsConfidentEarlyWithTheTrackersNoise) {
  auto run = [](const std::string& pixel_std_px) {
    std::vector<std::string> o = {"duration_s=12", "person.height_m=1.7",
                                  "controller.estimation.height=true"};
    if (!pixel_std_px.empty()) o.push_back("controller.estimation.pixel_std_px=" + pixel_std_px);
    const Scenario s = LoadScenario("indoor", o);
    auto c = MakeController("mpc-ipopt", s, kUntimed);
    RunOptions options;
    options.seed = 2;  // follow_sim --seed 2
    return RunClosedLoop(s, *c, options).metrics;
  };
  for (const char* floor_px : {"", "2"}) {
    const Metrics m = run(floor_px);
    std::printf("floor %s px: within 5 %% from %.2f s, covered %.3f\n",
                *floor_px ? floor_px : "3 (tracker)", m.height_within_5pct_s,
                m.height_covered_fraction);
    EXPECT_LE(m.height_within_5pct_s, 5.0) << floor_px;
    EXPECT_GE(m.height_covered_fraction, 0.9) << floor_px;
  }
}

TEST(EstimationInTheLoop, DriftFeedForwardCutsTheServoLawsLag) {
  const RunResult plain = RunWith({}, "servo");
  const RunResult ff = RunWith({"controller.estimation.drift_feedforward=true"}, "servo");
  EXPECT_LT(ff.metrics.rms_e_u_px, 0.5 * plain.metrics.rms_e_u_px);
  EXPECT_LT(ff.metrics.rms_e_h_px, 0.5 * plain.metrics.rms_e_h_px);
  EXPECT_EQ(ff.metrics.limit_violations, 0);
  EXPECT_TRUE(std::isfinite(ff.rows.back().diagnostics.drift_pxps[0]));
}

// Issue 18: the feed-forward must never lower the visible fraction against the same controller
// without it. One run per case where it used to, at the seed and over the part of the run where
// it lost the person:
// - paper-circle (servo): the person passes 0.3 m from the camera at the start; the drift lagged
//   the bearing rate's reversal and the feed-forward panned into the -2.6 rad limit (0.96 -> 0.86).
// - indoor (servo): a walker stopping in front of a box that fills the frame; the fed-forward
//   speed carried the robot on and put the head top out of the image (1.00 -> 0.11 before the
//   switch-off rules; 1.000 -> 0.996 for the servo law with a 1 s margin horizon).
// - random-walk seed 3, outdoor seed 1, sideways-exit seed 2, pan-limit (servo): the walker
//   circles the robot and the pan runs into its stop; fed forward through the pan the drift took
//   it there sooner (0.905 -> 0.873, 0.840 -> 0.829, 0.952 -> 0.948). The base now takes the
//   share that would carry the pan outwards (ServoLaw::Options::drift_through_base_yaw).
// NOT covered, because it does not hold yet: indoor with either MPC (the walker's stop at 4 s;
// visible 0.996 -> 0.970 / 0.993 / 0.910 with Ipopt and 1.000 -> 0.988 / 0.984 / 1.000 with Ceres,
// seeds 1-3; control/estimation/README.md).
struct DriftCase {
  const char* scenario;
  const char* controller;
  int seed;
  double duration_s;  // 0: the scenario's own
  bool expect_switch_off;  // the weight must reach 0 on some step with a box
};

class DriftNeverLowersVisibility : public ::testing::TestWithParam<DriftCase> {};

TEST_P(DriftNeverLowersVisibility, AgainstTheSameControllerWithout) {
  const DriftCase c = GetParam();
  std::vector<std::string> overrides{"seed=" + std::to_string(c.seed)};
  if (c.duration_s > 0.0) overrides.push_back("duration_s=" + std::to_string(c.duration_s));
  const Scenario plain_s = LoadScenario(c.scenario, overrides);
  overrides.push_back("controller.estimation.drift_feedforward=true");
  const Scenario ff_s = LoadScenario(c.scenario, overrides);
  auto plain_c = MakeController(c.controller, plain_s, kUntimed);
  auto ff_c = MakeController(c.controller, ff_s, kUntimed);
  const RunResult plain = RunClosedLoop(plain_s, *plain_c, RunOptions{});
  const RunResult ff = RunClosedLoop(ff_s, *ff_c, RunOptions{});
  std::printf("%s / %s / seed %d: visible %.3f -> %.3f, rms e_u %.1f -> %.1f px, e_h %.1f -> %.1f px\n",
              c.scenario, c.controller, c.seed, plain.metrics.visible_fraction,
              ff.metrics.visible_fraction, plain.metrics.rms_e_u_px, ff.metrics.rms_e_u_px,
              plain.metrics.rms_e_h_px, ff.metrics.rms_e_h_px);
  EXPECT_GE(ff.metrics.visible_fraction, plain.metrics.visible_fraction);
  EXPECT_EQ(ff.metrics.limit_violations, 0);
  // The feed-forward was used (and, where asked, switched itself off on some step with a box).
  double max_weight = 0.0, min_weight_valid = 1.0;
  for (const auto& row : ff.rows) {
    const double w = row.diagnostics.drift_weight;
    if (!std::isfinite(w)) continue;
    max_weight = std::max(max_weight, w);
    if (row.valid) min_weight_valid = std::min(min_weight_valid, w);
  }
  EXPECT_EQ(max_weight, 1.0);
  if (c.expect_switch_off) {
    EXPECT_EQ(min_weight_valid, 0.0);
  }
}

INSTANTIATE_TEST_SUITE_P(
    Sim, DriftNeverLowersVisibility,
    ::testing::Values(DriftCase{"paper-circle", "servo", 1, 8.0, true},
                      DriftCase{"indoor", "servo", 1, 10.0, true},
                      DriftCase{"random-walk", "servo", 3, 0.0, false},
                      DriftCase{"outdoor", "servo", 1, 0.0, false},
                      DriftCase{"sideways-exit", "servo", 2, 0.0, false},
                      DriftCase{"pan-limit", "servo", 1, 0.0, false}),
    [](const ::testing::TestParamInfo<DriftCase>& info) {
      std::string name = std::string(info.param.scenario) + "_" + info.param.controller + "_seed" +
                         std::to_string(info.param.seed);
      for (char& ch : name) {
        if (ch == '-') ch = '_';
      }
      return name;
    });

}  // namespace
}  // namespace pantilt::sim
