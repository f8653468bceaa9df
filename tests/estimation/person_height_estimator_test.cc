#include "pantilt/control/estimation/person_height_estimator.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <stdexcept>
#include <string>
#include <vector>

#include <ceres/jet.h>
#include <gtest/gtest.h>

#include "pantilt/models/person_projection.h"
#include "pantilt/sim/rng.h"
#include "sim_data.h"

namespace pantilt::control::estimation {
namespace {

PersonHeightEstimator::Options OptionsFor(const sim::Scenario& s) {
  PersonHeightEstimator::Options o;
  o.camera = s.camera;
  o.mount_height_m = s.rig.mount_height_m;
  return o;
}

// A mount with offsets (the estimator's forward model must place the camera as the world does).
const models::CameraMount kMount{0.7, {0.12, -0.03, 0.05, 0.04}};

TEST(PredictBoxFeatures, MatchesTheGroundTruthProjection) {
  const models::PinholeCamera camera;
  models::RigPose<double> rig{0.3, -0.2, 0.4, 0.2, 0.25};
  models::PersonBody body;
  body.height_m = 1.65;
  models::PersonImage<double> truth;
  ASSERT_TRUE(models::ProjectPerson(camera, kMount, rig, 2.5, 1.0, body, &truth));
  const double ground[2] = {2.5, 1.0};
  double f[3];
  ASSERT_TRUE(PredictBoxFeatures(camera, kMount, rig, 1.65, ground, 3.0, f));
  EXPECT_DOUBLE_EQ(f[0], truth.u_px);
  EXPECT_NEAR(f[1], truth.v_px + 3.0, 1e-9);
  EXPECT_NEAR(f[2], truth.v2_px + 3.0, 1e-9);
  // Behind the camera: no image.
  const double behind[2] = {-3.0, -1.0};
  EXPECT_FALSE(PredictBoxFeatures(camera, kMount, rig, 1.65, behind, 0.0, f));
}

// The solver differentiates PredictBoxFeatures with Jets; check those derivatives.
TEST(PredictBoxFeatures, JetDerivativesMatchCentralDifferences) {
  using Jet = ceres::Jet<double, 4>;
  const models::PinholeCamera camera;
  sim::Rng rng(5);
  int checked = 0;
  for (int trial = 0; trial < 100; ++trial) {
    const models::RigPose<double> rig{rng.Uniform(-1, 1), rng.Uniform(-1, 1),
                                      rng.Uniform(-3, 3), rng.Uniform(-1, 1),
                                      rng.Uniform(-0.3, 0.8)};
    const double psi = rig.theta_rad + rig.alpha_rad;
    const double dist = rng.Uniform(1.0, 5.0);
    const double x0[4] = {rng.Uniform(1.3, 2.1), rig.x_m + dist * std::cos(psi),
                          rig.y_m + dist * std::sin(psi), rng.Uniform(-20, 20)};
    const Jet h(x0[0], 0), g[2] = {Jet(x0[1], 1), Jet(x0[2], 2)}, b(x0[3], 3);
    Jet fj[3];
    if (!PredictBoxFeatures(camera, kMount, rig, h, g, b, fj)) continue;
    for (int j = 0; j < 4; ++j) {
      const double step = 1e-6;
      double xp[4], xm[4];
      std::copy(x0, x0 + 4, xp);
      std::copy(x0, x0 + 4, xm);
      xp[j] += step;
      xm[j] -= step;
      double fp[3], fm[3];
      ASSERT_TRUE(PredictBoxFeatures(camera, kMount, rig, xp[0], xp + 1, xp[3], fp));
      ASSERT_TRUE(PredictBoxFeatures(camera, kMount, rig, xm[0], xm + 1, xm[3], fm));
      for (int i = 0; i < 3; ++i) {
        const double fd = (fp[i] - fm[i]) / (2 * step);
        EXPECT_NEAR(fj[i].v(j), fd, 1e-4 * (1.0 + std::abs(fd))) << trial << " " << i << j;
      }
    }
    ++checked;
  }
  EXPECT_GT(checked, 50);
}

struct HeightRun {
  double truth_m = 0.0;
  double t_within_5pct_s = std::numeric_limits<double>::quiet_NaN();  // first time
  double t_confident_s = std::numeric_limits<double>::quiet_NaN();
  HeightEstimate final_estimate;
  double max_abs_deviation_from_prior_m = 0.0;
  double min_std_m = std::numeric_limits<double>::infinity();
  bool all_finite = true;
};

HeightRun RunEstimator(const testing::SimRun& run, PersonHeightEstimator& est) {
  HeightRun r;
  r.truth_m = run.scenario.person.body.height_m;
  int solves = 0;
  for (const testing::SimStep& step : run.steps) {
    const HeightEstimate& e = est.Update(step.observation);
    if (e.solves == solves) continue;
    solves = e.solves;
    const double t = step.observation.t_s;
    r.all_finite = r.all_finite && std::isfinite(e.height_m) && std::isfinite(e.height_std_m);
    if (std::isnan(r.t_within_5pct_s) && std::abs(e.height_m - r.truth_m) < 0.05 * r.truth_m) {
      r.t_within_5pct_s = t;
    }
    if (std::isnan(r.t_confident_s) && e.confident) r.t_confident_s = t;
    r.max_abs_deviation_from_prior_m = std::max(
        r.max_abs_deviation_from_prior_m, std::abs(e.height_m - est.options().prior_height_m));
    r.min_std_m = std::min(r.min_std_m, e.height_std_m);
    }
  r.final_estimate = est.estimate();
  return r;
}

void Print(const char* label, const HeightRun& r) {
  std::printf(
      "%-28s truth %.2f m: final %.3f m (accepted %.3f) std %.3f m, within 5%% at %.2f s, "
      "confident at %.2f s, baseline %.2f m, outliers %d\n",
      label, r.truth_m, r.final_estimate.height_m, r.final_estimate.accepted_height_m,
      r.final_estimate.height_std_m, r.t_within_5pct_s, r.t_confident_s,
      r.final_estimate.baseline_m, r.final_estimate.outliers);
}

// The robot drives from 3.1 m to its H = 100 px distance towards a standing person: about a
// metre of baseline along the line of sight.
testing::SimRun ApproachRun(double height_m, bool noisy, std::uint64_t seed) {
  std::vector<std::string> overrides = {"duration_s=12",
                                        "person.height_m=" + std::to_string(height_m),
                                        "controller.assumed_person_height_m=1.8"};
  if (noisy) {
    overrides.push_back("sensor.model=noisy");
    overrides.push_back("sensor.noise_px=1.0");
  }
  return testing::RecordRun("static", overrides, seed);
}

class HeightConvergence : public ::testing::TestWithParam<std::tuple<double, bool>> {};

TEST_P(HeightConvergence, ApproachingAStandingPersonConvergesToTheTruth) {
  const auto [height_m, noisy] = GetParam();
  const testing::SimRun run = ApproachRun(height_m, noisy, 21);
  PersonHeightEstimator est(OptionsFor(run.scenario));
  const HeightRun r = RunEstimator(run, est);
  Print(noisy ? "approach, noisy 1 px" : "approach, ideal", r);
  EXPECT_TRUE(r.all_finite);
  EXPECT_NEAR(r.final_estimate.height_m, height_m, noisy ? 0.04 : 0.02);
  EXPECT_TRUE(r.final_estimate.ever_confident);
  EXPECT_NEAR(r.final_estimate.accepted_height_m, height_m, noisy ? 0.05 : 0.02);
  EXPECT_LT(r.min_std_m, 0.05);
  EXPECT_FALSE(std::isnan(r.t_within_5pct_s));
  EXPECT_LT(r.t_within_5pct_s, 8.0);
}

INSTANTIATE_TEST_SUITE_P(Heights, HeightConvergence,
                         ::testing::Combine(::testing::Values(1.5, 1.7, 1.95),
                                            ::testing::Bool()));

TEST(PersonHeightEstimator, FollowingAWalkerConvergesFromTheRobotsAcceleration) {
  const testing::SimRun run = testing::RecordRun(
      "line", {"duration_s=12", "person.height_m=1.95", "controller.assumed_person_height_m=1.8",
               "sensor.model=noisy", "sensor.noise_px=1.0"},
      31);
  PersonHeightEstimator est(OptionsFor(run.scenario));
  const HeightRun r = RunEstimator(run, est);
  Print("line walker, noisy 1 px", r);
  EXPECT_TRUE(r.all_finite);
  EXPECT_NEAR(r.final_estimate.height_m, 1.95, 0.06);
  EXPECT_LT(r.final_estimate.height_std_m, 0.07);
  EXPECT_LT(std::abs(r.final_estimate.height_m - 1.95), 2.0 * r.final_estimate.height_std_m);
  EXPECT_LT(r.t_within_5pct_s, 8.0);
}

// An uncalibrated tilt (offset prior 0.25 rad, 50 px here): a standing robot watching a standing
// person has no baseline, the common vertical offset makes height and distance trade off
// exactly, so the window carries (almost) nothing about the height: the estimator must say so.
PersonHeightEstimator::Options UncalibratedTilt(const sim::Scenario& s, bool smooth_path) {
  PersonHeightEstimator::Options o = OptionsFor(s);
  o.vertical_offset_prior_std_rad = 0.25;
  o.smooth_path = smooth_path;
  return o;
}

TEST(PersonHeightEstimator, StandingRobotStaysAtThePriorAndIsNotConfident) {
  for (const double height_m : {1.5, 1.95}) {
    const testing::SimRun run = testing::RecordRun(
        "static", {"duration_s=10", "person.height_m=" + std::to_string(height_m),
                   "sensor.model=noisy", "sensor.noise_px=1.0"},
        41, /*drive=*/false);
    PersonHeightEstimator est(UncalibratedTilt(run.scenario, /*smooth_path=*/false));
    const HeightRun r = RunEstimator(run, est);
    Print("standing robot", r);
    EXPECT_TRUE(r.all_finite);
    EXPECT_LT(r.max_abs_deviation_from_prior_m, 0.08) << "the estimate wandered";
    EXPECT_GT(r.final_estimate.height_std_m, 0.6 * est.options().prior_height_std_m);
    EXPECT_LT(r.final_estimate.baseline_m, 0.01);
    EXPECT_FALSE(r.final_estimate.confident);
    EXPECT_FALSE(r.final_estimate.ever_confident);
    EXPECT_DOUBLE_EQ(r.final_estimate.accepted_height_m, est.options().prior_height_m);
  }
}

TEST(PersonHeightEstimator, WildOutlierBoxesDoNotMoveTheEstimate) {
  const testing::SimRun clean = ApproachRun(1.6, true, 51);
  testing::SimRun dirty = clean;
  sim::Rng rng(52);
  int injected = 0;
  for (std::size_t k = 0; k < dirty.steps.size(); k += 17) {
    Observation& o = dirty.steps[k].observation;
    if (!o.valid) continue;
    o.u_px += rng.Uniform(-250, 250);
    o.v_px += rng.Uniform(80, 200);
    o.v2_px = o.v_px - rng.Uniform(10, 150);
    ++injected;
  }
  ASSERT_GT(injected, 20);
  PersonHeightEstimator a(OptionsFor(clean.scenario));
  PersonHeightEstimator b(OptionsFor(clean.scenario));
  const HeightRun ra = RunEstimator(clean, a);
  const HeightRun rb = RunEstimator(dirty, b);
  Print("clean", ra);
  Print("with outliers", rb);
  EXPECT_NEAR(rb.final_estimate.height_m, ra.final_estimate.height_m, 0.02);
  EXPECT_NEAR(rb.final_estimate.height_m, 1.6, 0.05);
  EXPECT_GT(rb.final_estimate.outliers, 0);
}

TEST(PersonHeightEstimator, HuberLossAlsoConverges) {
  const testing::SimRun run = ApproachRun(1.7, true, 61);
  PersonHeightEstimator::Options o = OptionsFor(run.scenario);
  o.loss = RobustLoss::kHuber;
  PersonHeightEstimator est(o);
  const HeightRun r = RunEstimator(run, est);
  EXPECT_NEAR(r.final_estimate.height_m, 1.7, 0.05);
}

TEST(PersonHeightEstimator, DegenerateInputNeverGivesNaN) {
  PersonHeightEstimator::Options o;
  PersonHeightEstimator est(o);
  // Empty window.
  EXPECT_FALSE(est.Solve());
  EXPECT_DOUBLE_EQ(est.estimate().height_m, o.prior_height_m);
  EXPECT_DOUBLE_EQ(est.estimate().height_std_m, o.prior_height_std_m);
  ASSERT_TRUE(est.estimate().constraint.has_value());
  const double nan = std::numeric_limits<double>::quiet_NaN();
  Observation obs;
  obs.beta_rad = 0.2;
  for (int k = 0; k < 200; ++k) {
    obs.t_s = 0.025 * k;
    obs.valid = k % 2 == 0;  // even a "valid" box may be garbage
    switch (k % 4) {
      case 0: obs.u_px = nan; obs.v_px = 200; obs.v2_px = 100; break;
      case 1: obs.u_px = nan; obs.v_px = nan; obs.v2_px = nan; break;
      case 2: obs.u_px = 320; obs.v_px = 150; obs.v2_px = 150; break;  // zero-size box
      default: obs.u_px = 320; obs.v_px = 150; obs.v2_px = 170; break;  // inverted box
    }
    const HeightEstimate& e = est.Update(obs);
    ASSERT_TRUE(std::isfinite(e.height_m));
    ASSERT_TRUE(std::isfinite(e.height_std_m));
  }
  EXPECT_EQ(est.window_size(), 0);
  EXPECT_FALSE(est.estimate().solved);
  // Non-finite odometry is refused too.
  HeightSample s;
  s.u_px = 320;
  s.v_px = 250;
  s.v2_px = 120;
  s.rig.x_m = nan;
  EXPECT_FALSE(est.AddSample(s));
  // One good sample alone: solvable, finite, at the prior, not confident.
  s.rig.x_m = 0.0;
  s.rig.beta_rad = 0.2;
  ASSERT_TRUE(est.AddSample(s));
  ASSERT_TRUE(est.Solve());
  EXPECT_TRUE(std::isfinite(est.estimate().height_m));
  EXPECT_TRUE(std::isfinite(est.estimate().height_std_m));
  EXPECT_FALSE(est.estimate().confident);
}

TEST(PersonHeightEstimator, LongLossEmptiesTheWindowButKeepsTheAcceptedHeight) {
  const testing::SimRun run = ApproachRun(1.95, false, 71);
  PersonHeightEstimator est(OptionsFor(run.scenario));
  RunEstimator(run, est);
  ASSERT_TRUE(est.estimate().ever_confident);
  const double accepted = est.estimate().accepted_height_m;
  Observation lost = run.steps.back().observation;
  lost.valid = false;
  double accepted_at_reset = std::numeric_limits<double>::quiet_NaN();
  for (int k = 1; k <= 300; ++k) {
    lost.t_s = run.steps.back().observation.t_s + 0.025 * k;
    const HeightEstimate& e = est.Update(lost);
    ASSERT_TRUE(std::isfinite(e.height_m));
    if (std::isnan(accepted_at_reset) && est.window_size() == 0) {
      accepted_at_reset = e.accepted_height_m;
      EXPECT_GT(lost.t_s - run.steps.back().observation.t_s, 2.9);  // reset_after_lost_s = 3
    }
  }
  ASSERT_FALSE(std::isnan(accepted_at_reset));
  EXPECT_FALSE(est.estimate().confident);
  EXPECT_FALSE(est.estimate().solved);
  // Kept through the reset, and it is still the pre-loss estimate (the remaining window only
  // refined it).
  EXPECT_DOUBLE_EQ(est.estimate().accepted_height_m, accepted_at_reset);
  EXPECT_NEAR(accepted_at_reset, accepted, 0.01);
}

// The approach's baseline leaves the 8 s window after the robot has stood for a while: the
// marginalised prior keeps what it said, so the estimate neither relaxes to the prior nor
// loses its confidence. Without marginalisation it does relax.
TEST(PersonHeightEstimator, MarginalisedBaselineOutlivesTheWindow) {
  const testing::SimRun run = testing::RecordRun(
      "static", {"duration_s=25", "person.height_m=1.95", "sensor.model=noisy",
                 "sensor.noise_px=1.0"},
      81);
  PersonHeightEstimator::Options o = UncalibratedTilt(run.scenario, /*smooth_path=*/false);
  o.marginalize = true;
  PersonHeightEstimator with(o);
  o.marginalize = false;
  PersonHeightEstimator without(o);
  const HeightRun a = RunEstimator(run, with);
  const HeightRun b = RunEstimator(run, without);
  Print("approach + 15 s standing", a);
  Print("  same, no marginalisation", b);
  EXPECT_NEAR(a.final_estimate.height_m, 1.95, 0.04);
  EXPECT_LT(a.final_estimate.height_std_m, 0.055);
  EXPECT_TRUE(a.final_estimate.confident);
  EXPECT_GT(b.final_estimate.height_std_m, 0.15);
  EXPECT_FALSE(b.final_estimate.confident);
  // The latch still gives the controllers a usable value, if a worse one.
  EXPECT_NEAR(b.final_estimate.accepted_height_m, 1.95, 0.07);
}

// Walkers that stop, turn or circle, 20 s, noise and latency as the scenario says.
HeightRun ManoeuvringRun(const char* name, double height_m, bool smooth_path) {
  const testing::SimRun run = testing::RecordRun(
      name, {"duration_s=20", "person.height_m=" + std::to_string(height_m)}, 91);
  PersonHeightEstimator::Options o = OptionsFor(run.scenario);
  if (run.scenario.sensor.model == sim::SensorModel::kNoisy) {
    o.pixel_std_px = std::max(1.0, run.scenario.sensor.noise_px);
    o.box_latency_s = run.scenario.sensor.latency_s;
  }
  o.smooth_path = smooth_path;
  PersonHeightEstimator est(o);
  HeightRun r = RunEstimator(run, est);  // not const: the return moves it
  std::printf("%-13s %s", name, smooth_path ? "smooth" : "cv    ");
  Print("", r);
  return r;
}

constexpr const char* kManoeuvring[] = {"stop-and-go", "random-walk", "paper-circle", "indoor"};

// The constant-velocity window (smooth_path = false) does not fit these walkers. With the
// calibrated tilt prior and the learnt box noise the outlier gate no longer catches every case
// (random-walk 1.5 m, seed 91: accepted 1.855 m): it is not the default, and kept for straight
// walks only (README).
// With per-sample deviations from the track the same walkers fit, and the height converges.
TEST(PersonHeightEstimator, SmoothPathConvergesOnManoeuvringWalkers) {
  int confident = 0;
  for (const char* name : kManoeuvring) {
    for (const double height_m : {1.5, 1.95}) {
      const HeightRun r = ManoeuvringRun(name, height_m, /*smooth_path=*/true);
      EXPECT_TRUE(r.all_finite);
      EXPECT_NEAR(r.final_estimate.height_m, height_m, 0.04 * height_m) << name;
      EXPECT_NEAR(r.final_estimate.accepted_height_m,
                  r.final_estimate.ever_confident ? height_m : 1.7, 0.05 * height_m)
          << name;
      confident += r.final_estimate.ever_confident ? 1 : 0;
    }
  }
  EXPECT_GE(confident, 6);
}

TEST(PersonHeightEstimator, SmoothPathStandingRobotStaysAtThePrior) {
  const testing::SimRun run = testing::RecordRun(
      "static", {"duration_s=10", "person.height_m=1.95", "sensor.model=noisy",
                 "sensor.noise_px=1.0"},
      43, /*drive=*/false);
  const PersonHeightEstimator::Options o = UncalibratedTilt(run.scenario, /*smooth_path=*/true);
  PersonHeightEstimator est(o);
  const HeightRun r = RunEstimator(run, est);
  Print("standing robot, smooth", r);
  EXPECT_LT(r.max_abs_deviation_from_prior_m, 0.08);
  EXPECT_GT(r.final_estimate.height_std_m, 0.6 * o.prior_height_std_m);
  EXPECT_FALSE(r.final_estimate.ever_confident);
}

// The box noise learnt from a walker's fit is the tracker's. The per-sample path deviations
// absorb part of the noise, so the raw residuals read it low (indoor, 3 px: 2.0-2.3 px learnt,
// and the rest then counted as outliers); each residual is divided by sqrt(1 - h), h its
// leverage in the fit.
TEST(PersonHeightEstimator, LearntBoxNoiseIsTheTrackers) {
  for (const double noise_px : {3.0, 6.0}) {
    const testing::SimRun run = testing::RecordRun(
        "indoor", {"duration_s=20", "sensor.noise_px=" + std::to_string(noise_px)}, 7);
    PersonHeightEstimator::Options o = OptionsFor(run.scenario);
    o.pixel_std_px = 1.0;  // a floor well below the noise: the fit alone must find it
    o.box_latency_s = run.scenario.sensor.latency_s;
    PersonHeightEstimator est(o);
    std::vector<double> learnt_px;
    int solves = 0;
    for (const testing::SimStep& step : run.steps) {
      const HeightEstimate& e = est.Update(step.observation);
      if (e.solves == solves) continue;
      solves = e.solves;
      if (step.observation.t_s >= 10.0) learnt_px.push_back(e.pixel_std_px);
    }
    ASSERT_GT(learnt_px.size(), 10u);
    std::sort(learnt_px.begin(), learnt_px.end());
    const double median_px = learnt_px[learnt_px.size() / 2];
    std::printf("tracker noise %.1f px: learnt %.2f px (median after 10 s), %.2f-%.2f\n",
                noise_px, median_px, learnt_px.front(), learnt_px.back());
    EXPECT_NEAR(median_px, noise_px, 0.1 * noise_px);
  }
}

TEST(PersonHeightEstimator, BoxLatencyIsUndoneWithThePoseHistory) {
  // 50 ms tracker latency while the robot approaches: pairing each box with the pose it was
  // taken from removes most of the bias.
  const testing::SimRun run = testing::RecordRun(
      "static", {"duration_s=12", "person.height_m=1.95", "sensor.model=noisy",
                 "sensor.noise_px=0.5", "sensor.latency_s=0.05"},
      95);
  PersonHeightEstimator::Options o = OptionsFor(run.scenario);
  PersonHeightEstimator naive(o);
  o.box_latency_s = 0.05;
  PersonHeightEstimator compensated(o);
  const HeightRun a = RunEstimator(run, naive);
  const HeightRun b = RunEstimator(run, compensated);
  Print("latency 50 ms, ignored", a);
  Print("latency 50 ms, undone", b);
  EXPECT_NEAR(b.final_estimate.height_m, 1.95, 0.03);
  // With the calibrated tilt prior both are close; undoing the latency must not hurt.
  EXPECT_LE(std::abs(b.final_estimate.height_m - 1.95),
            std::abs(a.final_estimate.height_m - 1.95) + 0.002);
}

// With the calibrated tilt (the default) one view fixes the height through the two-point
// geometry: a standing robot gets it right, and its std says how well.
TEST(PersonHeightEstimator, CalibratedTiltGivesTheHeightFromOneViewWithAnHonestStd) {
  for (const double height_m : {1.5, 1.95}) {
    const testing::SimRun run = testing::RecordRun(
        "static", {"duration_s=10", "person.height_m=" + std::to_string(height_m),
                   "sensor.model=noisy", "sensor.noise_px=1.0"},
        41, /*drive=*/false);
    PersonHeightEstimator est(OptionsFor(run.scenario));
    const HeightRun r = RunEstimator(run, est);
    Print("standing robot, calibrated", r);
    const HeightEstimate& e = r.final_estimate;
    EXPECT_LT(std::abs(e.height_m - height_m), 2.0 * e.height_std_m);
    EXPECT_LT(std::abs(e.height_m - height_m), 0.05 * height_m);
    // Not more certain than the tilt tolerance allows (about 3 m/rad x 0.01 rad here).
    EXPECT_GT(e.height_std_m, 0.015);
  }
}

// The estimator as the loop runs it (defaults, one walker model), on walkers that go straight,
// circle, stop and wander, at both ends of the height range: within 5 % by 10 s, the std covers
// the error after the first confident solve, and nothing confident is wrong by more than 5 %.
struct WalkerCase {
  const char* scenario;
  double height_m;
};

class WalkerHeight : public ::testing::TestWithParam<WalkerCase> {};

TEST_P(WalkerHeight, WithinFivePercentByTenSecondsAndCovered) {
  const WalkerCase c = GetParam();
  const testing::SimRun run = testing::RecordRun(
      c.scenario, {"duration_s=20", "person.height_m=" + std::to_string(c.height_m)}, 7);
  PersonHeightEstimator::Options o = OptionsFor(run.scenario);
  if (run.scenario.sensor.model == sim::SensorModel::kNoisy) {
    o.box_latency_s = run.scenario.sensor.latency_s;  // as the controller factory does
  }
  PersonHeightEstimator est(o);
  int after_confident = 0, covered = 0, solves = 0;
  double last_wrong_s = -1.0;  // last solve with the applied (accepted) height outside 5 %
  for (const testing::SimStep& step : run.steps) {
    const HeightEstimate& e = est.Update(step.observation);
    if (e.solves == solves) continue;
    solves = e.solves;
    const double error = std::abs(e.height_m - c.height_m);
    if (std::abs(e.accepted_height_m - c.height_m) > 0.05 * c.height_m) {
      last_wrong_s = step.observation.t_s;
    }
    if (e.confident) {
      EXPECT_LT(error, 0.05 * c.height_m) << "confidently wrong at " << step.observation.t_s;
    }
    if (!e.ever_confident) continue;
    ++after_confident;
    covered += error < 2.0 * e.height_std_m ? 1 : 0;
  }
  EXPECT_LT(last_wrong_s, 10.0);
  ASSERT_GT(after_confident, 0) << "never confident";
  EXPECT_GE(static_cast<double>(covered) / after_confident, 0.9);
  EXPECT_NEAR(est.estimate().accepted_height_m, c.height_m, 0.05 * c.height_m);
}

INSTANTIATE_TEST_SUITE_P(
    Walkers, WalkerHeight,
    ::testing::Values(WalkerCase{"paper-circle", 1.5}, WalkerCase{"paper-circle", 1.9},
                      WalkerCase{"stop-and-go", 1.5}, WalkerCase{"figure-eight", 1.9},
                      WalkerCase{"indoor", 1.5}, WalkerCase{"random-walk", 1.5}),
    [](const ::testing::TestParamInfo<WalkerCase>& info) {
      std::string name = std::string(info.param.scenario) + "_" +
                         std::to_string(static_cast<int>(info.param.height_m * 100));
      std::replace(name.begin(), name.end(), '-', '_');
      return name;
    });

TEST(PersonHeightEstimator, InvalidOptionsThrow) {
  PersonHeightEstimator::Options o;
  std::string why;
  EXPECT_TRUE(o.IsValid(&why)) << why;
  o.prior_height_m = 3.0;
  EXPECT_FALSE(o.IsValid(&why));
  EXPECT_NE(why.find("prior_height_m"), std::string::npos);
  EXPECT_THROW(PersonHeightEstimator{o}, std::invalid_argument);
  o = PersonHeightEstimator::Options{};
  o.pixel_std_px = -1.0;
  EXPECT_THROW(PersonHeightEstimator{o}, std::invalid_argument);
  o = PersonHeightEstimator::Options{};
  o.box_latency_s = 0.7;
  EXPECT_THROW(PersonHeightEstimator{o}, std::invalid_argument);
  o = PersonHeightEstimator::Options{};
  o.max_outlier_fraction = 1.5;
  EXPECT_THROW(PersonHeightEstimator{o}, std::invalid_argument);
  o = PersonHeightEstimator::Options{};
  o.vertical_offset_prior_std_rad = 0.0;
  EXPECT_THROW(PersonHeightEstimator{o}, std::invalid_argument);
  o = PersonHeightEstimator::Options{};
  o.max_pixel_std_px = 1.0;  // below pixel_std_px
  EXPECT_THROW(PersonHeightEstimator{o}, std::invalid_argument);
  o = PersonHeightEstimator::Options{};
  o.model_error_std_fraction = -0.1;
  EXPECT_THROW(PersonHeightEstimator{o}, std::invalid_argument);
}

}  // namespace
}  // namespace pantilt::control::estimation
