#include "pantilt/sim/scenario_loader.h"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <iomanip>
#include <sstream>
#include <stdexcept>

#include "pantilt/models/data_paths.h"
#include "pantilt/robot/checked_reader.h"
#include "pantilt/robot/robot_loader.h"

namespace pantilt::sim {
namespace {

namespace fs = std::filesystem;

Eigen::Vector2d Point(ConfigSection& s, const std::string& key, const Eigen::Vector2d& def) {
  const std::vector<double> v = s.Numbers(key, {def.x(), def.y()});
  if (v.size() != 2) s.Fail(key, "expected [x, y] in metres");
  return {v[0], v[1]};
}

// The controllers' height constraint needs the person's centre and head above the camera.
void RequireAboveCamera(const ConfigSection& s, const std::string& key, double height_m,
                        double mount_height_m) {
  try {
    models::HeightConstraint::FromBody(models::PersonBody{height_m}, mount_height_m);
  } catch (const std::invalid_argument& e) {
    s.Fail(key, e.what());
  }
}

// A run keeps one trace row per control step in memory and computes every physics step: a
// scenario that would need more is refused before it starts (it would end in std::bad_alloc,
// or run for days), naming the key and the size.
void RequireRunFits(const ConfigSection& root, const ConfigSection& rates, const Scenario& s) {
  const double control_steps = s.duration_s * s.control_hz;
  const double physics_steps = s.duration_s * s.physics_hz;
  auto size = [](double x) {
    std::ostringstream text;
    text << std::setprecision(3) << x;
    return text.str();
  };
  if (control_steps > kMaxControlSteps) {
    root.Fail("duration_s", "a run of " + size(s.duration_s) + " s at " + size(s.control_hz) +
                                " Hz would make " + size(control_steps) +
                                " control steps; at most " + size(kMaxControlSteps));
  }
  if (physics_steps > kMaxPhysicsSteps) {
    rates.Fail("physics_hz", size(s.physics_hz) + " Hz for " + size(s.duration_s) +
                                 " s would make " + size(physics_steps) +
                                 " physics steps; at most " + size(kMaxPhysicsSteps));
  }
}

// Through the checked reader, so that a rule of TrajectorySpec::IsValid is blamed on the key
// that broke it, not always on `type`.
TrajectorySpec ReadTrajectory(ConfigSection s) {
  TrajectorySpec t;
  robot::CheckedReader<TrajectorySpec> r(
      &t, [](const TrajectorySpec& x, std::string* why) { return x.IsValid(why); });
#define PANTILT_TRAJECTORY(member) [](TrajectorySpec& x) -> auto& { return x.member; }
  r.Custom(s, "type", PANTILT_TRAJECTORY(type), [&] {
    TrajectoryType type = t.type;
    ParseTrajectoryType(s.Choice("type", "static",
                                 {"static", "circle", "line", "stop_and_go", "figure_eight",
                                  "random_walk"}),
                        &type);
    return type;
  });
  r.Custom(s, "center_m", PANTILT_TRAJECTORY(center_m), [&] { return Point(s, "center_m", t.center_m); });
  r.Number(s, "radius_m", PANTILT_TRAJECTORY(radius_m));
  r.Number(s, "rate_radps", PANTILT_TRAJECTORY(rate_radps));
  r.Number(s, "phase_rad", PANTILT_TRAJECTORY(phase_rad));
  r.Custom(s, "start_m", PANTILT_TRAJECTORY(start_m), [&] { return Point(s, "start_m", t.start_m); });
  r.Number(s, "heading_rad", PANTILT_TRAJECTORY(heading_rad));
  r.Number(s, "speed_mps", PANTILT_TRAJECTORY(speed_mps));
  r.Number(s, "walk_s", PANTILT_TRAJECTORY(walk_s));
  r.Number(s, "stop_s", PANTILT_TRAJECTORY(stop_s));
  r.Number(s, "turn_rate_std_radps", PANTILT_TRAJECTORY(turn_rate_std_radps));
  r.Number(s, "start_delay_s", PANTILT_TRAJECTORY(start_delay_s));
#undef PANTILT_TRAJECTORY
  s.RejectUnknownKeys();
  r.Check(s, "type");
  return t;
}

PersonSpec ReadPerson(ConfigSection s) {
  PersonSpec p;
  p.body.height_m = s.Number("height_m", p.body.height_m);
  if (!(p.body.height_m > 0.0)) s.Fail("height_m", "must be positive");
  p.trajectory = ReadTrajectory(s.Section("trajectory"));
  s.RejectUnknownKeys();
  return p;
}

WorldOccluder ReadOccluder(ConfigSection s) {
  WorldOccluder o;
  o.center_m = Point(s, "center_m", o.center_m);
  o.size_m = Point(s, "size_m", o.size_m);
  o.height_m = s.Number("height_m", o.height_m);
  o.yaw_rad = s.Number("yaw_rad", o.yaw_rad);
  const std::vector<double> rgb =
      s.Numbers("color_rgb", {static_cast<double>(o.color_rgb[0]),
                              static_cast<double>(o.color_rgb[1]),
                              static_cast<double>(o.color_rgb[2])});
  if (rgb.size() != 3) s.Fail("color_rgb", "expected [r, g, b], each 0 to 255");
  for (int c = 0; c < 3; ++c) {
    if (!(rgb[c] >= 0.0 && rgb[c] <= 255.0) || rgb[c] != std::floor(rgb[c])) {
      s.Fail("color_rgb", "expected [r, g, b], each a whole number 0 to 255");
    }
    o.color_rgb[c] = static_cast<int>(rgb[c]);
  }
  if (!(o.size_m.x() > 0.0 && o.size_m.y() > 0.0)) s.Fail("size_m", "both sides must be positive");
  if (!(o.height_m > 0.0)) s.Fail("height_m", "must be positive");
  s.RejectUnknownKeys();
  return o;
}

WorldRoom ReadRoom(ConfigSection s, const RigSpec& rig) {
  WorldRoom room;
  room.center_m = Point(s, "center_m", room.center_m);
  room.size_m = Point(s, "size_m", room.size_m);
  room.wall_height_m = s.Number("wall_height_m", room.wall_height_m);
  s.RejectUnknownKeys();
  if (!(room.size_m.x() > 0.0 && room.size_m.y() > 0.0)) s.Fail("size_m", "both sides must be positive");
  if (!(room.wall_height_m > 0.0)) s.Fail("wall_height_m", "must be positive");
  if (!room.Contains({rig.initial.x_m, rig.initial.y_m})) {
    s.Fail("size_m", "the robot starts outside the room");
  }
  return room;
}

void ReadWorld(ConfigSection s, Scenario* scenario) {
  const RigSpec& rig = scenario->rig;
  const Eigen::Vector3d camera_start = models::CameraCentreInWorld(rig.initial, rig.mount());
  for (const ConfigSection& o : s.List("occluders")) {
    scenario->occluders.push_back(ReadOccluder(o));
    // The simulator has no collisions; a camera starting inside a box would see nothing at all.
    if (scenario->occluders.back().Contains(camera_start)) {
      o.Fail("center_m", "the robot starts inside it");
    }
  }
  scenario->room = ReadRoom(s.Section("room"), rig);
  scenario->tilt_zero_error_rad = s.Number("tilt_zero_error_rad", scenario->tilt_zero_error_rad);
  // A person who starts outside the walls would be hidden from the first frame on.
  if (!scenario->room.Contains(Person(scenario->person, Rng(0)).position_m())) {
    s.Fail("room", "the person starts outside the room");
  }
  for (const PersonSpec& other : scenario->others) {
    if (!scenario->room.Contains(Person(other, Rng(0)).position_m())) {
      s.Fail("room", "a person in 'others' starts outside the room");
    }
  }
  s.RejectUnknownKeys();
}

SensorOptions ReadSensor(ConfigSection s) {
  SensorOptions o;
  robot::CheckedReader<SensorOptions> r(
      &o, [](const SensorOptions& x, std::string* why) { return x.IsValid(why); });
#define PANTILT_SENSOR(member) [](SensorOptions& x) -> auto& { return x.member; }
  r.Custom(s, "model", PANTILT_SENSOR(model), [&] {
    const std::string model = s.Choice("model", "ideal", {"ideal", "noisy", "vision"});
    return model == "ideal"   ? SensorModel::kIdeal
           : model == "noisy" ? SensorModel::kNoisy
                              : SensorModel::kVision;
  });
  r.Number(s, "noise_px", PANTILT_SENSOR(noise_px));
  r.Number(s, "latency_s", PANTILT_SENSOR(latency_s));
  r.Number(s, "rate_hz", PANTILT_SENSOR(rate_hz));
  r.Number(s, "dropout_prob", PANTILT_SENSOR(dropout_prob));
  r.Custom(s, "occlusions_s", PANTILT_SENSOR(occlusions_s), [&] { return s.Intervals("occlusions_s"); });
#undef PANTILT_SENSOR
  s.RejectUnknownKeys();
  r.Check(s, "model");
  return o;
}

}  // namespace

std::string ScenarioDirectory() {
  return models::FindDataDirectory("scenarios", "PANTILT_SCENARIO_DIR");
}

std::string ResolveScenarioPath(const std::string& name_or_path) {
  if (fs::is_regular_file(name_or_path)) return name_or_path;
  if (fs::is_directory(name_or_path)) {
    throw ConfigError("scenario '" + name_or_path + "' is a folder; give a YAML file or a shipped name");
  }
  const fs::path shipped = fs::path(ScenarioDirectory()) / (name_or_path + ".yaml");
  if (fs::is_regular_file(shipped)) return shipped.string();
  std::string known;
  for (const auto& n : ListScenarios()) known += " " + n;
  throw ConfigError("scenario '" + name_or_path + "': no such file, and no " + shipped.string() +
                    " (shipped scenarios:" + known + ")");
}

std::vector<std::string> ListScenarios() {
  std::vector<std::string> names;
  std::error_code ec;
  for (const auto& entry : fs::directory_iterator(ScenarioDirectory(), ec)) {
    if (entry.path().extension() == ".yaml") names.push_back(entry.path().stem().string());
  }
  std::sort(names.begin(), names.end());
  return names;
}

Scenario LoadScenario(const std::string& name_or_path, const std::vector<std::string>& overrides,
                      const robot::OverrideOrigins& origins) {
  const std::string path = ResolveScenarioPath(name_or_path);
  return ParseScenario(ConfigSection::LoadFile(path, overrides, origins), path);
}

namespace {

// robot_file: a path relative to the scenario's folder, any path, or a shipped robot's name.
std::string RobotFilePath(ConfigSection& root, const std::string& source) {
  const std::string name = root.Text("robot_file", "");
  const fs::path beside = fs::path(source).parent_path() / name;
  if (fs::is_regular_file(beside)) return beside.string();
  try {
    return robot::ResolveRobotPath(name);
  } catch (const ConfigError& e) {
    root.Fail("robot_file", e.what());
  }
}

}  // namespace

Scenario ParseScenario(ConfigSection root, const std::string& source) {
  Scenario s;
  s.source = source;
  s.name = root.Text("name", fs::path(source).stem().string());
  s.description = root.Text("description", "");
  s.seed = static_cast<std::uint64_t>(root.Integer("seed", 1));
  s.duration_s = root.Number("duration_s", s.duration_s);
  if (!(s.duration_s > 0.0)) root.Fail("duration_s", "must be positive");
  // The robot: a robot file (its errors name that file), then this file's robot keys on top.
  if (root.Has("robot_file")) {
    static_cast<robot::RobotConfig&>(s) = robot::LoadRobotConfig(RobotFilePath(root, source), {});
  } else {
    root.Text("robot_file", "");
  }
  robot::ReadRobotConfig(root, &s);
  ConfigSection rates = root.Section("rates");
  s.physics_hz = rates.Number("physics_hz", s.physics_hz);
  rates.RejectUnknownKeys();
  if (!(s.physics_hz > 0.0)) rates.Fail("physics_hz", "must be positive");
  const double ratio = s.physics_hz / s.control_hz;
  if (ratio < 1.0 || std::abs(ratio - std::round(ratio)) > 1e-9) {
    rates.Fail("physics_hz", "must be a whole multiple of control_hz");
  }
  RequireRunFits(root, rates, s);
  ConfigSection person = root.Section("person");
  s.person = ReadPerson(person);
  RequireAboveCamera(person, "height_m", s.person.body.height_m, s.rig.mount_height_m);
  for (const ConfigSection& other : root.List("others")) s.others.push_back(ReadPerson(other));
  ConfigSection world = root.Section("world");
  ReadWorld(world, &s);
  s.sensor = ReadSensor(root.Section("sensor"));
  std::string why;
  if (!TiltZeroErrorIsValid(s.tilt_zero_error_rad, s.sensor.model, &why)) {
    world.Fail("tilt_zero_error_rad", why);
  }
  // The tracker's latency is a property of the deployed pipeline, known as its noise is: the
  // height estimator dates each box back by it.
  if (s.sensor.model != SensorModel::kIdeal && s.sensor.latency_s < 0.5) {
    s.controller.height.box_latency_s = s.sensor.latency_s;
  }
  // So is the noisy sensor's box noise (calibrate_tilt measures a real tracker's): the height
  // estimator's floor, unless the file sets controller.estimation.pixel_std_px. The estimator
  // learns the noise from its residuals too, but starts from the floor and moves halfway per
  // solve, so its first confident solves would assume too little (without the floor: indoor's
  // worst coverage 0.92 against 0.99, and an outdoor servo run confidently 6 % high).
  // The drift filter keeps its own measurement noise (its gate and rates are tuned with it).
  const bool noise_given = root.Section("controller").Section("estimation").Has("pixel_std_px");
  if (s.sensor.model == SensorModel::kNoisy && !noise_given &&
      s.sensor.noise_px > s.controller.height.pixel_std_px) {
    s.controller.height.pixel_std_px =
        std::min(s.sensor.noise_px, s.controller.height.max_pixel_std_px);
  }
  ConfigSection metrics = root.Section("metrics");
  s.settle_s = metrics.Number("settle_s", s.settle_s);
  metrics.RejectUnknownKeys();
  if (!(s.settle_s >= 0.0)) metrics.Fail("settle_s", "must be >= 0");
  root.RejectUnknownKeys();
  // Every rule of IsValid was checked above at its key; this only guards rules added later.
  if (!s.IsValid(&why)) throw ConfigError(source + ": " + why);
  return s;
}

}  // namespace pantilt::sim
