// The controller interface every follow controller implements (servo law, MPC, ...).
#pragma once

#include "pantilt/models/body.h"

#include <array>
#include <limits>
#include <string>
#include <utility>
#include <vector>

namespace pantilt::control {

// What a controller sees each control step. Box features may be NaN when `valid` is false.
struct Observation {
  double t_s = 0.0;
  double u_px = 0.0;   // box centre, column
  double v_px = 0.0;   // box centre, row
  double v2_px = 0.0;  // middle of the box's top border (head top), row
  bool valid = false;  // the tracker vouches for the box
  double score = 0.0;  // tracker confidence in [0, 1]
  double alpha_rad = 0.0;  // pan encoder
  double beta_rad = 0.0;   // tilt encoder
  double alpha_rate_radps = 0.0;  // pan joint's measured rate
  double beta_rate_radps = 0.0;   // tilt joint's measured rate
  // Wheel odometry: the base pose dead-reckoned from the wheel encoders in the odometry frame
  // (the start pose is its origin), and the measured base rates.
  double odom_x_m = 0.0;
  double odom_y_m = 0.0;
  double odom_theta_rad = 0.0;
  double base_speed_mps = 0.0;
  double base_yaw_rate_radps = 0.0;
  // Set by the limit layer while the person is lost: the box is the person predicted from their
  // last motion (estimation/person_predictor.h), possibly outside the image, and its weight in
  // (0, 1] falls as the prediction's uncertainty grows. Only controllers whose
  // FollowsPredictions() is true are given such observations.
  bool predicted = false;
  double prediction_weight = 1.0;
  // The box's age: its image was captured this long before t_s (the encoders are at t_s).
  // LatencyCompensatingController predicts it forward; other controllers take it as it is.
  double age_s = 0.0;
};

struct Command {
  double V_r_mps = 0.0;
  double omega_r_radps = 0.0;
  double omega_alpha_radps = 0.0;
  double omega_beta_radps = 0.0;
};

// Per-step facts a trace logs next to the command.
struct Diagnostics {
  double solve_ms = 0.0;    // time spent in the controller's own computation
  bool fallback = false;    // the primary law could not produce this command
  bool target_lost = false; // the command is the lost-target behaviour
  bool limited = false;     // the limit layer changed the command
  // Optimizing controllers: solved, acceptable, capped, deadline, failed; empty: no solve ran.
  std::string solver_status;
  int iterations = 0;         // optimizing controllers: solver iterations this step
  // Estimators (NaN when not running): image drift of the person (px/s) and their height.
  std::array<double, 3> drift_pxps{kNaN, kNaN, kNaN};
  // The share of that drift fed forward this step, [0, 1] (NaN without drift feed-forward).
  double drift_weight = kNaN;
  double height_estimate_m = kNaN;  // the estimator's latest solve (raw)
  double height_std_m = kNaN;
  bool height_confident = false;
  double height_applied_m = kNaN;   // the height behind the lambdas the controller uses now
  // Limit layer, while lost: the command follows the predicted person (search), or sweeps after
  // the search timed out; a returning box far from the prediction with a poor score was refused.
  bool searching = false;
  bool sweeping = false;
  bool box_refused = false;

  static constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
};

using ParameterList = std::vector<std::pair<std::string, double>>;

class Controller {
 public:
  virtual ~Controller() = default;
  virtual Command Compute(const Observation& observation) = 0;
  // Forgets all history (filters, warm starts, last command).
  virtual void Reset() = 0;
  virtual std::string name() const = 0;
  // Every gain and limit in use, for summaries and sweeps.
  virtual ParameterList Parameters() const = 0;
  virtual Diagnostics diagnostics() const = 0;
  // The command the motors actually received after any later layer (the limit layer) changed
  // it; controllers that plan from their last input (MPC) take increments against it.
  virtual void NotifyApplied(const Command& /*applied*/) {}
  // True when the controller acts on predicted observations (Observation::predicted) as well.
  virtual bool FollowsPredictions() const { return false; }
  // Estimates from the estimators. A controller that uses them overrides these and returns true.
  // drift: the part of [de_u, de_v, de_v2]/dt (px/s) that the robot's own motion does not explain.
  virtual bool SetImageDrift(const std::array<double, 3>& /*drift_pxps*/) { return false; }
  // The person's height, as the lambdas of the height constraint.
  virtual bool SetHeightConstraint(const models::HeightConstraint& /*height*/) { return false; }
};

}  // namespace pantilt::control
