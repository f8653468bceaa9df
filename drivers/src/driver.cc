#include "pantilt/drivers/driver.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace pantilt::drivers {
namespace {
bool Fail(std::string* error, const std::string& why) {
  if (error != nullptr) *error = why;
  return false;
}
bool Positive(double x) { return x > 0.0 && std::isfinite(x); }
}  // namespace

bool JointLimits::IsValid(std::string* error) const {
  if (!std::isfinite(min_rad) || !std::isfinite(max_rad) || !(min_rad < max_rad)) {
    return Fail(error, "joint limits need finite min_rad < max_rad");
  }
  if (!Positive(max_rate_radps)) return Fail(error, "max_rate_radps must be positive");
  if (!Positive(max_accel_radps2)) return Fail(error, "max_accel_radps2 must be positive");
  if (!(stop_lookahead_s >= 0.0 && stop_lookahead_s <= 1.0)) {
    return Fail(error, "stop_lookahead_s must be in [0, 1] s");
  }
  return true;
}

bool PanTiltLimits::IsValid(std::string* error) const {
  std::string why;
  if (!pan.IsValid(&why)) return Fail(error, "pan: " + why);
  if (!tilt.IsValid(&why)) return Fail(error, "tilt: " + why);
  return true;
}

bool BaseGeometry::IsValid(std::string* error) const {
  if (!Positive(wheel_radius_m)) return Fail(error, "wheel_radius_m must be positive");
  if (!Positive(track_width_m)) return Fail(error, "track_width_m must be positive");
  if (!Positive(max_wheel_radps)) return Fail(error, "max_wheel_radps must be positive");
  if (!Positive(max_speed_mps)) return Fail(error, "max_speed_mps must be positive");
  if (!Positive(max_yaw_rate_radps)) return Fail(error, "max_yaw_rate_radps must be positive");
  return true;
}

namespace {
// Largest rate r >= 0 with r D + r^2 / (2 a) <= room.
double StoppingRate(double room_rad, double accel_radps2, double lookahead_s) {
  if (!(room_rad > 0.0)) return 0.0;
  const double aD = accel_radps2 * lookahead_s;
  return std::sqrt(aD * aD + 2.0 * accel_radps2 * room_rad) - aD;
}
}  // namespace

double SafeRate(double position_rad, double rate_radps, const JointLimits& limits,
                double present_rate_radps) {
  double rate = std::clamp(rate_radps, -limits.max_rate_radps, limits.max_rate_radps);
  const double lookahead_s = limits.stop_lookahead_s;
  const double present = std::isfinite(present_rate_radps) ? present_rate_radps : 0.0;
  // Travel already committed: the present rate carries on through the servo's dead time and lag.
  const double room_up = limits.max_rad - position_rad - std::max(present, 0.0) * lookahead_s;
  const double room_down = position_rad - limits.min_rad - std::max(-present, 0.0) * lookahead_s;
  const double accel = limits.max_accel_radps2;
  if (rate > 0.0) rate = std::min(rate, StoppingRate(room_up, accel, lookahead_s));
  if (rate < 0.0) rate = std::max(rate, -StoppingRate(room_down, accel, lookahead_s));
  return rate;
}

CommandWatchdog::CommandWatchdog(double timeout_s) : timeout_s_(timeout_s) {
  if (!Positive(timeout_s)) throw std::invalid_argument("command watchdog timeout must be positive");
}

WheelRates BaseToWheels(double v_mps, double omega_radps, const BaseGeometry& g) {
  double scale = 1.0;
  if (std::fabs(v_mps) > g.max_speed_mps) scale = std::min(scale, g.max_speed_mps / std::fabs(v_mps));
  if (std::fabs(omega_radps) > g.max_yaw_rate_radps) {
    scale = std::min(scale, g.max_yaw_rate_radps / std::fabs(omega_radps));
  }
  const double half_track = 0.5 * g.track_width_m;
  WheelRates w{(v_mps - omega_radps * half_track) / g.wheel_radius_m,
               (v_mps + omega_radps * half_track) / g.wheel_radius_m};
  const double biggest = std::max(std::fabs(w.left_radps), std::fabs(w.right_radps)) * scale;
  if (biggest > g.max_wheel_radps) scale *= g.max_wheel_radps / biggest;
  w.left_radps *= scale;
  w.right_radps *= scale;
  return w;
}

void Odometry::Integrate(double d_left_rad, double d_right_rad, const BaseGeometry& g) {
  const double d_left_m = d_left_rad * g.wheel_radius_m;
  const double d_right_m = d_right_rad * g.wheel_radius_m;
  const double ds = 0.5 * (d_left_m + d_right_m);
  const double dtheta = (d_right_m - d_left_m) / g.track_width_m;
  // Midpoint heading: exact for constant wheel rates to second order.
  x_m += ds * std::cos(theta_rad + 0.5 * dtheta);
  y_m += ds * std::sin(theta_rad + 0.5 * dtheta);
  theta_rad += dtheta;
}

}  // namespace pantilt::drivers
