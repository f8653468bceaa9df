// One velocity-commanded joint or wheel drive: command latency, first-order lag, rate and
// acceleration limits, optional position limits, encoder quantization. The simulator drives the
// pan, tilt and base through it, and the simulated motor drivers reuse it, so the motor physics
// exists once.
#pragma once

#include <deque>
#include <limits>
#include <string>

namespace pantilt::models {

class MotorModel final {
 public:
  struct Options {
    double max_rate = 1.0;            // |rate| limit (rad/s or m/s)
    double max_accel = 4.0;           // |d rate / dt| limit (rad/s^2 or m/s^2)
    double time_constant_s = 0.02;    // first-order lag from command to rate; 0 = none
    double latency_s = 0.0;           // dead time between a command and its effect
    double min_position = -std::numeric_limits<double>::infinity();
    double max_position = std::numeric_limits<double>::infinity();
    double encoder_resolution = 0.0;  // quantum of the position read-back; 0 = exact
    // Quantum of the rate command (a Dynamixel takes 0.229 rpm steps), rounded towards zero so
    // a command is never exceeded; 0 = exact.
    double command_resolution = 0.0;

    bool IsValid(std::string* error) const;
  };

  explicit MotorModel(const Options& options, double initial_position = 0.0);

  // Queues a rate command issued at time t_s; it takes effect at t_s + latency_s. Non-finite
  // commands are replaced by zero: a motor never receives NaN.
  void Command(double t_s, double rate);
  // Advances the motor from t_s to t_s + dt_s.
  void Step(double t_s, double dt_s);

  double position() const { return position_; }
  double rate() const { return rate_; }
  // The last Step ended on a position limit: the hard stop held the joint there (the limit
  // layer is meant to stop short of it, so each such step is an event worth reporting).
  bool at_hard_stop() const { return at_hard_stop_; }
  // What an encoder reports: the position rounded to the encoder resolution.
  double measured_position() const;
  const Options& options() const { return options_; }

 private:
  struct Pending {
    double t_effective_s;
    double rate;
  };
  double TargetRate(double t_s);

  Options options_;
  std::deque<Pending> pending_;
  double target_rate_ = 0.0;
  double rate_ = 0.0;
  double position_ = 0.0;
  bool at_hard_stop_ = false;
};

}  // namespace pantilt::models
