// Person motion in the image: an extended Kalman filter on eq11 whose state is the three image
// errors plus the drift d (px/s), the part of the error rate that the robot's and camera's own
// motion do not explain (the person walking, and any model error such as a wrong height):
//   e_{k+1} = e_k + T (M(e_k, alpha, beta) u_k + d_k),   d_{k+1} = d_k + w_k (random walk).
// The controllers use d as a feed-forward: the servo law targets de/dt = -K e - d, the MPC holds
// d constant over its horizon (offset-free MPC). See README.md in this folder.
#pragma once

#include <deque>
#include <limits>
#include <optional>
#include <utility>
#include <string>

#include <Eigen/Core>

#include "pantilt/control/controller.h"
#include "pantilt/models/image_dynamics.h"

namespace pantilt::control::estimation {

// What the filter needs from one Observation, in model terms.
struct DriftInputs {
  Eigen::Vector3d e_px;  // eq6 errors from the box (unused when !valid)
  bool valid = false;
  double alpha_rad = 0.0;
  double beta_rad = 0.0;
  models::RigVelocity<double> rates;  // measured: odometry base rates, encoder joint rates
};

// eq6 errors and the measured rig rates of an Observation. `valid` is false when the tracker
// does not vouch for the box or any box feature is not finite.
DriftInputs DriftInputsFrom(const Observation& observation, const models::ImageErrorModel& model);

// The model-explained error rate M(e, alpha, beta) u and its Jacobian d/de (from Jets). Returns
// false, leaving the outputs untouched, when the model is not finite there (the tracked points at
// or below the horizon of eq10).
bool ExplainedErrorRate(const models::ImageErrorModel& model, const Eigen::Vector3d& e_px,
                        double alpha_rad, double beta_rad,
                        const models::RigVelocity<double>& rates, Eigen::Vector3d* rate_pxps,
                        Eigen::Matrix3d* jacobian_per_s);

struct DriftEstimate {
  bool initialized = false;  // false until the first valid box, and again after a long loss
  bool updated = false;      // this step's box was used (valid and within the gate)
  double t_s = 0.0;
  Eigen::Vector3d error_px = Eigen::Vector3d::Zero();    // filtered eq6 errors
  Eigen::Vector3d drift_pxps = Eigen::Vector3d::Zero();  // [d_u, d_v, d_v2]
  Eigen::Matrix3d drift_covariance = Eigen::Matrix3d::Zero();  // (px/s)^2
  double time_since_box_s = 0.0;
  // Innovation consistency (README: "When the feed-forward switches itself off").
  double nis = 0.0;        // this step's normalised innovation squared (3 dof); 0 without a box
  double nis_ratio = 1.0;  // short-term mean NIS over the long-term (noise-level) mean
  bool consistent = false; // nis_ratio below the chi-square bound of its window
  double process_noise_scale = 1.0;  // the drift's process noise variance is scaled by this
  // How much of the drift a controller should feed forward, in [0, 1]: 0 until initialised, on a
  // step without a box, and while inconsistent, ramping to 1 over feedforward_ramp_s once
  // consistent.
  double feedforward_weight = 0.0;
  // The parts of that weight: consistency ramp, image-margin cap, acquisition rule.
  double consistency_weight = 0.0;
  double margin_weight = 0.0;
  bool acquired = false;
};

class ImageDriftEstimator final {
 public:
  struct Options {
    // The controllers' model (camera, H, assumed lambda1/lambda2).
    models::ImageErrorModel model;
    double measurement_std_px = 1.5;          // box feature noise, per error component
    // Unmodelled error motion (discretisation, encoder quantisation), px / sqrt(s).
    double error_process_std_px_per_sqrt_s = 5.0;
    // Drift random walk: how fast the person's image motion can change, (px/s) / sqrt(s).
    double drift_process_std_pxps_per_sqrt_s = 25.0;
    double initial_drift_std_pxps = 50.0;
    // Mahalanobis gate (chi-square, 3 dof) on the innovation; <= 0 disables it.
    double innovation_gate_chi2 = 30.0;
    // This many gated boxes in a row mean the target really moved: re-initialise on the next.
    int max_consecutive_rejections = 4;
    // Without a box for this long, forget everything; the next valid box re-initialises.
    double reset_after_lost_s = 1.0;
    // Steps longer than this (or backwards in time) are not predicted across: re-initialise. A
    // repeated time only corrects.
    double max_step_s = 0.5;
    // Consistency of the innovations: mean NIS over a short window (EWMA time constant), against
    // the long-term mean (the noise level the filter actually sees, which may differ from
    // measurement_std_px). The ratio is bounded under a consistent filter by the chi-square
    // quantile of the short window's effective sample count at this standard-normal quantile
    // (2.33: 1 % false alarms, Wilson-Hilferty).
    double consistency_time_constant_s = 0.2;
    double noise_level_time_constant_s = 5.0;
    double inconsistency_z = 2.33;
    // While inconsistent, the drift's process noise variance is scaled by the NIS ratio (at most
    // this), so the filter catches up with a walker who stops, starts or turns.
    double max_process_noise_scale = 25.0;
    // The feed-forward weight ramps from 0 to 1 over this long once consistent (after a
    // (re)initialisation and after every inconsistency).
    double feedforward_ramp_s = 0.5;
    // Image margin: fed forward, a drift that has stopped being true (a walker who stops) moves
    // each tracked point at -d until the filter notices. The weight is capped so that this
    // motion over this horizon (the filter's lag to a stop) keeps the centre and the head top
    // inside the image: w <= margin_px / (|rate_pxps| * horizon). <= 0 disables the cap. 1.5 s:
    // the filter's ~0.5 s lag to a stop, the base's 0.8 s stop from 0.8 m/s at 1 m/s^2, and the
    // tilt's and pan's own catch-up (1 s let indoor's head top out for 0.13 s, README).
    double feedforward_margin_horizon_s = 1.5;
    // Acquisition: no feed-forward while the box's half height is off the target H by more than
    // this factor either way (the controller's own transient changes the geometry faster than
    // the drift's random walk follows). <= 1 disables the rule.
    double feedforward_max_size_ratio = 1.5;
    // Date every box back by its age (Observation::age_s, the tracker's latency): the filter runs
    // at the capture times, with the encoder and odometry rates of that moment (interpolated from
    // the last input_history_s). Otherwise a box 50 ms old is predicted with the rig's rates of
    // now, the camera's own motion of the last 50 ms lands in the drift, and the drift fed
    // forward feeds that motion back (indoor/outdoor: a tilt limit cycle, README).
    bool date_boxes_by_age = true;
    double input_history_s = 0.5;

    bool IsValid(std::string* error) const;
  };

  // Throws std::invalid_argument for invalid options.
  explicit ImageDriftEstimator(const Options& options);

  // One control step: predict from the previous step with its measured rates, then correct
  // with this step's box if valid. Call once per Observation, in time order. With
  // date_boxes_by_age the filter's time is the box's capture time (t_s - age_s; the last box's
  // age on steps without one), and its rates are the history's at that time.
  const DriftEstimate& Update(const Observation& observation);
  const DriftEstimate& Update(double t_s, const DriftInputs& inputs);
  void Reset();
  // New lambda1, lambda2 (from the height estimator) for the model part; the state is kept, and
  // the drift absorbs the change over the next steps. Throws std::invalid_argument if invalid.
  void SetHeightConstraint(const models::HeightConstraint& height);

  const DriftEstimate& estimate() const { return estimate_; }
  const Options& options() const { return options_; }
  // The NIS-ratio bound below which the innovations count as consistent (from the options and
  // the control period `dt_s`, which sets the short window's effective sample count).
  double ConsistencyBound(double dt_s) const;
  // Full 6x6 covariance of [e, d].
  const Eigen::Matrix<double, 6, 6>& covariance() const { return P_; }

 private:
  void Initialize(double t_s, const DriftInputs& in);
  void Predict(double dt_s, const DriftInputs& in);
  bool Correct(const Eigen::Vector3d& z_px, double* nis);
  void UpdateConsistency(double t_s, double nis);
  void Publish(double t_s);

  Options options_;
  Eigen::Matrix<double, 6, 1> x_ = Eigen::Matrix<double, 6, 1>::Zero();
  Eigen::Matrix<double, 6, 6> P_ = Eigen::Matrix<double, 6, 6>::Zero();
  DriftInputs last_inputs_;
  double last_t_s_ = 0.0;
  double last_box_t_s_ = 0.0;
  int consecutive_rejections_ = 0;
  double nis_fast_ = 3.0;  // EWMA of the NIS, short window
  double nis_slow_ = 3.0;  // EWMA of the NIS, long window
  double last_nis_t_s_ = 0.0;
  bool consistent_ = false;
  double consistent_since_s_ = 0.0;
  double process_noise_scale_ = 1.0;
  DriftEstimate estimate_;
  // Measured rig inputs of the last input_history_s, for dating boxes back (time, inputs).
  std::deque<std::pair<double, DriftInputs>> history_;
  double last_age_s_ = 0.0;
  double last_filter_t_s_ = -std::numeric_limits<double>::infinity();
};

// The image-margin cap of Options::feedforward_margin_horizon_s for the filtered errors `e_px` and
// drift `drift_pxps`: 1 when every tracked point (centre u, v; head top v2) stays inside the image
// while moving at -drift for `horizon_s`, else the largest weight that keeps it inside; 0 when a
// point is already outside the image in the direction it would move.
double FeedForwardMarginWeight(const models::ImageErrorModel& model, const Eigen::Vector3d& e_px,
                               const Eigen::Vector3d& drift_pxps, double horizon_s);

// Servo feed-forward. The servo law solves M [V, omega_alpha, omega_beta]^T = -K e - M_w omega_r;
// with the drift it targets -K e - d instead. The system is linear in its right-hand side, so the
// drift-compensated command is the plain servo command plus
//   delta = -M^{-1} d    ([delta V_r, delta omega_alpha, delta omega_beta]),
// at the same state (omega_r from c4 unchanged). Returns nothing when |det M| < min_abs_det or d
// is not finite; then apply no correction.
std::optional<Eigen::Vector3d> ServoDriftFeedForward(const models::ImageErrorModel& model,
                                                     const models::ImageErrorState<double>& state,
                                                     const Eigen::Vector3d& drift_pxps,
                                                     double min_abs_det = 1e-6);

}  // namespace pantilt::control::estimation
