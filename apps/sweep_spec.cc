#include "sweep_spec.h"

#include <algorithm>
#include <cinttypes>
#include <cmath>
#include <cstdio>
#include <sstream>
#include <stdexcept>

#include <yaml-cpp/yaml.h>

#include "pantilt/robot/config_reader.h"

#include "pantilt/sim/rng.h"

namespace pantilt::apps {
namespace {

std::string Where(const std::string& path, const YAML::Node& n, const std::string& key) {
  return path + ":" + std::to_string(n.Mark().line + 1) + ": key '" + key + "'";
}

template <typename T>
T As(const std::string& path, const YAML::Node& n, const std::string& key) {
  try {
    return n.as<T>();
  } catch (const YAML::Exception&) {
    throw std::runtime_error(Where(path, n, key) + ": wrong type");
  }
}

SweepParameter ReadParameter(const std::string& path, const std::string& key,
                             const YAML::Node& n, SweepMethod method) {
  SweepParameter p;
  p.key = key;
  if (!n.IsMap()) throw std::runtime_error(Where(path, n, key) + ": expected {min, max, ...}");
  for (const auto& kv : n) {
    const std::string k = kv.first.as<std::string>();
    if (k == "values") {
      p.values = As<std::vector<double>>(path, kv.second, key + ".values");
    } else if (k == "min") {
      p.min = As<double>(path, kv.second, key + ".min");
    } else if (k == "max") {
      p.max = As<double>(path, kv.second, key + ".max");
    } else if (k == "steps") {
      p.steps = As<int>(path, kv.second, key + ".steps");
    } else if (k == "log") {
      p.log = As<bool>(path, kv.second, key + ".log");
    } else {
      throw std::runtime_error(Where(path, kv.first, key + "." + k) +
                               ": unknown (values, min, max, steps, log)");
    }
  }
  const bool range = p.max > p.min && (!p.log || p.min > 0.0);
  if (method == SweepMethod::kGrid && p.values.empty() && !(range && p.steps >= 2)) {
    throw std::runtime_error(Where(path, n, key) +
                             ": a grid needs values: [...] or min < max with steps >= 2");
  }
  if (method != SweepMethod::kGrid && !range) {
    throw std::runtime_error(Where(path, n, key) +
                             ": random and lhs need min < max (and min > 0 with log: true)");
  }
  return p;
}

double FromUnit(const SweepParameter& p, double u) {
  if (p.log) return std::exp(std::log(p.min) + u * (std::log(p.max) - std::log(p.min)));
  return p.min + u * (p.max - p.min);
}

std::vector<double> GridValues(const SweepParameter& p) {
  if (!p.values.empty()) return p.values;
  std::vector<double> v;
  if (p.steps > 0) v.reserve(static_cast<std::size_t>(p.steps));
  for (int i = 0; i < p.steps; ++i) v.push_back(FromUnit(p, i / double(p.steps - 1)));
  return v;
}

}  // namespace

SweepSpec ReadSweepSpec(const std::string& path) {
  YAML::Node root;
  try {
    root = YAML::LoadFile(path);
  } catch (const YAML::Exception& e) {
    throw std::runtime_error(path + ":" + std::to_string(e.mark.line + 1) + ": " + e.msg);
  }
  if (!root.IsMap()) throw std::runtime_error(path + ": expected a mapping of keys");
  pantilt::robot::RejectDuplicateKeys(root, path);
  SweepSpec s;
  YAML::Node parameters;
  for (const auto& kv : root) {
    const std::string k = kv.first.as<std::string>();
    const YAML::Node& v = kv.second;
    if (k == "controller") {
      s.controller = As<std::string>(path, v, k);
    } else if (k == "scenarios") {
      s.scenarios = As<std::vector<std::string>>(path, v, k);
    } else if (k == "seeds") {
      s.seeds = As<std::vector<int>>(path, v, k);
    } else if (k == "objective") {
      s.objective = As<std::string>(path, v, k);
      if (!IsKnownObjective(s.objective)) {
        throw std::runtime_error(Where(path, v, k) + ": unknown objective '" + s.objective + "'");
      }
    } else if (k == "method") {
      const std::string m = As<std::string>(path, v, k);
      if (m == "grid") s.method = SweepMethod::kGrid;
      else if (m == "random") s.method = SweepMethod::kRandom;
      else if (m == "lhs") s.method = SweepMethod::kLatinHypercube;
      else throw std::runtime_error(Where(path, v, k) + ": grid, random or lhs");
    } else if (k == "samples") {
      s.samples = As<int>(path, v, k);
    } else if (k == "seed") {
      s.seed = As<std::uint64_t>(path, v, k);
    } else if (k == "set") {
      if (!v.IsMap()) throw std::runtime_error(Where(path, v, k) + ": expected {key: value}");
      for (const auto& o : v) {
        s.overrides.push_back(o.first.as<std::string>() + "=" + o.second.as<std::string>());
      }
    } else if (k == "parameters") {
      parameters = v;
    } else {
      throw std::runtime_error(Where(path, kv.first, k) + ": unknown key");
    }
  }
  if (!parameters.IsMap() || parameters.size() == 0) {
    throw std::runtime_error(path + ": 'parameters' must list at least one key to sweep");
  }
  for (const auto& kv : parameters) {
    s.parameters.push_back(ReadParameter(path, kv.first.as<std::string>(), kv.second, s.method));
  }
  if (s.scenarios.empty()) throw std::runtime_error(path + ": 'scenarios' is empty or missing");
  if (s.seeds.empty()) throw std::runtime_error(path + ": 'seeds' is empty");
  if (s.samples < 1) throw std::runtime_error(path + ": 'samples' must be >= 1");
  // Each setting is a run per scenario and seed: refuse a sweep that could never finish (or
  // whose list of settings alone would not fit in memory) before expanding it.
  double settings = s.method == SweepMethod::kGrid ? 1.0 : s.samples;
  if (s.method == SweepMethod::kGrid) {
    for (const auto& p : s.parameters) {
      settings *= p.values.empty() ? static_cast<double>(p.steps) : p.values.size();
    }
  }
  const double runs = settings * static_cast<double>(s.scenarios.size() * s.seeds.size());
  if (runs > kMaxSweepRuns) {
    std::ostringstream why;
    why << path << ": 'parameters' and '" << (s.method == SweepMethod::kGrid ? "steps" : "samples")
        << "' make " << settings << " settings, " << runs << " runs; at most " << kMaxSweepRuns
        << " runs (split the sweep, or sample it: method: lhs)";
    throw std::runtime_error(why.str());
  }
  return s;
}

std::vector<std::vector<double>> ExpandSettings(const SweepSpec& spec) {
  const std::size_t n_params = spec.parameters.size();
  std::vector<std::vector<double>> settings;
  if (spec.method == SweepMethod::kGrid) {
    settings.push_back({});
    for (const auto& p : spec.parameters) {
      std::vector<std::vector<double>> next;
      for (const auto& partial : settings) {
        for (double v : GridValues(p)) {
          auto s = partial;
          s.push_back(v);
          next.push_back(s);
        }
      }
      settings = next;
    }
    return settings;
  }
  sim::Rng rng(spec.seed);
  const auto n = static_cast<std::size_t>(spec.samples);
  settings.assign(n, std::vector<double>(n_params));
  for (std::size_t p = 0; p < n_params; ++p) {
    // Latin hypercube: one sample in each of n strata per parameter, strata shuffled.
    std::vector<std::size_t> strata(n);
    for (std::size_t i = 0; i < n; ++i) strata[i] = i;
    for (std::size_t i = n; i > 1; --i) {
      std::swap(strata[i - 1], strata[static_cast<std::size_t>(rng.Uniform() * i)]);
    }
    for (std::size_t i = 0; i < n; ++i) {
      const double u = spec.method == SweepMethod::kLatinHypercube
                           ? (strata[i] + rng.Uniform()) / static_cast<double>(n)
                           : rng.Uniform();
      settings[i][p] = FromUnit(spec.parameters[p], u);
    }
  }
  return settings;
}

std::string SpecHash(const SweepSpec& spec) {
  std::ostringstream canonical;
  canonical.precision(17);  // every double exactly
  auto list = [&](const char* key, const auto& values) {
    canonical << key << ":";
    for (const auto& v : values) canonical << v << ";";
    canonical << "\n";
  };
  canonical << "controller:" << spec.controller << "\n";
  list("scenarios", spec.scenarios);
  list("seeds", spec.seeds);
  canonical << "objective:" << spec.objective << "\nmethod:" << static_cast<int>(spec.method)
            << "\nsamples:" << spec.samples << "\nseed:" << spec.seed << "\n";
  list("set", spec.overrides);
  for (const auto& p : spec.parameters) {
    canonical << "parameter:" << p.key << ":" << p.min << ":" << p.max << ":" << p.steps << ":"
              << p.log << "\n";
    list("values", p.values);
  }
  std::uint64_t h = 14695981039346656037ULL;  // FNV-1a offset basis and prime
  for (const unsigned char c : canonical.str()) h = (h ^ c) * 1099511628211ULL;
  char hex[17];
  std::snprintf(hex, sizeof hex, "%016" PRIx64, h);
  return hex;
}

bool IsKnownObjective(const std::string& name) {
  for (const char* known : {"tracking_px", "rms_e_u_px", "rms_e_v_px", "rms_e_h_px",
                            "visible_fraction", "control_effort", "limit_violations",
                            "fallback_steps", "lost_steps", "solve_ms_p99", "solve_ms_p50"}) {
    if (name == known) return true;
  }
  return false;
}

}  // namespace pantilt::apps
