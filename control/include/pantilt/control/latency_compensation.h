// Latency compensation: a box describes the image captured `age_s` before the control step, while
// the encoders and odometry describe now. The robot's own motion since the capture (pan, tilt,
// base) moves the person in the image; eq11 says how. PredictFeatures integrates the controllers'
// image-error model (models::ImageErrorModel, the MPC's own dynamics) from the captured features
// and the joint angles at capture, through the rig velocities that the encoder and odometry
// history shows since then. For the MPC this is its initial state integrated through its model
// with the commands already applied (as the motors carried them out, lag included).
//
// What it cannot predict is the person's own motion over the age (the drift estimator's
// business), and it assumes what eq11 assumes (the height constraint gives the depth).
#pragma once

#include <deque>
#include <memory>
#include <string>

#include "pantilt/control/controller.h"
#include "pantilt/models/image_dynamics.h"

namespace pantilt::control {

// The joints and the dead-reckoned base pose at one instant (odometry frame).
struct MotionSample {
  double t_s = 0.0;
  double alpha_rad = 0.0, beta_rad = 0.0;
  double odom_x_m = 0.0, odom_y_m = 0.0, odom_theta_rad = 0.0;

  static MotionSample Of(const Observation& observation);
};

// The recent motion, oldest first; samples must come in time order (an older or equal time is
// ignored), and samples older than `keep_s` before the newest are dropped.
class MotionHistory {
 public:
  explicit MotionHistory(double keep_s = 1.0) : keep_s_(keep_s) {}
  void Add(const MotionSample& sample);
  void Clear() { samples_.clear(); }
  const std::deque<MotionSample>& samples() const { return samples_; }
  double keep_s() const { return keep_s_; }

 private:
  double keep_s_;
  std::deque<MotionSample> samples_;
};

// The rig velocity between two samples that explains their difference: joint rates from the
// encoders, yaw rate from the heading, forward speed from the displacement along the mean
// heading (exact for a base driving a constant arc).
models::RigVelocity<double> VelocityBetween(const MotionSample& a, const MotionSample& b);

struct PredictedFeatures {
  double u_px = 0.0, v_px = 0.0, v2_px = 0.0;
  double from_t_s = 0.0;  // where the history let the integration start (>= the capture time)
  bool ok = false;        // false: the model has no finite prediction (point not above camera)
};

// The features (u, v, v2) captured at `capture_t_s`, predicted at `now_t_s` through the motion in
// `history` (piecewise constant between samples; the joints at capture interpolated). A capture
// older than the history starts at its oldest sample; no history, or now <= capture: unchanged.
PredictedFeatures PredictFeatures(const models::ImageErrorModel& model,
                                  const MotionHistory& history, double u_px, double v_px,
                                  double v2_px, double capture_t_s, double now_t_s,
                                  double max_step_s = 0.0025);

// Wraps a controller: records every observation's encoders and odometry, and hands the inner
// controller a valid observation predicted to its own time (age_s 0). Invalid observations and
// those without age pass unchanged. Height estimates that reach it (SetHeightConstraint) update
// its model as well as the inner controller's.
class LatencyCompensatingController final : public Controller {
 public:
  struct Options {
    models::ImageErrorModel model;  // the controllers' own (assumed height)
    double history_s = 1.0;         // motion kept; older ages are compensated only this far
  };
  LatencyCompensatingController(std::unique_ptr<Controller> inner, const Options& options);

  Command Compute(const Observation& observation) override;
  void Reset() override;
  std::string name() const override { return inner_->name(); }
  ParameterList Parameters() const override;
  Diagnostics diagnostics() const override { return inner_->diagnostics(); }
  void NotifyApplied(const Command& applied) override { inner_->NotifyApplied(applied); }
  bool SetImageDrift(const std::array<double, 3>& d) override { return inner_->SetImageDrift(d); }
  bool SetHeightConstraint(const models::HeightConstraint& h) override;

 private:
  std::unique_ptr<Controller> inner_;
  Options options_;
  MotionHistory history_;
};

}  // namespace pantilt::control
