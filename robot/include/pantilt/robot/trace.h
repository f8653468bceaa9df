// trace.csv: one row per control step, written the same by the simulator and by follow_robot
// (the columns are listed in sim/README.md). On the robot the truth columns are NaN and the pose
// is odometry; the simulator fills in the truth.
#pragma once

#include <iosfwd>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "pantilt/control/controller.h"
#include "pantilt/robot/robot_config.h"

namespace pantilt::robot {

// One control step. Box features are NaN when the observation was invalid; true_* are NaN when
// the person is behind the camera (or unknown, on the robot). The camera centre is
// models::CameraCentreInWorld of the robot pose and pan/tilt with the rig's mount(): (robot_x_m,
// robot_y_m, rig.mount_height_m) when the mount has no offsets.
struct TraceRow {
  double t_s = 0.0;
  double u_px = 0.0, v_px = 0.0, v2_px = 0.0, h_px = 0.0;  // given to the controller; h = v - v2
  double e_u_px = 0.0, e_v_px = 0.0, e_v2_px = 0.0;        // eq6 on the given features
  double true_u_px = 0.0, true_v_px = 0.0, true_v2_px = 0.0;
  bool valid = false;     // the observation was valid
  bool in_image = false;  // the person's centre and head top are inside the image
  // In the image and not hidden by a wall, an occluder or an occlusion window (sim/README.md);
  // on the robot, where nothing else is known, the observation's validity.
  bool visible = false;
  control::Command command;
  double alpha_rad = 0.0, beta_rad = 0.0;  // true joint angles (encoders, on the robot)
  // The encoder readings the controller was given (alpha_rad, beta_rad on the robot): the
  // joint-limit check measures the command from here. Not in trace.csv.
  double alpha_read_rad = 0.0, beta_read_rad = 0.0;
  // Simulation only: a joint rested on its hard stop during the period after this command.
  // Not in trace.csv.
  bool at_hard_stop = false;
  double robot_x_m = 0.0, robot_y_m = 0.0, robot_theta_rad = 0.0;
  double human_x_m = 0.0, human_y_m = 0.0;
  std::vector<Eigen::Vector2d> others_m;  // everyone else in the scene (simulator only)
  double solve_ms = 0.0;
  control::Diagnostics diagnostics;
};

// A row from what the controller saw and did; the truth columns are NaN, the pose is odometry.
TraceRow ObservedTraceRow(const RobotConfig& config, const control::Observation& obs,
                          const control::Command& cmd, const control::Diagnostics& d,
                          double solve_ms);

// The columns are fixed but for the trailing other<i>_x_m, other<i>_y_m pairs, one per entry of
// the first row's others_m.
void WriteTraceCsv(const std::vector<TraceRow>& rows, std::ostream& out);

// What the controller saw at each step of a trace.csv (the box, its validity, the encoders and
// the pose), by column name; a step with the lost-target behaviour is marked invalid (its box
// was a prediction). Throws std::runtime_error naming `source`, the line and the column of the
// first malformed field.
std::vector<control::Observation> ReadTraceObservations(std::istream& in,
                                                        const std::string& source);

}  // namespace pantilt::robot
