#include "pantilt/perception/tracker_config.h"

#include <functional>
#include <map>
#include <sstream>
#include <stdexcept>

namespace pantilt::perception {
namespace {

[[noreturn]] void Bad(const std::string& key, const std::string& value, const std::string& why) {
  throw std::invalid_argument("tracker config: " + key + "=" + value + ": " + why);
}

bool ParseBool(const std::string& key, const std::string& v) {
  if (v == "1" || v == "on" || v == "true") return true;
  if (v == "0" || v == "off" || v == "false") return false;
  Bad(key, v, "expected 0 or 1");
}

double ParseNumber(const std::string& key, const std::string& v) {
  std::size_t used = 0;
  double x = 0.0;
  try {
    x = std::stod(v, &used);
  } catch (const std::exception&) {
    used = 0;
  }
  if (used == 0 || used != v.size()) Bad(key, v, "expected a number");
  return x;
}

int ParseInt(const std::string& key, const std::string& v) {
  const double x = ParseNumber(key, v);
  if (static_cast<double>(static_cast<int>(x)) != x) Bad(key, v, "expected a whole number");
  return static_cast<int>(x);
}

using Setter = std::function<void(TrackerConfig*, const std::string& key, const std::string& v)>;

const std::map<std::string, Setter>& Setters() {
  static const std::map<std::string, Setter> setters = {
      {"backbone", [](TrackerConfig* c, const std::string& k, const std::string& v) {
         try {
           c->tracker.backbone = ParseNanoTrackVersion(v);
         } catch (const std::invalid_argument&) {
           Bad(k, v, "expected v1, v2 or v3");
         }
       }},
      {"graph", [](TrackerConfig* c, const std::string& k, const std::string& v) {
         try {
           c->tracker.graph = ParseNanoTrackGraph(v);
         } catch (const std::invalid_argument&) {
           Bad(k, v, "expected fast or reference");
         }
       }},
      {"k", [](TrackerConfig* c, const std::string& k, const std::string& v) {
         c->tracker.flow_frames = ParseInt(k, v);
       }},
      {"interval", [](TrackerConfig* c, const std::string& k, const std::string& v) {
         c->tracker.flow_interval = ParseInt(k, v);
       }},
      {"flow_search", [](TrackerConfig* c, const std::string& k, const std::string& v) {
         c->tracker.flow_guided_search = ParseBool(k, v);
       }},
      {"smoothing", [](TrackerConfig* c, const std::string& k, const std::string& v) {
         c->tracker.velocity_smoothing = ParseNumber(k, v);
       }},
      {"distractors", [](TrackerConfig* c, const std::string& k, const std::string& v) {
         c->tracker.suppress_distractors = ParseBool(k, v);
       }},
      {"coast", [](TrackerConfig* c, const std::string& k, const std::string& v) {
         c->tracker.coast_crossings = ParseBool(k, v);
       }},
      {"recovery", [](TrackerConfig* c, const std::string& k, const std::string& v) {
         c->tracker.recovery = ParseBool(k, v);
       }},
      {"confirm", [](TrackerConfig* c, const std::string& k, const std::string& v) {
         if (v != "none" && v != "yolo" && v != "fastestdet") {
           Bad(k, v, "expected none, yolo or fastestdet");
         }
         c->confirm_detector = v;
       }},
      {"appearance", [](TrackerConfig* c, const std::string& k, const std::string& v) {
         c->tracker.appearance_model = ParseBool(k, v);
       }},
      {"reid", [](TrackerConfig* c, const std::string& k, const std::string& v) {
         c->tracker.reidentify = ParseBool(k, v);
       }},
      {"floor", [](TrackerConfig* c, const std::string& k, const std::string& v) {
         c->tracker.appearance_floor = ParseNumber(k, v);
       }},
      {"full", [](TrackerConfig* c, const std::string& k, const std::string& v) {
         c->tracker.appearance_full = ParseNumber(k, v);
       }},
      {"feature_weight", [](TrackerConfig* c, const std::string& k, const std::string& v) {
         c->tracker.appearance.feature_weight = ParseNumber(k, v);
       }},
      {"reid_strength", [](TrackerConfig* c, const std::string& k, const std::string& v) {
         c->tracker.reid_strength = ParseNumber(k, v);
       }},
      {"size_lr", [](TrackerConfig* c, const std::string& k, const std::string& v) {
         c->tracker.size_lr = ParseNumber(k, v);
       }},
      {"window", [](TrackerConfig* c, const std::string& k, const std::string& v) {
         c->tracker.window_influence = ParseNumber(k, v);
       }},
      {"penalty_k", [](TrackerConfig* c, const std::string& k, const std::string& v) {
         c->tracker.penalty_k = ParseNumber(k, v);
       }},
      {"th_low", [](TrackerConfig* c, const std::string& k, const std::string& v) {
         c->tracker.th_low = ParseNumber(k, v);
       }},
      {"th_high", [](TrackerConfig* c, const std::string& k, const std::string& v) {
         c->tracker.th_high = ParseNumber(k, v);
       }},
  };
  return setters;
}

}  // namespace

NanoTrackVersion ParseNanoTrackVersion(const std::string& name) {
  if (name == "v1") return NanoTrackVersion::kV1;
  if (name == "v2") return NanoTrackVersion::kV2;
  if (name == "v3") return NanoTrackVersion::kV3;
  throw std::invalid_argument("unknown NanoTrack version '" + name + "' (v1, v2 or v3)");
}

FlowTrackOptions PlainNanoTrackOptions(NanoTrackVersion backbone) {
  FlowTrackOptions o;
  o.backbone = backbone;
  o.flow_frames = 0;
  o.flow_guided_search = false;
  o.velocity_smoothing = 0.0;
  o.suppress_distractors = false;
  o.coast_crossings = false;
  o.recovery = false;
  o.appearance_model = false;
  o.reidentify = false;
  return o;
}

TrackerConfig ParseTrackerConfig(const std::string& spec) {
  TrackerConfig config;
  std::stringstream in(spec);
  std::string item;
  bool first = true;
  while (std::getline(in, item, ',')) {
    const bool is_first = first;
    first = false;
    if (item.empty()) continue;
    const std::size_t eq = item.find('=');
    if (eq == std::string::npos) {
      if (!is_first) Bad(item, "", "a preset name may only come first");
      if (item == "plain") {
        config.tracker = PlainNanoTrackOptions();
      } else if (item != "default") {
        throw std::invalid_argument("tracker config: unknown preset '" + item +
                                    "' (default or plain)");
      }
      continue;
    }
    const std::string key = item.substr(0, eq);
    const std::string value = item.substr(eq + 1);
    const auto setter = Setters().find(key);
    if (setter == Setters().end()) {
      std::string known;
      for (const auto& [name, unused] : Setters()) known += " " + name;
      throw std::invalid_argument("tracker config: unknown key '" + key + "' (known:" + known + ")");
    }
    setter->second(&config, key, value);
  }
  std::string error;
  if (!config.tracker.IsValid(&error)) {
    throw std::invalid_argument("tracker config '" + spec + "': " + error);
  }
  return config;
}

}  // namespace pantilt::perception
