// The prediction of the box to now is checked against the forward model: a static person
// projected at the rig pose of the capture and at the rig pose now.
#include "pantilt/control/latency_compensation.h"

#include <cmath>
#include <memory>

#include <gtest/gtest.h>

#include "pantilt/models/person_projection.h"

namespace pantilt::control {
namespace {

constexpr double kMount_m = 0.7;
const models::PersonBody kBody{1.8};
constexpr double kPersonX_m = 3.0, kPersonY_m = 0.4;

// The rig driving a constant arc with constant joint rates, exactly.
struct Motion {
  double V_mps = 0.6, omega_r_radps = 0.5, omega_alpha_radps = -0.7, omega_beta_radps = 0.3;
  models::RigPose<double> At(double t_s) const {
    models::RigPose<double> p;
    p.theta_rad = omega_r_radps * t_s;
    p.x_m = V_mps / omega_r_radps * std::sin(p.theta_rad);
    p.y_m = V_mps / omega_r_radps * (1.0 - std::cos(p.theta_rad));
    p.alpha_rad = 0.1 + omega_alpha_radps * t_s;
    p.beta_rad = 0.05 + omega_beta_radps * t_s;
    return p;
  }
};

models::ImageErrorModel Model() {
  models::ImageErrorModel m;
  m.H_px = 100.0;
  m.height = models::HeightConstraint::FromBody(kBody, kMount_m);
  return m;
}

models::PersonImage<double> Seen(const models::RigPose<double>& pose) {
  models::PersonImage<double> image;
  EXPECT_TRUE(models::ProjectPerson(models::PinholeCamera{}, kMount_m, pose, kPersonX_m,
                                    kPersonY_m, kBody, &image));
  return image;
}

Observation ObservationAt(const Motion& motion, double t_s) {
  const auto p = motion.At(t_s);
  Observation o;
  o.t_s = t_s;
  o.alpha_rad = p.alpha_rad;
  o.beta_rad = p.beta_rad;
  o.odom_x_m = p.x_m;
  o.odom_y_m = p.y_m;
  o.odom_theta_rad = p.theta_rad;
  return o;
}

MotionHistory HistoryUntil(const Motion& motion, double now_s, double period_s) {
  MotionHistory h;
  for (double t = 0.0; t <= now_s + 1e-9; t += period_s) h.Add(MotionSample::Of(ObservationAt(motion, t)));
  return h;
}

TEST(VelocityBetween, RecoversTheArcAndJointRates) {
  const Motion m;
  const auto v = VelocityBetween(MotionSample::Of(ObservationAt(m, 0.1)),
                                 MotionSample::Of(ObservationAt(m, 0.125)));
  // The chord of an arc is shorter than the arc by a factor sinc(d_theta / 2).
  const double half = 0.5 * m.omega_r_radps * 0.025;
  EXPECT_NEAR(v.V_r_mps, m.V_mps * std::sin(half) / half, 1e-12);
  EXPECT_NEAR(v.omega_r_radps, m.omega_r_radps, 1e-12);
  EXPECT_NEAR(v.omega_alpha_radps, m.omega_alpha_radps, 1e-12);
  EXPECT_NEAR(v.omega_beta_radps, m.omega_beta_radps, 1e-12);
}

TEST(PredictFeatures, MatchesTheForwardModelAfterTheRobotMoved) {
  const Motion m;
  const double capture_s = 0.05, now_s = 0.15;  // 100 ms old, four 40 Hz samples since
  const MotionHistory h = HistoryUntil(m, now_s, 0.025);
  const auto then = Seen(m.At(capture_s));
  const auto now = Seen(m.At(now_s));
  const PredictedFeatures p =
      PredictFeatures(Model(), h, then.u_px, then.v_px, then.v2_px, capture_s, now_s);
  ASSERT_TRUE(p.ok);
  EXPECT_DOUBLE_EQ(p.from_t_s, capture_s);
  // Without compensation the box is this far off: the test would not notice a no-op.
  ASSERT_GT(std::abs(then.u_px - now.u_px), 3.0);
  ASSERT_GT(std::abs(then.v_px - now.v_px) + std::abs(then.v2_px - now.v2_px), 3.0);
  EXPECT_NEAR(p.u_px, now.u_px, 0.05);
  EXPECT_NEAR(p.v_px, now.v_px, 0.05);
  EXPECT_NEAR(p.v2_px, now.v2_px, 0.05);
}

TEST(PredictFeatures, CaptureBetweenSamplesInterpolatesTheJoints) {
  const Motion m;
  const double capture_s = 0.0613, now_s = 0.2;
  const MotionHistory h = HistoryUntil(m, now_s, 0.025);
  const auto then = Seen(m.At(capture_s));
  const auto now = Seen(m.At(now_s));
  const PredictedFeatures p =
      PredictFeatures(Model(), h, then.u_px, then.v_px, then.v2_px, capture_s, now_s);
  ASSERT_TRUE(p.ok);
  EXPECT_NEAR(p.u_px, now.u_px, 0.1);
  EXPECT_NEAR(p.v_px, now.v_px, 0.1);
  EXPECT_NEAR(p.v2_px, now.v2_px, 0.1);
}

TEST(PredictFeatures, NothingToPredictLeavesTheBox) {
  const Motion m;
  const MotionHistory h = HistoryUntil(m, 0.1, 0.025);
  const PredictedFeatures same = PredictFeatures(Model(), h, 300.0, 200.0, 120.0, 0.1, 0.1);
  EXPECT_TRUE(same.ok);
  EXPECT_EQ(same.u_px, 300.0);
  EXPECT_EQ(same.v2_px, 120.0);
  const PredictedFeatures none = PredictFeatures(Model(), MotionHistory{}, 300.0, 200.0, 120.0, 0.0, 0.1);
  EXPECT_EQ(none.u_px, 300.0);
}

TEST(PredictFeatures, CaptureOlderThanTheHistoryStartsAtItsOldestSample) {
  const Motion m;
  MotionHistory h(0.05);
  for (double t = 0.0; t <= 0.2 + 1e-9; t += 0.025) h.Add(MotionSample::Of(ObservationAt(m, t)));
  const PredictedFeatures p = PredictFeatures(Model(), h, 300.0, 200.0, 120.0, 0.0, 0.2);
  EXPECT_NEAR(p.from_t_s, h.samples().front().t_s, 1e-12);
  EXPECT_GT(p.from_t_s, 0.1);
}

// The inner controller only records what it was given.
class Recorder final : public Controller {
 public:
  explicit Recorder(Observation* seen) : seen_(seen) {}
  Command Compute(const Observation& o) override {
    *seen_ = o;
    return {};
  }
  void Reset() override {}
  std::string name() const override { return "recorder"; }
  ParameterList Parameters() const override { return {}; }
  Diagnostics diagnostics() const override { return {}; }

 private:
  Observation* seen_;
};

TEST(LatencyCompensatingController, HandsOnTheBoxPredictedToNow) {
  const Motion m;
  Observation seen;
  LatencyCompensatingController c(std::make_unique<Recorder>(&seen), {Model(), 1.0});
  const double capture_s = 0.05;
  const auto then = Seen(m.At(capture_s));
  for (int k = 0; k <= 6; ++k) {
    Observation o = ObservationAt(m, 0.025 * k);
    o.valid = true;
    o.u_px = then.u_px;
    o.v_px = then.v_px;
    o.v2_px = then.v2_px;
    o.age_s = std::max(0.0, o.t_s - capture_s);
    c.Compute(o);
  }
  const auto now = Seen(m.At(0.15));
  EXPECT_NEAR(seen.u_px, now.u_px, 0.05);
  EXPECT_NEAR(seen.v_px, now.v_px, 0.05);
  EXPECT_NEAR(seen.v2_px, now.v2_px, 0.05);
  EXPECT_EQ(seen.age_s, 0.0);

  Observation lost = ObservationAt(m, 0.175);
  lost.age_s = 0.1;
  lost.u_px = 1.0;
  c.Compute(lost);  // invalid: passes as it is
  EXPECT_EQ(seen.u_px, 1.0);
  EXPECT_FALSE(seen.valid);
}

}  // namespace
}  // namespace pantilt::control
