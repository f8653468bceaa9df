#include "pantilt/control/command_limiter.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace pantilt::control {
namespace {

bool AxisValid(const AxisLimits& a) {
  return a.max_rate > 0.0 && a.max_accel > 0.0 && std::isfinite(a.max_rate) &&
         std::isfinite(a.max_accel);
}

double FiniteOrZero(double x) { return std::isfinite(x) ? x : 0.0; }

double RateAndAccelLimit(double wanted, double previous, const AxisLimits& axis,
                         double period_s) {
  const double max_step = axis.max_accel * period_s;
  const double stepped = std::clamp(wanted, previous - max_step, previous + max_step);
  return std::clamp(stepped, -axis.max_rate, axis.max_rate);
}

// The rates a joint at `position` may take: up towards max_pos, down towards min_pos.
struct JointRange {
  double up, down;
};

JointRange AllowedRates(double position, double min_pos, double max_pos, const AxisLimits& axis,
                        double period_s) {
  return {MaxRateTowardsLimit(max_pos - position, axis.max_rate, axis.max_accel, period_s),
          MaxRateTowardsLimit(position - min_pos, axis.max_rate, axis.max_accel, period_s)};
}

double LimitJoint(double rate, double position, double min_pos, double max_pos,
                  const AxisLimits& axis, double period_s) {
  const JointRange r = AllowedRates(position, min_pos, max_pos, axis, period_s);
  return std::clamp(rate, -r.down, r.up);
}

bool SameCommand(const Command& a, const Command& b) {
  return a.V_r_mps == b.V_r_mps && a.omega_r_radps == b.omega_r_radps &&
         a.omega_alpha_radps == b.omega_alpha_radps && a.omega_beta_radps == b.omega_beta_radps;
}

}  // namespace

const char* ToString(LostTargetPolicy p) {
  switch (p) {
    case LostTargetPolicy::kHold: return "hold";
    case LostTargetPolicy::kSweep: return "sweep";
    case LostTargetPolicy::kPredict: return "predict";
  }
  return "unknown";
}

LostTargetPolicy LostTargetPolicyFrom(const std::string& name) {
  for (auto p : {LostTargetPolicy::kHold, LostTargetPolicy::kSweep, LostTargetPolicy::kPredict}) {
    if (name == ToString(p)) return p;
  }
  throw std::invalid_argument("unknown lost-target policy '" + name + "'");
}

bool CommandLimits::IsValid(std::string* error) const {
  auto fail = [error](const char* why) {
    if (error != nullptr) *error = why;
    return false;
  };
  if (!AxisValid(base_speed) || !AxisValid(base_yaw) || !AxisValid(pan) || !AxisValid(tilt)) {
    return fail("every rate and acceleration limit must be positive and finite");
  }
  if (!(pan_min_rad < pan_max_rad) || !(tilt_min_rad < tilt_max_rad)) {
    return fail("pan and tilt position limits need min < max");
  }
  if (!(control_period_s > 0.0)) return fail("control period must be positive");
  if (!(lost_sweep_rate_radps >= 0.0)) return fail("lost-target sweep rate must be >= 0");
  if (!(image_margin_px >= 0.0)) return fail("image margin must be >= 0");
  if (!(search_timeout_s >= 0.0) || !(search_max_bearing_std_rad > 0.0) ||
      !(search_pan_margin_rad >= 0.0) || !(search_gain_per_s > 0.0) ||
      !(search_yaw_gain_per_s >= 0.0) || !(prediction_weight_std_rad > 0.0) ||
      !std::isfinite(search_timeout_s) || !std::isfinite(search_gain_per_s) ||
      !std::isfinite(search_yaw_gain_per_s)) {
    return fail("search timeout, margin and gains must be finite and >= 0 (gain, spreads > 0)");
  }
  if (!(search_max_off_axis_rad > 0.0 && search_max_off_axis_rad < 1.5)) {
    return fail("search_max_off_axis_rad must be in (0, 1.5)");
  }
  if (!(2.0 * search_pan_margin_rad < pan_max_rad - pan_min_rad)) {
    return fail("search pan margin leaves no pan range");
  }
  if (!(search_view_share > 0.0 && search_view_share <= 1.0)) {
    return fail("search_view_share must be in (0, 1]");
  }
  if (!(reacquire_gate_chi2 > 0.0) || !(reacquire_min_score >= 0.0 && reacquire_min_score <= 1.0)) {
    return fail("re-acquisition gate must be > 0 and its minimum score in [0, 1]");
  }
  if (!(pan_rate_quantum_radps >= 0.0) || !(tilt_rate_quantum_radps >= 0.0) ||
      !std::isfinite(pan_rate_quantum_radps) || !std::isfinite(tilt_rate_quantum_radps)) {
    return fail("pan and tilt rate quanta must be finite and >= 0");
  }
  return true;
}

ObservationFault CheckObservation(const Observation& obs, const models::PinholeCamera& camera,
                                  double margin_px) {
  if (!obs.valid) return ObservationFault::kNotValid;
  if (!std::isfinite(obs.u_px) || !std::isfinite(obs.v_px) || !std::isfinite(obs.v2_px) ||
      !std::isfinite(obs.alpha_rad) || !std::isfinite(obs.beta_rad)) {
    return ObservationFault::kNonFinite;
  }
  if (!(obs.v2_px < obs.v_px)) return ObservationFault::kEmptyBox;
  if (!camera.Contains(obs.u_px, obs.v_px, margin_px) ||
      !camera.Contains(obs.u_px, obs.v2_px, margin_px)) {
    return ObservationFault::kOutOfImage;
  }
  return ObservationFault::kUsable;
}

double MaxRateTowardsLimit(double distance, double max_rate, double max_accel, double period_s) {
  if (!(distance > 0.0)) return 0.0;
  const double braking = std::sqrt(2.0 * max_accel * distance);
  return std::min({max_rate, braking, distance / period_s});
}

double RateQuantizer::Quantize(double rate, double max_up, double max_down) {
  if (!(quantum_ > 0.0)) return rate;
  if (rate == 0.0 || !std::isfinite(rate)) {
    residual_ = 0.0;
    return 0.0;
  }
  // What is owed in one direction is not paid in the other.
  if ((rate > 0.0) != (last_rate_ > 0.0)) residual_ = 0.0;
  last_rate_ = rate;
  const double wanted = rate / quantum_ + residual_;
  double quanta = std::round(wanted);
  // Never against the request, and never past what the joint may do (floor: whole quanta only).
  quanta = rate > 0.0 ? std::max(quanta, 0.0) : std::min(quanta, 0.0);
  quanta = std::clamp(quanta, -std::floor(max_down / quantum_), std::floor(max_up / quantum_));
  // Rounding to nearest leaves at most half a quantum; more means the range cut the output,
  // and what it cut is not owed later (no wind-up against a limit).
  residual_ = std::clamp(wanted - quanta, -0.5, 0.5);
  return quanta * quantum_;
}

SafeController::SafeController(std::unique_ptr<Controller> inner, const CommandLimits& limits,
                               const models::PinholeCamera& camera,
                               const estimation::PersonPredictorOptions* predictor)
    : inner_(std::move(inner)),
      limits_(limits),
      camera_(camera),
      pan_quantizer_(limits.pan_rate_quantum_radps),
      tilt_quantizer_(limits.tilt_rate_quantum_radps) {
  if (!inner_) throw std::invalid_argument("limit layer: no inner controller");
  std::string error;
  if (!limits_.IsValid(&error)) throw std::invalid_argument("limit layer: " + error);
  if (!camera_.IsValid(&error)) throw std::invalid_argument("limit layer camera: " + error);
  if (predictor != nullptr && limits_.lost_policy == LostTargetPolicy::kPredict) {
    predictor_.emplace(*predictor);
  }
}

// A box must agree with the prediction (a gate that grows with its uncertainty), or it is
// refused and counted. Every box, not only the first after a loss: a tracker that jumps from a
// covered person to a look-alike keeps reporting a confident track (rendered pillar-turnback:
// FlowTrack++'s S_t is 1.0 on the bystander). A box outside the gate is taken only with a score
// above reacquire_min_score, and then the prediction restarts from it.
bool SafeController::AcceptBox(const Observation& obs) {
  if (!predictor_) return true;
  if (predictor_->prediction().valid) {
    const double m2 = predictor_->GateDistance2(obs);
    const bool agrees = !std::isfinite(m2) || m2 <= limits_.reacquire_gate_chi2;
    if (!agrees && !(obs.score > limits_.reacquire_min_score)) {
      ++refused_boxes_;
      return false;
    }
    if (!agrees) predictor_->Reset();
  }
  predictor_->Correct(obs);
  return true;
}

bool SafeController::SetHeightConstraint(const models::HeightConstraint& h) {
  const bool taken = inner_->SetHeightConstraint(h);
  // The prediction's distance, its points and the search's tilt use the height the controller
  // uses, not the prior (a tall walker predicted at the prior's distance is looked for too far).
  if (taken && predictor_) predictor_->SetHeightConstraint(h);
  return taken;
}

Command SafeController::Compute(const Observation& obs) {
  Command wanted;
  bool usable =
      CheckObservation(obs, camera_, limits_.image_margin_px) == ObservationFault::kUsable;
  bool refused = false;
  if (predictor_) {
    predictor_->Predict(obs);
    if (usable && !AcceptBox(obs)) usable = false, refused = true;
  }
  if (usable) {
    wanted = inner_->Compute(obs);
    diagnostics_ = inner_->diagnostics();
    last_seen_e_u_px_ = obs.u_px - camera_.cx_px;
    sweep_direction_ = 0.0;
  } else if (SearchActive()) {
    if (inner_->FollowsPredictions()) {
      // The MPC plans on the predicted points, their field-of-view terms weighted by how sure
      // the prediction is.
      const estimation::PersonPrediction& p = predictor_->prediction();
      const estimation::PredictedImage img =
          predictor_->Project(obs, limits_.search_max_off_axis_rad);
      Observation virt = obs;
      virt.u_px = img.u_px;
      virt.v_px = img.v_px;
      virt.v2_px = img.v2_px;
      virt.valid = true;
      virt.score = 0.0;
      virt.predicted = true;
      const double s2 = limits_.prediction_weight_std_rad * limits_.prediction_weight_std_rad;
      virt.prediction_weight = s2 / (s2 + p.bearing_std_rad * p.bearing_std_rad);
      wanted = inner_->Compute(virt);
      diagnostics_ = inner_->diagnostics();
    } else {
      wanted = SearchCommand(obs);
      diagnostics_ = Diagnostics{};
    }
    diagnostics_.searching = true;
    diagnostics_.target_lost = true;
  } else {
    const bool sweep = predictor_ && predictor_->prediction().valid;
    wanted = sweep ? SweepCommand(obs) : LostTargetCommand();
    diagnostics_ = Diagnostics{};
    diagnostics_.sweeping = sweep;
    diagnostics_.target_lost = true;
  }
  diagnostics_.box_refused = refused;
  const Command finite{FiniteOrZero(wanted.V_r_mps), FiniteOrZero(wanted.omega_r_radps),
                       FiniteOrZero(wanted.omega_alpha_radps),
                       FiniteOrZero(wanted.omega_beta_radps)};
  if (!SameCommand(finite, wanted)) diagnostics_.fallback = true;

  const Command limited = LimitPositions(LimitRatesAndAccelerations(finite), obs);
  diagnostics_.limited = !SameCommand(limited, finite);
  // The acceleration limits and the inner controller follow the unquantized command: the
  // quanta are the drivers' business, and feeding the dither back would let one quantum's
  // difference rescale every axis (uniform saturation) and the MPC's first increment.
  last_ = limited;
  inner_->NotifyApplied(limited);
  return Quantize(limited, obs);
}

bool SafeController::SearchActive() const {
  if (!predictor_) return false;
  const estimation::PersonPrediction& p = predictor_->prediction();
  return p.valid && p.since_box_s <= limits_.search_timeout_s &&
         p.bearing_std_rad <= limits_.search_max_bearing_std_rad;
}

// Aims the camera at the predicted person: the pan at their bearing as far as its range (less
// the margin) allows, the base turning the rest. The tilt moves only when the predicted centre
// or head top would lie outside search_view_share of the image, and then just far enough: a
// person lost sideways is not looked for at another tilt (whose aim rests on the assumed
// height, and which a reacquiring controller then inherits as a tilt rate). The rate,
// acceleration and position limits come after.
Command SafeController::SearchCommand(const Observation& obs) const {
  const estimation::PersonPrediction& p = predictor_->prediction();
  Command cmd;
  const double lo = limits_.pan_min_rad + limits_.search_pan_margin_rad;
  const double hi = limits_.pan_max_rad - limits_.search_pan_margin_rad;
  const double pan_aim = std::clamp(p.bearing_rad, lo, hi);
  if (std::isfinite(obs.alpha_rad)) {
    cmd.omega_alpha_radps = limits_.search_gain_per_s * (pan_aim - obs.alpha_rad);
  }
  // Turning the base counter-clockwise lowers the bearing relative to it.
  cmd.omega_r_radps = limits_.search_yaw_gain_per_s * (p.bearing_rad - pan_aim);
  if (std::isfinite(obs.beta_rad)) {
    cmd.omega_beta_radps = limits_.search_gain_per_s * (SearchTiltAim(obs.beta_rad) - obs.beta_rad);
  }
  return cmd;
}

double SafeController::SearchTiltAim(double tilt_rad) const {
  const double d = std::max(predictor_->prediction().distance_m, 0.1);
  const double centre = std::atan2(predictor_->centre_above_camera_m(), d);
  const double head = std::atan2(predictor_->head_above_camera_m(), d);
  const double share = limits_.search_view_share;
  const double above = share * std::atan(camera_.cy_px / camera_.fy_px);
  const double below = share * std::atan((camera_.height_px - camera_.cy_px) / camera_.fy_px);
  // Tilts with the head top below the image's top and the centre above its bottom.
  const double lowest = head - above, highest = centre + below;
  const double aim = lowest <= highest ? std::clamp(tilt_rad, lowest, highest)
                                       : 0.5 * (lowest + highest);  // too tall to fit: split
  return std::clamp(aim, limits_.tilt_min_rad, limits_.tilt_max_rad);
}

// After the search: the pan goes back and forth between its limits less the margin, starting
// towards the last predicted bearing; base and tilt stop.
Command SafeController::SweepCommand(const Observation& obs) {
  Command cmd;
  if (!std::isfinite(obs.alpha_rad)) return cmd;
  const double lo = limits_.pan_min_rad + limits_.search_pan_margin_rad;
  const double hi = limits_.pan_max_rad - limits_.search_pan_margin_rad;
  if (sweep_direction_ == 0.0) {
    sweep_direction_ = predictor_->prediction().bearing_rad >= obs.alpha_rad ? 1.0 : -1.0;
  }
  if (obs.alpha_rad >= hi) sweep_direction_ = -1.0;
  if (obs.alpha_rad <= lo) sweep_direction_ = 1.0;
  cmd.omega_alpha_radps = sweep_direction_ * limits_.lost_sweep_rate_radps;
  return cmd;
}

Command SafeController::LostTargetCommand() const {
  Command cmd;  // base and tilt stop
  if (limits_.lost_policy != LostTargetPolicy::kHold && last_seen_e_u_px_ != 0.0) {
    // Person last seen right of centre (e_u > 0) lies clockwise: pan with negative rate.
    cmd.omega_alpha_radps =
        last_seen_e_u_px_ > 0.0 ? -limits_.lost_sweep_rate_radps : limits_.lost_sweep_rate_radps;
  }
  return cmd;
}

Command SafeController::LimitRatesAndAccelerations(const Command& cmd) const {
  const double dt = limits_.control_period_s;
  const double wanted[4] = {cmd.V_r_mps, cmd.omega_r_radps, cmd.omega_alpha_radps,
                            cmd.omega_beta_radps};
  const double previous[4] = {last_.V_r_mps, last_.omega_r_radps, last_.omega_alpha_radps,
                              last_.omega_beta_radps};
  const AxisLimits* axes[4] = {&limits_.base_speed, &limits_.base_yaw, &limits_.pan,
                               &limits_.tilt};
  double out[4];
  if (limits_.saturation == SaturationMode::kPerAxis) {
    for (int i = 0; i < 4; ++i) out[i] = RateAndAccelLimit(wanted[i], previous[i], *axes[i], dt);
  } else {
    // One step fraction for all axes, so the command changes along the direction the law asked
    // for and the image errors keep the ratios the law designed (eq11 is linear in the inputs).
    double fraction = 1.0;
    for (int i = 0; i < 4; ++i) {
      const double step = wanted[i] - previous[i];
      const double allowed = RateAndAccelLimit(wanted[i], previous[i], *axes[i], dt) - previous[i];
      if (std::abs(step) > 0.0) fraction = std::min(fraction, std::max(0.0, allowed / step));
    }
    for (int i = 0; i < 4; ++i) {
      out[i] = RateAndAccelLimit(previous[i] + fraction * (wanted[i] - previous[i]), previous[i],
                                 *axes[i], dt);
    }
  }
  return Command{out[0], out[1], out[2], out[3]};
}

Command SafeController::LimitPositions(const Command& cmd, const Observation& obs) const {
  Command out = cmd;
  // Without a finite encoder reading the distance to a limit is unknown: the joint stops.
  if (!std::isfinite(obs.alpha_rad)) {
    out.omega_alpha_radps = 0.0;
  } else {
    out.omega_alpha_radps = LimitJoint(cmd.omega_alpha_radps, obs.alpha_rad, limits_.pan_min_rad,
                                       limits_.pan_max_rad, limits_.pan,
                                       limits_.control_period_s);
  }
  if (!std::isfinite(obs.beta_rad)) {
    out.omega_beta_radps = 0.0;
  } else {
    out.omega_beta_radps = LimitJoint(cmd.omega_beta_radps, obs.beta_rad, limits_.tilt_min_rad,
                                      limits_.tilt_max_rad, limits_.tilt,
                                      limits_.control_period_s);
  }
  return out;
}

Command SafeController::Quantize(const Command& cmd, const Observation& obs) {
  Command out = cmd;
  const double dt = limits_.control_period_s;
  // An unreadable encoder left the rate at 0, which quantizes to 0 whatever the range says.
  const auto range = [&](double position, double min_pos, double max_pos, const AxisLimits& a) {
    return std::isfinite(position) ? AllowedRates(position, min_pos, max_pos, a, dt)
                                   : JointRange{0.0, 0.0};
  };
  const JointRange pan = range(obs.alpha_rad, limits_.pan_min_rad, limits_.pan_max_rad,
                               limits_.pan);
  const JointRange tilt = range(obs.beta_rad, limits_.tilt_min_rad, limits_.tilt_max_rad,
                                limits_.tilt);
  out.omega_alpha_radps = pan_quantizer_.Quantize(cmd.omega_alpha_radps, pan.up, pan.down);
  out.omega_beta_radps = tilt_quantizer_.Quantize(cmd.omega_beta_radps, tilt.up, tilt.down);
  return out;
}

void SafeController::Reset() {
  pan_quantizer_.Reset();
  tilt_quantizer_.Reset();
  inner_->Reset();
  last_ = Command{};
  last_seen_e_u_px_ = 0.0;
  if (predictor_) predictor_->Reset();
  sweep_direction_ = 0.0;
  refused_boxes_ = 0;
  diagnostics_ = Diagnostics{};
}

ParameterList SafeController::Parameters() const {
  ParameterList p = inner_->Parameters();
  const ParameterList limits = {
      {"max_speed_mps", limits_.base_speed.max_rate},
      {"max_accel_mps2", limits_.base_speed.max_accel},
      {"max_yaw_rate_radps", limits_.base_yaw.max_rate},
      {"max_yaw_accel_radps2", limits_.base_yaw.max_accel},
      {"max_pan_rate_radps", limits_.pan.max_rate},
      {"max_pan_accel_radps2", limits_.pan.max_accel},
      {"max_tilt_rate_radps", limits_.tilt.max_rate},
      {"max_tilt_accel_radps2", limits_.tilt.max_accel},
      {"pan_min_rad", limits_.pan_min_rad},
      {"pan_max_rad", limits_.pan_max_rad},
      {"tilt_min_rad", limits_.tilt_min_rad},
      {"tilt_max_rad", limits_.tilt_max_rad},
      {"lost_sweep_rate_radps", limits_.lost_sweep_rate_radps},
      {"lost_policy", static_cast<double>(limits_.lost_policy)},
      {"search_timeout_s", limits_.search_timeout_s},
      {"reacquire_gate_chi2", limits_.reacquire_gate_chi2},
      {"reacquire_min_score", limits_.reacquire_min_score}};
  p.insert(p.end(), limits.begin(), limits.end());
  return p;
}

}  // namespace pantilt::control
