// follow_compare: a matrix of controllers x scenarios x seeds, run in parallel processes, with
// results.csv, a Markdown report (stdout and report.md) and overlay plots per scenario.
#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iomanip>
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

#include "pantilt/sim/controller_factory.h"
#include "pantilt/sim/lost_accounting.h"
#include "pantilt/sim/scenario_loader.h"
#include "cli_common.h"
#include "plot_runner.h"
#include "run_matrix.h"
#include "variant.h"

namespace {

namespace fs = std::filesystem;
using pantilt::apps::ReadVariant;
using pantilt::apps::SimJob;
using pantilt::apps::Variant;
using json = nlohmann::ordered_json;

struct RunKey {
  std::string scenario;
  const Variant* variant;
  std::uint64_t seed;
  fs::path dir;
};

// Metric columns of the report: summary key, header, whether larger is better.
// Not a summary metric: the median of every re-acquisition time of all seeds' runs, pooled
// (summary.json's reacquire_times_s), so that a seed with many outages weighs as many.
constexpr const char* kPooledReacquireMedian = "pooled reacquire median";

struct Column {
  const char* key;
  const char* header;
  bool higher_is_better;
};
constexpr Column kColumns[] = {
    {"rms_e_u_px", "RMS e_u [px]", false},   {"rms_e_v_px", "RMS e_v [px]", false},
    {"rms_e_h_px", "RMS e_h [px]", false},   {"visible_fraction", "visible", true},
    {"limit_violations", "violations", false}, {"control_effort", "effort", false},
    {"solve_ms_p50", "solve p50 [ms]", false}, {"solve_ms_p99", "solve p99 [ms]", false},
    {"fallback_steps", "fallbacks", false},
    {"no_box_in_view_fraction", "no box, in view", false},
    {"out_of_image_fraction", "out of image", false},
    {"out_of_reach_fraction", "out of reach", false},
    {kPooledReacquireMedian, "re-acq p50 [s]", false}};

std::string Format(double x) {
  if (!std::isfinite(x)) return "n/a";
  std::ostringstream s;
  s << std::setprecision(4) << x;
  return s.str();
}

// One metric of a run's summary, or null when the run failed or did not measure it (json's
// const operator[] on a missing key is undefined behaviour: a failed run crashed the report).
json Metric(const json& summary, const std::string& key) {
  const auto metrics = summary.find("metrics");
  if (metrics == summary.end() || !metrics->is_object()) return nullptr;
  const auto v = metrics->find(key);
  return v == metrics->end() ? json(nullptr) : *v;
}

double PooledReacquireMedian(const std::vector<json>& summaries) {
  std::vector<double> times;
  for (const json& s : summaries) {
    const auto list = s.find("reacquire_times_s");
    if (list == s.end() || !list->is_array()) continue;
    for (const json& t : *list) times.push_back(t.get<double>());
  }
  return pantilt::sim::Median(times);
}

// Mean over seeds of one metric for one scenario and variant; NaN when not measured.
double MeanMetric(const std::vector<json>& summaries, const char* key) {
  if (std::string(key) == kPooledReacquireMedian) return PooledReacquireMedian(summaries);
  double sum = 0.0;
  int n = 0;
  for (const json& s : summaries) {
    const json v = Metric(s, key);
    if (v.is_number()) {
      sum += v.get<double>();
      ++n;
    }
  }
  return n == 0 ? std::nan("") : sum / n;
}

std::string ScenarioTable(const std::string& scenario, const std::vector<Variant>& variants,
                          const std::map<std::string, std::vector<json>>& by_variant) {
  std::vector<std::vector<double>> values;
  for (const auto& v : variants) {
    std::vector<double> row;
    for (const auto& c : kColumns) row.push_back(MeanMetric(by_variant.at(v.label), c.key));
    values.push_back(row);
  }
  std::ostringstream md;
  md << "\n### " << scenario << "\n\n| controller |";
  for (const auto& c : kColumns) md << ' ' << c.header << " |";
  md << "\n|---|";
  for (std::size_t i = 0; i < std::size(kColumns); ++i) md << "---|";
  md << '\n';
  for (std::size_t r = 0; r < variants.size(); ++r) {
    md << "| " << variants[r].label << " |";
    for (std::size_t c = 0; c < std::size(kColumns); ++c) {
      bool best = std::isfinite(values[r][c]) && variants.size() > 1;
      for (std::size_t o = 0; o < variants.size() && best; ++o) {
        if (!std::isfinite(values[o][c])) continue;
        best = kColumns[c].higher_is_better ? values[r][c] >= values[o][c]
                                            : values[r][c] <= values[o][c];
      }
      const std::string cell = Format(values[r][c]);
      md << ' ' << (best ? "**" + cell + "**" : cell) << " |";
    }
    md << '\n';
  }
  return md.str();
}

std::string ResultsCsv(const std::vector<RunKey>& runs, const std::vector<json>& summaries) {
  std::ostringstream csv;
  csv << "scenario,controller,seed";
  // The columns come from the first run that produced metrics; failed runs get empty cells.
  std::vector<std::string> keys;
  for (const json& s : summaries) {
    const auto metrics = s.find("metrics");
    if (metrics == s.end() || !metrics->is_object() || metrics->empty()) continue;
    for (const auto& kv : metrics->items()) keys.push_back(kv.key());
    break;
  }
  for (const auto& key : keys) csv << ',' << key;
  csv << '\n';
  for (std::size_t i = 0; i < runs.size(); ++i) {
    csv << runs[i].scenario << ',' << runs[i].variant->label << ',' << runs[i].seed;
    for (const auto& key : keys) {
      const json v = Metric(summaries[i], key);
      csv << ',' << (v.is_number() ? v.dump() : "");
    }
    csv << '\n';
  }
  return csv.str();
}

constexpr const char* kResultsHeader = "scenario,controller,seed";
// What follow_sim writes into a run folder, beside the log RunJobs writes.
std::vector<std::string> RunFolderFiles() {
  std::vector<std::string> files = pantilt::apps::FollowSimPlots();
  files.insert(files.end(), {"trace.csv", "summary.json", "log.txt"});
  return files;
}

// Removes the files of run folders this comparison owns (runs/<scenario>/<label>/seed<N>/) and
// the folders left empty, up to runs/.
void ClearRunFolder(const fs::path& out, const fs::path& dir) {
  std::error_code ec;
  if (!fs::is_directory(dir, ec)) return;
  {
    pantilt::apps::OutputFolder folder(dir);
    folder.RemoveStale(RunFolderFiles());
    folder.Commit();
  }
  for (fs::path d = dir; d != out / "runs" && d.has_parent_path() && fs::is_empty(d, ec);
       d = d.parent_path()) {
    fs::remove(d, ec);
  }
}

// A rerun into the folder of an earlier comparison: its results.csv, report.md and overlays, and
// the run folders of runs this matrix does not make, would sit beside the new runs as if they
// were theirs. They are the earlier follow_compare's outputs (its results.csv lists them), so
// they go before the first run starts; the rest of the folder is left as it is. A results.csv
// that follow_compare did not write is refused, not overwritten.
void ForgetEarlierComparison(const fs::path& out, const std::set<fs::path>& new_runs) {
  const fs::path csv_path = out / "results.csv";
  if (!fs::exists(csv_path)) return;
  std::ifstream csv(csv_path);
  std::string line;
  std::getline(csv, line);
  if (line.rfind(kResultsHeader, 0) != 0) {
    throw std::runtime_error(csv_path.string() + " was not written by follow_compare; give "
                             "another --out");
  }
  std::set<std::string> scenarios;
  while (std::getline(csv, line)) {
    std::vector<std::string> cells;
    std::stringstream row(line);
    for (std::string cell; cells.size() < 3 && std::getline(row, cell, ',');) cells.push_back(cell);
    // Names as follow_compare files them: never a path that leads out of runs/.
    const auto is_name = [](const std::string& c) {
      return !c.empty() && c != "." && c != ".." && c.find('/') == std::string::npos;
    };
    if (cells.size() < 3 || !is_name(cells[0]) || !is_name(cells[1]) || !is_name(cells[2])) continue;
    scenarios.insert(cells[0]);
    const fs::path dir = out / "runs" / cells[0] / cells[1] / ("seed" + cells[2]);
    if (new_runs.count(dir) == 0) ClearRunFolder(out, dir);
  }
  csv.close();
  std::error_code ec;
  for (const std::string& scenario : scenarios) fs::remove(out / (scenario + ".png"), ec);
  fs::remove(out / "report.md", ec);
  fs::remove(csv_path, ec);
}

struct Args {
  std::string controllers = "servo";
  std::vector<std::string> variant_files;
  std::string scenarios = "all";
  std::string seeds = "1";
  double duration_s = 0.0;  // 0: each scenario's own
  int jobs = pantilt::apps::DefaultJobs();
  std::vector<std::string> overrides;
  std::string out_dir;
  bool timing = false;
  bool no_plots = false;
  bool no_progress = false;
};

// A scenario of the matrix: what follow_sim is given, and the name its runs are filed under.
struct ScenarioRef {
  std::string arg;   // shipped name or file path
  std::string name;  // the scenario's name (its file name unless it sets name:)
};

// Every scenario is loaded with the matrix's overrides before any run starts, so that a wrong
// name, path or --set fails at once instead of as "every run failed".
std::vector<ScenarioRef> ResolveScenarios(const Args& args) {
  std::vector<ScenarioRef> out;
  const std::vector<std::string> given = args.scenarios == "all"
                                             ? pantilt::sim::ListScenarios()
                                             : pantilt::apps::ParseList(args.scenarios, "--scenarios");
  std::map<std::string, std::string> by_name;
  for (const std::string& arg : given) {
    const std::string name = pantilt::sim::LoadScenario(arg, args.overrides).name;
    const auto [it, fresh] = by_name.emplace(name, arg);
    if (!fresh) {
      throw std::runtime_error("--scenarios: '" + it->second + "' and '" + arg +
                               "' are both named '" + name + "'");
    }
    out.push_back({arg, name});
  }
  return out;
}

std::vector<Variant> ResolveVariants(const Args& args) {
  std::vector<Variant> variants;
  for (const auto& c : pantilt::apps::ParseListOf(args.controllers, "--controllers",
                                                  pantilt::sim::ControllerNames())) {
    variants.push_back({c, c, {}, "", {}});
  }
  for (const auto& f : args.variant_files) variants.push_back(ReadVariant(f));
  std::set<std::string> labels;
  const std::vector<std::string> known = pantilt::sim::ControllerNames();
  for (const Variant& v : variants) {
    if (std::find(known.begin(), known.end(), v.controller) == known.end()) {
      throw std::runtime_error(v.source + ": unknown controller '" + v.controller + "'");
    }
    if (!labels.insert(v.label).second) {
      throw std::runtime_error("two controllers are labelled '" + v.label +
                               "' (a variant file's label: sets it)");
    }
  }
  return variants;
}

int Run(const Args& args) {
  const std::vector<Variant> variants = ResolveVariants(args);
  const std::vector<ScenarioRef> scenarios = ResolveScenarios(args);
  const std::vector<std::uint64_t> seeds = pantilt::apps::ParseSeeds(args.seeds, "--seeds");
  if (variants.empty() || scenarios.empty() || seeds.empty()) {
    throw std::runtime_error("nothing to run: give controllers, scenarios and seeds");
  }

  const fs::path out(args.out_dir);
  std::vector<RunKey> runs;
  std::vector<SimJob> jobs;
  for (const auto& scenario : scenarios) {
    for (const auto& v : variants) {
      for (std::uint64_t seed : seeds) {
        const fs::path dir =
            out / "runs" / scenario.name / v.label / ("seed" + std::to_string(seed));
        std::vector<std::string> argv = {"--scenario", scenario.arg, "--controller", v.controller,
                                         "--seed",     std::to_string(seed), "--out", dir.string(),
                                         "--no-plots"};
        if (args.timing) argv.push_back("--timing");
        if (args.duration_s > 0.0) {
          argv.insert(argv.end(), {"--duration", std::to_string(args.duration_s)});
        }
        for (const auto& o : args.overrides) argv.insert(argv.end(), {"--set", o});
        // A variant file goes as it is, so that an error in it names the file and line.
        if (!v.source.empty()) argv.insert(argv.end(), {"--variant", v.source});
        runs.push_back({scenario.name, &v, seed, dir});
        jobs.push_back({argv, dir.string()});
      }
    }
  }
  // Results are staged in the folder and renamed once the report is complete: a comparison that
  // fails leaves no results.csv or report.md (and takes back the folder it made).
  pantilt::apps::OutputFolder out_folder(out);
  std::set<fs::path> new_runs;
  for (const RunKey& r : runs) new_runs.insert(r.dir);
  ForgetEarlierComparison(out, new_runs);
  // A run that fails must not leave the summary of an earlier run in its folder.
  for (const RunKey& r : runs) ClearRunFolder(out, r.dir);
  const std::string follow_sim = (fs::path(pantilt::apps::ExecutableDirectory()) / "follow_sim").string();
  const auto results = pantilt::apps::RunJobs(follow_sim, jobs, args.jobs, !args.no_progress);

  std::vector<json> summaries;
  int failed = 0;
  for (std::size_t i = 0; i < runs.size(); ++i) {
    std::ifstream in(runs[i].dir / "summary.json");
    if (results[i].exit_code != 0 || !in) {
      spdlog::error("run failed: {} (see {})", runs[i].dir.string(),
                    (runs[i].dir / "log.txt").string());
      ++failed;
      summaries.push_back(json{{"metrics", json::object()}});
      continue;
    }
    summaries.push_back(json::parse(in));
  }
  if (failed == static_cast<int>(runs.size())) throw std::runtime_error("every run failed");

  out_folder.Write("results.csv", ResultsCsv(runs, summaries));
  std::ostringstream report;
  report << "# follow_compare\n\nMeans over seeds " << args.seeds
         << "; best value per column in bold. RMS errors from the exact projections after each "
            "scenario's settle_s. Lost time as shares of the run: no box while the person is in "
            "the image, person out of the image, person out of reach (sim/README.md); re-acq "
            "p50: median time from the person back in view to the first accepted box, over all "
            "seeds' outages (n/a: none)."
         << (args.timing ? "" : " Solve times: run with --timing to measure them.") << '\n';
  for (const auto& scenario : scenarios) {
    std::map<std::string, std::vector<json>> by_variant;
    for (std::size_t i = 0; i < runs.size(); ++i) {
      if (runs[i].scenario == scenario.name) {
        by_variant[runs[i].variant->label].push_back(summaries[i]);
      }
    }
    report << ScenarioTable(scenario.name, variants, by_variant);
  }
  out_folder.Write("report.md", report.str());
  out_folder.Commit();
  std::cout << report.str();
  if (!args.no_plots) pantilt::apps::RunPlotScript("plot_compare.py", {out.string()});
  return failed == 0 ? 0 : 2;
}

}  // namespace

int main(int argc, char** argv) {
  pantilt::apps::UseStderrLogger("follow_compare");
  Args args;
  CLI::App app{"Compare controllers over scenarios and seeds, in parallel processes."};
  pantilt::apps::StandardFlags(app);
  app.add_option("--controllers", args.controllers, "comma-separated controller names");
  app.add_option("--variant", args.variant_files,
                 "YAML file: controller, label, set {key: value} (repeatable; default: none)")
      ->check(CLI::ExistingFile)
      ->default_str("");
  app.add_option("--scenarios", args.scenarios, "comma-separated names or YAML files, or all");
  app.add_option("--seeds", args.seeds, "comma-separated seeds");
  app.add_option("--duration", args.duration_s, "override every scenario's duration_s (0: its own)")
      ->check(pantilt::apps::SecondsOrZero());
  app.add_option("--jobs", args.jobs, "parallel processes")
      ->check(pantilt::apps::IntegerRange(1, 1024));
  app.add_option("--set", args.overrides,
                 "scenario override for every run (repeatable; default: none)")
      ->default_str("");
  app.add_option("--out", args.out_dir, "output folder")->required();
  app.add_flag("--timing", args.timing, "measure solve times (results then vary run to run)");
  app.add_flag("--no-plots", args.no_plots, "skip the overlay plots");
  app.add_flag("--no-progress", args.no_progress, "no progress bar");
  CLI11_PARSE(app, argc, argv);
  return pantilt::apps::ReportErrors([&] { return Run(args); });
}
