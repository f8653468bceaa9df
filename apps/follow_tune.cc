// follow_tune: sweeps controller parameters (grid, random or Latin hypercube), scores every
// setting by a named objective over scenarios and seeds in parallel processes, resumes an
// interrupted sweep from its sweep.csv, runs one shard of a sweep split over machines, merges
// shards, and writes the best setting as a variant file plus a Pareto plot.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <set>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>
#include <spdlog/spdlog.h>

#include "cli_common.h"
#include "pantilt/sim/controller_factory.h"
#include "pantilt/sim/scenario_loader.h"
#include "plot_runner.h"
#include "run_matrix.h"
#include "shard.h"
#include "sweep_spec.h"
#include "variant.h"

namespace {

namespace fs = std::filesystem;
using json = nlohmann::ordered_json;
using namespace pantilt::apps;

constexpr const char* kMetricColumns[] = {"rms_e_u_px",       "rms_e_v_px",
                                          "rms_e_h_px",       "visible_fraction",
                                          "limit_violations", "control_effort",
                                          "solve_ms_p99"};

std::string Num(double x) {
  if (!std::isfinite(x)) return "";
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.10g", x);
  return buf;
}

double Metric(const json& metrics, const std::string& key) {
  const json& v = metrics[key];
  return v.is_number() ? v.get<double>() : std::nan("");
}

double Objective(const json& m, const std::string& name) {
  if (name == "tracking_px") {
    return Metric(m, "rms_e_u_px") + Metric(m, "rms_e_v_px") + Metric(m, "rms_e_h_px") +
           1000.0 * (1.0 - Metric(m, "visible_fraction"));
  }
  if (name == "visible_fraction") return -Metric(m, name);
  return Metric(m, name);
}

std::string Header(const SweepSpec& spec) {
  std::string h = "id";
  for (const auto& p : spec.parameters) h += "," + p.key;
  h += ",objective";
  for (const char* c : kMetricColumns) h += std::string(",") + c;
  return h + ",failed_runs,spec_hash";
}

std::vector<std::string> Overrides(const SweepSpec& spec, const std::vector<double>& setting) {
  std::vector<std::string> o;
  for (std::size_t p = 0; p < spec.parameters.size(); ++p) {
    o.push_back(spec.parameters[p].key + "=" + Num(setting[p]));
  }
  return o;
}

// id -> csv row, from a sweep.csv written for this spec (empty when there is none). A file from
// another sweep, or a row with another spec's hash, is refused: its ids mean other settings.
std::map<int, std::string> ReadRows(const fs::path& path, const std::string& header,
                                    const std::string& spec_hash) {
  std::map<int, std::string> rows;
  std::ifstream in(path);
  if (!in) return rows;
  std::string line;
  std::getline(in, line);
  if (line != header) {
    throw std::runtime_error(path.string() +
                             " was written by a different sweep (header differs; a sweep.csv "
                             "without a spec_hash column is from an older follow_tune)");
  }
  for (int n = 2; std::getline(in, line); ++n) {
    if (line.empty()) continue;
    const std::string row_hash = line.substr(line.rfind(',') + 1);
    if (row_hash != spec_hash) {
      throw std::runtime_error(path.string() + ":" + std::to_string(n) +
                               ": written by a different spec (spec hash " + row_hash +
                               ", this spec " + spec_hash + "); refused");
    }
    rows[std::stoi(line.substr(0, line.find(',')))] = line;
  }
  return rows;
}

// Rewritten whole under a temporary name and renamed: a reader (or a sweep killed now) never
// sees half a sweep.csv.
void WriteRows(const fs::path& path, const std::string& header,
               const std::map<int, std::string>& rows) {
  std::string text = header + "\n";
  for (const auto& [id, row] : rows) text += row + "\n";
  WriteFileAtomically(path, text);
}

std::string ScoreSetting(const SweepSpec& spec, const std::string& spec_hash, int id,
                         const std::vector<double>& setting,
                         const std::vector<fs::path>& run_dirs) {
  double objective = 0.0;
  std::vector<double> sums(std::size(kMetricColumns), 0.0);
  int ok = 0, failed = 0;
  for (const auto& dir : run_dirs) {
    std::ifstream in(dir / "summary.json");
    if (!in) {
      ++failed;
      continue;
    }
    const json m = json::parse(in)["metrics"];
    objective += Objective(m, spec.objective);
    for (std::size_t c = 0; c < sums.size(); ++c) sums[c] += Metric(m, kMetricColumns[c]);
    ++ok;
  }
  std::string row = std::to_string(id);
  for (double v : setting) row += "," + Num(v);
  row += "," + Num(ok > 0 ? objective / ok : std::nan(""));
  for (double s : sums) row += "," + Num(ok > 0 ? s / ok : std::nan(""));
  return row + "," + std::to_string(failed) + "," + spec_hash;
}

struct Args {
  std::string spec_file;
  std::string out_dir;
  int jobs = pantilt::apps::DefaultJobs();
  std::string shard = "0/1";
  std::string merge;
  bool timing = false;
  bool no_plots = false;
  bool no_progress = false;
};

void RunSweep(const Args& args, const SweepSpec& spec, const std::string& spec_hash,
              std::map<int, std::string>& rows) {
  const auto settings = ExpandSettings(spec);
  const Shard shard = ParseShard(args.shard);
  std::vector<int> pending;
  int in_shard = 0;
  for (int id = 0; id < static_cast<int>(settings.size()); ++id) {
    if (!shard.Holds(static_cast<std::uint64_t>(id))) continue;
    ++in_shard;
    if (rows.count(id) == 0) pending.push_back(id);
  }
  const fs::path out(args.out_dir);
  const std::string follow_sim = (fs::path(ExecutableDirectory()) / "follow_sim").string();
  const std::size_t chunk = static_cast<std::size_t>(std::max(1, args.jobs));
  spdlog::info("{} settings in the sweep, {} in shard {}, {} already done, {} to run",
               settings.size(), in_shard, shard.Name(), in_shard - static_cast<int>(pending.size()),
               pending.size());
  for (std::size_t start = 0; start < pending.size(); start += chunk) {
    std::vector<SimJob> jobs;
    std::vector<int> job_setting;  // jobs[j] belongs to setting job_setting[j]
    std::map<int, std::vector<fs::path>> dirs;
    for (std::size_t k = start; k < std::min(pending.size(), start + chunk); ++k) {
      const int id = pending[k];
      for (const auto& scenario : spec.scenarios) {
        for (int seed : spec.seeds) {
          const fs::path dir = out / "runs" / std::to_string(id) / scenario /
                               ("seed" + std::to_string(seed));
          std::vector<std::string> argv = {"--scenario", scenario, "--controller",
                                           spec.controller, "--seed", std::to_string(seed),
                                           "--out", dir.string(), "--no-plots"};
          if (args.timing) argv.push_back("--timing");
          for (const auto& o : spec.overrides) argv.insert(argv.end(), {"--set", o});
          for (const auto& o : Overrides(spec, settings[id])) argv.insert(argv.end(), {"--set", o});
          jobs.push_back({argv, dir.string()});
          job_setting.push_back(id);
          dirs[id].push_back(dir);
        }
      }
    }
    const auto results = RunJobs(follow_sim, jobs, args.jobs, false);
    // A setting with a run someone stopped (e.g. a cancelled batch job) is not scored: its row
    // would count the run as failed for good, and a rerun could not retry it.
    std::set<int> interrupted;
    for (std::size_t j = 0; j < jobs.size(); ++j) {
      if (WasInterrupted(results[j])) interrupted.insert(job_setting[j]);
    }
    // Append as we go, so an interrupted sweep resumes from here.
    std::ofstream append(out / "sweep.csv", std::ios::app);
    for (const auto& [id, run_dirs] : dirs) {
      if (interrupted.count(id) > 0) {
        spdlog::warn("setting {}: a run was stopped by a signal; not scored, a rerun retries it",
                     id);
        continue;
      }
      rows[id] = ScoreSetting(spec, spec_hash, id, settings[id], run_dirs);
      append << rows[id] << "\n";
    }
    if (!append.flush()) throw std::runtime_error("cannot write " + (out / "sweep.csv").string());
    if (!args.no_progress) {
      // Redrawn in place on a terminal; one line per batch of settings in a log file.
      std::fprintf(stderr, StderrIsTerminal() ? "\rsettings %zu/%zu" : "settings %zu/%zu\n",
                   std::min(pending.size(), start + chunk), pending.size());
      std::fflush(stderr);
    }
  }
  if (!args.no_progress && !pending.empty() && StderrIsTerminal()) std::fprintf(stderr, "\n");
}

// Returns the best setting's id (the plot highlights it).
int WriteBest(const Args& args, const SweepSpec& spec, const std::map<int, std::string>& rows) {
  int best_id = -1;
  double best = std::numeric_limits<double>::infinity();
  std::vector<double> best_values;
  for (const auto& [id, row] : rows) {
    std::vector<std::string> cells;
    std::stringstream in(row);
    for (std::string c; std::getline(in, c, ',');) cells.push_back(c);
    const std::size_t n = spec.parameters.size();
    // cells: id, parameters, objective, metrics..., failed_runs, spec_hash
    if (cells.size() < n + 3 || cells[n + 1].empty() || cells[cells.size() - 2] != "0") continue;
    const double objective = std::stod(cells[n + 1]);
    if (objective < best) {
      best = objective;
      best_id = id;
      best_values.clear();
      for (std::size_t p = 0; p < n; ++p) best_values.push_back(std::stod(cells[p + 1]));
    }
  }
  if (best_id < 0) throw std::runtime_error("no setting finished all its runs");
  Variant v;
  v.controller = spec.controller;
  v.label = "tuned";
  v.overrides = Overrides(spec, best_values);
  const std::string comment = "follow_tune best of " + std::to_string(rows.size()) +
                              " settings: id " + std::to_string(best_id) + ", " +
                              spec.objective + " = " + Num(best) +
                              "\nuse: follow_sim --variant best.yaml ...";
  WriteFileAtomically(fs::path(args.out_dir) / "best.yaml", VariantYaml(v, comment));
  std::cout << "best setting: id " << best_id << ", " << spec.objective << " = " << Num(best);
  for (const auto& o : v.overrides) std::cout << "  " << o;
  std::cout << "\nwrote " << (fs::path(args.out_dir) / "best.yaml").string() << "\n";
  return best_id;
}

// The shards' rows: every file must exist and hold this spec's rows, and together they must
// cover every setting; otherwise the error names the shards to rerun.
std::map<int, std::string> MergeShards(const Args& args, const SweepSpec& spec,
                                       const std::string& header, const std::string& spec_hash) {
  const std::vector<std::string> files = ParseList(args.merge, "--merge");
  const std::size_t settings = ExpandSettings(spec).size();
  std::map<int, std::string> rows;
  for (const auto& file : files) {
    // A shard that never ran has no file; its settings are reported missing below, by shard.
    if (!fs::exists(file)) {
      spdlog::warn("shard file {} does not exist", file);
      continue;
    }
    if (!std::ifstream(file)) throw std::runtime_error("cannot read shard file " + file);
    for (auto& [id, row] : ReadRows(file, header, spec_hash)) {
      if (id < 0 || static_cast<std::size_t>(id) >= settings) {
        throw std::runtime_error(file + ": setting id " + std::to_string(id) +
                                 " is not in this spec's " + std::to_string(settings) +
                                 " settings");
      }
      rows.emplace(id, row);
    }
  }
  std::vector<std::pair<std::uint64_t, std::string>> missing;
  for (std::size_t id = 0; id < settings; ++id) {
    if (rows.count(static_cast<int>(id)) == 0) missing.emplace_back(id, std::to_string(id));
  }
  if (!missing.empty()) {
    throw std::runtime_error(
        MissingShardsMessage(missing, static_cast<int>(files.size()), "setting"));
  }
  return rows;
}

// Every scenario of the spec is loaded with the spec's overrides and its first setting before
// any run, so that an unknown controller, scenario or parameter fails now, naming itself,
// instead of as "no setting finished".
void ValidateSpec(const SweepSpec& spec) {
  const std::vector<std::string> known = pantilt::sim::ControllerNames();
  if (std::find(known.begin(), known.end(), spec.controller) == known.end()) {
    ParseListOf(spec.controller, "controller", known);  // throws, listing the known ones
  }
  std::vector<std::string> overrides = spec.overrides;
  const auto first = Overrides(spec, ExpandSettings(spec).front());
  overrides.insert(overrides.end(), first.begin(), first.end());
  for (const auto& scenario : spec.scenarios) pantilt::sim::LoadScenario(scenario, overrides);
}

int Run(const Args& args) {
  const SweepSpec spec = ReadSweepSpec(args.spec_file);
  const std::string header = Header(spec);
  const std::string spec_hash = SpecHash(spec);
  const Shard shard = ParseShard(args.shard);  // a bad --shard fails before --out is touched
  if (!args.merge.empty() && shard.count != 1) {
    throw std::runtime_error("--merge and --shard exclude each other");
  }
  ValidateSpec(spec);
  fs::create_directories(args.out_dir);
  const fs::path csv = fs::path(args.out_dir) / "sweep.csv";
  std::map<int, std::string> rows;
  if (!args.merge.empty()) {
    rows = MergeShards(args, spec, header, spec_hash);
  } else {
    rows = ReadRows(csv, header, spec_hash);
    if (rows.empty()) WriteRows(csv, header, rows);
    RunSweep(args, spec, spec_hash, rows);
  }
  WriteRows(csv, header, rows);  // sorted by id, whatever the completion order
  if (args.merge.empty() && ParseShard(args.shard).count > 1) {
    // One shard's best is not the sweep's: best.yaml and the plot come from the merge.
    std::cout << "shard " << args.shard << ": " << rows.size() << " settings in "
              << csv.string() << "; merge all shards for the best setting\n";
    return 0;
  }
  const int best_id = WriteBest(args, spec, rows);
  if (args.no_plots) {
    // The plot of an earlier sweep in this folder would not show this best setting.
    OutputFolder folder(args.out_dir);
    folder.RemoveStale({"pareto.png"});
    folder.Commit();
  } else {
    RunPlotScript("plot_tune.py", {args.out_dir, spec.objective, std::to_string(best_id)});
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  pantilt::apps::UseStderrLogger("follow_tune");
  Args args;
  CLI::App app{"Sweep controller parameters over scenarios and seeds; best setting and Pareto plot."};
  StandardFlags(app);
  app.add_option("--spec", args.spec_file, "sweep YAML (see README)")
      ->required()
      ->check(CLI::ExistingFile);
  app.add_option("--out", args.out_dir, "output folder (sweep.csv there is resumed)")->required();
  app.add_option("--jobs", args.jobs, "parallel processes")->check(IntegerRange(1, 1024));
  app.add_option("--shard", args.shard, "run only settings with id % n == i, as i/n");
  app.add_option("--merge", args.merge,
                 "comma-separated sweep.csv files, one per shard (all n), to merge into --out "
                 "(default: none, run the sweep)");
  app.add_flag("--timing", args.timing, "measure solve times (for the solve-time Pareto plot)");
  app.add_flag("--no-plots", args.no_plots, "skip the Pareto plot");
  app.add_flag("--no-progress", args.no_progress, "no progress output");
  CLI11_PARSE(app, argc, argv);
  return pantilt::apps::ReportErrors([&] { return Run(args); });
}
