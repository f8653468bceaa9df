// The limit layer every controller's command passes through before it reaches a motor:
// lost-target behaviour, non-finite rejection, acceleration and velocity limits, and pan/tilt
// position limits. Whatever the inner controller or the observation hold, the output is finite
// and inside every limit. Where limits conflict, position limits win over acceleration limits:
// a joint at its stop, or with an unreadable encoder, stops at once.
#pragma once

#include <memory>
#include <optional>
#include <string>

#include "pantilt/control/controller.h"
#include "pantilt/control/estimation/person_predictor.h"
#include "pantilt/models/camera.h"

namespace pantilt::control {

struct AxisLimits {
  double max_rate = 1.0;   // rad/s or m/s
  double max_accel = 4.0;  // rad/s^2 or m/s^2
};

// While no box is accepted: hold still; sweep the pan towards the side the person was last seen;
// or predict: follow the person predicted from their last motion (estimation/person_predictor.h)
// until search_timeout_s, then a bounded sweep. kPredict without a predictor is kSweep.
enum class LostTargetPolicy { kHold, kSweep, kPredict };
const char* ToString(LostTargetPolicy p);  // hold, sweep, predict
// The policy a name gives; throws std::invalid_argument for another name.
LostTargetPolicy LostTargetPolicyFrom(const std::string& name);

// How a command beyond the rate or acceleration limits is cut back. Per axis: each input is
// clipped on its own (the paper's plain saturation; the inputs then no longer solve eq11
// together). Uniform: the whole change from the last command is scaled by one factor.
enum class SaturationMode { kPerAxis, kUniform };

struct CommandLimits {
  AxisLimits base_speed{0.8, 1.0};      // V_r: m/s, m/s^2
  AxisLimits base_yaw{1.5, 3.0};        // omega_r
  AxisLimits pan{2.0, 8.0};             // omega_alpha
  AxisLimits tilt{2.0, 8.0};            // omega_beta
  double pan_min_rad = -2.6;
  double pan_max_rad = 2.6;
  double tilt_min_rad = -0.5;
  double tilt_max_rad = 1.0;
  double control_period_s = 0.025;      // the accel limits act per period
  SaturationMode saturation = SaturationMode::kUniform;
  LostTargetPolicy lost_policy = LostTargetPolicy::kPredict;
  double lost_sweep_rate_radps = 0.3;   // pan rate towards where the person was last seen
  double image_margin_px = 0.0;         // a box point closer than this to a border counts as out
  // kPredict: follow the prediction this long after the last accepted box, or until its bearing
  // is more uncertain than search_max_bearing_std_rad; then sweep the pan between its limits
  // (less search_pan_margin_rad) at lost_sweep_rate_radps.
  double search_timeout_s = 3.0;
  double search_max_bearing_std_rad = 1.0;
  double search_pan_margin_rad = 0.3;   // the base turns once the pan target is this near a limit
  double search_gain_per_s = 4.0;       // pan and tilt rate per rad of aim error
  // The search keeps the predicted centre and head top inside this share of the half image
  // (the rest is room for the prediction's error and the assumed height's).
  double search_view_share = 0.8;
  double search_yaw_gain_per_s = 2.0;   // base yaw rate per rad of bearing beyond the pan's reach
  // Predicted points further off the optical axis are drawn at this angle (outside the image of
  // any lens up to 140 degrees across).
  double search_max_off_axis_rad = 1.3;
  // MPC weight of the predicted points: s^2 / (s^2 + bearing_std^2) with s this.
  double prediction_weight_std_rad = 0.2;
  // A box is accepted if within this squared Mahalanobis distance of the prediction (2 dof;
  // 13.8 leaves out 0.1 % of true boxes), or if its score is above reacquire_min_score;
  // otherwise refused (and the person counts as lost). 1: no score overrides the gate, since the
  // default tracker's score is 1.0 on a look-alike; a tracker whose score is an appearance
  // match (FlowTrack++ with its appearance model) may be given less.
  double reacquire_gate_chi2 = 13.8;
  double reacquire_min_score = 1.0;
  // The smallest pan and tilt rate step the motors take (a Dynamixel's 0.229 rpm); 0: exact.
  // The output is a whole number of quanta, with the rounding residual carried to the next
  // period (first-order sigma-delta), so that the mean rate is the one asked for: rounding
  // towards zero alone lost every rate below one quantum.
  double pan_rate_quantum_radps = 0.0;
  double tilt_rate_quantum_radps = 0.0;

  bool IsValid(std::string* error) const;
};

// Why an observation cannot be acted on; kUsable when it can.
enum class ObservationFault { kUsable, kNotValid, kNonFinite, kEmptyBox, kOutOfImage };
ObservationFault CheckObservation(const Observation& obs, const models::PinholeCamera& camera,
                                  double margin_px);

// The largest rate a joint at `position` may move towards a limit that is `distance` away, so
// that it can still stop there with `accel` and never crosses within one period.
double MaxRateTowardsLimit(double distance, double max_rate, double max_accel, double period_s);

// First-order sigma-delta for one joint's rate: whole quanta out, the rounding residual (in
// quanta) carried into the next call. Never the opposite sign of the request, never above
// `max_up` or below `-max_down` (the joint's allowed rates), and an exact 0 for a request of 0
// (a stop is a stop; the residual is dropped, as on a change of direction or when the range
// cut the output). Deterministic: the state is the residual and the last request's sign.
class RateQuantizer {
 public:
  explicit RateQuantizer(double quantum = 0.0) : quantum_(quantum) {}
  double Quantize(double rate, double max_up, double max_down);
  void Reset() { residual_ = last_rate_ = 0.0; }
  double residual() const { return residual_; }

 private:
  double quantum_;
  double residual_ = 0.0;  // quanta
  double last_rate_ = 0.0;
};

// Decorates any controller with the limit layer.
class SafeController final : public Controller {
 public:
  // With predictor options, kPredict follows the predicted person; without, it sweeps.
  SafeController(std::unique_ptr<Controller> inner, const CommandLimits& limits,
                 const models::PinholeCamera& camera,
                 const estimation::PersonPredictorOptions* predictor = nullptr);

  Command Compute(const Observation& observation) override;
  void Reset() override;
  std::string name() const override { return inner_->name(); }
  ParameterList Parameters() const override;
  Diagnostics diagnostics() const override { return diagnostics_; }
  bool SetImageDrift(const std::array<double, 3>& d) override { return inner_->SetImageDrift(d); }
  // The inner controller's, and the predictor's too when the controller took it.
  bool SetHeightConstraint(const models::HeightConstraint& h) override;

  const CommandLimits& limits() const { return limits_; }
  // Boxes refused since Reset (far from the prediction, poor score).
  long refused_boxes() const { return refused_boxes_; }
  const std::optional<estimation::PersonPredictor>& predictor() const { return predictor_; }

 private:
  bool AcceptBox(const Observation& obs);
  Command LostTargetCommand() const;
  Command SearchCommand(const Observation& obs) const;
  double SearchTiltAim(double tilt_rad) const;
  Command SweepCommand(const Observation& obs);
  bool SearchActive() const;
  Command LimitRatesAndAccelerations(const Command& cmd) const;
  Command LimitPositions(const Command& cmd, const Observation& obs) const;
  Command Quantize(const Command& cmd, const Observation& obs);

  std::unique_ptr<Controller> inner_;
  CommandLimits limits_;
  models::PinholeCamera camera_;
  Command last_;
  double last_seen_e_u_px_ = 0.0;
  std::optional<estimation::PersonPredictor> predictor_;
  double sweep_direction_ = 0.0;  // +1 / -1 while sweeping, 0 before the sweep starts
  long refused_boxes_ = 0;
  Diagnostics diagnostics_;
  RateQuantizer pan_quantizer_, tilt_quantizer_;
};

}  // namespace pantilt::control
