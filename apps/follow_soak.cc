// follow_soak: seeded random scenarios x controllers, each run in its own follow_sim process
// (crashes and hangs are caught, Ipopt stays single-threaded per process), with the invariants
// follow_sim checks on every control step (finite commands, no command beyond a hard limit, no
// joint commanded past its limit; motor hard-stop steps reported beside them) summed into one
// table. A soak can be split into shards over machines
// (--shard i/n) and the shards' soak.csv files merged (--merge); an interrupted soak resumes.
#include <algorithm>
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
#include "pantilt/sim/scenario_generator.h"
#include "pantilt/sim/scenario_loader.h"
#include "cli_common.h"
#include "run_matrix.h"
#include "shard.h"

namespace {

namespace fs = std::filesystem;
using json = nlohmann::ordered_json;
using namespace pantilt;

struct Args {
  int runs = 50;
  std::string controllers = "servo";
  std::uint64_t seed = 1;
  int jobs = pantilt::apps::DefaultJobs();
  double timeout_s = 120.0;
  double duration_s = 0.0;
  std::string out_dir;
  std::string shard = "0/1";
  std::string merge;
  // --set: applied by follow_sim on top of every generated scenario (and to the control rates
  // the table uses); part of each run's identity, so a resumed soak with other overrides reruns.
  std::vector<std::string> overrides;
  bool no_progress = false;
};

constexpr const char* kHeader =
    "scenario_seed,controller,exit_code,timed_out,steps,limit_violations,fallback_steps,"
    "lost_steps,visible_fraction,rms_e_u_px,joint_limit_violations,hard_stop_steps,"
    "no_box_in_view_steps,out_of_image_steps,out_of_reach_steps,reacquire_missed,"
    "refused_boxes,reacquire_times_s";
// The summary metrics soak.csv keeps, in its column order. The last is summary.json's list of
// re-acquisition times, its numbers joined by ';' (empty: none).
constexpr const char* kMetrics[] = {"limit_violations",     "fallback_steps",
                                    "lost_steps",           "visible_fraction",
                                    "rms_e_u_px",           "joint_limit_violations",
                                    "hard_stop_steps",      "no_box_in_view_steps",
                                    "out_of_image_steps",   "out_of_reach_steps",
                                    "reacquire_missed",     "refused_boxes",
                                    "reacquire_times_s"};
constexpr const char* kReacquireTimes = "reacquire_times_s";
constexpr std::size_t kMetricCount = std::size(kMetrics);

// One line of soak.csv. The metric cells are kept as text (JSON numbers as follow_sim wrote
// them), so a merged soak.csv repeats the shards' cells byte for byte and the table is computed
// from the same text whether the rows come from runs or from shard files.
struct Row {
  std::uint64_t scenario_seed = 0;
  std::string controller;
  int exit_code = -1;
  bool timed_out = false;
  int steps = 0;
  bool finished = false;  // summary.json read; otherwise the metric cells are empty
  std::vector<std::string> metrics = std::vector<std::string>(kMetricCount);
};

double MetricValue(const Row& r, const char* key) {
  for (std::size_t c = 0; c < kMetricCount; ++c) {
    if (std::string(kMetrics[c]) == key) return std::stod(r.metrics[c]);
  }
  throw std::logic_error(std::string("no soak metric ") + key);
}

std::vector<double> ReacquireTimes(const Row& r) {
  std::vector<double> times;
  const std::string& cell = r.metrics[kMetricCount - 1];
  std::size_t start = 0;
  while (start < cell.size()) {
    std::size_t end = cell.find(';', start);
    if (end == std::string::npos) end = cell.size();
    times.push_back(std::stod(cell.substr(start, end - start)));
    start = end + 1;
  }
  return times;
}

std::string CsvLine(const Row& r) {
  std::ostringstream line;
  line << r.scenario_seed << ',' << r.controller << ',' << r.exit_code << ',' << r.timed_out
       << ',' << r.steps;
  for (const auto& cell : r.metrics) line << ',' << cell;
  return line.str();
}

std::vector<std::string> SplitCells(const std::string& line) {
  std::vector<std::string> cells;
  std::size_t start = 0;
  for (std::size_t comma; (comma = line.find(',', start)) != std::string::npos; start = comma + 1) {
    cells.push_back(line.substr(start, comma - start));
  }
  cells.push_back(line.substr(start));
  return cells;
}

Row ParseCsvLine(const std::string& line, const std::string& where) {
  const auto cells = SplitCells(line);
  if (cells.size() != 5 + kMetricCount) throw std::runtime_error(where + ": wrong number of cells");
  Row r;
  try {
    r.scenario_seed = std::stoull(cells[0]);
    r.controller = cells[1];
    r.exit_code = std::stoi(cells[2]);
    r.timed_out = cells[3] == "1";
    r.steps = std::stoi(cells[4]);
  } catch (const std::exception&) {
    throw std::runtime_error(where + ": not a soak.csv row");
  }
  std::copy(cells.begin() + 5, cells.end(), r.metrics.begin());
  r.finished = !r.metrics[0].empty();
  return r;
}

struct Totals {
  int runs = 0, steps = 0, breaches = 0, joint_breaches = 0, hard_stops = 0, crashes = 0,
      hangs = 0, fallbacks = 0;
  double lost_s = 0.0;
  // Step counts of the three-way split (sim/include/pantilt/sim/lost_accounting.h).
  long lost_steps = 0, no_box_in_view = 0, out_of_image = 0, out_of_reach = 0, missed = 0,
       refused = 0;
  std::vector<double> reacquire_s;
  std::vector<const Row*> rows;
};

// A share of the finished runs' steps, in percent; n/a without steps.
std::string Percent(long part, long whole) {
  if (whole <= 0) return "n/a";
  std::ostringstream s;
  s << std::fixed << std::setprecision(2) << 100.0 * static_cast<double>(part) / whole << " %";
  return s.str();
}

// The p-quantile (nearest rank, linear between ranks) of the samples in seconds; n/a without.
std::string Quantile(std::vector<double> v, double p) {
  if (v.empty()) return "n/a";
  std::sort(v.begin(), v.end());
  const double rank = p * static_cast<double>(v.size() - 1);
  const auto lo = static_cast<std::size_t>(rank);
  const std::size_t hi = std::min(lo + 1, v.size() - 1);
  std::ostringstream s;
  s << std::fixed << std::setprecision(3) << v[lo] + (rank - static_cast<double>(lo)) * (v[hi] - v[lo]);
  return s.str();
}

sim::Scenario SoakScenario(const Args& args, std::uint64_t seed) {
  sim::Scenario scenario = sim::GenerateScenario(seed);
  if (args.duration_s > 0.0) scenario.duration_s = args.duration_s;
  return scenario;
}

std::string ScenarioFileName(std::uint64_t seed) { return "seed" + std::to_string(seed) + ".yaml"; }

// The scenario a run of `seed` simulates: the generated one as written to scenarios/, read back
// with --set on top, as follow_sim reads it. A wrong override throws, naming "seedN.yaml (--set)".
sim::Scenario RunScenario(const Args& args, std::uint64_t seed) {
  const std::string name = ScenarioFileName(seed);
  return sim::ParseScenario(
      sim::ConfigSection::LoadString(sim::ScenarioYaml(SoakScenario(args, seed)), name,
                                     args.overrides),
      name);
}

// Every seed's control rate, which turns lost steps into seconds (the generator is seeded, so a
// merge finds the same rates as the runs had; --set may change them).
class ControlRates {
 public:
  explicit ControlRates(const Args& args) : args_(args) {}
  double Of(std::uint64_t seed) {
    auto it = hz_.find(seed);
    if (it == hz_.end()) it = hz_.emplace(seed, RunScenario(args_, seed).control_hz).first;
    return it->second;
  }

 private:
  const Args& args_;
  std::map<std::uint64_t, double> hz_;
};

// One word of a shell command: as it is when it needs no quoting, else in single quotes.
std::string ShellWord(const std::string& word) {
  const bool plain = !word.empty() && word.find_first_not_of(
      "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789_.,=+-/:") == std::string::npos;
  if (plain) return word;
  std::string quoted = "'";
  for (char c : word) quoted += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return quoted + "'";
}

// Runs as printed from the soak's folder: the program by its full path (a soak's folder and a
// merged one print the same, so the paths inside stay relative), with the soak's --set.
std::string Replay(const Row& r, const std::vector<std::string>& overrides) {
  std::string command = (fs::path(apps::ExecutableDirectory()) / "follow_sim").string() +
                        " --scenario scenarios/" + ScenarioFileName(r.scenario_seed) +
                        " --controller " + r.controller;
  for (const auto& o : overrides) command += " --set " + ShellWord(o);
  return command + " --out runs/replay";
}

std::string Table(const std::vector<Row>& rows, ControlRates& rates,
                  const std::vector<std::string>& overrides) {
  std::map<std::string, Totals> totals;
  auto lost_s = [&](const Row& r) {
    return r.finished ? MetricValue(r, "lost_steps") / rates.Of(r.scenario_seed) : 0.0;
  };
  for (const Row& r : rows) {
    Totals& t = totals[r.controller];
    ++t.runs;
    t.rows.push_back(&r);
    if (r.timed_out) {
      ++t.hangs;
    } else if (!r.finished) {
      ++t.crashes;
    }
    if (!r.finished) continue;
    t.steps += r.steps;
    t.breaches += static_cast<int>(MetricValue(r, "limit_violations"));
    t.joint_breaches += static_cast<int>(MetricValue(r, "joint_limit_violations"));
    t.hard_stops += static_cast<int>(MetricValue(r, "hard_stop_steps"));
    t.fallbacks += static_cast<int>(MetricValue(r, "fallback_steps"));
    t.lost_s += lost_s(r);
    t.lost_steps += static_cast<long>(MetricValue(r, "lost_steps"));
    t.no_box_in_view += static_cast<long>(MetricValue(r, "no_box_in_view_steps"));
    t.out_of_image += static_cast<long>(MetricValue(r, "out_of_image_steps"));
    t.out_of_reach += static_cast<long>(MetricValue(r, "out_of_reach_steps"));
    t.missed += static_cast<long>(MetricValue(r, "reacquire_missed"));
    t.refused += static_cast<long>(MetricValue(r, "refused_boxes"));
    const std::vector<double> times = ReacquireTimes(r);
    t.reacquire_s.insert(t.reacquire_s.end(), times.begin(), times.end());
  }
  std::ostringstream md;
  if (!overrides.empty()) {
    md << "Every run with";
    for (const auto& o : overrides) md << " `--set " << o << "`";
    md << ".\n\n";
  }
  // Joint-limit steps are part of the breaches; hard-stop steps are physics, counted apart.
  md << "| controller | runs | steps | invariant breaches | of them joint-limit | hard-stop steps "
        "| crashes | hangs | fallbacks | lost-person time [s] |\n"
        "|---|---|---|---|---|---|---|---|---|---|\n";
  for (const auto& [name, t] : totals) {
    md << "| " << name << " | " << t.runs << " | " << t.steps << " | " << t.breaches << " | "
       << t.joint_breaches << " | " << t.hard_stops << " | " << t.crashes << " | " << t.hangs << " | " << t.fallbacks << " | " << t.lost_s << " |\n";
  }
  md << "\nLost-person time split three ways (share of the finished runs' steps; "
        "sim/README.md, *Lost time and re-acquisition*), and the re-acquisition times over all "
        "outages of all runs, and the boxes the re-acquisition gate refused (far from the "
        "prediction, score not above reacquire_min_score):\n\n"
        "| controller | lost | no box, person in view | person out of image | person out of "
        "reach | re-acquisitions | median [s] | p90 [s] | max [s] | missed | refused boxes |\n"
        "|---|---|---|---|---|---|---|---|---|---|---|\n";
  for (const auto& [name, t] : totals) {
    md << "| " << name << " | " << Percent(t.lost_steps, t.steps) << " | "
       << Percent(t.no_box_in_view, t.steps) << " | " << Percent(t.out_of_image, t.steps) << " | "
       << Percent(t.out_of_reach, t.steps) << " | " << t.reacquire_s.size() << " | "
       << Quantile(t.reacquire_s, 0.5) << " | " << Quantile(t.reacquire_s, 0.9) << " | "
       << Quantile(t.reacquire_s, 1.0) << " | " << t.missed << " | " << t.refused << " |\n";
  }
  md << "\nWorst cases (most lost-person time; breaches and failures first; run each replay "
        "command in the soak's folder):\n\n";
  for (const auto& [name, t] : totals) {
    std::vector<const Row*> worst = t.rows;
    auto badness = [&](const Row* r) {
      const bool failed = !r->finished || MetricValue(*r, "limit_violations") > 0;
      return std::pair(failed, lost_s(*r));
    };
    std::sort(worst.begin(), worst.end(), [&](const Row* a, const Row* b) {
      return badness(a) > badness(b) ||
             (badness(a) == badness(b) && a->scenario_seed < b->scenario_seed);
    });
    for (std::size_t i = 0; i < std::min<std::size_t>(3, worst.size()); ++i) {
      const Row& r = *worst[i];
      md << "- " << name << ", seed " << r.scenario_seed << ": lost " << lost_s(r) << " s"
         << (r.finished ? "" : " (did not finish)") << "; replay: `" << Replay(r, overrides) << "`\n";
    }
  }
  return md.str();
}

// The soak's plan: every (seed, controller) run in output order, seed-major.
struct Plan {
  std::vector<std::string> controllers;
  std::vector<std::uint64_t> seeds;  // seeds[k] = seed + k
};

Plan MakePlan(const Args& args) {
  Plan p{apps::ParseListOf(args.controllers, "--controllers", sim::ControllerNames()), {}};
  if (p.controllers.empty()) throw std::runtime_error("--controllers names no controller");
  if (args.seed > apps::kMaxSeed - static_cast<std::uint64_t>(args.runs - 1)) {
    throw std::runtime_error("--seed " + std::to_string(args.seed) + " with --runs " +
                             std::to_string(args.runs) + " goes past the largest seed, 2^63-1");
  }
  for (int k = 0; k < args.runs; ++k) p.seeds.push_back(args.seed + static_cast<std::uint64_t>(k));
  return p;
}

fs::path WriteScenario(const Args& args, std::uint64_t seed, std::string* yaml) {
  *yaml = sim::ScenarioYaml(SoakScenario(args, seed));
  fs::path file = fs::path(args.out_dir) / "scenarios" / ScenarioFileName(seed);
  std::ofstream out(file);
  out << *yaml;
  if (!out.flush()) throw std::runtime_error("cannot write " + file.string());
  return file;
}

// A finished run leaves outcome.json beside its summary: the exact follow_sim arguments and
// scenario it ran, and how the process ended. A rerun of the soak with the same --out takes it
// as done only when both match, so an interrupted soak (or shard) resumes where it stopped.
struct PendingRun {
  Row row;
  fs::path run_dir;
  json identity;  // {"argv": [...], "scenario": yaml}
};

bool ReadOutcome(PendingRun& run) {
  std::ifstream in(run.run_dir / "outcome.json");
  if (!in) return false;
  const json outcome = json::parse(in, nullptr, /*allow_exceptions=*/false);
  if (!outcome.is_object() || outcome.value("argv", json()) != run.identity["argv"] ||
      outcome.value("scenario", json()) != run.identity["scenario"]) {
    return false;
  }
  run.row.exit_code = outcome.value("exit_code", -1);
  run.row.timed_out = outcome.value("timed_out", false);
  return true;
}

void WriteOutcome(const PendingRun& run, const apps::SimJobResult& result) {
  json outcome = run.identity;
  outcome["exit_code"] = result.exit_code;
  outcome["timed_out"] = result.timed_out;
  const fs::path file = run.run_dir / "outcome.json";
  const fs::path tmp = run.run_dir / "outcome.json.tmp";
  {
    std::ofstream out(tmp);
    out << outcome.dump(2) << '\n';
    if (!out.flush()) throw std::runtime_error("cannot write " + tmp.string());
  }
  fs::rename(tmp, file);  // a soak killed while writing leaves no half outcome
}

// The row's measured cells, from the run's summary and trace.
void ReadMetrics(const fs::path& run_dir, Row& row) {
  std::ifstream in(run_dir / "summary.json");
  if (row.exit_code != 0 || !in) return;
  const json summary = json::parse(in);
  const json& metrics = summary["metrics"];
  std::ifstream trace(run_dir / "trace.csv");
  row.steps = static_cast<int>(std::count(std::istreambuf_iterator<char>(trace),
                                          std::istreambuf_iterator<char>(), '\n')) - 1;
  for (std::size_t c = 0; c + 1 < kMetricCount; ++c) row.metrics[c] = metrics[kMetrics[c]].dump();
  std::string times;
  for (const json& t : summary[kReacquireTimes]) times += (times.empty() ? "" : ";") + t.dump();
  row.metrics[kMetricCount - 1] = times;
  row.finished = true;
}

std::vector<Row> RunShard(const Args& args, const Plan& plan, const apps::Shard& shard) {
  const fs::path out(args.out_dir);
  fs::create_directories(out / "scenarios");
  std::vector<PendingRun> runs;
  for (std::size_t k = 0; k < plan.seeds.size(); ++k) {
    if (!shard.Holds(k)) continue;
    const std::uint64_t seed = plan.seeds[k];
    std::string yaml;
    const fs::path file = WriteScenario(args, seed, &yaml);
    for (const auto& controller : plan.controllers) {
      PendingRun run;
      run.row.scenario_seed = seed;
      run.row.controller = controller;
      run.run_dir = out / "runs" / ("seed" + std::to_string(seed)) / controller;
      std::vector<std::string> argv = {"--scenario", file.string(), "--controller", controller};
      for (const auto& o : args.overrides) argv.insert(argv.end(), {"--set", o});
      argv.insert(argv.end(), {"--out", run.run_dir.string(), "--no-plots"});
      run.identity = {{"argv", argv}, {"scenario", yaml}};
      runs.push_back(run);
    }
  }
  std::vector<apps::SimJob> jobs;
  std::vector<std::size_t> job_run;  // jobs[j] runs runs[job_run[j]]
  for (std::size_t i = 0; i < runs.size(); ++i) {
    if (ReadOutcome(runs[i])) continue;
    jobs.push_back({runs[i].identity["argv"].get<std::vector<std::string>>(),
                    runs[i].run_dir.string()});
    job_run.push_back(i);
  }
  spdlog::info("{} runs in the soak, {} in shard {}, {} already done, {} to run",
               plan.seeds.size() * plan.controllers.size(), runs.size(), shard.Name(),
               runs.size() - jobs.size(), jobs.size());
  const std::string follow_sim = (fs::path(apps::ExecutableDirectory()) / "follow_sim").string();
  const auto results = apps::RunJobs(
      follow_sim, jobs, args.jobs, !args.no_progress, args.timeout_s,
      [&](std::size_t j, const apps::SimJobResult& result) {
        // A run someone stopped is counted below but not recorded, so a rerun retries it.
        if (!apps::WasInterrupted(result)) WriteOutcome(runs[job_run[j]], result);
      });
  for (std::size_t j = 0; j < jobs.size(); ++j) {
    Row& row = runs[job_run[j]].row;
    row.exit_code = results[j].exit_code;
    row.timed_out = results[j].timed_out;
    if (apps::WasInterrupted(results[j])) {
      spdlog::warn("run {} was stopped by signal {}; a rerun retries it",
                   runs[job_run[j]].run_dir.string(), results[j].term_signal);
    }
  }
  std::vector<Row> rows;
  for (PendingRun& run : runs) {
    ReadMetrics(run.run_dir, run.row);
    rows.push_back(run.row);
  }
  return rows;
}

// The shards' rows, checked against the plan, in the plan's order.
std::vector<Row> MergeShards(const Args& args, const Plan& plan) {
  const std::vector<std::string> files = pantilt::apps::ParseList(args.merge, "--merge");
  std::map<std::pair<std::uint64_t, std::string>, Row> by_run;
  std::set<std::string> controllers(plan.controllers.begin(), plan.controllers.end());
  for (const auto& file : files) {
    // A shard that never ran has no file; its seeds are reported missing below, by shard.
    if (!fs::exists(file)) {
      spdlog::warn("shard file {} does not exist", file);
      continue;
    }
    std::ifstream in(file);
    if (!in) throw std::runtime_error("cannot read shard file " + file);
    std::string line;
    std::getline(in, line);
    if (line != kHeader) {
      throw std::runtime_error(file + " is not a follow_soak soak.csv (header differs)");
    }
    for (int n = 2; std::getline(in, line); ++n) {
      if (line.empty()) continue;
      const std::string where = file + ":" + std::to_string(n);
      Row row = ParseCsvLine(line, where);
      const bool planned = row.scenario_seed >= args.seed &&
                           row.scenario_seed - args.seed < plan.seeds.size() &&
                           controllers.count(row.controller) > 0;
      if (!planned) {
        throw std::runtime_error(where + ": seed " + std::to_string(row.scenario_seed) + ", " +
                                 row.controller +
                                 " is not part of this soak (give the shards' --runs, --seed and "
                                 "--controllers)");
      }
      const auto key = std::pair(row.scenario_seed, row.controller);
      const auto [it, added] = by_run.emplace(key, row);
      if (!added && CsvLine(it->second) != CsvLine(row)) {
        throw std::runtime_error(where + ": seed " + std::to_string(row.scenario_seed) + ", " +
                                 row.controller + " differs from another shard's row");
      }
    }
  }
  std::vector<Row> rows;
  std::vector<std::pair<std::uint64_t, std::string>> missing;
  for (std::size_t k = 0; k < plan.seeds.size(); ++k) {
    bool seed_missing = false;
    for (const auto& controller : plan.controllers) {
      const auto it = by_run.find({plan.seeds[k], controller});
      if (it == by_run.end()) {
        seed_missing = true;
      } else {
        rows.push_back(it->second);
      }
    }
    if (seed_missing) missing.emplace_back(k, std::to_string(plan.seeds[k]));
  }
  if (!missing.empty()) {
    throw std::runtime_error(
        pantilt::apps::MissingShardsMessage(missing, static_cast<int>(files.size()), "seed"));
  }
  // The merged folder replays like an unsharded soak's: the same scenario files.
  fs::create_directories(fs::path(args.out_dir) / "scenarios");
  std::string yaml;
  for (std::uint64_t seed : plan.seeds) WriteScenario(args, seed, &yaml);
  return rows;
}

int Run(const Args& args) {
  const Plan plan = MakePlan(args);
  const apps::Shard shard = apps::ParseShard(args.shard);
  if (args.duration_s > 0.0) {
    // A duration too long for a run (the loader refuses it, naming the size) fails here, once,
    // instead of in every run.
    const std::string yaml = sim::ScenarioYaml(SoakScenario(args, plan.seeds.front()));
    sim::ParseScenario(sim::ConfigSection::LoadString(yaml, "--duration", {}), "--duration");
  }
  // A wrong --set fails here, naming the key and "(--set)", instead of in every run. Each seed
  // is checked: an override can fit one generated scenario and not another.
  if (!args.overrides.empty()) {
    for (std::uint64_t seed : plan.seeds) RunScenario(args, seed);
  }
  if (!args.merge.empty() && shard.count != 1) {
    throw std::runtime_error("--merge and --shard exclude each other");
  }
  // soak.csv and soak.md are staged and renamed together at the end: a soak that fails (or is
  // killed) leaves neither, and takes back a folder it made and left empty.
  apps::OutputFolder out_folder(args.out_dir);
  const std::vector<Row> rows = args.merge.empty() ? RunShard(args, plan, shard)
                                                   : MergeShards(args, plan);
  std::string csv = std::string(kHeader) + "\n";
  for (const Row& r : rows) csv += CsvLine(r) + "\n";
  out_folder.Write("soak.csv", csv);
  ControlRates rates(args);
  const std::string table = Table(rows, rates, args.overrides);
  out_folder.Write("soak.md", table);
  out_folder.Commit();
  std::cout << table;
  for (const Row& r : rows) {
    if (!r.finished || MetricValue(r, "limit_violations") > 0) return 2;
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  pantilt::apps::UseStderrLogger("follow_soak");
  Args args;
  CLI::App app{"Soak: seeded random scenarios x controllers, invariants checked on every step."};
  apps::StandardFlags(app);
  app.add_option("--runs", args.runs, "number of random scenarios")
      ->check(apps::IntegerRange(1, 1000000));
  app.add_option("--controllers", args.controllers, "comma-separated controller names");
  app.add_option("--seed", args.seed, "first scenario seed; run k uses seed + k")
      ->check(apps::SeedValue());
  app.add_option("--jobs", args.jobs, "parallel processes")->check(apps::IntegerRange(1, 1024));
  app.add_option("--timeout", args.timeout_s, "seconds before a run counts as hung")
      ->check(apps::PositiveSeconds());
  app.add_option("--duration", args.duration_s,
                 "override each scenario's duration (default: the generator's 30 s)")
      ->check(apps::PositiveSeconds())
      ->default_str("");
  app.add_option("--out", args.out_dir, "output folder (finished runs there are resumed)")
      ->required();
  app.add_option("--shard", args.shard, "run only the seeds seed + k with k % n == i, as i/n")
      ->capture_default_str();
  app.add_option("--merge", args.merge,
                 "comma-separated soak.csv files, one per shard, to merge into --out (give the "
                 "shards' --runs, --seed, --controllers and --duration; default: none, run "
                 "the soak)");
  apps::AddSetOption(app, &args.overrides,
                     "override any scenario key in every run, e.g. "
                     "controller.lost_target.policy=predict (give the same to --merge; default: "
                     "none)");
  app.add_flag("--no-progress", args.no_progress, "no progress bar");
  CLI11_PARSE(app, argc, argv);
  return pantilt::apps::ReportErrors([&] { return Run(args); });
}
