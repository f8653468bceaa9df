// follow_faults: the hardware-in-the-loop closed loop once per bus fault (corrupted bytes,
// dropped and delayed replies, a deaf bus, hardware errors, the port vanishing) for each
// controller; one table of invariant breaches, corrupted goals applied, bus errors and the time
// from the fault to the motors stopped (faults.md, faults.csv, and the table on stdout).
#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <stdexcept>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>
#include <spdlog/spdlog.h>

#include "pantilt/control/mpc/mpc_solver.h"
#include "pantilt/sim/controller_factory.h"
#include "pantilt/sim/scenario_loader.h"
#include "cli_common.h"
#include "fault_runs.h"

namespace {

namespace fs = std::filesystem;
using namespace pantilt;

// As follow_sim's untimed runs: results must not depend on how fast this machine is.

struct Args {
  std::string scenario = "paper-circle";
  std::string controllers = "servo";
  std::string cases = "all";
  long long seed = -1;
  double duration_s = 0.0;
  double onset_s = -1.0;
  faults::CaseSettings settings;
  std::vector<std::string> overrides;
  std::string out_dir;
};

std::vector<faults::FaultCase> SelectCases(const Args& args) {
  std::vector<faults::FaultCase> all = faults::StandardCases(args.settings);  // not const: moved
  if (args.cases == "all") return all;
  std::vector<faults::FaultCase> chosen;
  for (const std::string& family : apps::ParseListOf(args.cases, "--cases", faults::CaseFamilies())) {
    for (const auto& c : all) {
      if (faults::InFamily(c, family)) chosen.push_back(c);
    }
  }
  return chosen;
}

int Run(const Args& args) {
  std::vector<std::string> overrides = args.overrides;
  if (args.duration_s > 0.0) overrides.push_back("duration_s=" + std::to_string(args.duration_s));
  sim::Scenario scenario = sim::LoadScenario(args.scenario, overrides);
  faults::RunSettings run;
  run.seed = args.seed >= 0 ? static_cast<std::uint64_t>(args.seed) : scenario.seed;
  run.onset_s = args.onset_s >= 0.0 ? args.onset_s : faults::DefaultOnset_s(scenario);
  if (run.onset_s >= scenario.duration_s) {
    throw std::invalid_argument("--fault-at " + std::to_string(run.onset_s) +
                                " s must lie inside the run (duration_s " +
                                std::to_string(scenario.duration_s) + ")");
  }
  const std::vector<faults::FaultCase> cases = SelectCases(args);

  std::vector<faults::FaultResult> results;
  for (const std::string& controller :
       apps::ParseListOf(args.controllers, "--controllers", sim::ControllerNames())) {
    run.controller = controller;
    for (const faults::FaultCase& fault : cases) {
      spdlog::info("{} / {} ...", controller, fault.key);
      results.push_back(faults::RunFaultCase(scenario, fault, run));
    }
  }

  std::string csv = faults::CsvHeader();
  for (const auto& r : results) csv += faults::CsvRow(r);
  char title[256];
  std::snprintf(title, sizeof title,
                "# Faults in the loop: %s, seed %llu, %.1f s; replies lost, hardware errors, port "
                "vanish and noise burst strike at t = %.3f s\n\n",
                scenario.name.c_str(), static_cast<unsigned long long>(run.seed),
                scenario.duration_s, run.onset_s);
  const std::string md = title + faults::MarkdownTable(results);
  const fs::path out(args.out_dir);
  // Both files are staged and renamed together: a failure leaves neither.
  apps::OutputFolder folder(out);
  folder.Write("faults.csv", csv);
  folder.Write("faults.md", md);
  folder.Commit();
  std::cout << md << "\nwrote " << (out / "faults.csv").string() << " and "
            << (out / "faults.md").string() << "\n";
  for (const auto& r : results) {
    if (!r.Passed()) return 2;
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  pantilt::apps::UseStderrLogger("follow_faults");
  pantilt::control::mpc::KeepHeapForRealTime();
  Args args;
  CLI::App app{"Fault injection in the hardware-in-the-loop closed loop: one run per bus fault "
               "and controller; faults.md and faults.csv."};
  pantilt::apps::StandardFlags(app);
  app.add_option("--scenario", args.scenario, "shipped scenario name or YAML file");
  // --controllers as in follow_compare and follow_soak; --controller is the old spelling.
  app.add_option("--controllers,--controller", args.controllers,
                 "servo, mpc-ipopt, mpc-ceres (or mpc); a comma list runs each");
  app.add_option("--cases", args.cases,
                 "all, or a comma list of: none, corrupt, drop, delay, replies-lost, "
                 "hw-error-tilt, hw-error-wheel, port-vanish, noise-burst");
  app.add_option("--seed", args.seed, "random seed (default: the scenario's)")
      ->check(pantilt::apps::SeedValue())
      ->default_str("");
  app.add_option("--duration", args.duration_s, "override duration_s (default: the scenario's)")
      ->check(pantilt::apps::PositiveSeconds())
      ->default_str("");
  app.add_option("--fault-at", args.onset_s,
                 "onset of replies-lost, hw-error, port-vanish and noise-burst (s; default: "
                 "mid-run)")
      ->check(pantilt::apps::SecondsOrZero())
      ->default_str("");
  app.add_option("--corrupt-rates", args.settings.corrupt_rates,
                 "byte corruption rates, both directions")
      ->delimiter(',')
      ->check(pantilt::apps::FiniteRange(0.0, 1.0));
  app.add_option("--drop-rate", args.settings.drop_rate, "reply drop rate")
      ->check(pantilt::apps::FiniteRange(0.0, 1.0));
  app.add_option("--delay", args.settings.delay_s,
                 "reply delay (s, wall clock; keep it below the 0.2 s bus timeout margin)")
      ->check(pantilt::apps::FiniteRange(0.0, 0.1));
  app.add_option("--set", args.overrides, "override any scenario key, e.g. person.height_m=1.5 (default: none)")
      ->take_all()
      ->default_str("");
  app.add_option("--out", args.out_dir, "output folder")->required();
  CLI11_PARSE(app, argc, argv);
  return pantilt::apps::ReportErrors([&] { return Run(args); });
}
