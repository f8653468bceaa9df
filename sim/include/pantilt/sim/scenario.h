// A scenario: the robot (robot::RobotConfig: camera, joints, base, bus, rate, controllers) plus
// the world (people, occluders, sensor model, duration), loaded from a YAML file in
// sim/scenarios/. The world's keys, defaults and units are listed in sim/README.md (the robot's
// in robot/README.md); the world's defaults live here.
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "pantilt/robot/robot_config.h"
#include "pantilt/sim/person.h"
#include "pantilt/sim/sensor.h"

namespace pantilt::sim {

// A static box standing on the ground (pillar, wall panel, parked crate): the rendered camera
// draws it, and it hides the person from every sensor model (world.occluders).
struct WorldOccluder {
  Eigen::Vector2d center_m{0.0, 0.0};
  Eigen::Vector2d size_m{0.4, 0.4};  // along its own x and y axes
  double height_m = 2.0;
  double yaw_rad = 0.0;  // its x axis, counter-clockwise from world X
  std::array<int, 3> color_rgb{140, 90, 60};

  bool IsValid(std::string* error) const;
  bool Contains(const Eigen::Vector3d& p_world_m) const;
};

// The walls around the scene (world.room): an axis-aligned rectangle of walls standing on the
// ground. The rendered camera draws them, and they hide whoever is on the other side from every
// sensor model, as the occluders do.
struct WorldRoom {
  Eigen::Vector2d center_m{0.0, 0.0};
  Eigen::Vector2d size_m{20.0, 20.0};  // along world X and Y
  double wall_height_m = 2.5;

  bool IsValid(std::string* error) const;
  // At least margin_m inside every wall.
  bool Contains(const Eigen::Vector2d& p_world_m, double margin_m = 0.0) const;
  // The four walls as thin boxes just outside the rectangle (for the sight-line tests).
  std::vector<WorldOccluder> WallBoxes() const;
};

// True when the straight segment between the two points passes through any occluder.
bool SightBlocked(const std::vector<WorldOccluder>& occluders, const Eigen::Vector3d& from_m,
                  const Eigen::Vector3d& to_m);

// Share of a person's silhouette that the occluders hide from the camera: the silhouette is a
// rectangle 0.3 x height wide facing the camera, feet at person_m, sampled on a 5 x 9 grid.
double HiddenFraction(const std::vector<WorldOccluder>& occluders,
                      const Eigen::Vector3d& camera_centre_m, const Eigen::Vector2d& person_m,
                      double height_m);

// The ideal and noisy sensors give no box while more than this share is hidden (the rendered
// camera needs no rule, its tracker sees the pixels), and the trace's `visible` is 0.
constexpr double kHiddenFractionNoBox = 0.5;

using robot::RigSpec;

// Scenario = RobotConfig + the world. A Scenario is a RobotConfig, so everything the robot layer
// builds from one (controllers, limits, drivers' options) takes a Scenario as it is.
struct Scenario : robot::RobotConfig {
  std::string name = "unnamed";
  std::string description;
  std::string source;  // the file it came from
  std::uint64_t seed = 1;
  double duration_s = 20.0;
  double physics_hz = 1000.0;
  PersonSpec person;               // the one followed
  std::vector<PersonSpec> others;  // everyone else in the scene
  std::vector<WorldOccluder> occluders;  // world.occluders
  WorldRoom room;                        // world.room
  // world.tilt_zero_error_rad: the rig as built, which the controller does not know. The camera
  // looks this much further up than the tilt encoder says (a mount or zero calibration error),
  // so the boxes carry a common vertical offset; the estimators' prior on it is
  // controller.estimation.tilt_zero_std_rad. Ideal and noisy sensors only.
  double tilt_zero_error_rad = 0.0;
  SensorOptions sensor;
  double settle_s = 2.0;  // metrics ignore the transient before this time

  // The robot's rules (RobotConfig::IsValid) and the world's (rates divide evenly, people above
  // the camera, the robot outside every box, ...).
  bool IsValid(std::string* error) const;
};

// The rule for world.tilt_zero_error_rad (at most 0.2 rad; not with the rendered camera).
bool TiltZeroErrorIsValid(double error_rad, SensorModel sensor, std::string* why);

using robot::CommandLimitsFor;
using robot::ControllerModelFor;

}  // namespace pantilt::sim
