#include "pantilt/robot/robot_config.h"

#include <algorithm>
#include <cmath>
#include <sstream>
#include <stdexcept>

#include "pantilt/drivers/control_table.h"

namespace pantilt::robot {
namespace {

bool Fail(std::string* error, const std::string& why) {
  if (error != nullptr) *error = why;
  return false;
}

std::string Ms(double s) {
  std::ostringstream out;
  out << s * 1e3 << " ms";
  return out.str();
}

}  // namespace

bool CameraDistortion::IsZero() const {
  return std::all_of(coefficients.begin(), coefficients.end(), [](double c) { return c == 0.0; });
}

bool CameraDistortion::IsValid(std::string* error) const {
  for (double c : coefficients) {
    if (!std::isfinite(c)) return Fail(error, "distortion coefficients must be finite");
  }
  return true;
}

namespace {

// Brown-Conrady on normalized coordinates (OpenCV's model).
void DistortNormalized(const std::array<double, 5>& k, double x, double y, double* xd, double* yd) {
  const double r2 = x * x + y * y;
  const double radial = 1.0 + r2 * (k[0] + r2 * (k[1] + r2 * k[4]));
  *xd = x * radial + 2.0 * k[2] * x * y + k[3] * (r2 + 2.0 * x * x);
  *yd = y * radial + k[2] * (r2 + 2.0 * y * y) + 2.0 * k[3] * x * y;
}

}  // namespace

void CameraDistortion::Distort(const models::PinholeCamera& c, double* u, double* v) const {
  double xd = 0.0, yd = 0.0;
  DistortNormalized(coefficients, (*u - c.cx_px) / c.fx_px, (*v - c.cy_px) / c.fy_px, &xd, &yd);
  *u = c.cx_px + c.fx_px * xd;
  *v = c.cy_px + c.fy_px * yd;
}

void CameraDistortion::Undistort(const models::PinholeCamera& c, double* u, double* v) const {
  if (IsZero()) return;
  const double xd = (*u - c.cx_px) / c.fx_px, yd = (*v - c.cy_px) / c.fy_px;
  double x = xd, y = yd;
  for (int i = 0; i < 50; ++i) {  // x <- x - (distort(x) - xd): converges for mild distortion
    double px = 0.0, py = 0.0;
    DistortNormalized(coefficients, x, y, &px, &py);
    const double dx = px - xd, dy = py - yd;
    x -= dx;
    y -= dy;
    if (std::abs(dx) + std::abs(dy) < 1e-14) break;
  }
  *u = c.cx_px + c.fx_px * x;
  *v = c.cy_px + c.fy_px * y;
}

bool BaseWheels::IsValid(std::string* error) const {
  if (!(wheel_radius_m > 0.0) || !std::isfinite(wheel_radius_m)) {
    return Fail(error, "wheel_radius_m must be positive");
  }
  if (!(track_m > 0.0) || !std::isfinite(track_m)) return Fail(error, "track_m must be positive");
  if (!(wheel_speed_headroom >= 1.0) || !std::isfinite(wheel_speed_headroom)) {
    return Fail(error, "wheel_speed_headroom must be >= 1 (the wheels must reach full speed)");
  }
  return true;
}

RigSpec::RigSpec() {
  // The limit layer's defaults are the joints' and drives' rate, acceleration and range.
  const control::CommandLimits limits;
  const drivers::DynamixelPanTilt::Options head;
  const drivers::DynamixelBase::Options base;
  base_speed.max_rate = limits.base_speed.max_rate;
  base_speed.max_accel = limits.base_speed.max_accel;
  base_speed.time_constant_s = 0.05;
  base_speed.latency_s = 0.02;
  base_yaw.max_rate = limits.base_yaw.max_rate;
  base_yaw.max_accel = limits.base_yaw.max_accel;
  base_yaw.time_constant_s = 0.05;
  base_yaw.latency_s = 0.02;
  pan.max_rate = limits.pan.max_rate;
  pan.max_accel = limits.pan.max_accel;
  pan.time_constant_s = 0.02;
  pan.latency_s = 0.01;
  pan.min_position = limits.pan_min_rad;
  pan.max_position = limits.pan_max_rad;
  pan.encoder_resolution = 2.0 * M_PI / drivers::xseries::kTicksPerRev;
  pan.command_resolution = drivers::xseries::kVelocityUnit_rpm * 2.0 * M_PI / 60.0;  // 0.229 rpm
  pan.id = head.pan_id;
  pan.mode = JointMode::kVelocity;
  tilt = pan;
  tilt.max_rate = limits.tilt.max_rate;
  tilt.max_accel = limits.tilt.max_accel;
  tilt.min_position = limits.tilt_min_rad;
  tilt.max_position = limits.tilt_max_rad;
  tilt.id = head.tilt_id;
  wheels.left_id = base.left_id;
  wheels.right_id = base.right_id;
  wheels.left_direction = base.left_direction;
  wheels.right_direction = base.right_direction;
}


double DefaultCommandTimeout_s(double control_hz) { return std::max(0.1, 4.0 / control_hz); }

namespace {

// The servo's Bus Watchdog counts 20 ms units; at least the drivers' default, and at least three
// periods so that one late command does not trip it.
double DefaultBusWatchdog_s(double control_hz) {
  constexpr double kUnit_s = drivers::xseries::kBusWatchdogUnit_s;
  const double three_periods_s = std::ceil(3.0 / control_hz / kUnit_s - 1e-9) * kUnit_s;
  return std::min(2.54, std::max(drivers::DxlSafetyOptions{}.bus_watchdog_s, three_periods_s));
}

}  // namespace

void RobotConfig::Derive() {
  const models::ImageErrorModel model = ControllerModelFor(*this);
  controller.servo.model = model;
  controller.limits = CommandLimitsFor(*this);
  controller.mpc.problem.model = model;
  controller.mpc.problem.limits = controller.limits;
  controller.mpc.fallback_gains = controller.servo.gains;
  controller.drift.model = model;
  controller.height.camera = camera;
  controller.height.mount_height_m = rig.mount_height_m;
  controller.height.mount_offsets = rig.mount_offsets;
  if (!bus.command_timeout_given) bus.safety.command_timeout_s = DefaultCommandTimeout_s(control_hz);
  if (!bus.watchdog_given) bus.safety.bus_watchdog_s = DefaultBusWatchdog_s(control_hz);
}

bool RobotConfig::IsValid(std::string* error) const {
  std::string why;
  if (!(control_hz > 0.0) || !std::isfinite(control_hz)) {
    return Fail(error, "rates.control_hz must be positive");
  }
  if (!camera.IsValid(&why)) return Fail(error, "camera: " + why);
  if (!distortion.IsValid(&why)) return Fail(error, "camera: " + why);
  if (!(H_px > 0.0)) return Fail(error, "target.H_px must be positive");
  if (!(rig.mount_height_m > 0.0)) return Fail(error, "robot.mount_height_m must be positive");
  if (!rig.mount_offsets.IsValid(&why)) return Fail(error, "robot.mount_offsets." + why);
  if (!(rig.mount_height_m - rig.mount_offsets.optical_up_m > 0.0)) {
    return Fail(error, "robot.mount_offsets.optical_up_m puts the tilt axis below the ground "
                       "(robot.mount_height_m is the optical centre's height at tilt 0)");
  }
  for (const models::MotorModel::Options* m : rig.Motors()) {
    if (!m->IsValid(&why)) return Fail(error, "robot motor: " + why);
  }
  const auto& init = rig.initial;
  if (init.alpha_rad < rig.pan.min_position || init.alpha_rad > rig.pan.max_position ||
      init.beta_rad < rig.tilt.min_position || init.beta_rad > rig.tilt.max_position) {
    return Fail(error, "robot.initial pan/tilt lie outside the joint limits");
  }
  if (!rig.wheels.IsValid(&why)) return Fail(error, "robot.base: " + why);
  if (rig.pan.mode != rig.tilt.mode) {
    return Fail(error, "robot.pan.mode and robot.tilt.mode must agree (one driver runs both joints)");
  }
  try {
    models::HeightConstraint::FromBody(models::PersonBody{controller.assumed_person_height_m},
                                       rig.mount_height_m);
  } catch (const std::invalid_argument& e) {
    return Fail(error, e.what());
  }
  // eq10 at every tilt: a lens ahead of the tilt axis rises as the head tilts up, and must stay
  // below the assumed person's centre.
  const double max_rise_m = models::MaxLensRise_m(rig.mount_offsets, rig.tilt.min_position,
                                                  rig.tilt.max_position);
  if (!(rig.mount_height_m + max_rise_m <
        models::PersonBody{controller.assumed_person_height_m}.centre_height_m())) {
    return Fail(error, "robot.mount_offsets: within the tilt limits the optical centre rises to " +
                           std::to_string(rig.mount_height_m + max_rise_m) +
                           " m, not below the assumed person's centre");
  }
  const auto& c = controller;
  if (!c.servo.IsValid(&why)) return Fail(error, "controller.servo: " + why);
  if (!c.limits.IsValid(&why)) return Fail(error, "controller limits: " + why);
  if (!c.mpc.IsValid(&why)) return Fail(error, "mpc: " + why);
  // Checked whether on or not: a value that is wrong is wrong before someone switches it on.
  if (!c.drift.IsValid(&why)) return Fail(error, "controller.estimation (drift): " + why);
  if (!c.height.IsValid(&why)) return Fail(error, "controller.estimation (height): " + why);
  // Periods against the control rate (the MPC's deadline and stage length are control's rules,
  // checked in c.mpc.IsValid above): a watchdog shorter than two periods stops the robot
  // between two good commands.
  const double period_s = control_period_s();
  if (!bus.safety.IsValid(&why)) return Fail(error, "bus: " + why);
  if (!bus.bus.IsValid(&why)) return Fail(error, "bus: " + why);
  if (!(bus.safety.command_timeout_s >= 2.0 * period_s)) {
    return Fail(error, "bus.command_timeout_s = " + Ms(bus.safety.command_timeout_s) +
                           " is shorter than two control periods (" + Ms(2.0 * period_s) +
                           " at rates.control_hz): the robot would stop between good commands");
  }
  if (!(bus.safety.bus_watchdog_s >= 2.0 * period_s)) {
    return Fail(error, "bus.watchdog_s = " + Ms(bus.safety.bus_watchdog_s) +
                           " is shorter than two control periods (" + Ms(2.0 * period_s) +
                           " at rates.control_hz): the servos would stop between good commands");
  }
  if (!(bus.baud_bps > 0)) return Fail(error, "bus.baud_bps must be positive");
  return true;
}

bool RobotConfig::FitsDynamixel(std::string* error) const {
  std::string why;
  if (!IsValid(error)) return false;
  if (!PanTiltOptionsFor(*this).IsValid(&why)) return Fail(error, "robot (pan-tilt driver): " + why);
  if (!BaseOptionsFor(*this).IsValid(&why)) return Fail(error, "robot.base (base driver): " + why);
  return true;
}

control::estimation::PersonPredictorOptions PersonPredictorOptionsFor(const RobotConfig& r) {
  control::estimation::PersonPredictorOptions o;
  o.camera = r.camera;
  o.mount_height_m = r.rig.mount_height_m;
  o.mount_offsets = r.rig.mount_offsets;
  o.body.height_m = r.controller.assumed_person_height_m;
  return o;
}

control::CommandLimits CommandLimitsFor(const RobotConfig& r) {
  control::CommandLimits l = r.controller.limits;  // its policies
  l.base_speed = {r.rig.base_speed.max_rate, r.rig.base_speed.max_accel};
  l.base_yaw = {r.rig.base_yaw.max_rate, r.rig.base_yaw.max_accel};
  l.pan = {r.rig.pan.max_rate, r.rig.pan.max_accel};
  l.tilt = {r.rig.tilt.max_rate, r.rig.tilt.max_accel};
  l.pan_min_rad = r.rig.pan.min_position;
  l.pan_max_rad = r.rig.pan.max_position;
  l.tilt_min_rad = r.rig.tilt.min_position;
  l.tilt_max_rad = r.rig.tilt.max_position;
  l.control_period_s = r.control_period_s();
  // The limit layer hands the drivers whole rate quanta and carries the rest (sigma-delta).
  l.pan_rate_quantum_radps = r.rig.pan.command_resolution;
  l.tilt_rate_quantum_radps = r.rig.tilt.command_resolution;
  return l;
}

models::ImageErrorModel ControllerModelFor(const RobotConfig& r) {
  models::ImageErrorModel m;
  m.camera = r.camera;
  m.H_px = r.H_px;
  m.height = models::HeightConstraint::FromBody(
      models::PersonBody{r.controller.assumed_person_height_m}, r.rig.mount_height_m);
  m.mount = r.rig.mount_offsets;
  return m;
}

namespace {

// A commanded rate lasts until the next command, then the servo's dead time and lag pass before
// braking at max accel shows.
drivers::JointLimits JointLimitsOf(const JointSpec& j, double control_hz) {
  return {j.min_position, j.max_position, j.max_rate, j.max_accel,
          1.0 / control_hz + j.latency_s + j.time_constant_s};
}

}  // namespace

drivers::DynamixelPanTilt::Options PanTiltOptionsFor(const RobotConfig& r) {
  drivers::DynamixelPanTilt::Options head;
  head.pan_id = r.rig.pan.id;
  head.tilt_id = r.rig.tilt.id;
  head.mode = r.rig.pan.mode == JointMode::kVelocity
                  ? drivers::DynamixelPanTilt::JointMode::kVelocity
                  : drivers::DynamixelPanTilt::JointMode::kPosition;
  head.limits.pan = JointLimitsOf(r.rig.pan, r.control_hz);
  head.limits.tilt = JointLimitsOf(r.rig.tilt, r.control_hz);
  head.safety = r.bus.safety;
  return head;
}

drivers::BaseGeometry GeometryFor(const RobotConfig& r) {
  drivers::BaseGeometry g;
  const BaseWheels& w = r.rig.wheels;
  g.wheel_radius_m = w.wheel_radius_m;
  g.track_width_m = w.track_m;
  g.max_speed_mps = r.rig.base_speed.max_rate;
  g.max_yaw_rate_radps = r.rig.base_yaw.max_rate;
  // The wheels may spin as fast as the faster of full speed and full yaw rate needs.
  g.max_wheel_radps = std::max(g.max_speed_mps, 0.5 * g.track_width_m * g.max_yaw_rate_radps) /
                      g.wheel_radius_m * w.wheel_speed_headroom;
  return g;
}

drivers::DynamixelBase::Options BaseOptionsFor(const RobotConfig& r) {
  drivers::DynamixelBase::Options base;
  base.left_id = r.rig.wheels.left_id;
  base.right_id = r.rig.wheels.right_id;
  base.left_direction = r.rig.wheels.left_direction;
  base.right_direction = r.rig.wheels.right_direction;
  base.geometry = GeometryFor(r);
  base.safety = r.bus.safety;
  return base;
}

const char* ToString(JointMode mode) {
  return mode == JointMode::kVelocity ? "velocity" : "position";
}

const char* ToString(LatencyCompensation mode) {
  switch (mode) {
    case LatencyCompensation::kOff: return "off";
    case LatencyCompensation::kMpc: return "mpc";
    case LatencyCompensation::kOn: return "on";
  }
  return "unknown";
}

bool CompensatesLatency(const ControllerSpec& spec, const std::string& controller_name) {
  switch (spec.latency_compensation) {
    case LatencyCompensation::kOff: return false;
    case LatencyCompensation::kOn: return true;
    case LatencyCompensation::kMpc: return controller_name.rfind("mpc", 0) == 0;
  }
  return false;
}

}  // namespace pantilt::robot
