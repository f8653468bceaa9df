#include "pantilt/control/servo_law.h"

#include <cmath>
#include <limits>
#include <random>

#include <gtest/gtest.h>

namespace pantilt::control {
namespace {

ServoLaw::Options DefaultOptions() {
  ServoLaw::Options o;
  o.model.camera = models::PinholeCamera{};
  o.model.H_px = 100.0;
  o.model.height = models::HeightConstraint::FromBody(models::PersonBody{1.8}, 0.7);
  o.gains = {1.0, 2.0, 3.0};
  return o;
}

models::ImageErrorState<double> RandomState(std::mt19937_64& rng) {
  auto u = [&rng](double lo, double hi) {
    return std::uniform_real_distribution<double>(lo, hi)(rng);
  };
  // Keep both tracked points above the horizon (the model's domain).
  models::ImageErrorState<double> s;
  s.e_u_px = u(-250, 250);
  s.e_v_px = u(-150, 50);
  s.e_v2_px = u(-60, 120);
  s.alpha_rad = u(-2.5, 2.5);
  s.beta_rad = u(0.1, 0.8);
  return s;
}

TEST(ServoLaw, SolutionMakesEq11EqualMinusKTimesTheError) {
  const auto opt = DefaultOptions();
  std::mt19937_64 rng(1);
  for (int trial = 0; trial < 500; ++trial) {
    const auto s = RandomState(rng);
    const double omega_r = BaseYawRateRule(s.alpha_rad, M_PI / 6, 0.1);
    const auto u = SolveServoLaw(opt.model, s, opt.gains, omega_r, 1e-9);
    ASSERT_TRUE(u.has_value());
    EXPECT_EQ(u->omega_r_radps, omega_r);
    const Eigen::Vector3d rates = opt.model.ErrorRates(s, *u);
    EXPECT_NEAR(rates(0), -opt.gains.K1 * s.e_u_px, 1e-8 * (1 + std::abs(s.e_u_px)));
    EXPECT_NEAR(rates(1), -opt.gains.K2 * s.e_v_px, 1e-8 * (1 + std::abs(s.e_v_px)));
    EXPECT_NEAR(rates(2), -opt.gains.K3 * s.e_v2_px, 1e-8 * (1 + std::abs(s.e_v2_px)));
  }
}

// The printed c1 (with omega_r = 0) is Cramer's rule on eq11: the transcription agrees with our
// solution once the coefficients are the corrected ones.
TEST(ServoLaw, PrintedC1AgreesWithTheSolvedSystem) {
  const auto opt = DefaultOptions();
  std::mt19937_64 rng(2);
  for (int trial = 0; trial < 200; ++trial) {
    const auto s = RandomState(rng);
    const auto k = opt.model.Coefficients(s);
    const double l1 = opt.model.height.lambda1_per_m, l2 = opt.model.height.lambda2_per_m;
    const double K1 = opt.gains.K1, K2 = opt.gains.K2, K3 = opt.gains.K3;
    const double eu = s.e_u_px, ev = s.e_v_px, ev2 = s.e_v2_px;
    const double num = (k.B * k.C - k.A * k.D) * (K2 * ev - K3 * ev2) +
                       (k.A * k.F - k.B * k.E) * K2 * ev - (k.C * k.F - k.D * k.E) * K1 * eu;
    const double den = (k.B * k.C - k.A * k.D) * k.Omega3 * l2 +
                       (k.A * k.F - k.B * k.E) * k.Omega2 * l1 -
                       (k.C * k.F - k.D * k.E) * k.Omega1 * l1;
    const auto u = SolveServoLaw(opt.model, s, opt.gains, 0.0, 1e-9);
    ASSERT_TRUE(u.has_value());
    EXPECT_NEAR(u->V_r_mps, -num / den, 1e-9 * (1 + std::abs(u->V_r_mps)));
  }
}

// The drift feed-forward through the base: added to the plain command, the forward model's error
// rates fall by exactly the drift, and the pan rate is the plain law's.
TEST(ServoLaw, DriftThroughTheBaseCancelsTheDriftWithoutThePan) {
  auto opt = DefaultOptions();
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> drift(-80.0, 80.0);
  for (bool lever : {false, true}) {
    // A pan axis off the robot origin: the base yaw then also translates the camera.
    if (lever) opt.model.mount.pan_axis_forward_m = 0.12;
    for (int trial = 0; trial < 200; ++trial) {
      const auto s = RandomState(rng);
      const Eigen::Vector3d d(drift(rng), drift(rng), drift(rng));
      const double omega_r = BaseYawRateRule(s.alpha_rad, M_PI / 6, 0.1);
      const auto plain = SolveServoLaw(opt.model, s, opt.gains, omega_r, 1e-9);
      const auto ff = DriftFeedForwardThroughBase(opt.model, s, d, 1e-9);
      ASSERT_TRUE(plain && ff);
      EXPECT_EQ(ff->omega_alpha_radps, 0.0);
      models::RigVelocity<double> total = *plain;
      total.V_r_mps += ff->V_r_mps;
      total.omega_r_radps += ff->omega_r_radps;
      total.omega_beta_radps += ff->omega_beta_radps;
      const Eigen::Vector3d change =
          opt.model.ErrorRates(s, total) - opt.model.ErrorRates(s, *plain);
      EXPECT_LT((change + d).norm(), 1e-7 * (1.0 + d.norm())) << "lever " << lever;
    }
  }
}

// The law itself. The pan at +0.6 rad (left of centre). A person drifting left in the image
// (d_u < 0) would carry the pan further left, towards its stop: the base takes that feed-forward
// (turning left, omega_r > 0) and the pan rate is the plain law's. Drifting right, the pan takes
// it back towards the centre itself. With the option off the pan takes both.
TEST(ServoLaw, DriftThatWouldCarryThePanOutwardsGoesToTheBase) {
  for (bool through_base : {true, false}) {
    for (double d_u : {-60.0, 60.0}) {
      auto opt = DefaultOptions();
      opt.drift_through_base_yaw = through_base;
      ServoLaw plain_law(opt), ff_law(opt);
      ASSERT_TRUE(ff_law.SetImageDrift({d_u, 0.0, 0.0}));
      Observation obs;
      obs.valid = true;
      obs.u_px = opt.model.camera.cx_px + 30.0;
      obs.v_px = opt.model.camera.cy_px - 20.0;
      obs.v2_px = obs.v_px - opt.model.H_px - 10.0;
      obs.alpha_rad = 0.6;
      obs.beta_rad = 0.3;
      const Command a = plain_law.Compute(obs), b = ff_law.Compute(obs);
      SCOPED_TRACE(testing::Message() << "through_base " << through_base << " d_u " << d_u);
      if (through_base && d_u < 0.0) {
        EXPECT_EQ(b.omega_alpha_radps, a.omega_alpha_radps);
        EXPECT_GT(b.omega_r_radps, a.omega_r_radps + 0.05);
      } else {
        EXPECT_EQ(b.omega_r_radps, a.omega_r_radps);
        if (d_u < 0.0) {
          EXPECT_GT(b.omega_alpha_radps, a.omega_alpha_radps + 0.05);
        } else {
          EXPECT_LT(b.omega_alpha_radps, a.omega_alpha_radps - 0.05);
        }
      }
    }
  }
}

TEST(ServoLaw, BaseYawRuleC4HasADeadbandAroundTheCentre) {
  EXPECT_EQ(BaseYawRateRule(0.5, M_PI / 6, 0.1), 0.0);
  EXPECT_EQ(BaseYawRateRule(-0.5, M_PI / 6, 0.1), 0.0);
  EXPECT_DOUBLE_EQ(BaseYawRateRule(1.0, M_PI / 6, 0.1), 0.1);
  EXPECT_DOUBLE_EQ(BaseYawRateRule(-1.0, M_PI / 6, 0.1), -0.1);
}

TEST(ServoLaw, InvalidObservationGivesZeroCommandAndFlagsFallback) {
  ServoLaw law(DefaultOptions());
  Observation obs;
  obs.valid = false;
  obs.u_px = std::numeric_limits<double>::quiet_NaN();
  const Command c = law.Compute(obs);
  EXPECT_EQ(c.V_r_mps, 0.0);
  EXPECT_EQ(c.omega_alpha_radps, 0.0);
  EXPECT_TRUE(law.diagnostics().fallback);
}

TEST(ServoLaw, CentredPersonAtTargetSizeNeedsNoMotion) {
  const auto opt = DefaultOptions();
  ServoLaw law(opt);
  Observation obs;
  obs.valid = true;
  obs.u_px = opt.model.camera.cx_px;
  obs.v_px = opt.model.camera.cy_px;
  obs.v2_px = obs.v_px - opt.model.H_px;
  obs.beta_rad = 0.3;
  const Command c = law.Compute(obs);
  EXPECT_NEAR(c.V_r_mps, 0.0, 1e-12);
  EXPECT_NEAR(c.omega_alpha_radps, 0.0, 1e-12);
  EXPECT_NEAR(c.omega_beta_radps, 0.0, 1e-12);
  EXPECT_FALSE(law.diagnostics().fallback);
}

TEST(ServoLaw, RejectsNonPositiveGains) {
  auto opt = DefaultOptions();
  opt.gains.K2 = 0.0;
  EXPECT_THROW(ServoLaw{opt}, std::invalid_argument);
  opt = DefaultOptions();
  opt.model.H_px = -5;
  EXPECT_THROW(ServoLaw{opt}, std::invalid_argument);
}

}  // namespace
}  // namespace pantilt::control
