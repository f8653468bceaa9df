// Tracker configurations by name: the presets of the ablation table ("plain" NanoTrack, the
// "default" FlowTrack++) plus key=value overrides, so programs and tests share one spelling.
#pragma once

#include <string>

#include "pantilt/perception/flowtrack.h"

namespace pantilt::perception {

struct TrackerConfig {
  FlowTrackOptions tracker;
  std::string confirm_detector = "none";  // none | yolo | fastestdet (Algorithm 1 confirmation)
};

// Plain NanoTrack: search centred where the target was, no flow frames, no distractor handling,
// no coasting, no recovery, no appearance model; the given backbone.
FlowTrackOptions PlainNanoTrackOptions(NanoTrackVersion backbone = NanoTrackVersion::kV1);

// SPEC = [PRESET][,key=value]... with PRESET `default` (FlowTrackOptions{}) or `plain`; keys:
//   backbone=v1|v2|v3  graph=fast|reference  k=N  interval=N  flow_search=0|1  smoothing=X  distractors=0|1
//   coast=0|1  recovery=0|1  confirm=none|yolo|fastestdet  appearance=0|1  reid=0|1
//   size_lr=X  window=X  penalty_k=X  th_low=X  th_high=X
// Throws std::invalid_argument naming the key for an unknown key, a bad value or options that
// fail FlowTrackOptions::IsValid.
TrackerConfig ParseTrackerConfig(const std::string& spec);

NanoTrackVersion ParseNanoTrackVersion(const std::string& name);  // v1 | v2 | v3

}  // namespace pantilt::perception
