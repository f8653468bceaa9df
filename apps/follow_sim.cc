// follow_sim: one closed-loop simulation of a scenario with one controller; writes trace.csv,
// summary.json and the paper's Figure 5 plots.
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <optional>
#include <sstream>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>
#include <spdlog/spdlog.h>

#include "pantilt/control/mpc/mpc_solver.h"
#include "pantilt/sim/closed_loop.h"
#include "pantilt/sim/controller_factory.h"
#include "pantilt/sim/scenario_loader.h"
#include "cli_common.h"
#include "plot_runner.h"
#include "versions.h"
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
  std::string seed;  // "": the scenario's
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
};

// Every digit of a double, so that an override means exactly the number given.
std::string Exact(double x) {
  std::ostringstream text;
  text << std::setprecision(17) << x;
  return text.str();
}

// Options that mean nothing for this run are an error, not a silent no-op.
void RejectOptionsThatDoNotApply(const Args& args, const std::string& controller,
                                 const sim::Scenario& scenario) {
  if (!args.video.empty() && scenario.sensor.model != sim::SensorModel::kVision) {
    throw std::invalid_argument("--video records the vision sensor's camera view: give --sensor "
                                "vision (the scenario's sensor is not vision)");
  }
  if (!args.solver.empty() && controller != "mpc") {
    throw std::invalid_argument("--solver picks the backend of --controller mpc; controller '" +
                                controller + "' has none to pick");
  }
  if ((!args.port.empty() || args.baud_bps != 0) && args.drivers != "dynamixel") {
    throw std::invalid_argument("--port and --baud apply to --drivers dynamixel only");
  }
}

// What summary.json records about how the run was made, beside what the simulator reports.
std::string WithRunRecord(const std::string& summary, const Args& args,
                          const std::string& variant_label) {
  nlohmann::ordered_json j = nlohmann::ordered_json::parse(summary);
  j["run"] = {{"drivers", args.drivers},
              {"variant", variant_label.empty() ? nlohmann::ordered_json(nullptr)
                                                : nlohmann::ordered_json(variant_label)},
              {"variant_file", args.variant_file.empty()
                                   ? nlohmann::ordered_json(nullptr)
                                   : nlohmann::ordered_json(args.variant_file)},
              {"version", apps::VersionText()},
              {"libraries", apps::LibraryVersions()}};
  return j.dump(2) + "\n";
}

int Run(const Args& args) {
  std::vector<std::string> overrides;
  robot::OverrideOrigins origins;  // a variant's keys name its file; a later --set wins
  std::string controller_name = args.controller;
  std::string variant_label;
  if (!args.variant_file.empty()) {
    const apps::Variant variant = apps::ReadVariant(args.variant_file);
    controller_name = variant.controller;
    variant_label = variant.label;
    overrides = variant.overrides;
    origins = variant.origins;
  }
  const std::size_t variant_count = overrides.size();
  if (!args.sensor.empty()) overrides.push_back("sensor.model=" + args.sensor);
  if (!args.solver.empty()) overrides.push_back("mpc.solver=" + args.solver);
  if (args.duration_s > 0.0) overrides.push_back("duration_s=" + Exact(args.duration_s));
  overrides.insert(overrides.end(), args.overrides.begin(), args.overrides.end());
  for (std::size_t i = variant_count; i < overrides.size(); ++i) {
    origins.erase(overrides[i].substr(0, overrides[i].find('=')));
  }

  sim::Scenario scenario = sim::LoadScenario(args.scenario, overrides, origins);
  RejectOptionsThatDoNotApply(args, controller_name, scenario);
  const std::uint64_t seed = args.seed.empty() ? scenario.seed : apps::ParseSeed(args.seed, "--seed");
  // Untimed runs must not depend on how fast this machine is: the MPC's wall-clock deadline is
  // lifted (iteration limits still bound each solve). --timing keeps the real deadline and its
  // fallbacks on late solves.
  auto controller = sim::MakeController(
      controller_name, scenario, args.timing ? robot::Timing::kRealTime : robot::Timing::kUntimed);

  sim::RunOptions run;
  run.seed = seed;
  run.measure_time = args.timing;

  run.vision.flow_frames = args.flow_frames;
  if (args.drivers == "dynamixel") {
    const sim::DynamixelActuationOptions bus{args.port, args.baud_bps};
    run.make_actuation = [bus](const sim::Scenario& s) {
      auto actuation = sim::MakeDynamixelActuation(s, bus);
      for (const std::string& line : actuation->start_log()) spdlog::info("{}", line);
      return actuation;
    };
  }
  // Results are staged and renamed only once the run has finished, so a run that fails leaves
  // no trace or summary (and takes back the folder it made).
  apps::OutputFolder out_folder(args.out_dir);
  // The video too is written under a temporary name: a run that fails leaves no video of it.
  std::optional<apps::StagedFile> video;
  if (!args.video.empty()) {
    video.emplace(args.video, "--video");
    run.vision.video_path = video->Path().string();
  }
  // A vision run renders every frame (minutes for a 20 s scenario): show how far it got.
  std::optional<apps::Progress> progress;
  if (scenario.sensor.model == sim::SensorModel::kVision) {
    progress.emplace("follow_sim: simulated", scenario.duration_s);
    run.on_step = [&progress](double t_s) { progress->Update(t_s); };
  }
  const sim::RunResult result = sim::RunClosedLoop(scenario, *controller, run);
  if (progress) progress->Finish();

  const fs::path out(args.out_dir);
  {
    std::ofstream trace(out_folder.Stage("trace.csv"), std::ios::binary);
    sim::WriteTraceCsv(result.rows, trace);
    if (!trace.flush()) throw std::runtime_error("cannot write " + (out / "trace.csv").string());
  }
  out_folder.Write("summary.json",
                   WithRunRecord(sim::SummaryJson(scenario, *controller, seed, result.metrics),
                                 args, variant_label));
  // The plots of an earlier run would describe another trace.
  out_folder.RemoveStale(apps::FollowSimPlots());
  out_folder.Commit();
  if (video) video->Commit();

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
  if (std::isfinite(m.person_height_raw_m)) {
    // Height estimation on: what it found and what the controller ended up using.
    auto seconds = [](double t) {
      std::ostringstream text;
      if (std::isfinite(t)) text << "from " << t << " s"; else text << "never";
      return text.str();
    };
    std::cout << "person height: true " << scenario.person.body.height_m << " m, estimate "
              << m.person_height_raw_m << " m, applied " << m.person_height_applied_m
              << " m (assumed " << scenario.controller.assumed_person_height_m
              << " m until confident), within 5 % " << seconds(m.height_within_5pct_s) << "\n";
  }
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
  pantilt::apps::StandardFlags(app);
  app.add_option("--scenario", args.scenario, "shipped scenario name or YAML file");
  app.add_option("--controller", args.controller, "servo, mpc, mpc-ipopt or mpc-ceres")
      ->check(CLI::IsMember(pantilt::sim::ControllerNames()));
  app.add_option("--solver", args.solver,
                 "MPC backend for --controller mpc (sets mpc.solver; default: the scenario's)")
      ->check(CLI::IsMember({"ipopt", "ceres"}));
  app.add_option("--sensor", args.sensor, "override sensor.model (default: the scenario's)")
      ->check(CLI::IsMember({"ideal", "noisy", "vision"}));
  app.add_option("--duration", args.duration_s, "override duration_s (default: the scenario's)")
      ->check(pantilt::apps::PositiveSeconds())
      ->default_str("");
  app.add_option("--seed", args.seed, "random seed (default: the scenario's)")
      ->check(pantilt::apps::SeedValue());
  app.add_option("--set", args.overrides,
                 "override any scenario key, e.g. person.height_m=1.5 (default: none)")
      ->take_all()
      ->default_str("");
  app.add_option("--variant", args.variant_file,
                 "controller variant file (controller + set: {...}), e.g. follow_tune's best.yaml; "
                 "replaces --controller, --set still applies on top (default: none)")
      ->check(CLI::ExistingFile);
  app.add_option("--out", args.out_dir, "output folder")->required();
  app.add_option("--drivers", args.drivers,
                 "sim: motor models; dynamixel: through the Dynamixel drivers over a serial bus "
                 "(an emulated bus in-process unless --port is given)")
      ->check(CLI::IsMember({"sim", "dynamixel"}));
  app.add_option("--port", args.port,
                 "serial port of an external Dynamixel bus (--drivers dynamixel; default: an "
                 "emulated bus in-process)");
  app.add_option("--baud", args.baud_bps, "baud rate for --port (default: the robot's bus.baud_bps)")
      ->default_str("");
  app.add_option("--video", args.video,
                 "--sensor vision: write the camera view with box, score and tracker state (AVI; "
                 "default: none)");
  app.add_option("--flow-frames", args.flow_frames, "--sensor vision: FlowTrack++ K (0: NanoTrack)")
      ->check(pantilt::apps::IntegerRange(0, 64));
  app.add_flag("--no-plots", args.no_plots, "skip the PNG plots");
  app.add_flag("--timing", args.timing,
               "measure controller wall time per step (solve_ms; makes outputs differ run to run)");
  // Like --version: answered while parsing, so that --out is not required for it.
  app.add_flag_callback(
         "--list",
         [] {
           for (const auto& n : pantilt::sim::ListScenarios()) std::cout << n << "\n";
           throw CLI::Success();
         },
         "list the shipped scenarios and exit")
      ->trigger_on_parse();
  CLI11_PARSE(app, argc, argv);
  return pantilt::apps::ReportErrors([&] { return Run(args); });
}
