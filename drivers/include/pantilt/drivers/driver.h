// Motor-driver interfaces for the pan-tilt head and the differential base, with the safety
// helpers every implementation shares.
//
// Time: every call takes t_s, the caller's monotonic time in seconds. No implementation reads a
// clock for its logic (the host command watchdog, soft limits, odometry), so the simulator can
// step the simulated twins deterministically and tests can step the real drivers against an
// emulator in virtual time. A control cycle is Read(t_s) then one Command*(t_s).
#pragma once

#include <string>

#include "pantilt/drivers/status.h"

namespace pantilt::drivers {

struct JointLimits {
  double min_rad = -2.6;
  double max_rad = 2.6;
  double max_rate_radps = 2.0;
  double max_accel_radps2 = 8.0;  // used to slow down before a limit
  // How long a commanded rate lasts before braking can begin: the gap to the next command plus
  // the servo's dead time and lag time constant. A servo in velocity mode has no stop of its
  // own, so braking planned without this runs past the limit (by about rate x lookahead).
  double stop_lookahead_s = 0.05;

  bool IsValid(std::string* error) const;
};

struct PanTiltLimits {
  JointLimits pan;
  JointLimits tilt{-0.5, 1.0, 2.0, 8.0};

  bool IsValid(std::string* error) const;
};

struct PanTiltState {
  double t_s = 0.0;
  double pan_rad = 0.0, tilt_rad = 0.0;
  double pan_rate_radps = 0.0, tilt_rate_radps = 0.0;
  bool torque_on = false;
  bool watchdog_stopped = false;  // the host command watchdog zeroed the motion this cycle
};

class PanTiltDriver {
 public:
  virtual ~PanTiltDriver() = default;
  // Configures the joints (limits, modes, watchdogs) with torque off; reads the state.
  virtual Status Start(double t_s) = 0;
  virtual Status SetTorque(double t_s, bool on) = 0;
  // Rates are clamped to the limits and never drive further into a position limit; a
  // non-finite value is refused (kInvalidArgument) and nothing is sent. When the last good
  // reading is older than the command timeout, the limits cannot be judged: zero is sent and
  // kNotReady returned.
  virtual Status CommandRates(double t_s, double pan_radps, double tilt_radps) = 0;
  // Positions outside the limits or non-finite are refused.
  virtual Status CommandPositions(double t_s, double pan_rad, double tilt_rad) = 0;
  // Reads the joints; when no fresh command came within the watchdog time, commands zero.
  virtual Status Read(double t_s, PanTiltState* state) = 0;
  virtual const PanTiltLimits& limits() const = 0;
  // Ok, or the latched fault (hardware error, lost port) that refuses commands until Recover.
  virtual Status status() const = 0;
  // Explicit recovery: reboots servos that latched a hardware error, reopens a lost port, and
  // runs Start again. Torque stays off.
  virtual Status Recover(double t_s) = 0;
};

struct BaseState {
  double t_s = 0.0;
  double left_wheel_rad = 0.0, right_wheel_rad = 0.0;  // accumulated, forward positive
  double left_wheel_radps = 0.0, right_wheel_radps = 0.0;
  double x_m = 0.0, y_m = 0.0, theta_rad = 0.0;  // odometry pose since Start
  double v_mps = 0.0, omega_radps = 0.0;         // from the measured wheel rates
  bool torque_on = false;
  bool watchdog_stopped = false;
};

struct BaseGeometry {
  double wheel_radius_m = 0.033;
  double track_width_m = 0.16;
  double max_wheel_radps = 6.0;
  double max_speed_mps = 0.8;
  double max_yaw_rate_radps = 2.5;

  bool IsValid(std::string* error) const;
};

class BaseDriver {
 public:
  virtual ~BaseDriver() = default;
  virtual Status Start(double t_s) = 0;
  virtual Status SetTorque(double t_s, bool on) = 0;
  // V_r and omega_r; clamped to the geometry's limits keeping the curvature; non-finite refused.
  virtual Status CommandVelocity(double t_s, double v_mps, double omega_radps) = 0;
  virtual Status Read(double t_s, BaseState* state) = 0;
  virtual const BaseGeometry& geometry() const = 0;
  virtual Status status() const = 0;
  virtual Status Recover(double t_s) = 0;
};

// --- shared safety and kinematics -------------------------------------------------------

// Clamps a rate to the joint's limits: at most max rate, and towards a position limit at most
// the rate r that still stops at the limit when it lasts stop_lookahead_s (D) and the joint
// then brakes at max accel (a): r D + r^2 / (2 a) <= room, where room is what is left after the
// joint's present rate has also run for D. Zero at or beyond the limit.
double SafeRate(double position_rad, double rate_radps, const JointLimits& limits,
                double present_rate_radps = 0.0);

// Host command watchdog: expires when no fresh command came within timeout_s.
class CommandWatchdog final {
 public:
  explicit CommandWatchdog(double timeout_s);  // throws if timeout_s <= 0
  void Feed(double t_s) { last_t_s_ = t_s; fed_ = true; }
  void Reset() { fed_ = false; }
  bool Expired(double t_s) const { return fed_ && t_s - last_t_s_ > timeout_s_; }
  double timeout_s() const { return timeout_s_; }

 private:
  double timeout_s_;
  double last_t_s_ = 0.0;
  bool fed_ = false;
};

struct WheelRates {
  double left_radps = 0.0, right_radps = 0.0;
};
// (V_r, omega_r) -> wheel rates, scaled down together so that every limit holds.
WheelRates BaseToWheels(double v_mps, double omega_radps, const BaseGeometry& geometry);

// Dead reckoning from wheel angle increments (forward positive, radians).
struct Odometry {
  double x_m = 0.0, y_m = 0.0, theta_rad = 0.0;
  void Integrate(double d_left_rad, double d_right_rad, const BaseGeometry& geometry);
};

}  // namespace pantilt::drivers
