#include "pantilt/control/estimation/person_predictor.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

#include <Eigen/Dense>

#include "pantilt/models/frames.h"

namespace pantilt::control::estimation {
namespace {

models::RigPose<double> PoseOf(const Observation& obs) {
  return {obs.odom_x_m, obs.odom_y_m, obs.odom_theta_rad, obs.alpha_rad, obs.beta_rad};
}

// The pose the box's image was captured from: age_s before the encoders and odometry, dead-
// reckoned back with the measured rates (a box 0.1 s old seen through a pan turning at 1 rad/s
// is otherwise put 0.1 rad off, and the walker's velocity with it).
models::RigPose<double> CapturePoseOf(const Observation& obs) {
  models::RigPose<double> rig = PoseOf(obs);
  const double age = obs.age_s;
  if (!(age > 0.0) || !std::isfinite(age)) return rig;
  auto back = [age](double value, double rate) {
    return std::isfinite(rate) ? value - rate * age : value;
  };
  rig.alpha_rad = back(obs.alpha_rad, obs.alpha_rate_radps);
  rig.beta_rad = back(obs.beta_rad, obs.beta_rate_radps);
  rig.theta_rad = back(obs.odom_theta_rad, obs.base_yaw_rate_radps);
  const double mid_theta = 0.5 * (rig.theta_rad + obs.odom_theta_rad);
  if (std::isfinite(obs.base_speed_mps)) {
    rig.x_m = obs.odom_x_m - obs.base_speed_mps * std::cos(mid_theta) * age;
    rig.y_m = obs.odom_y_m - obs.base_speed_mps * std::sin(mid_theta) * age;
  }
  return rig;
}

double Wrap(double a) { return std::remainder(a, 2.0 * M_PI); }

bool Finite(const Observation& o) {
  return std::isfinite(o.u_px) && std::isfinite(o.v_px) && std::isfinite(o.v2_px) &&
         std::isfinite(o.alpha_rad) && std::isfinite(o.beta_rad) && std::isfinite(o.odom_x_m) &&
         std::isfinite(o.odom_y_m) && std::isfinite(o.odom_theta_rad) && std::isfinite(o.t_s);
}

}  // namespace

bool PersonPredictorOptions::IsValid(std::string* error) const {
  auto fail = [error](const char* why) {
    if (error != nullptr) *error = why;
    return false;
  };
  std::string why;
  if (!camera.IsValid(&why)) return fail("camera is not valid");
  if (!mount_offsets.IsValid(&why)) return fail("mount offsets are not valid");
  if (!(body.height_m > 0.0) || !(mount_height_m >= 0.0) ||
      !(body.centre_height_m() > mount_height_m - 10.0)) {
    return fail("person height must be > 0 and mount height >= 0");
  }
  if (!(bearing_std_rad > 0.0) || !(range_relative_std > 0.0) || !(accel_std_mps2 > 0.0) ||
      !(max_speed_mps > 0.0) || !(min_elevation_gap_rad > 0.0) || !(velocity_tau_s > 0.0) ||
      !std::isfinite(accel_std_mps2) ||
      !std::isfinite(max_speed_mps)) {
    return fail("predictor noise figures and speed cap must be positive and finite");
  }
  return true;
}

PersonPredictor::PersonPredictor(const PersonPredictorOptions& options)
    : options_(options),
      centre_above_camera_m_(options.body.centre_height_m() - options.mount_height_m),
      head_above_camera_m_(options.body.head_height_m() - options.mount_height_m) {
  std::string error;
  if (!options_.IsValid(&error)) throw std::invalid_argument("person predictor: " + error);
}

bool PersonPredictor::SetHeightConstraint(const models::HeightConstraint& height) {
  // The head must be above the centre, or no distance comes from the two rays.
  if (!height.IsValid(nullptr) || !(height.lambda2_per_m < height.lambda1_per_m)) return false;
  centre_above_camera_m_ = 1.0 / height.lambda1_per_m;
  head_above_camera_m_ = 1.0 / height.lambda2_per_m;
  return true;
}

void PersonPredictor::Reset() {
  x_.setZero();
  P_.setZero();
  t_s_ = box_t_s_ = 0.0;
  prediction_ = PersonPrediction{};
}

bool PersonPredictor::Measure(const Observation& obs, Eigen::Vector2d* position_m,
                              Eigen::Matrix2d* cov_m2) const {
  if (!obs.valid || !Finite(obs) || !(obs.v2_px < obs.v_px)) return false;
  const models::RigPose<double> rig = CapturePoseOf(obs);
  const auto& cam = options_.camera;
  const Eigen::Matrix3d world_r_camera =
      models::WorldFromCameraRotation(rig.theta_rad, rig.alpha_rad, rig.beta_rad);
  const Eigen::Vector3d centre_in_camera((obs.u_px - cam.cx_px) / cam.fx_px,
                                         (obs.v_px - cam.cy_px) / cam.fy_px, 1.0);
  const Eigen::Vector3d centre_ray = world_r_camera * centre_in_camera;
  const double centre_h = centre_ray.head<2>().norm();
  if (!(centre_h > 1e-9)) return false;
  // The centre point at ground distance d is d * a in the camera frame, the head top
  // d * a + rise * up (up: the world's vertical in the camera frame). A tilted camera draws the
  // person's vertical slanted, so the head top is not in the centre's column: solve the head's
  // row, (v2 - cy) / fy = (d a_y + rise up_y) / (d a_z + rise up_z), for d.
  const Eigen::Vector3d a = centre_in_camera / centre_h;
  const Eigen::Vector3d up = world_r_camera.row(2).transpose();
  const double rise = head_above_camera_m_ - centre_above_camera_m_;
  const double t = (obs.v2_px - cam.cy_px) / cam.fy_px;
  const double denominator = a.y() - t * a.z();
  if (!(denominator > 0.0)) return false;
  const double d = rise * (t * up.z() - up.y()) / denominator;
  if (!(d > 0.0) || !std::isfinite(d)) return false;
  // Too small an angle between the centre and head top: the distance is not determined.
  const double tan_centre = centre_ray.z() / centre_h;
  if (!(std::atan(tan_centre + rise / d) - std::atan(tan_centre) >
        options_.min_elevation_gap_rad)) {
    return false;
  }
  const Eigen::Vector2d dir = centre_ray.head<2>() / centre_h;
  const Eigen::Vector3d lens = models::CameraCentreInWorld(rig, Mount());
  *position_m = lens.head<2>() + d * dir;
  const Eigen::Vector2d side(-dir.y(), dir.x());
  const double range_std = options_.range_relative_std * d;
  const double side_std = options_.bearing_std_rad * d;
  *cov_m2 = range_std * range_std * dir * dir.transpose() +
            side_std * side_std * side * side.transpose();
  return true;
}

const PersonPrediction& PersonPredictor::Predict(const Observation& obs) {
  if (prediction_.valid && std::isfinite(obs.t_s) && obs.t_s > t_s_) {
    const double dt = obs.t_s - t_s_;
    // Velocity decays towards rest with velocity_tau_s (walkers stop, turn, and the velocity
    // seen through a turning, lagging camera is biased): the prediction runs on for at most
    // velocity_tau_s x the last velocity.
    const double decay = std::exp(-dt / options_.velocity_tau_s);
    Eigen::Matrix4d F = Eigen::Matrix4d::Identity();
    F.topRightCorner<2, 2>() = options_.velocity_tau_s * (1.0 - decay) * Eigen::Matrix2d::Identity();
    F.bottomRightCorner<2, 2>() = decay * Eigen::Matrix2d::Identity();
    const double q = options_.accel_std_mps2 * options_.accel_std_mps2;
    Eigen::Matrix4d Q = Eigen::Matrix4d::Zero();
    Q.topLeftCorner<2, 2>() = q * dt * dt * dt / 3.0 * Eigen::Matrix2d::Identity();
    Q.topRightCorner<2, 2>() = q * dt * dt / 2.0 * Eigen::Matrix2d::Identity();
    Q.bottomLeftCorner<2, 2>() = Q.topRightCorner<2, 2>();
    Q.bottomRightCorner<2, 2>() = q * dt * Eigen::Matrix2d::Identity();
    x_ = F * x_;
    P_ = F * P_ * F.transpose() + Q;
    t_s_ = obs.t_s;
  }
  Refresh(obs);
  return prediction_;
}

void PersonPredictor::Refresh(const Observation& obs) {
  if (!prediction_.valid) return;
  const double speed = x_.tail<2>().norm();
  if (speed > options_.max_speed_mps) x_.tail<2>() *= options_.max_speed_mps / speed;
  prediction_.since_box_s = t_s_ - box_t_s_;
  prediction_.position_m = x_.head<2>();
  prediction_.velocity_mps = x_.tail<2>();
  prediction_.position_cov_m2 = P_.topLeftCorner<2, 2>();
  if (!std::isfinite(obs.odom_x_m) || !std::isfinite(obs.odom_y_m) ||
      !std::isfinite(obs.odom_theta_rad)) {
    return;  // no pose to refer the prediction to: keep the last bearing
  }
  const Eigen::Vector2d rel = x_.head<2>() - Eigen::Vector2d(obs.odom_x_m, obs.odom_y_m);
  const double d = std::max(rel.norm(), 1e-3);
  prediction_.distance_m = d;
  prediction_.bearing_rad = Wrap(std::atan2(rel.y(), rel.x()) - obs.odom_theta_rad);
  const Eigen::Vector2d side(-rel.y() / d, rel.x() / d);
  const double side_var = side.dot(prediction_.position_cov_m2 * side);
  prediction_.bearing_std_rad = std::min(M_PI, std::sqrt(std::max(0.0, side_var)) / d);
}

double PersonPredictor::GateDistance2(const Observation& obs) const {
  Eigen::Vector2d z;
  Eigen::Matrix2d R;
  if (!prediction_.valid || !Measure(obs, &z, &R)) return std::numeric_limits<double>::quiet_NaN();
  const Eigen::Vector2d y = z - x_.head<2>();
  const Eigen::Matrix2d S = P_.topLeftCorner<2, 2>() + R;
  return y.dot(S.ldlt().solve(y));
}

bool PersonPredictor::Correct(const Observation& obs) {
  Eigen::Vector2d z;
  Eigen::Matrix2d R;
  if (!Measure(obs, &z, &R)) return false;
  if (!prediction_.valid) {
    x_ << z, 0.0, 0.0;
    P_.setZero();
    P_.topLeftCorner<2, 2>() = R;
    P_.bottomRightCorner<2, 2>() = Eigen::Matrix2d::Identity();  // (1 m/s)^2: walking speed
    prediction_.valid = true;
  } else {
    Eigen::Matrix<double, 2, 4> H = Eigen::Matrix<double, 2, 4>::Zero();
    H.leftCols<2>().setIdentity();
    const Eigen::Matrix2d S = H * P_ * H.transpose() + R;
    const Eigen::Matrix<double, 4, 2> K = P_ * H.transpose() * S.inverse();
    x_ += K * (z - H * x_);
    // Joseph form: the covariance stays symmetric positive definite through many updates.
    const Eigen::Matrix4d I_KH = Eigen::Matrix4d::Identity() - K * H;
    P_ = I_KH * P_ * I_KH.transpose() + K * R * K.transpose();
  }
  t_s_ = box_t_s_ = obs.t_s;
  Refresh(obs);
  return true;
}

PredictedImage PersonPredictor::Project(const Observation& obs, double max_off_axis_rad) const {
  PredictedImage out;
  const models::RigPose<double> rig = PoseOf(obs);
  const auto& cam = options_.camera;
  const Eigen::Vector3d centre_w(x_(0), x_(1), options_.mount_height_m + centre_above_camera_m_);
  const Eigen::Vector3d head_w(x_(0), x_(1), options_.mount_height_m + head_above_camera_m_);
  Eigen::Vector3d c = models::WorldToCamera(rig, Mount(), centre_w);
  const Eigen::Vector3d h = models::WorldToCamera(rig, Mount(), head_w);
  const double lateral = c.head<2>().norm();
  const double off_axis = std::atan2(lateral, c.z());
  // The person's image height at their distance, for the head top of a clamped point.
  const double depth = std::max(c.norm(), 1e-3);
  const double height_px = cam.fy_px * (head_above_camera_m_ - centre_above_camera_m_) / depth;
  if (off_axis > max_off_axis_rad) {
    // Straight behind, any side will do: turn left (counter-clockwise, image left).
    const Eigen::Vector2d side = lateral > 1e-9 ? Eigen::Vector2d(c.head<2>() / lateral)
                                                : Eigen::Vector2d(-1.0, 0.0);
    c = Eigen::Vector3d(side.x() * std::tan(max_off_axis_rad),
                        side.y() * std::tan(max_off_axis_rad), 1.0);
    out.clamped = true;
  }
  out.u_px = cam.cx_px + cam.fx_px * c.x() / c.z();
  out.v_px = cam.cy_px + cam.fy_px * c.y() / c.z();
  out.v2_px = !out.clamped && h.z() > 1e-6 ? cam.cy_px + cam.fy_px * h.y() / h.z()
                                           : out.v_px - height_px;
  if (!(out.v2_px < out.v_px)) out.v2_px = out.v_px - std::max(height_px, 1.0);
  return out;
}

}  // namespace pantilt::control::estimation
