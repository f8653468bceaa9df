#include "pantilt/drivers/simulated.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace pantilt::drivers {
namespace {

models::MotorModel::Options JointMotor(models::MotorModel::Options motor, const JointLimits& l) {
  motor.min_position = l.min_rad;
  motor.max_position = l.max_rad;
  return motor;
}

models::MotorModel::Options WheelMotor(models::MotorModel::Options motor, const BaseGeometry& g) {
  motor.max_rate = g.max_wheel_radps;
  motor.min_position = -std::numeric_limits<double>::infinity();
  motor.max_position = std::numeric_limits<double>::infinity();
  return motor;
}

template <typename Options>
const Options& Valid(const Options& options, const char* what) {
  std::string error;
  if (!options.IsValid(&error)) throw std::invalid_argument(std::string(what) + ": " + error);
  return options;
}

bool Fail(std::string* error, const std::string& why) {
  if (error != nullptr) *error = why;
  return false;
}

}  // namespace

bool SimulatedPanTilt::Options::IsValid(std::string* error) const {
  std::string why;
  if (!limits.IsValid(&why)) return Fail(error, why);
  if (!JointMotor(pan_motor, limits.pan).IsValid(&why)) return Fail(error, "pan motor: " + why);
  if (!JointMotor(tilt_motor, limits.tilt).IsValid(&why)) return Fail(error, "tilt motor: " + why);
  if (!(command_timeout_s > 0.0)) return Fail(error, "command_timeout_s must be positive");
  if (!(position_gain_per_s > 0.0)) return Fail(error, "position_gain_per_s must be positive");
  if (initial_pan_rad < limits.pan.min_rad || initial_pan_rad > limits.pan.max_rad ||
      initial_tilt_rad < limits.tilt.min_rad || initial_tilt_rad > limits.tilt.max_rad) {
    return Fail(error, "initial position outside the limits");
  }
  return true;
}

SimulatedPanTilt::SimulatedPanTilt(const Options& options)
    : options_(Valid(options, "simulated pan-tilt")),
      pan_(JointMotor(options.pan_motor, options.limits.pan), options.initial_pan_rad),
      tilt_(JointMotor(options.tilt_motor, options.limits.tilt), options.initial_tilt_rad),
      watchdog_(options.command_timeout_s) {}

Status SimulatedPanTilt::Start(double t_s) {
  torque_ = false;
  watchdog_.Reset();
  position_goal_.reset();
  Apply(t_s, 0.0, 0.0);
  return Status::Ok();
}

Status SimulatedPanTilt::SetTorque(double t_s, bool on) {
  torque_ = on;
  position_goal_.reset();
  Apply(t_s, 0.0, 0.0);
  if (on) watchdog_.Feed(t_s);
  return Status::Ok();
}

void SimulatedPanTilt::Apply(double t_s, double pan_radps, double tilt_radps) {
  pan_.Command(t_s, torque_ ? SafeRate(pan_.measured_position(), pan_radps, options_.limits.pan,
                                      pan_.rate())
                             : 0.0);
  tilt_.Command(t_s, torque_ ? SafeRate(tilt_.measured_position(), tilt_radps,
                                        options_.limits.tilt, tilt_.rate())
                             : 0.0);
}

Status SimulatedPanTilt::CommandRates(double t_s, double pan_radps, double tilt_radps) {
  if (!std::isfinite(pan_radps) || !std::isfinite(tilt_radps) || !std::isfinite(t_s)) {
    return {ErrorKind::kInvalidArgument, "pan-tilt rate command is not finite; not sent"};
  }
  if (!torque_) return {ErrorKind::kNotReady, "pan-tilt torque is off"};
  position_goal_.reset();
  Apply(t_s, pan_radps, tilt_radps);
  watchdog_.Feed(t_s);
  return Status::Ok();
}

Status SimulatedPanTilt::CommandPositions(double t_s, double pan_rad, double tilt_rad) {
  const PanTiltLimits& l = options_.limits;
  if (!std::isfinite(pan_rad) || !std::isfinite(tilt_rad) || pan_rad < l.pan.min_rad ||
      pan_rad > l.pan.max_rad || tilt_rad < l.tilt.min_rad || tilt_rad > l.tilt.max_rad) {
    return {ErrorKind::kInvalidArgument, "pan-tilt position command invalid or outside the limits"};
  }
  if (!torque_) return {ErrorKind::kNotReady, "pan-tilt torque is off"};
  position_goal_ = std::make_pair(pan_rad, tilt_rad);
  watchdog_.Feed(t_s);
  return Status::Ok();
}

Status SimulatedPanTilt::Read(double t_s, PanTiltState* state) {
  state->t_s = t_s;
  state->pan_rad = pan_.measured_position();
  state->tilt_rad = tilt_.measured_position();
  state->pan_rate_radps = pan_.rate();
  state->tilt_rate_radps = tilt_.rate();
  state->torque_on = torque_;
  state->watchdog_stopped = false;
  if (torque_ && watchdog_.Expired(t_s)) {
    position_goal_.reset();
    Apply(t_s, 0.0, 0.0);
    watchdog_.Reset();
    state->watchdog_stopped = true;
  }
  return Status::Ok();
}

void SimulatedPanTilt::Advance(double t_s, double dt_s) {
  if (position_goal_ && torque_) {
    const double g = options_.position_gain_per_s;
    Apply(t_s, g * (position_goal_->first - pan_.measured_position()),
          g * (position_goal_->second - tilt_.measured_position()));
  }
  pan_.Step(t_s, dt_s);
  tilt_.Step(t_s, dt_s);
}

bool SimulatedBase::Options::IsValid(std::string* error) const {
  std::string why;
  if (!geometry.IsValid(&why)) return Fail(error, why);
  if (!WheelMotor(wheel_motor, geometry).IsValid(&why)) return Fail(error, "wheel motor: " + why);
  if (!(command_timeout_s > 0.0)) return Fail(error, "command_timeout_s must be positive");
  return true;
}

SimulatedBase::SimulatedBase(const Options& options)
    : options_(Valid(options, "simulated base")),
      left_(WheelMotor(options.wheel_motor, options.geometry)),
      right_(WheelMotor(options.wheel_motor, options.geometry)),
      watchdog_(options.command_timeout_s) {}

Status SimulatedBase::Start(double t_s) {
  torque_ = false;
  watchdog_.Reset();
  left_.Command(t_s, 0.0);
  right_.Command(t_s, 0.0);
  odometry_ = Odometry{};
  last_left_rad_ = left_.measured_position();
  last_right_rad_ = right_.measured_position();
  state_ = BaseState{};
  return Status::Ok();
}

Status SimulatedBase::SetTorque(double t_s, bool on) {
  torque_ = on;
  left_.Command(t_s, 0.0);
  right_.Command(t_s, 0.0);
  if (on) watchdog_.Feed(t_s);
  return Status::Ok();
}

Status SimulatedBase::CommandVelocity(double t_s, double v_mps, double omega_radps) {
  if (!std::isfinite(v_mps) || !std::isfinite(omega_radps) || !std::isfinite(t_s)) {
    return {ErrorKind::kInvalidArgument, "base velocity command is not finite; not sent"};
  }
  if (!torque_) return {ErrorKind::kNotReady, "base torque is off"};
  const WheelRates w = BaseToWheels(v_mps, omega_radps, options_.geometry);
  left_.Command(t_s, w.left_radps);
  right_.Command(t_s, w.right_radps);
  watchdog_.Feed(t_s);
  return Status::Ok();
}

Status SimulatedBase::Read(double t_s, BaseState* state) {
  const double left = left_.measured_position();
  const double right = right_.measured_position();
  odometry_.Integrate(left - last_left_rad_, right - last_right_rad_, options_.geometry);
  state_.left_wheel_rad += left - last_left_rad_;
  state_.right_wheel_rad += right - last_right_rad_;
  last_left_rad_ = left;
  last_right_rad_ = right;
  const BaseGeometry& g = options_.geometry;
  state_.t_s = t_s;
  state_.left_wheel_radps = left_.rate();
  state_.right_wheel_radps = right_.rate();
  state_.x_m = odometry_.x_m;
  state_.y_m = odometry_.y_m;
  state_.theta_rad = odometry_.theta_rad;
  state_.v_mps = 0.5 * g.wheel_radius_m * (left_.rate() + right_.rate());
  state_.omega_radps = g.wheel_radius_m * (right_.rate() - left_.rate()) / g.track_width_m;
  state_.torque_on = torque_;
  state_.watchdog_stopped = false;
  if (torque_ && watchdog_.Expired(t_s)) {
    left_.Command(t_s, 0.0);
    right_.Command(t_s, 0.0);
    watchdog_.Reset();
    state_.watchdog_stopped = true;
  }
  *state = state_;
  return Status::Ok();
}

void SimulatedBase::Advance(double t_s, double dt_s) {
  left_.Step(t_s, dt_s);
  right_.Step(t_s, dt_s);
}

}  // namespace pantilt::drivers
