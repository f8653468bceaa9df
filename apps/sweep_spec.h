// follow_tune's sweep description and the settings it expands to.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

namespace pantilt::apps {

enum class SweepMethod { kGrid, kRandom, kLatinHypercube };

struct SweepParameter {
  std::string key;              // a scenario key, e.g. controller.servo.K1
  std::vector<double> values;   // grid: explicit values
  double min = 0.0, max = 0.0;  // range (random, lhs; grid with steps)
  int steps = 0;                // grid over a range
  bool log = false;             // sample or step in log space
};

struct SweepSpec {
  std::string controller = "servo";
  std::vector<std::string> scenarios;
  std::vector<int> seeds{1};
  std::string objective = "tracking_px";
  SweepMethod method = SweepMethod::kGrid;
  int samples = 10;           // random, lhs
  std::uint64_t seed = 1;     // random, lhs
  std::vector<std::string> overrides;  // applied to every run
  std::vector<SweepParameter> parameters;
};

// More runs than this (settings x scenarios x seeds) is refused: a week of follow_sim runs.
constexpr double kMaxSweepRuns = 1e6;

// Throws std::runtime_error naming file, line and key.
SweepSpec ReadSweepSpec(const std::string& path);

// Every setting of the sweep, in a fixed order: values[i][p] is parameter p of setting i. The
// same spec gives the same settings on every machine, so shards agree on setting ids.
std::vector<std::vector<double>> ExpandSettings(const SweepSpec& spec);

// A fingerprint of everything in the spec that decides which runs a sweep makes and how they
// are scored (controller, scenarios, seeds, objective, method, samples, seed, set overrides,
// parameters), as 16 hex digits (64-bit FNV-1a of a canonical text; not a cryptographic hash).
// Comments and formatting of the file do not change it. follow_tune writes it into every row
// of sweep.csv and refuses to resume or merge rows with another spec's hash.
std::string SpecHash(const SweepSpec& spec);

// Objective of one run's summary metrics; lower is better. "tracking_px" is
// rms_e_u + rms_e_v + rms_e_h + 1000 (1 - visible_fraction); "visible_fraction" is negated; any
// other metric name is taken as it is.
bool IsKnownObjective(const std::string& name);

}  // namespace pantilt::apps
