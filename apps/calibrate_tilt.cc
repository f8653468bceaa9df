// calibrate_tilt: the tilt zero of a rig from a trace of a person of known height standing in
// front of it (control/estimation/tilt_calibration.h). Prints one JSON object on stdout; a trace
// that cannot give the tilt zero is an error (exit 1) and prints nothing there.
#include <cstdio>
#include <fstream>
#include <iostream>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "cli_common.h"
#include "pantilt/control/estimation/tilt_calibration.h"
#include "pantilt/robot/robot_loader.h"
#include "pantilt/robot/trace.h"

namespace pantilt {
namespace {

struct Args {
  std::string trace;
  std::string robot = "default";
  std::vector<std::string> overrides;
  double person_height_m = 0.0;
  double person_height_std_m = 0.01;
  double from_s = 0.0;
  double to_s = 0.0;  // 0: the end
  std::optional<double> box_latency_s;
};

std::vector<control::Observation> ReadWindow(const Args& args) {
  std::ifstream in(args.trace);
  if (!in) throw std::runtime_error("cannot read " + args.trace);
  std::vector<control::Observation> all = robot::ReadTraceObservations(in, args.trace);
  std::vector<control::Observation> window;
  for (const control::Observation& o : all) {
    if (o.t_s >= args.from_s && (args.to_s <= 0.0 || o.t_s <= args.to_s)) window.push_back(o);
  }
  return window;
}

std::string Fixed(double x, int digits) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.*f", digits, x);
  return buf;
}

int Run(const Args& args) {
  const robot::RobotConfig config = robot::LoadRobotConfig(args.robot, args.overrides);
  control::estimation::PersonHeightEstimator::Options rig = config.controller.height;
  if (args.box_latency_s) rig.box_latency_s = *args.box_latency_s;
  control::estimation::TiltCalibrationOptions options;
  options.person_height_m = args.person_height_m;
  options.person_height_std_m = args.person_height_std_m;
  const control::estimation::TiltCalibration c =
      control::estimation::CalibrateTiltZero(rig, options, ReadWindow(args));
  if (!c.ok) throw std::runtime_error("no tilt zero from " + args.trace + ": " + c.why_not);
  nlohmann::ordered_json j;
  j["tilt_zero_rad"] = c.tilt_zero_rad;
  j["tilt_zero_std_rad"] = c.tilt_zero_std_rad;
  j["samples"] = c.samples;
  j["outliers"] = c.outliers;
  j["pixel_std_px"] = c.pixel_std_px;
  j["distance_m"] = c.distance_m;
  // The box noise of a standing person's fit is the tracker's (no path deviations absorb it,
  // and the estimator never learns it below the rig's floor): the height estimator's floor.
  j["set"] = "controller.estimation.tilt_zero_rad=" + Fixed(c.tilt_zero_rad, 5) +
             " controller.estimation.tilt_zero_std_rad=" + Fixed(c.tilt_zero_std_rad, 5) +
             " controller.estimation.pixel_std_px=" + Fixed(c.pixel_std_px, 2);
  std::cout << j.dump(2) << '\n';
  return 0;
}

}  // namespace
}  // namespace pantilt

int main(int argc, char** argv) {
  using namespace pantilt;
  apps::UseStderrLogger("calibrate_tilt");
  Args args;
  CLI::App app{"The tilt zero (camera pitch above the tilt encoder's reading) from a trace.csv "
               "of a person of known height standing in front of the robot, for "
               "controller.estimation.tilt_zero_rad / tilt_zero_std_rad."};
  apps::StandardFlags(app);
  app.add_option("--trace", args.trace, "trace.csv of follow_robot (or follow_sim)")
      ->required()
      ->check(CLI::ExistingFile);
  app.add_option("--person-height-m", args.person_height_m,
                 "the person's measured height, shoes on")
      ->required()
      ->check(apps::FiniteRange(0.5, 2.5));
  app.add_option("--height-std-m", args.person_height_std_m,
                 "how well that height is known")
      ->check(apps::FiniteRange(1e-4, 0.5));
  app.add_option("--robot", args.robot,
                 "robot file (NAME in robot/robots, or a path) the trace was recorded with: "
                 "camera and mount");
  apps::AddSetOption(app, &args.overrides,
                     "override robot keys, e.g. camera.fx_px=1000 for the simulator's scenario camera (default: none)");
  app.add_option("--from", args.from_s, "first trace time used, s (skip the acquisition)")
      ->check(apps::SecondsOrZero());
  app.add_option("--to", args.to_s, "last trace time used, s (0: the end)")
      ->check(apps::SecondsOrZero());
  app.add_option("--box-latency-s", args.box_latency_s,
                 "the tracker's latency (default: the robot file's)")
      ->check(apps::SecondsOrZero());
  CLI11_PARSE(app, argc, argv);
  return apps::ReportErrors([&] { return Run(args); });
}
