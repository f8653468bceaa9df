// RobotConfig: everything about the robot that a run needs, simulated or real: the camera, each
// joint, the base, the bus, the control rate and the controllers' own Options structs. Read from
// a robot file (robot/robots/*.yaml) or from the robot part of a scenario (robot_loader.h); every
// key, its default and its unit are listed in robot/README.md.
//
// Defaults live once: a value the controllers or drivers own (gains, horizon, margins, limits,
// estimator noise, safety periods) is the default of their Options struct; what only the robot
// layer knows (motor dynamics, servo ids, wheel geometry) is set in RigSpec's constructor and
// RobotConfig's member initializers below. Values derived from others (the controllers' error
// model, the limit layer's limits, the drivers' joint limits and timeouts) are filled in by
// Derive(), never read.
#pragma once

#include <array>
#include <cstdint>
#include <string>

#include "pantilt/control/command_limiter.h"
#include "pantilt/control/estimation/image_drift_estimator.h"
#include "pantilt/control/estimation/person_height_estimator.h"
#include "pantilt/control/mpc/mpc_controller.h"
#include "pantilt/control/servo_law.h"
#include "pantilt/drivers/dxl_bus.h"
#include "pantilt/drivers/dynamixel.h"
#include "pantilt/models/camera.h"
#include "pantilt/models/frames.h"
#include "pantilt/models/image_dynamics.h"
#include "pantilt/models/motor_model.h"

namespace pantilt::robot {

// Brown-Conrady lens distortion in OpenCV's order [k1, k2, p1, p2, k3]; all zero: an ideal
// pinhole. The box corners the tracker reports are undistorted with it before they reach a
// controller (the controllers' model is the ideal pinhole of `camera`).
struct CameraDistortion {
  std::array<double, 5> coefficients{0.0, 0.0, 0.0, 0.0, 0.0};
  bool IsZero() const;
  bool IsValid(std::string* error) const;
  // Where the lens puts an ideal pinhole pixel, and back (fixed-point iteration, to 1e-9 px
  // inside the image for the distortions real lenses have).
  void Distort(const models::PinholeCamera& camera, double* u_px, double* v_px) const;
  void Undistort(const models::PinholeCamera& camera, double* u_px, double* v_px) const;
};

enum class JointMode { kVelocity, kPosition };

// Which controllers get latency compensation (control::LatencyCompensatingController): a box
// older than the control step predicted to now through the encoder and odometry history.
// kMpc, the default: the MPC plans from its initial state, and a stale one makes its plans
// overshoot (200-seed soak: Ipopt's person out of image 0.28 % -> 0.08 %; seed 220 RMS e_v
// 68.6 -> 1.5 px), while the reference law gains little or loses (README, latency table) and
// stays the paper's.
enum class LatencyCompensation { kOff, kMpc, kOn };

// One pan or tilt joint: its servo on the bus and its motion (limits in min/max_position, rad;
// rate and acceleration limits; command resolution; encoder resolution; lag and dead time).
struct JointSpec : models::MotorModel::Options {
  std::uint8_t id = 0;
  JointMode mode = JointMode::kVelocity;
};

// The wheeled base: its two drives as the controllers see them (V_r and omega_r) and the wheels
// that realise them.
struct BaseWheels {
  // 0.1 m wheels 0.4 m apart reach 0.8 m/s at about 80 rpm, within an XM430's velocity range.
  double wheel_radius_m = 0.1;
  double track_m = 0.4;  // wheel separation
  // Ids and directions default to the drivers' (DynamixelBase::Options): set in RigSpec().
  std::uint8_t left_id = 0;
  std::uint8_t right_id = 0;
  int left_direction = 0;   // +1: the servo's positive rotation drives its wheel forward
  int right_direction = 0;  // -1: mirrored mounting
  // The wheels may spin this much faster than full speed or full yaw rate alone needs, so that a
  // command at both limits is not cut by the wheel limit first.
  double wheel_speed_headroom = 1.05;

  bool IsValid(std::string* error) const;
};

struct RigSpec {
  double mount_height_m = 0.7;     // optical centre above the ground at tilt 0
  models::MountOffsets mount_offsets;  // pan axis off the robot origin, lens off the tilt axis
  models::RigPose<double> initial;  // start pose (the simulator's world, the odometry origin)
  models::MotorModel::Options base_speed;  // V_r, m/s
  models::MotorModel::Options base_yaw;    // omega_r, rad/s
  JointSpec pan;                           // alpha, rad
  JointSpec tilt;                          // beta, rad
  BaseWheels wheels;

  RigSpec();
  models::CameraMount mount() const { return {mount_height_m, mount_offsets}; }
  // The four drives, for code that treats them alike: base speed, base yaw, pan, tilt.
  std::array<models::MotorModel::Options*, 4> Motors() {
    return {&base_speed, &base_yaw, &pan, &tilt};
  }
  std::array<const models::MotorModel::Options*, 4> Motors() const {
    return {&base_speed, &base_yaw, &pan, &tilt};
  }
};

// The serial bus and the safety periods. Zero for a period means "derive it from the control
// rate" (Derive() fills it in); a value given must fit the rate (RobotConfig::IsValid).
struct BusSpec {
  std::string port;  // empty: none configured (follow_robot takes --port or --dry-run)
  int baud_bps = 1000000;
  drivers::DxlBus::Options bus;          // latency margin on every reply
  drivers::DxlSafetyOptions safety;      // host command timeout and servo Bus Watchdog
  bool command_timeout_given = false;    // bus.command_timeout_s was set (else derived)
  bool watchdog_given = false;           // bus.watchdog_s was set (else the drivers' default)
};

// The controllers: the Options structs they are built from. Derive() sets the parts that follow
// from the rest of the robot (error model, limits, fallback gains).
struct ControllerSpec {
  // The height the controllers assume for lambda1, lambda2 (a simulated person's true height is
  // the world's business).
  double assumed_person_height_m = 1.8;
  control::ServoLaw::Options servo;
  // The limit layer: its policies are read (saturation, lost target, image margin); rates,
  // accelerations, joint ranges and the period come from the joints and the control rate.
  control::CommandLimits limits;
  control::mpc::MpcControllerOptions mpc;
  LatencyCompensation latency_compensation = LatencyCompensation::kMpc;
  // Online estimation (off by default, so the reference law stays the paper's).
  bool drift_feedforward = false;
  bool estimate_height = false;
  control::estimation::ImageDriftEstimator::Options drift;
  control::estimation::PersonHeightEstimator::Options height;
};

struct RobotConfig {
  std::string robot_source;  // the robot file it came from, or "" for the built-in defaults
  double control_hz = 40.0;  // the tracker's rate in the paper
  models::PinholeCamera camera;
  CameraDistortion distortion;
  double H_px = 100.0;  // target half box height, eq6
  RigSpec rig;
  BusSpec bus;
  ControllerSpec controller;

  double control_period_s() const { return 1.0 / control_hz; }

  // Fills in everything derived: the controllers' error models, the limit layer's limits (also
  // the MPC's), the MPC deadline, the fallback gains, the drivers' joint limits and timeouts.
  // Idempotent. The readers call it; code that changes a RobotConfig by hand calls it again.
  void Derive();
  // The rules that span parts (rates against periods, start pose inside the limits, the person
  // model above the camera) and every part's own IsValid. Call after Derive().
  bool IsValid(std::string* error) const;
  // IsValid, and the Dynamixel drivers accept it (distinct ids, rates within the X-series
  // velocity range, position-mode limits within one turn). Robot files must; a simulated rig
  // driven by the motor models need not.
  bool FitsDynamixel(std::string* error) const;
};

// The host command timeout when bus.command_timeout_s is not given: four periods, at least
// 0.1 s (a late frame or two must not stop the robot).
double DefaultCommandTimeout_s(double control_hz);

// The limit layer's limits, taken from the rig's joints so that both agree.
control::CommandLimits CommandLimitsFor(const RobotConfig& config);
// The lost-person predictor the limit layer gets: this camera and mount, the assumed height.
control::estimation::PersonPredictorOptions PersonPredictorOptionsFor(const RobotConfig& config);
// The error model a controller uses: the camera and H with the *assumed* height.
models::ImageErrorModel ControllerModelFor(const RobotConfig& config);
// The drivers' options for this robot (ids, modes, joint limits, geometry, timeouts).
drivers::DynamixelPanTilt::Options PanTiltOptionsFor(const RobotConfig& config);
drivers::DynamixelBase::Options BaseOptionsFor(const RobotConfig& config);
drivers::BaseGeometry GeometryFor(const RobotConfig& config);

const char* ToString(JointMode mode);
const char* ToString(LatencyCompensation mode);
// Whether the controller of this name (controller_factory.h) runs latency-compensated.
bool CompensatesLatency(const ControllerSpec& spec, const std::string& controller_name);

}  // namespace pantilt::robot
