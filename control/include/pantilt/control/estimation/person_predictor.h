// Where the followed person is while nobody sees them: a (decaying-)velocity Kalman filter on the
// person's ground position in the odometry frame (the frame the wheel odometry dead-reckons,
// start pose at its origin). Each accepted box gives a position: the bearing of the centre
// point's ray, and the ground distance at which the head top, half the person's height above
// the centre, projects onto the box's top row (the paper's height constraint: the assumed
// height, or the estimated one once the controller applies it, SetHeightConstraint). Without a box the filter keeps predicting
// from the last velocity, and the robot's own motion (odometry, joint encoders) turns that into
// a bearing and distance from the camera, with an uncertainty that grows with time.
//
// The limit layer (command_limiter.h) uses the prediction as its search direction, hands the
// MPC the predicted image points with a weight that falls with the uncertainty, and gates
// returning boxes by it (a Mahalanobis gate whose size grows with the uncertainty).
#pragma once

#include <string>

#include <Eigen/Core>

#include "pantilt/control/controller.h"
#include "pantilt/models/body.h"
#include "pantilt/models/camera.h"
#include "pantilt/models/frames.h"

namespace pantilt::control::estimation {

struct PersonPredictorOptions {
  models::PinholeCamera camera;
  double mount_height_m = 0.7;
  models::MountOffsets mount_offsets;  // where the optical centre sits (robot.mount_offsets)
  models::PersonBody body;  // the assumed person (controller.assumed_person_height_m) until
                            // SetHeightConstraint
  double bearing_std_rad = 0.05;     // of the centre ray from one box (latency, lag, noise)
  double range_relative_std = 0.3;   // of the distance from one box, per metre (height unknown)
  // White acceleration noise of the walker, m/s^2 (the constant-velocity model's process noise).
  double accel_std_mps2 = 1.0;
  double max_speed_mps = 2.0;  // the velocity estimate is held below this walking speed
  // The velocity decays towards rest with this time constant (a walker who stops, a velocity
  // biased by the camera's lag while it turns): the prediction never runs on more than
  // velocity_tau_s times the last velocity.
  double velocity_tau_s = 1.0;
  // Below this, the centre and head rays are too close in elevation to give a distance.
  double min_elevation_gap_rad = 0.005;

  bool IsValid(std::string* error) const;
};

struct PersonPrediction {
  bool valid = false;            // a box has been seen since the last Reset
  double since_box_s = 0.0;      // time since the last accepted box
  Eigen::Vector2d position_m = Eigen::Vector2d::Zero();    // odometry frame
  Eigen::Vector2d velocity_mps = Eigen::Vector2d::Zero();
  Eigen::Matrix2d position_cov_m2 = Eigen::Matrix2d::Zero();
  // From the camera at the observation's pose: the bearing relative to the robot's heading (the
  // pan angle that looks at the person), its standard deviation, and the ground distance.
  double bearing_rad = 0.0;
  double bearing_std_rad = 0.0;
  double distance_m = 0.0;
};

// Image points the controllers can act on: the centre and head top of the predicted person at
// the observation's pose. A person more than max_off_axis_rad from the optical axis (or behind
// the camera) is drawn at that angle in their direction, so the points stay finite and say
// which way to turn; `clamped` tells.
struct PredictedImage {
  double u_px = 0.0, v_px = 0.0, v2_px = 0.0;
  bool clamped = false;
};

class PersonPredictor final {
 public:
  // Throws std::invalid_argument for invalid options.
  explicit PersonPredictor(const PersonPredictorOptions& options);

  // Moves the prediction to obs.t_s and recomputes bearing and distance from obs's pose.
  const PersonPrediction& Predict(const Observation& obs);
  // The position (odometry frame) and its covariance that obs's box says; false when the box
  // gives none (invalid, non-finite, rays too close).
  bool Measure(const Observation& obs, Eigen::Vector2d* position_m, Eigen::Matrix2d* cov_m2) const;
  // Squared Mahalanobis distance of obs's box from the prediction (2 degrees of freedom); NaN
  // when there is no prediction yet or the box gives no position.
  double GateDistance2(const Observation& obs) const;
  // Takes obs's box as the person (call after Predict at the same time); false when unusable.
  bool Correct(const Observation& obs);
  PredictedImage Project(const Observation& obs, double max_off_axis_rad) const;
  // The height the controller now uses (the estimated one, once confident): later boxes are
  // measured, and the predicted points drawn, with it. Kept through Reset, as the controllers
  // keep theirs. False (and nothing changes) for an invalid constraint.
  bool SetHeightConstraint(const models::HeightConstraint& height);
  // Heights of the centre and head-top points above the optical centre (1 / lambda1, 1 / lambda2).
  double centre_above_camera_m() const { return centre_above_camera_m_; }
  double head_above_camera_m() const { return head_above_camera_m_; }
  void Reset();

  const PersonPrediction& prediction() const { return prediction_; }
  const PersonPredictorOptions& options() const { return options_; }

 private:
  void Refresh(const Observation& obs);
  models::CameraMount Mount() const { return {options_.mount_height_m, options_.mount_offsets}; }

  PersonPredictorOptions options_;
  double centre_above_camera_m_;
  double head_above_camera_m_;
  Eigen::Matrix<double, 4, 1> x_ = Eigen::Matrix<double, 4, 1>::Zero();  // [p, v]
  Eigen::Matrix<double, 4, 4> P_ = Eigen::Matrix<double, 4, 4>::Zero();
  double t_s_ = 0.0;
  double box_t_s_ = 0.0;
  PersonPrediction prediction_;
};

}  // namespace pantilt::control::estimation
