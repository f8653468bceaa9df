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
                               const models::PinholeCamera& camera)
    : inner_(std::move(inner)),
      limits_(limits),
      camera_(camera),
      pan_quantizer_(limits.pan_rate_quantum_radps),
      tilt_quantizer_(limits.tilt_rate_quantum_radps) {
  if (!inner_) throw std::invalid_argument("limit layer: no inner controller");
  std::string error;
  if (!limits_.IsValid(&error)) throw std::invalid_argument("limit layer: " + error);
  if (!camera_.IsValid(&error)) throw std::invalid_argument("limit layer camera: " + error);
}

Command SafeController::Compute(const Observation& obs) {
  Command wanted;
  const bool usable =
      CheckObservation(obs, camera_, limits_.image_margin_px) == ObservationFault::kUsable;
  if (usable) {
    wanted = inner_->Compute(obs);
    diagnostics_ = inner_->diagnostics();
    last_seen_e_u_px_ = obs.u_px - camera_.cx_px;
  } else {
    wanted = LostTargetCommand();
    diagnostics_ = Diagnostics{};
    diagnostics_.target_lost = true;
  }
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

Command SafeController::LostTargetCommand() const {
  Command cmd;  // base and tilt stop
  if (limits_.lost_policy == LostTargetPolicy::kSweep && last_seen_e_u_px_ != 0.0) {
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
      {"lost_sweep_rate_radps", limits_.lost_sweep_rate_radps}};
  p.insert(p.end(), limits.begin(), limits.end());
  return p;
}

}  // namespace pantilt::control
