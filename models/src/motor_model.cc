#include "pantilt/models/motor_model.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace pantilt::models {

bool MotorModel::Options::IsValid(std::string* error) const {
  auto fail = [error](const char* why) {
    if (error != nullptr) *error = why;
    return false;
  };
  if (!(max_rate > 0.0) || !std::isfinite(max_rate)) return fail("max rate must be positive");
  if (!(max_accel > 0.0) || !std::isfinite(max_accel)) return fail("max accel must be positive");
  if (!(time_constant_s >= 0.0)) return fail("time constant must be >= 0");
  if (!(latency_s >= 0.0)) return fail("latency must be >= 0");
  if (!(min_position < max_position)) return fail("min position must be below max position");
  if (!(encoder_resolution >= 0.0)) return fail("encoder resolution must be >= 0");
  if (!(command_resolution >= 0.0)) return fail("command resolution must be >= 0");
  return true;
}

MotorModel::MotorModel(const Options& options, double initial_position)
    : options_(options), position_(initial_position) {
  std::string error;
  if (!options_.IsValid(&error)) throw std::invalid_argument("motor model: " + error);
  if (initial_position < options_.min_position || initial_position > options_.max_position) {
    throw std::invalid_argument("motor model: initial position outside the position limits");
  }
}

void MotorModel::Command(double t_s, double rate) {
  if (!std::isfinite(rate)) rate = 0.0;
  if (options_.command_resolution > 0.0) {
    // A command that is a whole number of quanta (what the limit layer sends) stays that number:
    // k * q / q falls just below k for some k (57 of the 0.229 rpm unit), which trunc would cut.
    constexpr double kWholeQuantumTol = 1e-9;
    const double quanta = rate / options_.command_resolution;
    rate = std::trunc(quanta + std::copysign(kWholeQuantumTol, quanta)) *
           options_.command_resolution;
  }
  pending_.push_back({t_s + options_.latency_s, rate});
}

double MotorModel::TargetRate(double t_s) {
  // Small epsilon so that a command issued exactly at a step boundary with zero latency applies
  // in that step despite floating-point time accumulation.
  constexpr double kTimeEpsilon_s = 1e-9;
  while (!pending_.empty() && pending_.front().t_effective_s <= t_s + kTimeEpsilon_s) {
    target_rate_ = pending_.front().rate;
    pending_.pop_front();
  }
  return std::clamp(target_rate_, -options_.max_rate, options_.max_rate);
}

void MotorModel::Step(double t_s, double dt_s) {
  const double target = TargetRate(t_s);
  double desired = target;
  if (options_.time_constant_s > 0.0) {
    const double blend = 1.0 - std::exp(-dt_s / options_.time_constant_s);
    desired = rate_ + (target - rate_) * blend;
  }
  const double max_step = options_.max_accel * dt_s;
  rate_ += std::clamp(desired - rate_, -max_step, max_step);

  position_ += rate_ * dt_s;
  // A hard stop: the joint rests at the limit and loses the velocity pushing into it.
  at_hard_stop_ = position_ >= options_.max_position || position_ <= options_.min_position;
  if (position_ >= options_.max_position) {
    position_ = options_.max_position;
    rate_ = std::min(rate_, 0.0);
  } else if (position_ <= options_.min_position) {
    position_ = options_.min_position;
    rate_ = std::max(rate_, 0.0);
  }
}

double MotorModel::measured_position() const {
  if (options_.encoder_resolution <= 0.0) return position_;
  return std::round(position_ / options_.encoder_resolution) * options_.encoder_resolution;
}

}  // namespace pantilt::models
