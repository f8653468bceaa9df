// follow_sim: one closed-loop simulation of a scenario with one controller; writes trace.csv,
// summary.json and the paper's Figure 5 plots.
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <sstream>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>
#include <spdlog/spdlog.h>

#include "pantilt/control/mpc/mpc_solver.h"
#include "pantilt/sim/closed_loop.h"
#include "pantilt/sim/controller_factory.h"
#include "pantilt/sim/scenario_loader.h"
#include "cli_common.h"
#include "plot_runner.h"
#include "variant.h"

namespace {

namespace fs = std::filesystem;
using namespace pantilt;


struct Args {
  std::string scenario = "paper-circle";
  std::string controller = "servo";
  std::string sensor;
  std::string solver;
  double duration_s = 0.0;
  long long seed = -1;
  std::vector<std::string> overrides;
  std::string variant_file;
  std::string out_dir;
  std::string drivers = "sim";
  std::string port;
  int baud_bps = 0;  // 0: the robot's bus.baud_bps
  std::string video;
  int flow_frames = 2;
  bool no_plots = false;
  bool timing = false;
  bool list = false;
};

void WriteFile(const fs::path& path, const std::string& text) {
  std::ofstream out(path, std::ios::binary);
  out << text;
  if (!out) throw std::runtime_error("cannot write " + path.string());
}

int Run(const Args& args) {
  if (args.list) {
    for (const auto& n : sim::ListScenarios()) std::cout << n << "\n";
    return 0;
  }
  std::vector<std::string> overrides;
  robot::OverrideOrigins origins;  // a variant's keys name its file; a later --set wins
  std::string controller_name = args.controller;
  if (!args.variant_file.empty()) {
    const apps::Variant variant = apps::ReadVariant(args.variant_file);
    controller_name = variant.controller;
    overrides = variant.overrides;
    origins = variant.origins;
  }
  const std::size_t variant_count = overrides.size();
  if (!args.sensor.empty()) overrides.push_back("sensor.model=" + args.sensor);
  if (!args.solver.empty()) overrides.push_back("mpc.solver=" + args.solver);
  if (args.duration_s > 0.0) overrides.push_back("duration_s=" + std::to_string(args.duration_s));
  overrides.insert(overrides.end(), args.overrides.begin(), args.overrides.end());
  for (std::size_t i = variant_count; i < overrides.size(); ++i) {
    origins.erase(overrides[i].substr(0, overrides[i].find('=')));
  }

  sim::Scenario scenario = sim::LoadScenario(args.scenario, overrides, origins);
  const std::uint64_t seed = args.seed >= 0 ? static_cast<std::uint64_t>(args.seed) : scenario.seed;
  // Untimed runs must not depend on how fast this machine is: the MPC's wall-clock deadline is
  // lifted (iteration limits still bound each solve). --timing keeps the real deadline and its
  // fallbacks on late solves.
  auto controller = sim::MakeController(
      controller_name, scenario, args.timing ? robot::Timing::kRealTime : robot::Timing::kUntimed);

  sim::RunOptions run;
  run.seed = seed;
  run.measure_time = args.timing;
  run.vision.video_path = args.video;
  run.vision.flow_frames = args.flow_frames;
  if (args.drivers == "dynamixel") {
    const sim::DynamixelActuationOptions bus{args.port, args.baud_bps};
    run.make_actuation = [bus](const sim::Scenario& s) {
      auto actuation = sim::MakeDynamixelActuation(s, bus);
      for (const std::string& line : actuation->start_log()) spdlog::info("{}", line);
      return actuation;
    };
  }
  fs::create_directories(args.out_dir);
  if (!args.video.empty()) fs::create_directories(fs::absolute(args.video).parent_path());
  const sim::RunResult result = sim::RunClosedLoop(scenario, *controller, run);

  const fs::path out(args.out_dir);
  {
    std::ofstream trace(out / "trace.csv", std::ios::binary);
    sim::WriteTraceCsv(result.rows, trace);
    if (!trace) throw std::runtime_error("cannot write " + (out / "trace.csv").string());
  }
  WriteFile(out / "summary.json", sim::SummaryJson(scenario, *controller, seed, result.metrics));

  const auto& m = result.metrics;
  // No visible step after settle_s: say so instead of printing NaN (or a zero that reads as
  // perfect tracking).
  auto px = [](double x) {
    std::ostringstream text;
    if (std::isfinite(x)) text << x << " px"; else text << "n/a";
    return text.str();
  };
  std::cout << scenario.name << " / " << controller->name() << " / seed " << seed << ": "
            << result.rows.size() << " steps, RMS e_u " << px(m.rms_e_u_px) << ", e_v "
            << px(m.rms_e_v_px) << ", e_h " << px(m.rms_e_h_px) << " (after " << m.settle_s
            << " s), visible " << 100.0 * m.visible_fraction << " %, limit violations "
            << m.limit_violations << " (joint " << m.joint_limit_violations << "), hard-stop steps "
            << m.hard_stop_steps << "\n";
  std::cout << "wrote " << (out / "trace.csv").string() << " and "
            << (out / "summary.json").string() << "\n";
  if (!args.no_plots) {
    apps::RunPlotScript("plot_follow.py", {out.string()});
    std::cout << "plots in " << out.string() << "/*.png\n";
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  pantilt::apps::UseStderrLogger("follow_sim");
  // Keeps the solvers' buffers mapped between control steps (glibc would return and re-fault
  // them every solve).
  pantilt::control::mpc::KeepHeapForRealTime();
  Args args;
  CLI::App app{"Closed-loop simulation of a wheeled robot with a pan-tilt camera following a "
               "person (trace.csv, summary.json, plots)."};
  app.add_option("--scenario", args.scenario, "shipped scenario name or YAML file")
      ->capture_default_str();
  app.add_option("--controller", args.controller, "servo, mpc, mpc-ipopt or mpc-ceres")
      ->capture_default_str();
  app.add_option("--solver", args.solver, "MPC backend for --controller mpc (sets mpc.solver)")
      ->check(CLI::IsMember({"ipopt", "ceres"}));
  app.add_option("--sensor", args.sensor, "override sensor.model")
      ->check(CLI::IsMember({"ideal", "noisy", "vision"}));
  app.add_option("--duration", args.duration_s, "override duration_s (seconds)")
      ->check(CLI::PositiveNumber);
  app.add_option("--seed", args.seed, "random seed (default: the scenario's)")
      ->check(CLI::NonNegativeNumber);
  app.add_option("--set", args.overrides, "override any scenario key, e.g. person.height_m=1.5")
      ->take_all();
  app.add_option("--variant", args.variant_file,
                 "controller variant file (controller + set: {...}), e.g. follow_tune's best.yaml; "
                 "replaces --controller, --set still applies on top")
      ->check(CLI::ExistingFile);
  app.add_option("--out", args.out_dir, "output folder");
  app.add_option("--drivers", args.drivers,
                 "sim: motor models; dynamixel: through the Dynamixel drivers over a serial bus "
                 "(an emulated bus in-process unless --port is given)")
      ->check(CLI::IsMember({"sim", "dynamixel"}))
      ->capture_default_str();
  app.add_option("--port", args.port, "serial port of an external Dynamixel bus (--drivers dynamixel)");
  app.add_option("--baud", args.baud_bps, "baud rate for --port (default: the robot's bus.baud_bps)");
  app.add_option("--video", args.video,
                 "--sensor vision: write the camera view with box, score and tracker state (AVI)");
  app.add_option("--flow-frames", args.flow_frames, "--sensor vision: FlowTrack++ K (0: NanoTrack)")
      ->capture_default_str();
  app.add_flag("--no-plots", args.no_plots, "skip the PNG plots");
  app.add_flag("--timing", args.timing,
               "measure controller wall time per step (solve_ms; makes outputs differ run to run)");
  app.add_flag("--list", args.list, "list the shipped scenarios and exit");
  app.callback([&]() {
    if (!args.list && args.out_dir.empty()) throw CLI::RequiredError("--out");
  });
  CLI11_PARSE(app, argc, argv);
  return pantilt::apps::ReportErrors([&] { return Run(args); });
}
