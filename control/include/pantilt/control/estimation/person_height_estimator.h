// The person's height from a sliding window of boxes, joint encoders and wheel odometry: a small
// robust nonlinear least-squares problem (Ceres) re-solved at a low rate. Unknowns: the height,
// the person's ground position (optionally a constant velocity, with a prior, and per-sample
// deviations from that track) and a common vertical image offset (tilt zero / box-centre bias),
// plus a linearised prior from the samples that left the window. The offset makes one view
// uninformative: only a baseline from the robot's own motion fixes the height. See README.md in
// this folder.
#pragma once

#include <deque>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "pantilt/control/controller.h"
#include "pantilt/models/body.h"
#include "pantilt/models/camera.h"
#include "pantilt/models/frames.h"

namespace pantilt::control::estimation {

// One window sample: the box and where the camera was, in the odometry frame.
struct HeightSample {
  double t_s = 0.0;
  double u_px = 0.0;
  double v_px = 0.0;
  double v2_px = 0.0;
  models::RigPose<double> rig;  // odom x, y, theta and the pan/tilt encoders
};

// Predicted [u, v, v2] of a person of height `height_m` standing at `ground_m` (odometry frame),
// seen from `rig`, with a common vertical offset added to both rows. False when either point is
// not in front of the camera. Templated for Ceres' automatic differentiation.
template <typename T>
bool PredictBoxFeatures(const models::PinholeCamera& camera, const models::CameraMount& mount,
                        const models::RigPose<double>& rig, const T& height_m, const T* ground_m,
                        const T& vertical_offset_px, T* features_px) {
  models::RigPose<T> pose;
  pose.x_m = T(rig.x_m);
  pose.y_m = T(rig.y_m);
  pose.theta_rad = T(rig.theta_rad);
  pose.alpha_rad = T(rig.alpha_rad);
  pose.beta_rad = T(rig.beta_rad);
  const Eigen::Matrix<T, 3, 1> centre(ground_m[0], ground_m[1], T(0.5) * height_m);
  const Eigen::Matrix<T, 3, 1> head(ground_m[0], ground_m[1], height_m);
  T u, v, head_u, v2;
  if (!models::Project(camera, models::WorldToCamera(pose, mount, centre), &u, &v)) {
    return false;
  }
  if (!models::Project(camera, models::WorldToCamera(pose, mount, head), &head_u, &v2)) {
    return false;
  }
  features_px[0] = u;
  features_px[1] = v + vertical_offset_px;
  features_px[2] = v2 + vertical_offset_px;
  return true;
}

struct HeightEstimate {
  bool solved = false;     // at least one successful solve since the last reset
  double t_s = 0.0;        // time of the newest sample in the solved window
  double height_m = 0.0;   // the prior until the first solve
  double height_std_m = 0.0;
  // std below threshold, enough baseline and inlier samples, few outliers
  bool confident = false;
  // The height the controllers should use: the latest confident estimate, the prior until then.
  double accepted_height_m = 0.0;
  bool ever_confident = false;
  // lambda1, lambda2 implied by accepted_height_m and the mount height; nothing when a tracked
  // point would not be above the camera.
  std::optional<models::HeightConstraint> constraint;
  double vertical_offset_px = 0.0;
  double vertical_offset_std_px = 0.0;  // from the same covariance, scaled like the height's
  Eigen::Vector2d person_m = Eigen::Vector2d::Zero();  // odometry frame, at t_s
  Eigen::Vector2d person_velocity_mps = Eigen::Vector2d::Zero();
  // Largest camera displacement within the window, or behind the marginalised prior.
  double baseline_m = 0.0;
  int samples = 0;
  int outliers = 0;         // samples whose robust weight fell below one half
  int solves = 0;
  double pixel_std_px = 0.0;  // the box noise assumed in the latest solve
};

enum class RobustLoss { kHuber, kCauchy };

class PersonHeightEstimator final {
 public:
  struct Options {
    models::PinholeCamera camera;
    double mount_height_m = 0.7;
    models::MountOffsets mount_offsets;  // where the optical centre sits on the rig
    double prior_height_m = 1.7;
    double prior_height_std_m = 0.3;
    double min_height_m = 1.0;  // bounds of the search
    double max_height_m = 2.4;
    double pixel_std_px = 2.0;  // box feature noise (the least the estimator assumes)
    // Learn the box noise from the fit's residuals (robust scale of each residual over
    // sqrt(1 - its leverage), so the path deviations' share is given back; never below
    // pixel_std_px): a tracker noisier than assumed otherwise turns good boxes into outliers and
    // shrinks the std.
    bool adapt_pixel_std = true;
    double max_pixel_std_px = 12.0;
    RobustLoss loss = RobustLoss::kCauchy;
    double loss_scale = 3.0;    // in units of pixel_std_px (whitened residual)
    // Common vertical offset of v and v2 (tilt zero error, box-centre bias) as an angle: the
    // rig's tilt calibration tolerance. Small: one view fixes the height through the two-point
    // geometry to about 3 m/rad of this (2 m away); large (an uncalibrated tilt): only the
    // robot's motion does.
    double vertical_offset_prior_std_rad = 0.01;
    // The prior's mean, as an angle: the tilt zero a calibration found (the camera's pitch as
    // built above what the tilt encoder reads, tilt_calibration.h); 0 for an uncalibrated rig.
    double vertical_offset_prior_mean_rad = 0.0;
    // The reported std is scaled up by the fit's residual scale when the boxes are noisier than
    // pixel_std_px or the walker model does not fit (never scaled down).
    bool scale_std_by_residuals = true;
    bool estimate_velocity = true;
    double velocity_prior_std_mps = 0.3;
    double window_s = 8.0;          // samples older than this leave the window
    double sample_period_s = 0.1;   // at most one sample per period enters the window
    double solve_period_s = 0.5;    // re-solve rate (2 Hz)
    int max_iterations = 25;
    double min_half_height_px = 4.0;  // smaller (or inverted) boxes are degenerate
    double confident_std_m = 0.06;
    // ... and below this fraction of the height (two std within 6 % of it).
    double confident_std_fraction = 0.03;
    // Added (in quadrature, as a fraction of the height) to the reported std for the errors the
    // residuals cannot show.
    double model_error_std_fraction = 0.01;
    double min_baseline_m = 0.3;
    int min_samples = 10;
    // More outliers than this (a fraction of the window) mean the person's motion does not fit
    // the model: not confident, whatever the covariance says.
    double max_outlier_fraction = 0.1;
    // The box describes the image this long before its Observation (tracker latency): it is
    // paired with the odometry and encoders interpolated to that earlier time.
    double box_latency_s = 0.0;
    // Samples leaving the window are not forgotten: their linearised information becomes a
    // Gaussian prior on the unknowns (marginalisation), so a baseline driven earlier still counts
    // once the robot stands. The person's position and velocity in that prior diffuse with these
    // random-walk rates (the constant-velocity model only holds over the window).
    bool marginalize = false;
    double person_position_process_std_m_per_sqrt_s = 0.05;
    double person_velocity_process_std_mps_per_sqrt_s = 0.2;
    // Lets the person leave the constant-velocity track within the window: a per-sample
    // deviation with a random-walk velocity prior (for walkers that stop, turn or circle).
    // Samples leaving the window are still marginalised, linearised on the track.
    bool smooth_path = true;
    double path_velocity_random_walk_std_mps_per_sqrt_s = 0.3;
    // A lost target for this long empties the window (it may be someone else next).
    double reset_after_lost_s = 3.0;

    bool IsValid(std::string* error) const;
  };

  // Throws std::invalid_argument for invalid options.
  explicit PersonHeightEstimator(const Options& options);

  // Adds the observation to the window when due and usable, and re-solves when due. Call once
  // per control step, in time order; cheap except on solve steps.
  const HeightEstimate& Update(const Observation& observation);
  // Adds one sample without solving; false when it is not usable (non-finite, degenerate box).
  bool AddSample(const HeightSample& sample);
  // Solves the current window now; false (estimate unchanged) when it is empty or Ceres fails.
  bool Solve();
  void Reset();

  const HeightEstimate& estimate() const { return estimate_; }
  const Options& options() const { return options_; }
  int window_size() const { return static_cast<int>(window_.size()); }

 private:
  struct Solution {
    double height_m;
    double ground_m[2];
    double velocity_mps[2];
    double offset_px;
  };

  // What the marginalised samples say about [height, ground x, y, velocity x, y, offset] at
  // t_ref_s, as the residual sqrt_info (theta - mean).
  struct LinearPrior {
    bool active = false;
    double t_ref_s = 0.0;
    Eigen::Matrix<double, 6, 6> sqrt_info = Eigen::Matrix<double, 6, 6>::Zero();
    Eigen::Matrix<double, 6, 1> mean = Eigen::Matrix<double, 6, 1>::Zero();
    // Every later sample is linearised here too (first-estimate Jacobians): relinearising at
    // moving estimates would invent information along the unobservable direction.
    Eigen::Matrix<double, 6, 1> linearization = Eigen::Matrix<double, 6, 1>::Zero();
  };

  using Vector6d = Eigen::Matrix<double, 6, 1>;
  using PriorRow = Eigen::Matrix<double, 1, 7>;  // [row of A | c] of a residual A theta - c

  static Vector6d ToVector(const Solution& x);
  static Solution FromVector(const Vector6d& v);
  Solution InitialGuess() const;
  void DropOlderThan(double t_s);
  void Marginalize(double t_ref_s);
  bool AppendLinearizedSample(const HeightSample& s, double t0, const Vector6d& theta0,
                              const Solution& now, std::vector<PriorRow>* rows) const;
  void FoldIntoPrior(const std::vector<PriorRow>& rows, const Vector6d& theta0, double t0);
  void MovePrior(double t_ref_s);
  struct Spread {  // standard deviations of the solution
    double height_m = 0.0;
    double offset_px = 0.0;
  };
  bool SolveFrom(Solution* x, Spread* spread, int* outliers, double* residual_scale) const;
  double Baseline() const;
  bool RigAt(double t_s, models::RigPose<double>* rig) const;
  void Publish(const Solution& x, const Spread& spread, int outliers);

  Options options_;
  std::deque<HeightSample> window_;
  std::deque<HeightSample> dropped_;  // left the window since the last solve
  LinearPrior prior_;
  double prior_baseline_m_ = 0.0;  // largest baseline folded into prior_
  std::optional<Solution> last_solution_;
  double last_solution_t_s_ = 0.0;
  std::optional<double> last_sample_t_s_;
  std::optional<double> last_solve_t_s_;
  std::optional<double> last_valid_t_s_;
  std::deque<HeightSample> rig_history_;  // recent poses, to undo the box latency
  double pixel_std_px_ = 0.0;             // learnt box noise (adapt_pixel_std)
  HeightEstimate estimate_;
};

}  // namespace pantilt::control::estimation
