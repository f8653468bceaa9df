#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "pantilt/robot/controller_factory.h"
#include "pantilt/robot/readings.h"
#include "pantilt/robot/robot_loader.h"

namespace pantilt::robot {
namespace {

using ::testing::HasSubstr;

RobotConfig Defaults() {
  RobotConfig c;
  c.Derive();
  return c;
}

std::string ErrorOf(const std::string& yaml, const std::vector<std::string>& overrides = {}) {
  try {
    ConfigSection root = ConfigSection::LoadString(yaml, "robot.yaml", overrides);
    RobotConfig c;
    ReadRobotConfig(root, &c, true);
    root.RejectUnknownKeys();
  } catch (const ConfigError& e) {
    return e.what();
  }
  return "";
}

void ExpectSameMotor(const models::MotorModel::Options& a, const models::MotorModel::Options& b,
                     const char* which) {
  EXPECT_EQ(a.max_rate, b.max_rate) << which;
  EXPECT_EQ(a.max_accel, b.max_accel) << which;
  EXPECT_EQ(a.time_constant_s, b.time_constant_s) << which;
  EXPECT_EQ(a.latency_s, b.latency_s) << which;
  EXPECT_EQ(a.min_position, b.min_position) << which;
  EXPECT_EQ(a.max_position, b.max_position) << which;
  EXPECT_EQ(a.encoder_resolution, b.encoder_resolution) << which;
  EXPECT_EQ(a.command_resolution, b.command_resolution) << which;
}

// The shipped default.yaml documents the built-in defaults; it must say what the code does.
TEST(RobotFiles, TheDefaultRigFileIsTheBuiltInDefaults) {
  const RobotConfig f = LoadRobotConfig("default", {});
  const RobotConfig d = Defaults();
  EXPECT_EQ(f.control_hz, d.control_hz);
  EXPECT_EQ(f.camera.fx_px, d.camera.fx_px);
  EXPECT_EQ(f.camera.fy_px, d.camera.fy_px);
  EXPECT_EQ(f.camera.cx_px, d.camera.cx_px);
  EXPECT_EQ(f.camera.cy_px, d.camera.cy_px);
  EXPECT_EQ(f.camera.width_px, d.camera.width_px);
  EXPECT_EQ(f.camera.height_px, d.camera.height_px);
  EXPECT_EQ(f.distortion.coefficients, d.distortion.coefficients);
  EXPECT_EQ(f.H_px, d.H_px);
  EXPECT_EQ(f.rig.mount_height_m, d.rig.mount_height_m);
  EXPECT_TRUE(f.rig.mount_offsets.IsZero());
  EXPECT_TRUE(d.rig.mount_offsets.IsZero());
  ExpectSameMotor(f.rig.base_speed, d.rig.base_speed, "base_speed");
  ExpectSameMotor(f.rig.base_yaw, d.rig.base_yaw, "base_yaw");
  ExpectSameMotor(f.rig.pan, d.rig.pan, "pan");
  ExpectSameMotor(f.rig.tilt, d.rig.tilt, "tilt");
  EXPECT_EQ(f.rig.pan.id, d.rig.pan.id);
  EXPECT_EQ(f.rig.tilt.id, d.rig.tilt.id);
  EXPECT_EQ(f.rig.pan.mode, d.rig.pan.mode);
  EXPECT_EQ(f.rig.tilt.mode, d.rig.tilt.mode);
  const BaseWheels &fw = f.rig.wheels, &dw = d.rig.wheels;
  EXPECT_EQ(fw.wheel_radius_m, dw.wheel_radius_m);
  EXPECT_EQ(fw.track_m, dw.track_m);
  EXPECT_EQ(fw.left_id, dw.left_id);
  EXPECT_EQ(fw.right_id, dw.right_id);
  EXPECT_EQ(fw.left_direction, dw.left_direction);
  EXPECT_EQ(fw.right_direction, dw.right_direction);
  EXPECT_EQ(fw.wheel_speed_headroom, dw.wheel_speed_headroom);
  EXPECT_EQ(f.bus.port, d.bus.port);
  EXPECT_EQ(f.bus.baud_bps, d.bus.baud_bps);
  EXPECT_EQ(f.bus.bus.timeout_margin_s, d.bus.bus.timeout_margin_s);
  EXPECT_EQ(f.bus.safety.command_timeout_s, d.bus.safety.command_timeout_s);
  EXPECT_EQ(f.bus.safety.bus_watchdog_s, d.bus.safety.bus_watchdog_s);
  // The controllers' parameters as they report them (gains, limits, horizon, weights, solver).
  for (const char* name : {"servo", "mpc"}) {
    const auto a = MakeController(name, f)->Parameters();
    const auto b = MakeController(name, d)->Parameters();
    ASSERT_EQ(a.size(), b.size()) << name;
    for (std::size_t i = 0; i < a.size(); ++i) {
      EXPECT_EQ(a[i].first, b[i].first) << name;
      EXPECT_EQ(a[i].second, b[i].second) << name << " " << a[i].first;
    }
  }
  const auto& fm = f.controller.mpc.problem.weights;
  const auto& dm = d.controller.mpc.problem.weights;
  for (double control::mpc::MpcWeights::*w :
       {&control::mpc::MpcWeights::q_e_u_per_px2, &control::mpc::MpcWeights::q_alpha_per_rad2,
        &control::mpc::MpcWeights::terminal_scale, &control::mpc::MpcWeights::r_V_per_mps2,
        &control::mpc::MpcWeights::s_omega_beta_per_radps2,
        &control::mpc::MpcWeights::fov_slack_l1_per_px,
        &control::mpc::MpcWeights::joint_slack_l2_per_rad2}) {
    EXPECT_EQ(fm.*w, dm.*w);
  }
  EXPECT_EQ(f.controller.height.pixel_std_px, d.controller.height.pixel_std_px);
  EXPECT_EQ(f.controller.drift.measurement_std_px, d.controller.height.pixel_std_px);
  EXPECT_EQ(f.controller.height.prior_height_m, d.controller.height.prior_height_m);
  EXPECT_EQ(f.controller.height.prior_height_std_m, d.controller.height.prior_height_std_m);
}

TEST(RobotFiles, TheTurtleBotFileDescribesItsBaseAndHead) {
  const RobotConfig c = LoadRobotConfig("turtlebot3-xl430", {});
  EXPECT_EQ(c.rig.wheels.wheel_radius_m, 0.033);
  EXPECT_EQ(c.rig.wheels.track_m, 0.16);
  const drivers::DynamixelPanTilt::Options head = PanTiltOptionsFor(c);
  EXPECT_EQ(head.pan_id, 11);
  EXPECT_EQ(head.tilt_id, 12);
  EXPECT_EQ(head.mode, drivers::DynamixelPanTilt::JointMode::kVelocity);
  const drivers::DynamixelBase::Options base = BaseOptionsFor(c);
  EXPECT_EQ(base.left_id, 1);
  EXPECT_EQ(base.right_id, 2);
  // The wheel limit: full speed or full yaw rate, whichever needs more, with the headroom.
  EXPECT_NEAR(base.geometry.max_wheel_radps, std::max(0.22, 0.5 * 0.16 * 2.84) / 0.033 * 1.05,
              1e-12);
  EXPECT_FALSE(c.distortion.IsZero());
  EXPECT_EQ(c.bus.port, "/dev/ttyUSB0");
  EXPECT_EQ(c.rig.mount_offsets.pan_axis_forward_m, -0.032);
  EXPECT_EQ(c.controller.servo.model.mount.pan_axis_forward_m, -0.032);
  for (const auto& name : ControllerNames()) EXPECT_NO_THROW(MakeController(name, c)) << name;
}

TEST(RobotFiles, EveryShippedRobotLoads) {
  const auto names = ListRobots();
  EXPECT_THAT(names, ::testing::Contains(std::string("default")));
  EXPECT_THAT(names, ::testing::Contains(std::string("turtlebot3-xl430")));
  for (const auto& n : names) EXPECT_NO_THROW(LoadRobotConfig(n, {})) << n;
}

TEST(RobotLoader, ARobotFileHoldsOnlyRobotKeys) {
  const std::string path =
      (std::filesystem::temp_directory_path() / "pantilt_robot_test_bad.yaml").string();
  std::ofstream(path) << "camera: {fx_px: 300}\nperson: {height_m: 1.7}\n";
  try {
    LoadRobotConfig(path, {});
    FAIL() << "expected an error";
  } catch (const ConfigError& e) {
    EXPECT_THAT(e.what(), HasSubstr(path + ":2: unknown key 'person'"));
  }
  std::remove(path.c_str());
}

TEST(RobotLoader, EachRuleIsReportedAtItsKey) {
  EXPECT_THAT(ErrorOf("robot:\n  base: {wheel_radius_m: 0}\n"),
              HasSubstr("robot.yaml:2: key 'robot.base.wheel_radius_m'"));
  EXPECT_THAT(ErrorOf("robot:\n  base:\n    left_id: 7\n    right_id: 7\n"),
              HasSubstr("key 'robot.base.right_id'"));
  EXPECT_THAT(ErrorOf("robot:\n  pan: {mode: position}\n"),
              HasSubstr("robot.yaml:2: key 'robot.pan.mode'"));
  EXPECT_THAT(ErrorOf("robot:\n  tilt: {id: 300}\n"), HasSubstr("a Dynamixel id is 0..252"));
  EXPECT_THAT(ErrorOf("camera: {distortion: [1, 2]}\n"), HasSubstr("key 'camera.distortion'"));
  EXPECT_THAT(ErrorOf("controller:\n  servo: {K2: 0}\n"),
              HasSubstr("robot.yaml:2: key 'controller.servo.K2'"));
  EXPECT_THAT(ErrorOf("mpc: {tolerance: -1}\n"), HasSubstr("key 'mpc.tolerance'"));
  EXPECT_THAT(ErrorOf("rates: {control_hz: 20}\n", {"mpc.deadline_s=0.06"}),
              HasSubstr("robot.yaml (--set): key 'mpc.deadline_s'"));
  EXPECT_EQ(ErrorOf("rates: {control_hz: 20}\nmpc: {deadline_s: 0.04}\n"), "");
}

// A robot file lists its whole camera; overriding fx alone (or the image size alone) would keep
// the file's fy (or principal point): a non-square camera nobody asked for.
TEST(RobotLoader, AnOverriddenFocalLengthOrSizeNeedsItsPartner) {
  EXPECT_THAT(ErrorOf("camera: {fx_px: 200, fy_px: 200}\n", {"camera.fx_px=1000"}),
              HasSubstr("key 'camera.fx_px': overridden, but the file gives fy_px"));
  EXPECT_THAT(ErrorOf("camera: {width_px: 640, cx_px: 320}\n", {"camera.width_px=1920"}),
              HasSubstr("override camera.cx_px too"));
  EXPECT_EQ(ErrorOf("camera: {fx_px: 200, fy_px: 200}\n",
                    {"camera.fx_px=1000", "camera.fy_px=1000"}),
            "");
  EXPECT_EQ(ErrorOf("camera: {fx_px: 200}\n", {"camera.fx_px=1000"}), "");  // fy follows fx
  EXPECT_THROW(LoadRobotConfig("default", {"camera.fx_px=1000"}), ConfigError);
  EXPECT_EQ(LoadRobotConfig("default", {"camera.fx_px=1000", "camera.fy_px=1000"}).camera.fy_px,
            1000.0);
}

// The mount's offsets: read once, checked once, and they reach every model that places the camera.
TEST(RobotConfig, MountOffsetsReachTheControllersAndTheHeightEstimator) {
  ConfigSection root = ConfigSection::LoadString(
      "robot:\n  mount_offsets: {pan_axis_forward_m: 0.1, pan_axis_left_m: -0.02,\n"
      "                  optical_forward_m: 0.04, optical_up_m: 0.03}\n",
      "robot.yaml", {});
  RobotConfig c;
  ReadRobotConfig(root, &c, true);
  const models::MountOffsets& o = c.rig.mount_offsets;
  EXPECT_EQ(o.pan_axis_forward_m, 0.1);
  EXPECT_EQ(o.pan_axis_left_m, -0.02);
  EXPECT_EQ(o.optical_forward_m, 0.04);
  EXPECT_EQ(o.optical_up_m, 0.03);
  for (const models::MountOffsets* m :
       {&c.controller.servo.model.mount, &c.controller.mpc.problem.model.mount,
        &c.controller.drift.model.mount, &c.controller.height.mount_offsets}) {
    EXPECT_EQ(m->pan_axis_forward_m, 0.1);
    EXPECT_EQ(m->optical_up_m, 0.03);
  }
  EXPECT_EQ(c.rig.mount().height_m, c.rig.mount_height_m);
}

TEST(RobotLoader, MountOffsetRulesAreReportedAtTheirKeys) {
  EXPECT_THAT(ErrorOf("robot:\n  mount_offsets: {optical_forward_m: 4}\n"),
              HasSubstr("robot.yaml:2: key 'robot.mount_offsets.optical_forward_m'"));
  EXPECT_THAT(ErrorOf("robot:\n  mount_offsets: {optical_forward_m: 4}\n"),
              HasSubstr("within +-1 m"));
  EXPECT_THAT(ErrorOf("robot:\n  mount_offsets:\n    pan_axis_left_m: .nan\n"),
              HasSubstr("robot.yaml:3: key 'robot.mount_offsets.pan_axis_left_m'"));
  EXPECT_THAT(ErrorOf("robot:\n  mount_offsets: {lens_forward_m: 0.1}\n"),
              HasSubstr("lens_forward_m"));
  // The tilt axis below the ground.
  EXPECT_THAT(ErrorOf("robot:\n  mount_height_m: 0.2\n  mount_offsets: {optical_up_m: 0.3}\n"),
              HasSubstr("robot.yaml:3: key 'robot.mount_offsets.optical_up_m'"));
  // Tilted up to 1 rad, a lens 0.3 m ahead of the axis rises 0.25 m: above a 1.8 m person's
  // centre on a 0.7 m mast.
  EXPECT_THAT(ErrorOf("robot:\n  mount_offsets: {optical_forward_m: 0.3}\n"),
              HasSubstr("robot.yaml:2: key 'robot.mount_offsets.optical_forward_m'"));
  EXPECT_THAT(ErrorOf("robot:\n  mount_offsets: {optical_forward_m: 0.3}\n"),
              HasSubstr("not below the assumed person's centre"));
  EXPECT_EQ(ErrorOf("robot:\n  mount_offsets: {optical_forward_m: 0.1}\n"), "");
  EXPECT_THAT(ErrorOf("robot: {}\n", {"robot.mount_offsets.pan_axis_forward_m=2"}),
              HasSubstr("robot.yaml (--set): key 'robot.mount_offsets.pan_axis_forward_m'"));
}

// The lens model: undistorting what the lens did gives the pinhole pixel back.
TEST(CameraDistortion, UndistortInvertsDistort) {
  const RobotConfig c = LoadRobotConfig("turtlebot3-xl430", {});
  double worst_px = 0.0;
  for (double u = 0.0; u <= c.camera.width_px; u += 40.0) {
    for (double v = 0.0; v <= c.camera.height_px; v += 40.0) {
      double du = u, dv = v;
      c.distortion.Distort(c.camera, &du, &dv);
      c.distortion.Undistort(c.camera, &du, &dv);
      worst_px = std::max(worst_px, std::hypot(du - u, dv - v));
    }
  }
  EXPECT_LT(worst_px, 1e-6);
  // And it does something: a corner moves by pixels.
  double u = 0.0, v = 0.0;
  c.distortion.Distort(c.camera, &u, &v);
  EXPECT_GT(std::hypot(u, v), 1.0);
}

TEST(CameraDistortion, ObservationsAreUndistortedBoxPoints) {
  RobotConfig c = LoadRobotConfig("turtlebot3-xl430", {});
  const BoxPx box{100.0, 50.0, 60.0, 200.0};
  const control::Observation o = MakeObservation(c, 1.0, box, 0.9, ActuatorReadings{});
  double u = 130.0, v = 150.0, u2 = 130.0, v2 = 50.0;
  c.distortion.Undistort(c.camera, &u, &v);
  c.distortion.Undistort(c.camera, &u2, &v2);
  EXPECT_TRUE(o.valid);
  EXPECT_DOUBLE_EQ(o.u_px, u);
  EXPECT_DOUBLE_EQ(o.v_px, v);
  EXPECT_DOUBLE_EQ(o.v2_px, v2);
  EXPECT_NE(o.u_px, 130.0);
  c.distortion = CameraDistortion{};
  const control::Observation ideal = MakeObservation(c, 1.0, box, 0.9, ActuatorReadings{});
  EXPECT_EQ(ideal.u_px, 130.0);
  EXPECT_EQ(ideal.v2_px, 50.0);
  const control::Observation none = MakeObservation(c, 1.0, std::nullopt, 0.0, ActuatorReadings{});
  EXPECT_FALSE(none.valid);
  EXPECT_TRUE(std::isnan(none.u_px));
}

}  // namespace
}  // namespace pantilt::robot

namespace pantilt::robot {
namespace {

// The drivers' BaseGeometry defaults (0.033 m, 0.16 m: another robot) never reach a robot: every
// field the drivers use comes from the RobotConfig (DynamixelRobot builds its base only through
// BaseOptionsFor). Each config value is changed alone and must show up in the geometry.
TEST(RobotConfig, EveryBaseGeometryFieldComesFromTheConfig) {
  RobotConfig c;
  c.Derive();
  const drivers::BaseGeometry drivers_default;
  const drivers::BaseGeometry g = BaseOptionsFor(c).geometry;
  EXPECT_EQ(g.wheel_radius_m, c.rig.wheels.wheel_radius_m);
  EXPECT_EQ(g.track_width_m, c.rig.wheels.track_m);
  EXPECT_NE(g.wheel_radius_m, drivers_default.wheel_radius_m);
  EXPECT_NE(g.track_width_m, drivers_default.track_width_m);
  auto changed = [&](auto edit) {
    RobotConfig e = c;
    edit(e);
    e.Derive();
    return BaseOptionsFor(e).geometry;
  };
  EXPECT_EQ(changed([](RobotConfig& e) { e.rig.wheels.wheel_radius_m = 0.05; }).wheel_radius_m, 0.05);
  EXPECT_EQ(changed([](RobotConfig& e) { e.rig.wheels.track_m = 0.3; }).track_width_m, 0.3);
  EXPECT_EQ(changed([](RobotConfig& e) { e.rig.base_speed.max_rate = 0.5; }).max_speed_mps, 0.5);
  EXPECT_EQ(changed([](RobotConfig& e) { e.rig.base_yaw.max_rate = 1.5; }).max_yaw_rate_radps, 1.5);
  EXPECT_NE(changed([](RobotConfig& e) { e.rig.wheels.wheel_speed_headroom = 1.5; }).max_wheel_radps,
            g.max_wheel_radps);
}

}  // namespace
}  // namespace pantilt::robot
