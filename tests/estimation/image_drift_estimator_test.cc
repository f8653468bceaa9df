#include "pantilt/control/estimation/image_drift_estimator.h"

#include <cmath>
#include <cstdio>
#include <limits>
#include <memory>
#include <stdexcept>
#include <vector>

#include <gtest/gtest.h>

#include "pantilt/control/command_limiter.h"
#include "pantilt/control/servo_law.h"
#include "pantilt/sim/closed_loop.h"
#include "pantilt/sim/rng.h"
#include "pantilt/sim/scenario.h"
#include "sim_data.h"

namespace pantilt::control::estimation {
namespace {

models::ImageErrorModel DefaultModel() {
  models::ImageErrorModel m;
  m.H_px = 100.0;
  return m;
}

ImageDriftEstimator::Options DefaultOptions() {
  ImageDriftEstimator::Options o;
  o.model = DefaultModel();
  return o;
}

models::RigVelocity<double> Rates(double V, double w_r, double w_a, double w_b) {
  models::RigVelocity<double> u;
  u.V_r_mps = V;
  u.omega_r_radps = w_r;
  u.omega_alpha_radps = w_a;
  u.omega_beta_radps = w_b;
  return u;
}

TEST(ExplainedErrorRate, JacobianMatchesCentralDifferences) {
  const models::ImageErrorModel model = DefaultModel();
  sim::Rng rng(7);
  int checked = 0;
  for (int trial = 0; trial < 300; ++trial) {
    const Eigen::Vector3d e(rng.Uniform(-200, 200), rng.Uniform(-150, 100), rng.Uniform(-60, 60));
    const double alpha = rng.Uniform(-2.5, 2.5);
    const double beta = rng.Uniform(-0.4, 1.0);
    const auto u = Rates(rng.Uniform(-0.8, 0.8), rng.Uniform(-1, 1), rng.Uniform(-2, 2),
                         rng.Uniform(-2, 2));
    Eigen::Vector3d f;
    Eigen::Matrix3d jac;
    if (!ExplainedErrorRate(model, e, alpha, beta, u, &f, &jac)) continue;
    const double h = 1e-4;
    for (int j = 0; j < 3; ++j) {
      Eigen::Vector3d fp, fm;
      Eigen::Vector3d ep = e, em = e;
      ep(j) += h;
      em(j) -= h;
      ASSERT_TRUE(ExplainedErrorRate(model, ep, alpha, beta, u, &fp, nullptr));
      ASSERT_TRUE(ExplainedErrorRate(model, em, alpha, beta, u, &fm, nullptr));
      const Eigen::Vector3d fd = (fp - fm) / (2 * h);
      for (int i = 0; i < 3; ++i) {
        EXPECT_NEAR(jac(i, j), fd(i), 1e-5 * (1.0 + std::abs(fd(i)))) << trial;
      }
    }
    // The value is eq11 itself.
    models::ImageErrorState<double> s{e(0), e(1), e(2), alpha, beta};
    EXPECT_TRUE(f.isApprox(model.ErrorRates(s, u), 1e-12));
    ++checked;
  }
  EXPECT_GT(checked, 100);
}

TEST(ExplainedErrorRate, RefusesPointsBelowTheHorizon) {
  const models::ImageErrorModel model = DefaultModel();
  Eigen::Vector3d f(1, 2, 3);
  // Tilt level and the centre point 10 px below the image centre: it is below the horizon.
  EXPECT_FALSE(ExplainedErrorRate(model, Eigen::Vector3d(0, 10, 0), 0.0, 0.0,
                                  Rates(0.5, 0, 0, 0), &f, nullptr));
  EXPECT_EQ(f, Eigen::Vector3d(1, 2, 3));
}

// True errors integrated finely (RK4 at 1 kHz) under eq11 plus a constant drift, sampled at 40 Hz
// with measured rates, as the filter would see them.
struct SyntheticRun {
  std::vector<double> t_s;
  std::vector<DriftInputs> inputs;
};

// The drift is `drift` until `drift_until_s` and zero after (a walker who stops).
SyntheticRun ConstantDriftRun(const Eigen::Vector3d& drift, double noise_px, double duration_s,
                              std::uint64_t seed,
                              double drift_until_s = std::numeric_limits<double>::infinity()) {
  const models::ImageErrorModel model = DefaultModel();
  sim::Rng rng(seed);
  auto rates_at = [](double t) {
    return Rates(0.05 + 0.05 * std::sin(0.8 * t), 0.05 * std::sin(0.3 * t),
                 0.15 * std::sin(0.9 * t), 0.05 * std::cos(0.6 * t));
  };
  Eigen::Vector3d e(30, 0, 10);
  double alpha = 0.1, beta = 0.15;
  auto deriv = [&](const Eigen::Vector3d& x, double a, double b, double t) {
    Eigen::Vector3d f;
    if (!ExplainedErrorRate(model, x, a, b, rates_at(t), &f, nullptr)) {
      throw std::runtime_error("synthetic trajectory left the model's domain at t = " +
                               std::to_string(t) + " e_v = " + std::to_string(x(1)) +
                               " e_v2 = " + std::to_string(x(2)));
    }
    return Eigen::Vector3d(t < drift_until_s ? Eigen::Vector3d(f + drift) : f);
  };
  SyntheticRun run;
  const double dt = 1e-3;
  const int per_sample = 25;
  for (int k = 0; k * dt <= duration_s; ++k) {
    const double t = k * dt;
    if (k % per_sample == 0) {
      DriftInputs in;
      in.e_px = e + noise_px * Eigen::Vector3d(rng.Normal(), rng.Normal(), rng.Normal());
      in.valid = true;
      in.alpha_rad = alpha;
      in.beta_rad = beta;
      in.rates = rates_at(t);
      run.t_s.push_back(t);
      run.inputs.push_back(in);
    }
    const auto u0 = rates_at(t), u1 = rates_at(t + 0.5 * dt), u2 = rates_at(t + dt);
    const Eigen::Vector3d k1 = deriv(e, alpha, beta, t);
    const double a_mid = alpha + 0.5 * dt * u1.omega_alpha_radps;
    const double b_mid = beta + 0.5 * dt * u1.omega_beta_radps;
    const Eigen::Vector3d k2 = deriv(e + 0.5 * dt * k1, a_mid, b_mid, t + 0.5 * dt);
    const Eigen::Vector3d k3 = deriv(e + 0.5 * dt * k2, a_mid, b_mid, t + 0.5 * dt);
    alpha += dt * (u0.omega_alpha_radps + 4 * u1.omega_alpha_radps + u2.omega_alpha_radps) / 6;
    beta += dt * (u0.omega_beta_radps + 4 * u1.omega_beta_radps + u2.omega_beta_radps) / 6;
    const Eigen::Vector3d k4 = deriv(e + dt * k3, alpha, beta, t + dt);
    e += dt * (k1 + 2 * k2 + 2 * k3 + k4) / 6;
  }
  return run;
}

TEST(ImageDriftEstimator, ConvergesToAConstantDriftNoiseFree) {
  const Eigen::Vector3d drift(15, -4, 5);
  const SyntheticRun run = ConstantDriftRun(drift, 0.0, 6.0, 1);
  ImageDriftEstimator est(DefaultOptions());
  for (std::size_t k = 0; k < run.t_s.size(); ++k) {
    const DriftEstimate& d = est.Update(run.t_s[k], run.inputs[k]);
    if (run.t_s[k] > 3.0) {
      EXPECT_LT((d.drift_pxps - drift).norm(), 1.0) << "t " << run.t_s[k];
    }
  }
}

TEST(ImageDriftEstimator, ConvergesToAConstantDriftWithNoiseAndReportsItsSpread) {
  const Eigen::Vector3d drift(-20, -3, -6);
  ImageDriftEstimator::Options o = DefaultOptions();
  o.measurement_std_px = 1.0;
  o.drift_process_std_pxps_per_sqrt_s = 10.0;  // a slowly varying drift: filter harder
  ImageDriftEstimator est(o);
  const SyntheticRun run = ConstantDriftRun(drift, 1.0, 8.0, 2);
  double sq = 0.0;
  int n = 0;
  for (std::size_t k = 0; k < run.t_s.size(); ++k) {
    const DriftEstimate& d = est.Update(run.t_s[k], run.inputs[k]);
    if (run.t_s[k] > 4.0) {
      sq += (d.drift_pxps - drift).squaredNorm() / 3.0;
      ++n;
    }
  }
  const double rms = std::sqrt(sq / n);
  EXPECT_LT(rms, 4.0);
  const double reported = std::sqrt(est.estimate().drift_covariance.trace() / 3.0);
  // Not overconfident; larger than the actual error because the filter allows for a drift that
  // changes (random walk) while this one is constant.
  EXPECT_GT(reported, 0.5 * rms);
  EXPECT_LT(reported, 10.0);
}

// Under a consistent filter (the noise it assumes, a constant drift) the short-window NIS ratio
// stays below its chi-square bound about as often as the bound's 1 % false-alarm rate says, and
// the feed-forward weight ramps to 1.
TEST(DriftConsistency, AConsistentFilterKeepsTheFeedForward) {
  ImageDriftEstimator::Options o = DefaultOptions();
  o.measurement_std_px = 1.0;
  o.feedforward_margin_horizon_s = 0.0;  // the synthetic errors are not an image
  o.feedforward_max_size_ratio = 0.0;
  ImageDriftEstimator est(o);
  const SyntheticRun run = ConstantDriftRun(Eigen::Vector3d(12, -3, 4), 1.0, 8.0, 11);
  int steps = 0, inconsistent = 0;
  for (std::size_t k = 0; k < run.t_s.size(); ++k) {
    const DriftEstimate& d = est.Update(run.t_s[k], run.inputs[k]);
    if (run.t_s[k] < 2.0) continue;
    ++steps;
    if (!d.consistent) ++inconsistent;
  }
  EXPECT_LT(inconsistent, 0.05 * steps) << inconsistent << " of " << steps;
  EXPECT_EQ(est.estimate().feedforward_weight, 1.0);
  EXPECT_EQ(est.estimate().process_noise_scale, 1.0);
}

// The bound is the (1 - p) quantile of chi-square(3 N) / (3 N), N the short window's effective
// sample count: checked against a Monte-Carlo EWMA of chi-square(3) samples.
TEST(DriftConsistency, BoundIsTheChiSquareQuantileOfTheWindow) {
  const ImageDriftEstimator est(DefaultOptions());
  const double dt = 0.025;
  const double bound = est.ConsistencyBound(dt);
  const double a = 1.0 - std::exp(-dt / est.options().consistency_time_constant_s);
  sim::Rng rng(5);
  double ewma = 3.0;
  int above = 0, n = 0;
  for (int k = 0; k < 400000; ++k) {
    const double x = rng.Normal(), y = rng.Normal(), z = rng.Normal();
    ewma += a * (x * x + y * y + z * z - ewma);
    if (k < 1000) continue;
    ++n;
    if (ewma / 3.0 > bound) ++above;
  }
  const double rate = static_cast<double>(above) / n;
  EXPECT_GT(bound, 1.2);
  EXPECT_LT(bound, 2.0);
  EXPECT_NEAR(rate, 0.01, 0.006) << "bound " << bound;
}

// A walker passing close by who stops: the drift jumps from 200 px/s to 0, faster than the
// drift's random walk allows (a 60 px/s stop is within it: the filter follows it in 0.4 s and
// stays consistent). The innovations say so within a few steps, the feed-forward is withheld,
// the process noise opens up, and once the filter has caught up the weight ramps back to 1.
TEST(DriftConsistency, AStoppingWalkerWithholdsTheFeedForwardUntilTheFilterCatchesUp) {
  ImageDriftEstimator::Options o = DefaultOptions();
  o.measurement_std_px = 1.0;
  o.feedforward_margin_horizon_s = 0.0;
  o.feedforward_max_size_ratio = 0.0;
  const double stop_s = 3.0;
  const SyntheticRun run = ConstantDriftRun(Eigen::Vector3d(200, 0, -20), 1.0, 6.0, 12, stop_s);
  ImageDriftEstimator est(o);
  double withheld_at = -1.0, back_at = -1.0, max_scale = 1.0;
  for (std::size_t k = 0; k < run.t_s.size(); ++k) {
    const double t = run.t_s[k];
    const DriftEstimate& d = est.Update(t, run.inputs[k]);
    if (t < stop_s) {
      if (t > 2.5) {
        ASSERT_EQ(d.feedforward_weight, 1.0) << t;
      }
      continue;
    }
    max_scale = std::max(max_scale, d.process_noise_scale);
    if (withheld_at < 0.0 && d.feedforward_weight == 0.0) withheld_at = t - stop_s;
    if (withheld_at >= 0.0 && back_at < 0.0 && d.feedforward_weight == 1.0) back_at = t - stop_s;
  }
  ASSERT_GE(withheld_at, 0.0) << "the stop was never noticed";
  EXPECT_LT(withheld_at, 0.3);
  EXPECT_GT(max_scale, 1.0);
  ASSERT_GE(back_at, 0.0) << "the feed-forward never came back";
  EXPECT_LT(back_at, 3.0);
  EXPECT_LT(est.estimate().drift_pxps.norm(), 10.0);
}

TEST(DriftFeedForwardMargin, CapsTheWeightSoThatAWrongDriftKeepsThePointsInTheImage) {
  models::ImageErrorModel m = DefaultModel();  // 640 x 480, centre (320, 240), H = 100 px
  // Centred, box at target: head top at 240 - 100 = 140 px from the top.
  const Eigen::Vector3d centred(0, 0, 0);
  EXPECT_EQ(FeedForwardMarginWeight(m, centred, Eigen::Vector3d(20, 0, 0), 1.0), 1.0);
  // A drift d_u = -400 px/s fed forward moves the centre right at 400 px/s: 320 px of room over
  // 1 s gives 0.8.
  EXPECT_NEAR(FeedForwardMarginWeight(m, centred, Eigen::Vector3d(-400, 0, 0), 1.0), 0.8, 1e-12);
  // Box shrinking (d_v2 = -280 px/s, a walker leaving): fed forward, the head top moves up at
  // 280 px/s with 140 px of room: 0.5 over 1 s, 1 over 0.5 s.
  EXPECT_NEAR(FeedForwardMarginWeight(m, centred, Eigen::Vector3d(0, 0, -280), 1.0), 0.5, 1e-12);
  EXPECT_NEAR(FeedForwardMarginWeight(m, centred, Eigen::Vector3d(0, 0, -280), 0.5), 1.0, 1e-12);
  // Head top already above the image and pushed further up: nothing.
  EXPECT_EQ(FeedForwardMarginWeight(m, Eigen::Vector3d(0, 0, 150), Eigen::Vector3d(0, 0, -10),
                                    1.0), 0.0);
  // Non-finite input: nothing.
  EXPECT_EQ(FeedForwardMarginWeight(m, centred, Eigen::Vector3d(NAN, 0, 0), 1.0), 0.0);
}

TEST(DriftFeedForwardMargin, NoFeedForwardWhileTheBoxIsFarFromItsTargetSize) {
  ImageDriftEstimator::Options o = DefaultOptions();
  o.feedforward_ramp_s = 0.0;
  // Half height (H + e_v2) against H = 100 px: 1.6 and 0.6 are outside the factor 1.5, 1.4 and
  // 0.7 inside.
  for (const auto& [e_v2, acquired] : {std::pair{60.0, false}, std::pair{40.0, true},
                                       std::pair{-30.0, true}, std::pair{-40.0, false}}) {
    ImageDriftEstimator est(o);
    DriftInputs in;
    in.valid = true;
    in.beta_rad = 0.2;
    in.e_px = Eigen::Vector3d(0, -20, e_v2);
    const DriftEstimate& d = est.Update(0.0, in);
    EXPECT_EQ(d.acquired, acquired) << e_v2;
    EXPECT_EQ(d.feedforward_weight, acquired ? 1.0 : 0.0) << e_v2;
  }
}

TEST(ImageDriftEstimator, InvalidBoxesPredictOnlyAndGrowTheCovarianceThenReset) {
  const SyntheticRun run = ConstantDriftRun(Eigen::Vector3d(10, 0, 0), 0.5, 4.0, 3);
  ImageDriftEstimator::Options o = DefaultOptions();
  o.reset_after_lost_s = 1.0;
  ImageDriftEstimator est(o);
  std::size_t k = 0;
  for (; run.t_s[k] < 2.0; ++k) est.Update(run.t_s[k], run.inputs[k]);
  const double var_before = est.estimate().drift_covariance.trace();
  double last_var = var_before;
  for (; run.t_s[k] < 2.9; ++k) {
    DriftInputs in = run.inputs[k];
    in.valid = false;
    in.e_px.setConstant(std::numeric_limits<double>::quiet_NaN());
    const DriftEstimate& d = est.Update(run.t_s[k], in);
    ASSERT_TRUE(d.initialized);
    EXPECT_FALSE(d.updated);
    EXPECT_TRUE(d.drift_pxps.allFinite());
    EXPECT_TRUE(d.error_px.allFinite());
    EXPECT_GT(d.drift_covariance.trace(), last_var);
    last_var = d.drift_covariance.trace();
  }
  // Still lost past reset_after_lost_s: the filter forgets and says so.
  for (; run.t_s[k] < 3.2; ++k) {
    DriftInputs in = run.inputs[k];
    in.valid = false;
    est.Update(run.t_s[k], in);
  }
  EXPECT_FALSE(est.estimate().initialized);
  EXPECT_EQ(est.estimate().drift_pxps, Eigen::Vector3d::Zero());
  est.Update(run.t_s[k], run.inputs[k]);
  EXPECT_TRUE(est.estimate().initialized);
  EXPECT_TRUE(est.estimate().error_px.isApprox(run.inputs[k].e_px));
}

TEST(ImageDriftEstimator, NaNObservationsNeverPropagate) {
  ImageDriftEstimator est(DefaultOptions());
  Observation obs;
  obs.valid = true;  // a tracker that vouches for garbage
  obs.u_px = std::numeric_limits<double>::quiet_NaN();
  obs.v_px = 200;
  obs.v2_px = 100;
  for (int k = 0; k < 10; ++k) {
    obs.t_s = 0.025 * k;
    const DriftEstimate& d = est.Update(obs);
    EXPECT_FALSE(d.initialized);
    EXPECT_TRUE(d.drift_pxps.allFinite());
  }
  // Valid box, then non-finite rates.
  obs.u_px = 330;
  obs.v_px = 200;
  obs.v2_px = 110;
  obs.beta_rad = 0.3;
  obs.t_s = 0.3;
  est.Update(obs);
  obs.base_speed_mps = std::numeric_limits<double>::infinity();
  obs.t_s = 0.325;
  const DriftEstimate& d = est.Update(obs);
  EXPECT_TRUE(d.drift_pxps.allFinite());
  EXPECT_TRUE(d.drift_covariance.allFinite());
  EXPECT_TRUE(est.covariance().allFinite());
}

TEST(ImageDriftEstimator, GatesAWildBoxAndReinitialisesWhenTheJumpPersists) {
  const SyntheticRun run = ConstantDriftRun(Eigen::Vector3d(5, -2, 0), 0.5, 4.0, 4);
  ImageDriftEstimator::Options o = DefaultOptions();
  o.max_consecutive_rejections = 3;
  ImageDriftEstimator est(o);
  std::size_t k = 0;
  for (; run.t_s[k] < 2.0; ++k) est.Update(run.t_s[k], run.inputs[k]);
  const Eigen::Vector3d before = est.estimate().drift_pxps;
  DriftInputs wild = run.inputs[k];
  wild.e_px += Eigen::Vector3d(150, -120, 80);
  const DriftEstimate& d = est.Update(run.t_s[k], wild);
  EXPECT_FALSE(d.updated);
  EXPECT_LT((d.drift_pxps - before).norm(), 1.0);
  // Three jumped boxes in a row: the target did move (an ID switch); start over on it.
  for (int i = 1; i < 3; ++i) {
    DriftInputs again = run.inputs[k + i];
    again.e_px += Eigen::Vector3d(150, -120, 80);
    est.Update(run.t_s[k + i], again);
  }
  EXPECT_TRUE(est.estimate().updated);
  EXPECT_EQ(est.estimate().drift_pxps, Eigen::Vector3d::Zero());
}

TEST(ImageDriftEstimator, RepeatedTimeCorrectsAndBackwardsTimeReinitialises) {
  const SyntheticRun run = ConstantDriftRun(Eigen::Vector3d(5, -2, 0), 0.5, 3.0, 5);
  ImageDriftEstimator est(DefaultOptions());
  std::size_t k = 0;
  for (; run.t_s[k] < 2.0; ++k) est.Update(run.t_s[k], run.inputs[k]);
  const double var = est.estimate().drift_covariance.trace();
  est.Update(run.t_s[k - 1], run.inputs[k - 1]);  // the same step again
  EXPECT_TRUE(est.estimate().initialized);
  EXPECT_LE(est.estimate().drift_covariance.trace(), var);
  est.Update(run.t_s[k - 5], run.inputs[k - 5]);  // time went backwards
  EXPECT_TRUE(est.estimate().initialized);
  EXPECT_EQ(est.estimate().drift_pxps, Eigen::Vector3d::Zero());
}

// A standing person and a camera panning back and forth, boxes 50 ms old (the tracker's
// latency). Predicted with the rig's rates of now, the camera's own last 50 ms lands in the drift;
// dated back to the capture time it does not. The image errors come from eq11 itself.
double DriftRmsUnderLatency(bool date_boxes_by_age) {
  ImageDriftEstimator::Options o = DefaultOptions();
  o.date_boxes_by_age = date_boxes_by_age;
  ImageDriftEstimator filter(o);
  const double latency_s = 0.05, fine_dt_s = 0.001, control_dt_s = 0.025;
  const int per_step = static_cast<int>(std::lround(control_dt_s / fine_dt_s));
  const int lag = static_cast<int>(std::lround(latency_s / fine_dt_s));
  std::vector<Eigen::Vector3d> e_history;
  Eigen::Vector3d e(0.0, -20.0, 0.0);
  double alpha = 0.0;
  const double beta = 0.3;
  double sum2 = 0.0;
  int n = 0;
  for (int k = 0; k <= 8000; ++k) {
    const double t = k * fine_dt_s;
    const double omega_alpha = 1.0 * std::sin(2.0 * M_PI * 1.5 * t);
    const auto u = Rates(0.0, 0.0, omega_alpha, 0.0);
    e_history.push_back(e);
    if (k % per_step == 0 && k >= lag) {
      const Eigen::Vector3d seen = e_history[k - lag];
      Observation obs;
      obs.t_s = t;
      obs.valid = true;
      obs.u_px = o.model.camera.cx_px + seen(0);
      obs.v_px = o.model.camera.cy_px + seen(1);
      obs.v2_px = obs.v_px - (seen(2) + o.model.H_px);
      obs.alpha_rad = alpha;
      obs.beta_rad = beta;
      obs.alpha_rate_radps = omega_alpha;
      obs.age_s = latency_s;
      const DriftEstimate& d = filter.Update(obs);
      if (t > 2.0) {
        sum2 += d.drift_pxps.squaredNorm();
        ++n;
      }
    }
    Eigen::Vector3d rate;
    EXPECT_TRUE(ExplainedErrorRate(o.model, e, alpha, beta, u, &rate, nullptr));
    e += fine_dt_s * rate;
    alpha += fine_dt_s * omega_alpha;
  }
  return std::sqrt(sum2 / n);
}

TEST(ImageDriftEstimator, BoxesDatedBackByTheirAgeKeepTheCamerasOwnMotionOutOfTheDrift) {
  const double dated = DriftRmsUnderLatency(true);
  const double undated = DriftRmsUnderLatency(false);
  std::printf("drift rms of a standing person, 50 ms boxes: %.1f px/s dated, %.1f px/s not\n",
              dated, undated);
  EXPECT_LT(dated, 0.2 * undated);
  EXPECT_LT(dated, 10.0);
}

TEST(ImageDriftEstimator, InvalidOptionsThrow) {
  ImageDriftEstimator::Options o = DefaultOptions();
  std::string why;
  EXPECT_TRUE(o.IsValid(&why)) << why;
  o.measurement_std_px = 0.0;
  EXPECT_FALSE(o.IsValid(&why));
  EXPECT_NE(why.find("measurement_std_px"), std::string::npos);
  EXPECT_THROW(ImageDriftEstimator{o}, std::invalid_argument);
  o = DefaultOptions();
  o.reset_after_lost_s = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(ImageDriftEstimator{o}, std::invalid_argument);
  ImageDriftEstimator est(DefaultOptions());
  models::HeightConstraint bad;
  bad.lambda1_per_m = -1.0;
  EXPECT_THROW(est.SetHeightConstraint(bad), std::invalid_argument);
  models::HeightConstraint good;
  good.lambda1_per_m = 4.0;
  est.SetHeightConstraint(good);
  EXPECT_DOUBLE_EQ(est.options().model.height.lambda1_per_m, 4.0);
}

TEST(ServoDriftFeedForward, CorrectionCancelsTheDriftThroughTheModel) {
  const models::ImageErrorModel model = DefaultModel();
  const models::ImageErrorState<double> s{20.0, -40.0, 5.0, 0.2, 0.3};
  const Eigen::Vector3d drift(12, -7, 3);
  const auto delta = ServoDriftFeedForward(model, s, drift);
  ASSERT_TRUE(delta.has_value());
  // M [dV, d omega_alpha, d omega_beta] = -d: the correction's own image motion cancels d.
  const Eigen::Matrix3d m = model.InteractionMatrix(model.Coefficients(s));
  EXPECT_TRUE((m * *delta).isApprox(-drift, 1e-9));
  EXPECT_FALSE(ServoDriftFeedForward(model, s, Eigen::Vector3d(NAN, 0, 0)).has_value());
}

// The person's own image motion on a simulated walker: the finite difference of the true
// features minus the part the measured rig motion explains (eq11 on the true state).
class WalkerDrift : public ::testing::TestWithParam<const char*> {};

TEST_P(WalkerDrift, TracksTheTrueImageDrift) {
  const testing::SimRun run = testing::RecordRun(
      GetParam(), {"duration_s=12", "controller.assumed_person_height_m=1.8", "sensor.model=noisy",
               "sensor.noise_px=1.0"},
      11);
  const models::ImageErrorModel model = sim::ControllerModelFor(run.scenario);
  ImageDriftEstimator::Options o = DefaultOptions();
  o.model = model;
  o.measurement_std_px = 1.0;
  ImageDriftEstimator est(o);
  const double T = run.period_s;
  auto true_error = [&](const sim::WorldState& w) {
    return Eigen::Vector3d(w.target.image.u_px - model.camera.cx_px,
                           w.target.image.v_px - model.camera.cy_px,
                           w.target.image.v_px - w.target.image.v2_px - model.H_px);
  };
  double err_sq = 0.0, truth_sq = 0.0;
  int n = 0;
  for (std::size_t k = 0; k + 1 < run.steps.size(); ++k) {
    const DriftEstimate& d = est.Update(run.steps[k].observation);
    if (k == 0 || run.steps[k].observation.t_s < 3.0) continue;
    const sim::WorldState& w = run.steps[k].truth;
    const Eigen::Vector3d e_dot =
        (true_error(run.steps[k + 1].truth) - true_error(run.steps[k - 1].truth)) / (2 * T);
    const Observation& obs = run.steps[k].observation;
    Eigen::Vector3d explained;
    ASSERT_TRUE(ExplainedErrorRate(model, true_error(w), w.rig.alpha_rad, w.rig.beta_rad,
                                   DriftInputsFrom(obs, model).rates, &explained, nullptr));
    const Eigen::Vector3d truth = e_dot - explained;
    ASSERT_TRUE(d.drift_pxps.allFinite());
    err_sq += (d.drift_pxps - truth).squaredNorm();
    truth_sq += truth.squaredNorm();
    ++n;
  }
  ASSERT_GT(n, 200);
  const double rms_err = std::sqrt(err_sq / (3 * n));
  const double rms_truth = std::sqrt(truth_sq / (3 * n));
  std::printf("%s: walker drift rms %.2f px/s, estimate's rms error %.2f px/s\n", GetParam(),
              rms_truth, rms_err);
  EXPECT_GT(rms_truth, 5.0) << "the walker should move in the image";
  EXPECT_LT(rms_err, 0.5 * rms_truth);
}

INSTANTIATE_TEST_SUITE_P(Scenarios, WalkerDrift,
                         ::testing::Values("line", "paper-circle", "stop-and-go", "random-walk"));

}  // namespace
}  // namespace pantilt::control::estimation

namespace pantilt::control::estimation {
namespace {

// The servo law with the drift feed-forward added before the limit layer: a stand-in for the
// lead's wiring, to check that the feed-forward loop is stable and helps.
class DriftCompensatedServo final : public Controller {
 public:
  explicit DriftCompensatedServo(const sim::Scenario& s)
      : inner_(ServoOptionsFor(s)), model_(sim::ControllerModelFor(s)),
        estimator_(DriftOptionsFor(model_)) {}

  Command Compute(const Observation& obs) override {
    Command cmd = inner_.Compute(obs);
    const DriftEstimate& d = estimator_.Update(obs);
    if (!obs.valid || !d.initialized || inner_.diagnostics().fallback) return cmd;
    const models::ImageErrorState<double> state{obs.u_px - model_.camera.cx_px,
                                                obs.v_px - model_.camera.cy_px,
                                                obs.v_px - obs.v2_px - model_.H_px,
                                                obs.alpha_rad, obs.beta_rad};
    if (const auto delta = ServoDriftFeedForward(model_, state, d.drift_pxps)) {
      cmd.V_r_mps += (*delta)(0);
      cmd.omega_alpha_radps += (*delta)(1);
      cmd.omega_beta_radps += (*delta)(2);
    }
    return cmd;
  }
  void Reset() override {
    inner_.Reset();
    estimator_.Reset();
  }
  std::string name() const override { return "servo+drift"; }
  ParameterList Parameters() const override { return inner_.Parameters(); }
  Diagnostics diagnostics() const override { return inner_.diagnostics(); }

 private:
  static ServoLaw::Options ServoOptionsFor(const sim::Scenario& s) {
    ServoLaw::Options o;
    o.model = sim::ControllerModelFor(s);
    o.gains = s.controller.servo.gains;
    o.pan_deadband_rad = s.controller.servo.pan_deadband_rad;
    o.pan_to_yaw_gain_per_s = s.controller.servo.pan_to_yaw_gain_per_s;
    return o;
  }
  static ImageDriftEstimator::Options DriftOptionsFor(const models::ImageErrorModel& m) {
    ImageDriftEstimator::Options o;
    o.model = m;
    return o;
  }
  ServoLaw inner_;
  models::ImageErrorModel model_;
  ImageDriftEstimator estimator_;
};

// (scenario, limit-layer saturation). With uniform saturation the feed-forward makes paper-circle
// and stop-and-go worse (a saturated base speed scales the pan rate down with it); per axis it
// helps there too. See README.md.
class DriftFeedForward
    : public ::testing::TestWithParam<std::tuple<const char*, const char*>> {};

TEST_P(DriftFeedForward, ReducesTheServoLawsTrackingErrorOnAWalker) {
  const auto [name, saturation] = GetParam();
  const sim::Scenario s = sim::LoadScenario(
      name, {"duration_s=15", std::string("controller.saturation=") + saturation});
  auto plain = sim::MakeController("servo", s);
  // The same limit layer as the factory's, lost-person predictor included.
  const PersonPredictorOptions predictor = robot::PersonPredictorOptionsFor(s);
  SafeController compensated(std::make_unique<DriftCompensatedServo>(s), sim::CommandLimitsFor(s),
                             s.camera, &predictor);
  const sim::RunResult a = sim::RunClosedLoop(s, *plain, sim::RunOptions{});
  const sim::RunResult b = sim::RunClosedLoop(s, compensated, sim::RunOptions{});
  const auto rms = [](const sim::Metrics& m) {
    return std::sqrt((m.rms_e_u_px * m.rms_e_u_px + m.rms_e_v_px * m.rms_e_v_px +
                      m.rms_e_h_px * m.rms_e_h_px) / 3.0);
  };
  std::printf("%s (%s): servo rms e_u %.2f e_v %.2f e_h %.2f px | drift ff %.2f %.2f %.2f px\n",
              name, saturation, a.metrics.rms_e_u_px, a.metrics.rms_e_v_px, a.metrics.rms_e_h_px,
              b.metrics.rms_e_u_px, b.metrics.rms_e_v_px, b.metrics.rms_e_h_px);
  std::printf("  visible %.3f / %.3f, lost steps %d / %d\n", a.metrics.visible_fraction,
              b.metrics.visible_fraction, a.metrics.lost_steps, b.metrics.lost_steps);
  EXPECT_LT(rms(b.metrics), rms(a.metrics));
  EXPECT_GE(b.metrics.visible_fraction, a.metrics.visible_fraction - 0.01);
  EXPECT_EQ(b.metrics.limit_violations, 0);
}

INSTANTIATE_TEST_SUITE_P(
    Scenarios, DriftFeedForward,
    ::testing::Values(std::make_tuple("line", "uniform"), std::make_tuple("random-walk", "uniform"),
                      std::make_tuple("outdoor", "uniform"),
                      std::make_tuple("paper-circle", "per_axis"),
                      std::make_tuple("stop-and-go", "per_axis")));

}  // namespace
}  // namespace pantilt::control::estimation
