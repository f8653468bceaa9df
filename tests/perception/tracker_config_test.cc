#include <stdexcept>
#include <string>

#include <gtest/gtest.h>

#include "pantilt/perception/tracker_config.h"

namespace pantilt::perception {
namespace {

TEST(TrackerConfigTest, DefaultPresetIsTheOptionsDefaults) {
  const TrackerConfig c = ParseTrackerConfig("default");
  const FlowTrackOptions d;
  EXPECT_EQ(c.tracker.backbone, d.backbone);
  EXPECT_EQ(c.tracker.flow_frames, d.flow_frames);
  EXPECT_EQ(c.tracker.recovery, d.recovery);
  EXPECT_EQ(c.tracker.appearance_model, d.appearance_model);
  EXPECT_EQ(c.tracker.reidentify, d.reidentify);
  EXPECT_EQ(c.tracker.suppress_distractors, d.suppress_distractors);
  EXPECT_EQ(c.confirm_detector, "none");
  // An empty spec is the default too.
  EXPECT_EQ(ParseTrackerConfig("").tracker.flow_frames, d.flow_frames);
}

// The dev-set choice (perception/README.md): NanoTrack v3 plus Algorithm 1 recovery, every other
// addition off. The ablation rows `plain,backbone=v3,recovery=1` and `default` are the same.
TEST(TrackerConfigTest, DefaultIsPlainV3WithRecovery) {
  const FlowTrackOptions d = ParseTrackerConfig("default").tracker;
  const FlowTrackOptions p = ParseTrackerConfig("plain,backbone=v3,recovery=1").tracker;
  EXPECT_EQ(d.backbone, NanoTrackVersion::kV3);
  EXPECT_TRUE(d.recovery);
  EXPECT_EQ(d.backbone, p.backbone);
  EXPECT_EQ(d.flow_frames, p.flow_frames);
  EXPECT_EQ(d.flow_guided_search, p.flow_guided_search);
  EXPECT_DOUBLE_EQ(d.velocity_smoothing, p.velocity_smoothing);
  EXPECT_EQ(d.suppress_distractors, p.suppress_distractors);
  EXPECT_EQ(d.coast_crossings, p.coast_crossings);
  EXPECT_EQ(d.recovery, p.recovery);
  EXPECT_EQ(d.appearance_model, p.appearance_model);
  EXPECT_EQ(d.reidentify, p.reidentify);
}

TEST(TrackerConfigTest, PlainTurnsEveryAdditionOff) {
  const FlowTrackOptions p = ParseTrackerConfig("plain").tracker;
  EXPECT_EQ(p.backbone, NanoTrackVersion::kV1);
  EXPECT_EQ(p.flow_frames, 0);
  EXPECT_FALSE(p.flow_guided_search);
  EXPECT_DOUBLE_EQ(p.velocity_smoothing, 0.0);
  EXPECT_FALSE(p.suppress_distractors);
  EXPECT_FALSE(p.coast_crossings);
  EXPECT_FALSE(p.recovery);
  EXPECT_FALSE(p.appearance_model);
  EXPECT_FALSE(p.reidentify);
}

TEST(TrackerConfigTest, OverridesApplyInOrder) {
  const TrackerConfig c = ParseTrackerConfig(
      "plain,backbone=v3,k=4,interval=2,recovery=1,confirm=fastestdet,appearance=1,reid=1,"
      "th_low=0.2,size_lr=0.3,k=1");
  EXPECT_EQ(c.tracker.backbone, NanoTrackVersion::kV3);
  EXPECT_EQ(c.tracker.flow_frames, 1);  // the later k wins
  EXPECT_EQ(c.tracker.flow_interval, 2);
  EXPECT_TRUE(c.tracker.recovery);
  EXPECT_TRUE(c.tracker.appearance_model);
  EXPECT_TRUE(c.tracker.reidentify);
  EXPECT_DOUBLE_EQ(c.tracker.th_low, 0.2);
  EXPECT_DOUBLE_EQ(c.tracker.size_lr, 0.3);
  EXPECT_EQ(c.confirm_detector, "fastestdet");
}

TEST(TrackerConfigTest, GraphChoice) {
  EXPECT_EQ(ParseTrackerConfig("default").tracker.graph, NanoTrackGraph::kFast);
  EXPECT_EQ(ParseTrackerConfig("plain").tracker.graph, NanoTrackGraph::kFast);
  EXPECT_EQ(ParseTrackerConfig("default,graph=reference").tracker.graph,
            NanoTrackGraph::kReference);
  EXPECT_EQ(ParseTrackerConfig("plain,graph=reference,graph=fast").tracker.graph,
            NanoTrackGraph::kFast);
  EXPECT_EQ(ParseNanoTrackGraph(ToString(NanoTrackGraph::kReference)), NanoTrackGraph::kReference);
  EXPECT_THROW(ParseNanoTrackGraph("Fast"), std::invalid_argument);
}

void ExpectError(const std::string& spec, const std::string& fragment) {
  try {
    ParseTrackerConfig(spec);
    FAIL() << spec << ": expected an error";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find(fragment), std::string::npos) << e.what();
  }
}

TEST(TrackerConfigTest, BadSpecsNameTheKey) {
  ExpectError("plain,speed=3", "unknown key 'speed'");
  ExpectError("fancy", "unknown preset 'fancy'");
  ExpectError("k=2,plain", "preset name may only come first");
  ExpectError("backbone=v9", "backbone=v9");
  ExpectError("graph=slow", "graph=slow: expected fast or reference");
  ExpectError("k=two", "k=two");
  ExpectError("k=1.5", "whole number");
  ExpectError("recovery=yes", "recovery=yes");
  ExpectError("confirm=hog", "confirm=hog");
  ExpectError("k=-1", "flow_frames");  // caught by FlowTrackOptions::IsValid
  ExpectError("th_low=0.7,th_high=0.6", "thresholds");
}

}  // namespace
}  // namespace pantilt::perception
