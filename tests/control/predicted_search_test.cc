// The person predictor (estimation/person_predictor.h) against the forward projection, and the
// limit layer's predicted search and re-acquisition gate (command_limiter.h).
#include <cmath>
#include <map>
#include <vector>
#include <memory>

#include <Eigen/Dense>

#include <gtest/gtest.h>

#include "pantilt/control/command_limiter.h"
#include "pantilt/control/estimation/person_predictor.h"
#include "pantilt/models/person_projection.h"

namespace pantilt::control {
namespace {

using estimation::PersonPredictor;
using estimation::PersonPredictorOptions;

constexpr double kDt = 0.025;

PersonPredictorOptions Options() {
  PersonPredictorOptions o;
  o.mount_height_m = 0.7;
  o.body.height_m = 1.8;
  o.camera.fx_px = o.camera.fy_px = 400.0;  // 640 x 480: +-0.67 rad across
  o.velocity_tau_s = 1e6;  // constant velocity (its decay has its own test)
  return o;
}

// The observation of a person standing at (x, y) seen from the given pose; invalid when the
// person is outside the image.
Observation Seen(double t_s, double x_m, double y_m, const models::RigPose<double>& rig,
                 const PersonPredictorOptions& o = Options()) {
  Observation obs;
  obs.t_s = t_s;
  obs.alpha_rad = rig.alpha_rad;
  obs.beta_rad = rig.beta_rad;
  obs.odom_x_m = rig.x_m;
  obs.odom_y_m = rig.y_m;
  obs.odom_theta_rad = rig.theta_rad;
  obs.score = 1.0;
  models::PersonImage<double> img;
  if (models::ProjectPerson(o.camera, models::CameraMount{o.mount_height_m, o.mount_offsets}, rig,
                            x_m, y_m, o.body, &img) &&
      o.camera.Contains(img.u_px, img.v_px) && o.camera.Contains(img.head_u_px, img.v2_px)) {
    obs.valid = true;
    obs.u_px = img.u_px;
    obs.v_px = img.v_px;
    obs.v2_px = img.v2_px;
  } else {
    obs.u_px = obs.v_px = obs.v2_px = std::nan("");
  }
  return obs;
}

TEST(PersonPredictor, MeasureInvertsTheProjection) {
  PersonPredictor p(Options());
  for (double bearing : {-0.3, 0.0, 0.4}) {
    for (double d : {2.5, 3.5, 5.0}) {
      // Tilt 0: the head top lies straight above the centre in the image (same column).
      const models::RigPose<double> rig{0.5, -0.2, 0.3, bearing, 0.0};
      const double x = 0.5 + d * std::cos(0.3 + bearing), y = -0.2 + d * std::sin(0.3 + bearing);
      Eigen::Vector2d z;
      Eigen::Matrix2d cov;
      ASSERT_TRUE(p.Measure(Seen(0.0, x, y, rig), &z, &cov));
      EXPECT_NEAR(z.x(), x, 1e-9 * d);
      EXPECT_NEAR(z.y(), y, 1e-9 * d);
      EXPECT_GT(cov.determinant(), 0.0);
    }
  }
}

// Tilted up and off-centre, the camera draws the person's vertical slanted: the head top is not
// in the box's (the centre's) column. The distance comes from the head's row alone, so the
// position is still exact, for close walkers seen at the tilt limit and through a mount whose
// lens sits off the pan axis too. (Taking the ray through the centre's column at the head's row
// put a 1.95 m walker 0.8 m away at 2.4 m, and the search tilted down, away from them.)
TEST(PersonPredictor, MeasureIsExactForATiltedCameraAndAnOffsetMount) {
  PersonPredictorOptions o = Options();
  o.mount_offsets = {-0.06, 0.02, 0.04, 0.03};
  PersonPredictor p(o);
  std::map<double, int> measured;  // per tilt
  // Distances at which the whole person fits the image at that tilt (400 px focal length).
  const std::map<double, std::vector<double>> distances_at_tilt{
      {-0.3, {4.5, 6.0}}, {0.4, {1.0, 1.5, 2.5}}, {1.0, {0.3, 0.38}}};
  for (const auto& [tilt, distances] : distances_at_tilt) {
    for (double off_axis : {-0.5, -0.2, 0.3, 0.55}) {
      for (double d : distances) {
        const models::RigPose<double> rig{0.3, -0.4, 0.5, 0.7, tilt};
        const double heading = rig.theta_rad + rig.alpha_rad + off_axis;
        const double x = 0.3 + d * std::cos(heading), y = -0.4 + d * std::sin(heading);
        const Observation obs = Seen(0.0, x, y, rig, o);
        if (!obs.valid) continue;
        Eigen::Vector2d z;
        Eigen::Matrix2d cov;
        ASSERT_TRUE(p.Measure(obs, &z, &cov)) << tilt << " " << off_axis << " " << d;
        EXPECT_NEAR(z.x(), x, 1e-9) << tilt << " " << off_axis << " " << d;
        EXPECT_NEAR(z.y(), y, 1e-9) << tilt << " " << off_axis << " " << d;
        ++measured[tilt];
      }
    }
  }
  EXPECT_EQ(measured.size(), 3u);  // every tilt saw the person somewhere in the image
}

// A walker crossing at 0.8 m/s, seen for 2 s, then predicted for 1 s without a box: the
// prediction follows them, its bearing uncertainty grows, and the gate on a box at a fixed
// distance from the prediction loosens with it.
TEST(PersonPredictor, PredictsAWalkerWithGrowingUncertainty) {
  PersonPredictor p(Options());
  const models::RigPose<double> rig{0.0, 0.0, 0.0, 0.0, 0.1};
  auto walker = [](double t) { return Eigen::Vector2d(3.0, -1.0 + 0.8 * t); };
  double t = 0.0;
  for (; t < 2.0; t += kDt) {
    p.Predict(Seen(t, walker(t).x(), walker(t).y(), rig));
    ASSERT_TRUE(p.Correct(Seen(t, walker(t).x(), walker(t).y(), rig)));
  }
  EXPECT_NEAR(p.prediction().velocity_mps.y(), 0.8, 0.1);
  double last_std = p.prediction().bearing_std_rad;
  Observation blind = Seen(t, 0, 0, rig);
  blind.valid = false;
  const Eigen::Vector2d offset(0.0, 1.0);
  double last_gate = 1e300;
  for (; t < 3.0; t += kDt) {
    blind.t_s = t;
    p.Predict(blind);
    EXPECT_GE(p.prediction().bearing_std_rad, last_std);
    last_std = p.prediction().bearing_std_rad;
    const Eigen::Vector2d beside = p.prediction().position_m + offset;
    const double gate = p.GateDistance2(Seen(t, beside.x(), beside.y(), {0, 0, 0, 0.4, 0.1}));
    if (std::isfinite(gate)) {
      EXPECT_LE(gate, last_gate);
      last_gate = gate;
    }
  }
  EXPECT_LT((p.prediction().position_m - walker(t - kDt)).norm(), 0.25);
  EXPECT_NEAR(p.prediction().since_box_s, 1.0, 2 * kDt);
  EXPECT_NEAR(p.prediction().bearing_rad, std::atan2(walker(t - kDt).y(), 3.0), 0.05);
  EXPECT_GT(last_std, 0.05);
}

// With the default velocity decay the prediction runs on at most velocity_tau_s x the last
// velocity, however long the person is gone.
TEST(PersonPredictor, VelocityDecaysSoThePredictionStops) {
  PersonPredictorOptions o = Options();
  o.velocity_tau_s = PersonPredictorOptions{}.velocity_tau_s;
  PersonPredictor p(o);
  const models::RigPose<double> rig{0.0, 0.0, 0.0, 0.0, 0.1};
  double t = 0.0;
  Eigen::Vector2d last_seen;
  for (; t < 2.0; t += kDt) {
    const Observation seen = Seen(t, 3.0, -1.0 + 0.8 * t, rig, o);
    p.Predict(seen);
    ASSERT_TRUE(p.Correct(seen));
    last_seen = p.prediction().position_m;
  }
  const double speed = p.prediction().velocity_mps.norm();
  EXPECT_GT(speed, 0.6);
  Observation blind = Seen(t, 0, 0, rig, o);
  blind.valid = false;
  for (; t < 12.0; t += kDt) {
    blind.t_s = t;
    p.Predict(blind);
  }
  const double ran_on = (p.prediction().position_m - last_seen).norm();
  EXPECT_LT(ran_on, o.velocity_tau_s * speed + 1e-6);
  EXPECT_GT(ran_on, 0.9 * o.velocity_tau_s * speed);
  EXPECT_LT(p.prediction().velocity_mps.norm(), 0.01);
}

TEST(PersonPredictor, ProjectMatchesTheCameraInViewAndClampsBehindIt) {
  PersonPredictor p(Options());
  const models::RigPose<double> rig{0.0, 0.0, 0.0, 0.2, 0.1};
  const Observation seen = Seen(0.0, 2.5, 0.8, rig);
  ASSERT_TRUE(seen.valid);
  p.Predict(seen);
  ASSERT_TRUE(p.Correct(seen));
  const auto img = p.Project(seen, 1.3);
  EXPECT_FALSE(img.clamped);
  // Tilted, the measured position is off by the head's column (above): a fraction of a pixel.
  EXPECT_NEAR(img.u_px, seen.u_px, 0.05);
  EXPECT_NEAR(img.v_px, seen.v_px, 0.05);
  EXPECT_NEAR(img.v2_px, seen.v2_px, 2.0);  // the head's own column differs slightly
  // The camera turned far right: the person is to its left, behind the image's left border.
  Observation turned = seen;
  turned.alpha_rad = -2.0;
  const auto left = p.Project(turned, 1.3);
  EXPECT_TRUE(left.clamped);
  EXPECT_LT(left.u_px, 0.0);
  EXPECT_TRUE(std::isfinite(left.v_px) && std::isfinite(left.v2_px));
  EXPECT_LT(left.v2_px, left.v_px);
}

// A box is measured at the pose its image was captured from: 0.1 s before the encoders, with
// the pan turning at 1.2 rad/s and the base driving and turning, the box seen then gives the
// person where they stand (at the current pose it would be 0.12 rad off).
TEST(PersonPredictor, MeasuresABoxAtThePoseItWasCapturedFrom) {
  PersonPredictor p(Options());
  const models::RigPose<double> then{0.3, -0.1, 0.2, 0.1, 0.0};  // tilt 0: exact (above)
  Observation obs = Seen(1.0, 3.0, 0.8, then);
  ASSERT_TRUE(obs.valid);
  const double age = 0.1, pan_rate = 1.2, yaw_rate = -0.5, speed = 0.6;
  obs.age_s = age;
  obs.alpha_rate_radps = pan_rate;
  obs.alpha_rad = then.alpha_rad + pan_rate * age;
  obs.base_yaw_rate_radps = yaw_rate;
  obs.odom_theta_rad = then.theta_rad + yaw_rate * age;
  obs.base_speed_mps = speed;
  const double mid = then.theta_rad + 0.5 * yaw_rate * age;
  obs.odom_x_m = then.x_m + speed * std::cos(mid) * age;
  obs.odom_y_m = then.y_m + speed * std::sin(mid) * age;
  Eigen::Vector2d z;
  Eigen::Matrix2d cov;
  ASSERT_TRUE(p.Measure(obs, &z, &cov));
  EXPECT_NEAR(z.x(), 3.0, 1e-6);
  EXPECT_NEAR(z.y(), 0.8, 1e-6);
  obs.age_s = 0.0;  // taken as seen now: off by the pan's and the base's turn
  ASSERT_TRUE(p.Measure(obs, &z, &cov));
  EXPECT_GT((z - Eigen::Vector2d(3.0, 0.8)).norm(), 0.15);
}

// A 1.95 m walker seen with the 1.8 m prior: one box puts them 8 % too close (the distance
// scales with the height between the two tracked points). With the height the controller
// applies (the estimate, once confident) the distance is exact, and so are the predicted points.
TEST(PersonPredictor, TakesTheAppliedHeightForTheDistance) {
  PersonPredictorOptions tall = Options();
  tall.body.height_m = 1.95;
  const models::RigPose<double> rig{0.0, 0.0, 0.0, 0.0, 0.0};
  const Observation seen = Seen(0.0, 4.0, 0.0, rig, tall);
  ASSERT_TRUE(seen.valid);
  PersonPredictor p(Options());
  Eigen::Vector2d z;
  Eigen::Matrix2d cov;
  ASSERT_TRUE(p.Measure(seen, &z, &cov));
  EXPECT_NEAR(z.x(), 4.0 * (1.8 - 0.9) / (1.95 - 0.975), 1e-9);
  const models::HeightConstraint applied =
      models::HeightConstraint::FromBody(tall.body, tall.mount_height_m);
  ASSERT_TRUE(p.SetHeightConstraint(applied));
  EXPECT_NEAR(p.centre_above_camera_m(), 0.975 - 0.7, 1e-12);
  EXPECT_NEAR(p.head_above_camera_m(), 1.95 - 0.7, 1e-12);
  ASSERT_TRUE(p.Measure(seen, &z, &cov));
  EXPECT_NEAR(z.x(), 4.0, 1e-9);
  EXPECT_NEAR(z.y(), 0.0, 1e-9);
  p.Predict(seen);
  ASSERT_TRUE(p.Correct(seen));
  EXPECT_NEAR(p.prediction().distance_m, 4.0, 1e-9);
  const auto img = p.Project(seen, 1.3);
  EXPECT_NEAR(img.v_px, seen.v_px, 1e-6);
  EXPECT_NEAR(img.v2_px, seen.v2_px, 1e-6);
  // Invalid constraints change nothing: a negative lambda, a head below the centre.
  EXPECT_FALSE(p.SetHeightConstraint(models::HeightConstraint{-1.0, 0.5}));
  EXPECT_FALSE(p.SetHeightConstraint(models::HeightConstraint{1.0, 2.0}));
  EXPECT_NEAR(p.head_above_camera_m(), 1.95 - 0.7, 1e-12);
  p.Reset();  // kept, as the controllers keep theirs
  EXPECT_NEAR(p.head_above_camera_m(), 1.95 - 0.7, 1e-12);
}

// An inner controller that records what it is given and commands nothing.
class Recorder final : public Controller {
 public:
  explicit Recorder(bool follows) : follows_(follows) {}
  Observation last;
  int predicted_calls = 0;
  Command Compute(const Observation& o) override {
    last = o;
    predicted_calls += o.predicted ? 1 : 0;
    return {};
  }
  void Reset() override {}
  std::string name() const override { return "recorder"; }
  ParameterList Parameters() const override { return {}; }
  Diagnostics diagnostics() const override { return {}; }
  bool FollowsPredictions() const override { return follows_; }
  bool SetHeightConstraint(const models::HeightConstraint&) override { return takes_height; }
  bool takes_height = true;

 private:
  bool follows_;
};

struct Loop {
  Recorder* inner;
  std::unique_ptr<SafeController> safe;
  CommandLimits limits;
};

// The limit layer with the predict policy (the default is still the sweep).
CommandLimits PredictLimits() {
  CommandLimits limits;
  limits.lost_policy = LostTargetPolicy::kPredict;
  return limits;
}

Loop MakeLoop(bool follows, const CommandLimits& limits = PredictLimits()) {
  auto inner = std::make_unique<Recorder>(follows);
  Recorder* raw = inner.get();
  const PersonPredictorOptions o = Options();
  return {raw, std::make_unique<SafeController>(std::move(inner), limits, o.camera, &o), limits};
}

// A person walking left (counter-clockwise) at 1.5 m/s, 2.5 m away; the camera stays put.
Eigen::Vector2d Walker(double t) { return {2.5, -0.5 + 1.5 * t}; }

TEST(PredictedSearch, PansTowardsWhereThePersonWentThenTheBaseTakesOverThenSweeps) {
  CommandLimits limits = PredictLimits();
  limits.pan_min_rad = -0.6;
  limits.pan_max_rad = 0.6;
  Loop loop = MakeLoop(false, limits);
  double t = 0.0;
  const models::RigPose<double> rig{0.0, 0.0, 0.0, 0.0, 0.1};
  for (; t < 1.0; t += kDt) loop.safe->Compute(Seen(t, Walker(t).x(), Walker(t).y(), rig));
  Observation lost = Seen(t, 0, 0, rig);
  lost.valid = false;
  Command c = loop.safe->Compute(lost);
  EXPECT_TRUE(loop.safe->diagnostics().searching);
  EXPECT_GT(c.omega_alpha_radps, 0.0) << "towards the predicted person (to the left)";
  // Lost sideways with centre and head top inside the image's rows at this tilt: the tilt stays.
  EXPECT_EQ(c.omega_beta_radps, 0.0);
  // The person is predicted far to the left, beyond the pan's reach: the pan aims at its limit
  // less the margin, the base turns counter-clockwise for the rest.
  lost.alpha_rad = 0.3;
  bool base_turned = false;
  for (int i = 0; i < 60; ++i) {
    t += kDt;
    lost.t_s = t;
    c = loop.safe->Compute(lost);
    EXPECT_LE(std::abs(c.omega_alpha_radps), limits.pan.max_rate + 1e-12);
    EXPECT_LE(std::abs(c.omega_r_radps), limits.base_yaw.max_rate + 1e-12);
    base_turned = base_turned || c.omega_r_radps > 0.0;
  }
  EXPECT_TRUE(base_turned);
  // After the timeout: a sweep at the sweep rate, inside the pan range.
  for (; t < 1.0 + limits.search_timeout_s + 0.5; t += kDt) {
    lost.t_s = t;
    c = loop.safe->Compute(lost);
  }
  EXPECT_TRUE(loop.safe->diagnostics().sweeping);
  EXPECT_FALSE(loop.safe->diagnostics().searching);
  EXPECT_NEAR(std::abs(c.omega_alpha_radps), limits.lost_sweep_rate_radps, 1e-9);
  lost.alpha_rad = limits.pan_max_rad - 0.1;  // past the sweep's bound: it turns back
  c = loop.safe->Compute(lost);
  c = loop.safe->Compute(lost);
  EXPECT_LT(c.omega_alpha_radps, 0.0);
}

TEST(PredictedSearch, TiltLooksUpWhenTheHeadLeftOverTheTop) {
  Loop loop = MakeLoop(false);
  const models::RigPose<double> rig{0.0, 0.0, 0.0, 0.0, 0.2};
  double t = 0.0;
  // The person walks towards the camera: the head leaves over the top of the image.
  auto approach = [](double t) { return Eigen::Vector2d(2.5 - 1.2 * t, 0.0); };
  Observation obs;
  for (; t < 3.0; t += kDt) {
    obs = Seen(t, approach(t).x(), approach(t).y(), rig);
    if (!obs.valid) break;
    loop.safe->Compute(obs);
  }
  ASSERT_FALSE(obs.valid) << "the head never left the image";
  const Command c = loop.safe->Compute(obs);
  EXPECT_TRUE(loop.safe->diagnostics().searching);
  EXPECT_GT(c.omega_beta_radps, 0.0);
}

TEST(PredictedSearch, TheMpcIsGivenThePredictedPointsWeightedByTheirUncertainty) {
  Loop loop = MakeLoop(true);
  const models::RigPose<double> rig{0.0, 0.0, 0.0, 0.0, 0.1};
  double t = 0.0;
  for (; t < 1.0; t += kDt) loop.safe->Compute(Seen(t, Walker(t).x(), Walker(t).y(), rig));
  Observation lost = Seen(t, 0, 0, rig);
  lost.valid = false;
  double last_weight = 1.0;
  for (int i = 0; i < 60; ++i, t += kDt) {
    lost.t_s = t;
    loop.safe->Compute(lost);
    const Observation& given = loop.inner->last;
    ASSERT_TRUE(given.predicted && given.valid);
    EXPECT_TRUE(loop.safe->diagnostics().target_lost);
    EXPECT_LE(given.prediction_weight, last_weight);
    EXPECT_GT(given.prediction_weight, 0.0);
    last_weight = given.prediction_weight;
    // The predicted person walks left out of the image: u falls below the left border.
    const Eigen::Vector2d w = Walker(t);
    const Observation truth = Seen(t, w.x(), w.y(), rig);
    if (truth.valid) {
      EXPECT_NEAR(given.u_px, truth.u_px, 25.0);
    }
  }
  EXPECT_LT(loop.inner->last.u_px, 0.0);
  EXPECT_LT(last_weight, 0.9);
}

// A look-alike bystander appears far from where the person is predicted: a poor score is
// refused and counted, a good one accepted; the person themselves, near the prediction, is
// accepted whatever the score.
TEST(ReacquisitionGate, RefusesAFarBoxWithAPoorScore) {
  CommandLimits limits = PredictLimits();
  limits.reacquire_min_score = 0.6;  // a tracker whose score is an appearance match
  Loop loop = MakeLoop(false, limits);
  const models::RigPose<double> rig{0.0, 0.0, 0.0, 0.0, 0.1};
  double t = 0.0;
  for (; t < 1.0; t += kDt) loop.safe->Compute(Seen(t, 3.0, 0.0, rig));
  Observation lost = Seen(t, 0, 0, rig);
  lost.valid = false;
  for (int i = 0; i < 10; ++i, t += kDt) {
    lost.t_s = t;
    loop.safe->Compute(lost);
  }
  Observation bystander = Seen(t, 3.0, 1.5, rig);
  ASSERT_TRUE(bystander.valid);
  bystander.score = 0.3;
  loop.safe->Compute(bystander);
  EXPECT_TRUE(loop.safe->diagnostics().box_refused);
  EXPECT_TRUE(loop.safe->diagnostics().target_lost);
  EXPECT_EQ(loop.safe->refused_boxes(), 1);
  Observation person = Seen(t + kDt, 3.0, 0.05, rig);
  person.score = 0.3;
  loop.safe->Compute(person);
  EXPECT_FALSE(loop.safe->diagnostics().target_lost);
  EXPECT_EQ(loop.safe->refused_boxes(), 1);
  // Lost again; now the bystander looks like the person (score above the minimum): taken.
  for (int i = 0; i < 10; ++i, t += kDt) {
    lost.t_s = t + 2 * kDt;
    loop.safe->Compute(lost);
  }
  bystander.t_s = t + 3 * kDt;
  bystander.score = 0.9;
  loop.safe->Compute(bystander);
  EXPECT_FALSE(loop.safe->diagnostics().target_lost);
  EXPECT_EQ(loop.safe->refused_boxes(), 1);
}

// The height the controller takes reaches the predictor (the estimators call the limit layer,
// which hands it on); one the controller refuses does not.
TEST(PredictedSearch, ThePredictorUsesTheHeightTheControllerTook) {
  Loop loop = MakeLoop(false);
  models::PersonBody tall{1.95};
  const auto height = models::HeightConstraint::FromBody(tall, Options().mount_height_m);
  loop.inner->takes_height = false;
  EXPECT_FALSE(loop.safe->SetHeightConstraint(height));
  EXPECT_NEAR(loop.safe->predictor()->head_above_camera_m(), 1.8 - 0.7, 1e-12);
  loop.inner->takes_height = true;
  EXPECT_TRUE(loop.safe->SetHeightConstraint(height));
  EXPECT_NEAR(loop.safe->predictor()->head_above_camera_m(), 1.95 - 0.7, 1e-12);
  // A box of the walker now gives their true distance.
  const models::RigPose<double> rig{0.0, 0.0, 0.0, 0.0, 0.2};
  PersonPredictorOptions o = Options();
  o.body = tall;
  const Observation seen = Seen(0.0, 2.5, 0.0, rig, o);
  ASSERT_TRUE(seen.valid);
  loop.safe->Compute(seen);
  EXPECT_NEAR(loop.safe->predictor()->prediction().distance_m, 2.5, 1e-6);
}

TEST(PredictedSearch, WithoutAPredictorThePredictPolicySweeps) {
  CommandLimits limits = PredictLimits();
  auto safe = std::make_unique<SafeController>(std::make_unique<Recorder>(false), limits,
                                               models::PinholeCamera{});
  const Observation seen = Seen(0.0, 3.0, -0.5, {0, 0, 0, 0, 0.1});  // right of centre
  ASSERT_TRUE(seen.valid);
  safe->Compute(seen);
  Observation lost = seen;
  lost.valid = false;
  Command c;
  for (int i = 0; i < 40; ++i) c = safe->Compute(lost);
  EXPECT_DOUBLE_EQ(c.omega_alpha_radps, -limits.lost_sweep_rate_radps);
}

}  // namespace
}  // namespace pantilt::control
