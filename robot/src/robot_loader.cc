#include "pantilt/robot/robot_loader.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <system_error>
#include <utility>

#include "pantilt/models/data_paths.h"
#include "pantilt/robot/checked_reader.h"

namespace pantilt::robot {
namespace {

namespace fs = std::filesystem;
using Reader = CheckedReader<RobotConfig>;
// The member of RobotConfig a key lands in, as the reader needs it to put a value back.
#define PANTILT_FIELD(expr) [](RobotConfig& c) -> auto& { return c.expr; }

void ReadCamera(ConfigSection s, RobotConfig* config, Reader& r) {
  models::PinholeCamera& cam = config->camera;
  r.Integer(s, "width_px", PANTILT_FIELD(camera.width_px));
  r.Integer(s, "height_px", PANTILT_FIELD(camera.height_px));
  r.Number(s, "fx_px", PANTILT_FIELD(camera.fx_px));
  // Square pixels and a centred principal point, unless the same file says otherwise.
  // An override of fx or the image size on a file that gives fy or the principal point would
  // leave those as the file has them, a non-square camera or an off-centre point: refused.
  for (const auto& [set_key, kept_key] :
       {std::pair{"fx_px", "fy_px"}, std::pair{"width_px", "cx_px"},
        std::pair{"height_px", "cy_px"}}) {
    if (s.Overridden(set_key) && s.Has(kept_key) && !s.Overridden(kept_key)) {
      s.Fail(set_key, std::string("overridden, but the file gives ") + kept_key +
                          ", which would stay as it is: override camera." + kept_key + " too");
    }
  }
  if (s.Has("fx_px") && !s.Has("fy_px")) cam.fy_px = cam.fx_px;
  if (s.Has("width_px") && !s.Has("cx_px")) cam.cx_px = 0.5 * cam.width_px;
  if (s.Has("height_px") && !s.Has("cy_px")) cam.cy_px = 0.5 * cam.height_px;
  r.Number(s, "fy_px", PANTILT_FIELD(camera.fy_px));
  r.Number(s, "cx_px", PANTILT_FIELD(camera.cx_px));
  r.Number(s, "cy_px", PANTILT_FIELD(camera.cy_px));
  r.Custom(s, "distortion", PANTILT_FIELD(distortion.coefficients), [&] {
    const auto& d = config->distortion.coefficients;
    const std::vector<double> v = s.Numbers("distortion", {d.begin(), d.end()});
    if (v.size() != 5) s.Fail("distortion", "expected [k1, k2, p1, p2, k3] (OpenCV's order)");
    std::array<double, 5> out{};
    std::copy(v.begin(), v.end(), out.begin());
    return out;
  });
  s.RejectUnknownKeys();
}

// Rate, acceleration, dynamics and command quantum of one drive or joint; `motor` picks the
// member of RobotConfig it lands in.
template <class Motor>
void ReadMotor(ConfigSection& s, Reader& r, Motor motor) {
  r.Number(s, "max_rate", [motor](RobotConfig& c) -> double& { return motor(c).max_rate; });
  r.Number(s, "max_accel", [motor](RobotConfig& c) -> double& { return motor(c).max_accel; });
  r.Number(s, "time_constant_s",
           [motor](RobotConfig& c) -> double& { return motor(c).time_constant_s; });
  r.Number(s, "latency_s", [motor](RobotConfig& c) -> double& { return motor(c).latency_s; });
  r.Number(s, "command_resolution",
           [motor](RobotConfig& c) -> double& { return motor(c).command_resolution; });
}

std::uint8_t ReadId(ConfigSection& s, const std::string& key, int current) {
  const int id = s.Integer(key, current);
  if (id < 0 || id > 252) s.Fail(key, "a Dynamixel id is 0..252");
  return static_cast<std::uint8_t>(id);
}

void ReadJoint(ConfigSection s, RobotConfig* config, Reader& r, JointSpec RigSpec::*joint) {
  auto motor = [joint](RobotConfig& c) -> JointSpec& { return c.rig.*joint; };
  const JointSpec& j = config->rig.*joint;
  ReadMotor(s, r, motor);
  r.Number(s, "min_rad", [motor](RobotConfig& c) -> double& { return motor(c).min_position; });
  r.Number(s, "max_rad", [motor](RobotConfig& c) -> double& { return motor(c).max_position; });
  r.Custom(s, "encoder_ticks_per_rev",
           [motor](RobotConfig& c) -> double& { return motor(c).encoder_resolution; }, [&] {
             const double res = j.encoder_resolution;
             const double ticks =
                 s.Number("encoder_ticks_per_rev", res > 0.0 ? 2.0 * M_PI / res : 0.0);
             if (!(ticks >= 0.0)) s.Fail("encoder_ticks_per_rev", "must be >= 0 (0: exact encoder)");
             return ticks > 0.0 ? 2.0 * M_PI / ticks : 0.0;
           });
  r.Custom(s, "id", [motor](RobotConfig& c) -> std::uint8_t& { return motor(c).id; },
           [&] { return ReadId(s, "id", j.id); });
  r.Custom(s, "mode", [motor](RobotConfig& c) -> JointMode& { return motor(c).mode; }, [&] {
    return s.Choice("mode", ToString(j.mode), {"velocity", "position"}) == "velocity"
               ? JointMode::kVelocity
               : JointMode::kPosition;
  });
  s.RejectUnknownKeys();
}

void ReadWheels(ConfigSection s, RobotConfig* config, Reader& r) {
  const BaseWheels& w = config->rig.wheels;
  r.Number(s, "wheel_radius_m", PANTILT_FIELD(rig.wheels.wheel_radius_m));
  r.Number(s, "track_m", PANTILT_FIELD(rig.wheels.track_m));
  r.Number(s, "wheel_speed_headroom", PANTILT_FIELD(rig.wheels.wheel_speed_headroom));
  r.Custom(s, "left_id", PANTILT_FIELD(rig.wheels.left_id),
           [&] { return ReadId(s, "left_id", w.left_id); });
  r.Custom(s, "right_id", PANTILT_FIELD(rig.wheels.right_id),
           [&] { return ReadId(s, "right_id", w.right_id); });
  r.Integer(s, "left_direction", PANTILT_FIELD(rig.wheels.left_direction));
  r.Integer(s, "right_direction", PANTILT_FIELD(rig.wheels.right_direction));
  s.RejectUnknownKeys();
}

void ReadRobot(ConfigSection s, RobotConfig* config, Reader& r) {
  r.Number(s, "mount_height_m", PANTILT_FIELD(rig.mount_height_m));
  ConfigSection offsets = s.Section("mount_offsets");
  r.Number(offsets, "pan_axis_forward_m", PANTILT_FIELD(rig.mount_offsets.pan_axis_forward_m));
  r.Number(offsets, "pan_axis_left_m", PANTILT_FIELD(rig.mount_offsets.pan_axis_left_m));
  r.Number(offsets, "optical_forward_m", PANTILT_FIELD(rig.mount_offsets.optical_forward_m));
  r.Number(offsets, "optical_up_m", PANTILT_FIELD(rig.mount_offsets.optical_up_m));
  offsets.RejectUnknownKeys();
  ConfigSection init = s.Section("initial");
  r.Number(init, "x_m", PANTILT_FIELD(rig.initial.x_m));
  r.Number(init, "y_m", PANTILT_FIELD(rig.initial.y_m));
  r.Number(init, "theta_rad", PANTILT_FIELD(rig.initial.theta_rad));
  r.Number(init, "pan_rad", PANTILT_FIELD(rig.initial.alpha_rad));
  r.Number(init, "tilt_rad", PANTILT_FIELD(rig.initial.beta_rad));
  init.RejectUnknownKeys();
  ConfigSection speed = s.Section("base_speed");
  ReadMotor(speed, r, PANTILT_FIELD(rig.base_speed));
  speed.RejectUnknownKeys();
  ConfigSection yaw = s.Section("base_yaw");
  ReadMotor(yaw, r, PANTILT_FIELD(rig.base_yaw));
  yaw.RejectUnknownKeys();
  ReadJoint(s.Section("pan"), config, r, &RigSpec::pan);
  ReadJoint(s.Section("tilt"), config, r, &RigSpec::tilt);
  ReadWheels(s.Section("base"), config, r);
  s.RejectUnknownKeys();
}

void ReadBus(ConfigSection s, RobotConfig* config, Reader& r) {
  r.Custom(s, "port", PANTILT_FIELD(bus.port), [&] { return s.Text("port", config->bus.port); });
  r.Integer(s, "baud_bps", PANTILT_FIELD(bus.baud_bps));
  r.Number(s, "latency_s", PANTILT_FIELD(bus.bus.timeout_margin_s));
  r.Number(s, "watchdog_s", PANTILT_FIELD(bus.safety.bus_watchdog_s));
  r.Number(s, "command_timeout_s", PANTILT_FIELD(bus.safety.command_timeout_s));
  config->bus.watchdog_given |= s.Has("watchdog_s");
  config->bus.command_timeout_given |= s.Has("command_timeout_s");
  s.RejectUnknownKeys();
}

void ReadServo(ConfigSection s, Reader& r) {
  r.Number(s, "K1", PANTILT_FIELD(controller.servo.gains.K1));
  r.Number(s, "K2", PANTILT_FIELD(controller.servo.gains.K2));
  r.Number(s, "K3", PANTILT_FIELD(controller.servo.gains.K3));
  r.Number(s, "pan_deadband_rad", PANTILT_FIELD(controller.servo.pan_deadband_rad));
  r.Number(s, "pan_to_yaw_gain_per_s", PANTILT_FIELD(controller.servo.pan_to_yaw_gain_per_s));
  r.Flag(s, "drift_through_base_yaw", PANTILT_FIELD(controller.servo.drift_through_base_yaw));
  s.RejectUnknownKeys();
}

void ReadEstimation(ConfigSection s, RobotConfig* config, Reader& r) {
  ControllerSpec& c = config->controller;
  r.Flag(s, "drift_feedforward", PANTILT_FIELD(controller.drift_feedforward));
  r.Flag(s, "height", PANTILT_FIELD(controller.estimate_height));
  r.Flag(s, "smooth_path", PANTILT_FIELD(controller.height.smooth_path));
  r.Flag(s, "drift_date_boxes_by_age", PANTILT_FIELD(controller.drift.date_boxes_by_age));
  // One noise figure for both estimators; its default is the height estimator's.
  r.Number(s, "pixel_std_px", PANTILT_FIELD(controller.height.pixel_std_px));
  r.Custom(s, "pixel_std_px", PANTILT_FIELD(controller.drift.measurement_std_px),
           [&] { return c.height.pixel_std_px; });
  r.Number(s, "height_prior_m", PANTILT_FIELD(controller.height.prior_height_m));
  r.Number(s, "height_prior_std_m", PANTILT_FIELD(controller.height.prior_height_std_m));
  r.Number(s, "tilt_zero_std_rad", PANTILT_FIELD(controller.height.vertical_offset_prior_std_rad));
  r.Number(s, "tilt_zero_rad", PANTILT_FIELD(controller.height.vertical_offset_prior_mean_rad));
  s.RejectUnknownKeys();
}

void ReadLostTarget(ConfigSection s, RobotConfig* config, Reader& r) {
  r.Custom(s, "policy", PANTILT_FIELD(controller.limits.lost_policy), [&] {
    const std::string now = control::ToString(config->controller.limits.lost_policy);
    return control::LostTargetPolicyFrom(s.Choice("policy", now, {"hold", "sweep", "predict"}));
  });
  r.Number(s, "sweep_rate_radps", PANTILT_FIELD(controller.limits.lost_sweep_rate_radps));
  r.Number(s, "image_margin_px", PANTILT_FIELD(controller.limits.image_margin_px));
  r.Number(s, "search_timeout_s", PANTILT_FIELD(controller.limits.search_timeout_s));
  r.Number(s, "reacquire_gate_chi2", PANTILT_FIELD(controller.limits.reacquire_gate_chi2));
  r.Number(s, "reacquire_min_score", PANTILT_FIELD(controller.limits.reacquire_min_score));
  s.RejectUnknownKeys();
}

void ReadController(ConfigSection s, RobotConfig* config, Reader& r) {
  r.Number(s, "assumed_person_height_m", PANTILT_FIELD(controller.assumed_person_height_m));
  ReadServo(s.Section("servo"), r);
  r.Custom(s, "saturation", PANTILT_FIELD(controller.limits.saturation), [&] {
    const bool uniform =
        config->controller.limits.saturation == control::SaturationMode::kUniform;
    return s.Choice("saturation", uniform ? "uniform" : "per_axis", {"uniform", "per_axis"}) ==
                   "uniform"
               ? control::SaturationMode::kUniform
               : control::SaturationMode::kPerAxis;
  });
  r.Custom(s, "latency_compensation", PANTILT_FIELD(controller.latency_compensation), [&] {
    const std::string now = ToString(config->controller.latency_compensation);
    // true / false: the flag this key was before the mpc default, kept for existing files.
    const std::string v = s.Choice("latency_compensation", now, {"off", "mpc", "on", "false", "true"});
    if (v == "mpc") return LatencyCompensation::kMpc;
    return v == "on" || v == "true" ? LatencyCompensation::kOn : LatencyCompensation::kOff;
  });
  ReadEstimation(s.Section("estimation"), config, r);
  ReadLostTarget(s.Section("lost_target"), config, r);
  s.RejectUnknownKeys();
}

void ReadMpcWeights(ConfigSection s, Reader& r) {
  using W = control::mpc::MpcWeights;
  for (auto [key, member] : {std::pair{"q_e_u_per_px2", &W::q_e_u_per_px2},
                             {"q_e_v_per_px2", &W::q_e_v_per_px2},
                             {"q_e_v2_per_px2", &W::q_e_v2_per_px2},
                             {"q_alpha_per_rad2", &W::q_alpha_per_rad2},
                             {"q_beta_per_rad2", &W::q_beta_per_rad2},
                             {"terminal_scale", &W::terminal_scale},
                             {"r_V_per_mps2", &W::r_V_per_mps2},
                             {"r_omega_r_per_radps2", &W::r_omega_r_per_radps2},
                             {"r_omega_alpha_per_radps2", &W::r_omega_alpha_per_radps2},
                             {"r_omega_beta_per_radps2", &W::r_omega_beta_per_radps2},
                             {"s_V_per_mps2", &W::s_V_per_mps2},
                             {"s_omega_r_per_radps2", &W::s_omega_r_per_radps2},
                             {"s_omega_alpha_per_radps2", &W::s_omega_alpha_per_radps2},
                             {"s_omega_beta_per_radps2", &W::s_omega_beta_per_radps2},
                             {"fov_slack_l1_per_px", &W::fov_slack_l1_per_px},
                             {"fov_slack_l2_per_px2", &W::fov_slack_l2_per_px2},
                             {"joint_slack_l1_per_rad", &W::joint_slack_l1_per_rad},
                             {"joint_slack_l2_per_rad2", &W::joint_slack_l2_per_rad2}}) {
    r.Number(s, key, [m = member](RobotConfig& c) -> double& {
      return c.controller.mpc.problem.weights.*m;
    });
  }
  s.RejectUnknownKeys();
}

void ReadMpc(ConfigSection s, RobotConfig* config, Reader& r) {
  namespace mpc = control::mpc;
  mpc::MpcControllerOptions& m = config->controller.mpc;
  r.Integer(s, "horizon", PANTILT_FIELD(controller.mpc.problem.horizon));
  r.Number(s, "dt_s", PANTILT_FIELD(controller.mpc.problem.dt_s));
  r.Number(s, "fov_margin_u_px", PANTILT_FIELD(controller.mpc.problem.fov_margin_u_px));
  r.Number(s, "fov_margin_v_px", PANTILT_FIELD(controller.mpc.problem.fov_margin_v_px));
  r.Custom(s, "speed_increments", PANTILT_FIELD(controller.mpc.problem.speed_increments), [&] {
    const bool priced = m.problem.speed_increments == mpc::SpeedIncrements::kPriced;
    return s.Choice("speed_increments", priced ? "priced" : "hard", {"hard", "priced"}) ==
                   "priced"
               ? mpc::SpeedIncrements::kPriced
               : mpc::SpeedIncrements::kHard;
  });
  ReadMpcWeights(s.Section("weights"), r);
  r.Custom(s, "solver", PANTILT_FIELD(controller.mpc.solver.backend), [&] {
    const bool ipopt = m.solver.backend == mpc::MpcBackend::kIpopt;
    return s.Choice("solver", ipopt ? "ipopt" : "ceres", {"ipopt", "ceres"}) == "ipopt"
               ? mpc::MpcBackend::kIpopt
               : mpc::MpcBackend::kCeres;
  });
  r.Number(s, "deadline_s", PANTILT_FIELD(controller.mpc.solver.deadline_s));
  r.Number(s, "cold_start_deadline_s", PANTILT_FIELD(controller.mpc.solver.cold_start_deadline_s));
  r.Flag(s, "untimed", PANTILT_FIELD(controller.mpc.solver.untimed));
  r.Integer(s, "max_iterations", PANTILT_FIELD(controller.mpc.solver.max_iterations));
  r.Integer(s, "ceres_max_iterations", PANTILT_FIELD(controller.mpc.solver.ceres_max_iterations));
  r.Number(s, "tolerance", PANTILT_FIELD(controller.mpc.solver.tolerance));
  r.Custom(s, "hessian", PANTILT_FIELD(controller.mpc.solver.hessian), [&] {
    const bool exact = m.solver.hessian == mpc::HessianMode::kExact;
    return s.Choice("hessian", exact ? "exact" : "gauss_newton", {"gauss_newton", "exact"}) ==
                   "exact"
               ? mpc::HessianMode::kExact
               : mpc::HessianMode::kGaussNewton;
  });
  r.Flag(s, "warm_start", PANTILT_FIELD(controller.mpc.solver.warm_start));
  r.Flag(s, "resimulate_warm_start", PANTILT_FIELD(controller.mpc.solver.resimulate_warm_start));
  s.RejectUnknownKeys();
}

bool DerivedIsValid(const RobotConfig& config, std::string* why) {
  RobotConfig c = config;
  c.Derive();
  return c.IsValid(why);
}

bool DerivedFitsDynamixel(const RobotConfig& config, std::string* why) {
  RobotConfig c = config;
  c.Derive();
  return c.FitsDynamixel(why);
}

}  // namespace

std::string RobotDirectory() { return models::FindDataDirectory("robots", "PANTILT_ROBOT_DIR"); }

std::vector<std::string> ListRobots() {
  std::vector<std::string> names;
  std::error_code ec;
  for (const auto& entry : fs::directory_iterator(RobotDirectory(), ec)) {
    if (entry.path().extension() == ".yaml") names.push_back(entry.path().stem().string());
  }
  std::sort(names.begin(), names.end());
  return names;
}

std::string ResolveRobotPath(const std::string& name_or_path) {
  if (fs::is_regular_file(name_or_path)) return name_or_path;
  if (fs::is_directory(name_or_path)) {
    throw ConfigError("robot '" + name_or_path + "' is a folder; give a YAML file or a shipped name");
  }
  const fs::path shipped = fs::path(RobotDirectory()) / (name_or_path + ".yaml");
  if (fs::is_regular_file(shipped)) return shipped.string();
  std::string known;
  for (const auto& n : ListRobots()) known += " " + n;
  throw ConfigError("robot '" + name_or_path + "': no such file, and no " + shipped.string() +
                    " (shipped robots:" + known + ")");
}

void ReadRobotConfig(ConfigSection& root, RobotConfig* config, bool for_dynamixel) {
  Reader r(config, for_dynamixel ? DerivedFitsDynamixel : DerivedIsValid);
  ConfigSection rates = root.Section("rates");
  r.Number(rates, "control_hz", PANTILT_FIELD(control_hz));
  ReadCamera(root.Section("camera"), config, r);
  ConfigSection target = root.Section("target");
  r.Number(target, "H_px", PANTILT_FIELD(H_px));
  target.RejectUnknownKeys();
  ReadRobot(root.Section("robot"), config, r);
  ReadBus(root.Section("bus"), config, r);
  ReadController(root.Section("controller"), config, r);
  ReadMpc(root.Section("mpc"), config, r);
  r.Check(root, "robot");
  config->Derive();
}

RobotConfig LoadRobotConfig(const std::string& name_or_path,
                            const std::vector<std::string>& overrides,
                            const OverrideOrigins& origins) {
  const std::string path = ResolveRobotPath(name_or_path);
  ConfigSection root = ConfigSection::LoadFile(path, overrides, origins);
  RobotConfig config;
  config.robot_source = path;
  root.Text("description", "");  // free text, for the reader of the file
  ReadRobotConfig(root, &config, true);
  root.Section("rates").RejectUnknownKeys();
  root.RejectUnknownKeys();
  return config;
}

}  // namespace pantilt::robot
