#include <cstdint>
#include <memory>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include <gtest/gtest.h>
#include <opencv2/core.hpp>

#include "pantilt/perception/flowtrack.h"
#include "pantilt/perception/frame_renderer.h"
#include "pantilt/perception/tracker_config.h"
#include "scene_util.h"

namespace pantilt::perception {
namespace {

using testing::BaseScene;
using testing::kMountHeightM;
using testing::Person;
using testing::TestCamera;
using testing::TestRig;

class FlowTrackTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() { cv::setNumThreads(1); }

  RenderedFrame Render(const WorldScene& scene, int frame) const {
    return renderer_.Render(scene, TestCamera(), TestRig(), kMountHeightM,
                            static_cast<std::uint64_t>(frame));
  }

  FrameRenderer renderer_{FrameRendererOptions{}};
};

// The walker comes from 7 m to 3.8 m while drifting sideways: its box grows by about 1.8x.
double MinIoUApproaching(FrameRenderer const& renderer, const FlowTrackOptions& options) {
  WorldScene scene = BaseScene();
  scene.people.push_back(Person(1, 0, 7.0, 0.4));
  auto render = [&](int k) {
    return renderer.Render(scene, TestCamera(), TestRig(), kMountHeightM,
                           static_cast<std::uint64_t>(k));
  };
  FlowTrackPP tracker(options);
  const RenderedFrame first = render(0);
  tracker.Init(first.bgr, first.people[0].box_px);
  double min_iou = 1.0;
  constexpr int kFrames = 32;
  for (int k = 1; k <= kFrames; ++k) {
    scene.people[0].x_m = 7.0 - 0.1 * k;
    scene.people[0].y_m = 0.4 - 0.025 * k;
    const RenderedFrame frame = render(k);
    const TrackResult result = tracker.Track(frame.bgr);
    EXPECT_NE(result.state, TrackerState::kFailed) << "frame " << k;
    min_iou = std::min(min_iou, IoU(result.box_px, frame.people[0].box_px));
  }
  return min_iou;
}

TEST_F(FlowTrackTest, FollowsWalkerThroughScaleChangePlainNanoTrack) {
  FlowTrackOptions options;
  options.flow_frames = 0;
  EXPECT_GT(MinIoUApproaching(renderer_, options), 0.55);
}

// Every backbone loads through OpenCV 4.6 (v2 / v3 heads rewritten, scripts/rewrite_onnx_clip.py),
// has its own score-map geometry (v3: 15 x 15, 96 channels) and follows the walker.
class FlowTrackBackboneTest : public FlowTrackTest,
                              public ::testing::WithParamInterface<NanoTrackVersion> {};

TEST_P(FlowTrackBackboneTest, FollowsWalkerThroughScaleChange) {
  FlowTrackOptions options = PlainNanoTrackOptions(GetParam());
  EXPECT_GT(MinIoUApproaching(renderer_, options), 0.55) << ToString(GetParam());
}

TEST_P(FlowTrackBackboneTest, FollowsWalkerWithEveryPartOn) {
  FlowTrackOptions options;
  options.backbone = GetParam();
  options.flow_frames = 2;
  options.appearance_model = true;
  options.reidentify = true;
  EXPECT_GT(MinIoUApproaching(renderer_, options), 0.55) << ToString(GetParam());
}

INSTANTIATE_TEST_SUITE_P(Versions, FlowTrackBackboneTest,
                         ::testing::Values(NanoTrackVersion::kV1, NanoTrackVersion::kV2,
                                           NanoTrackVersion::kV3),
                         [](const auto& info) { return std::string(ToString(info.param)); });

TEST(NanoTrackNetsTest, GeometryReadFromTheGraphs) {
  const cv::Mat crop(kInstanceSizePx, kInstanceSizePx, CV_8UC3, cv::Scalar(90, 120, 100));
  const cv::Mat exemplar(kExemplarSizePx, kExemplarSizePx, CV_8UC3, cv::Scalar(90, 120, 100));
  for (const NanoTrackVersion v :
       {NanoTrackVersion::kV1, NanoTrackVersion::kV2, NanoTrackVersion::kV3}) {
    NanoTrackNets nets("", v);
    const cv::Mat x = nets.Features(crop);
    const cv::Mat z = nets.Features(exemplar);
    ASSERT_EQ(x.dims, 4) << ToString(v);
    EXPECT_EQ(x.size[1], nets.geometry().channels) << ToString(v);
    EXPECT_EQ(x.size[2], kScoreSize) << ToString(v);
    EXPECT_EQ(z.size[2], 8) << ToString(v);
    const HeadOutput h = nets.Head(z, x);
    EXPECT_EQ(h.score.rows, nets.geometry().score_size) << ToString(v);
    EXPECT_EQ(h.left.cols, nets.geometry().score_size) << ToString(v);
  }
  EXPECT_EQ(GeometryOf(NanoTrackVersion::kV3).score_size, 15);
  EXPECT_DOUBLE_EQ(GridToCropPx(7, 15), kInstanceCentrePx);  // v3's middle cell
  EXPECT_DOUBLE_EQ(GridToCropPx(8, 16), kInstanceCentrePx);
}

double RelativeDifference(const cv::Mat& a, const cv::Mat& b) {
  return cv::norm(a, b, cv::NORM_L2) / cv::norm(b, cv::NORM_L2);
}

// The fast graphs (scripts/rewrite_onnx_speed.py: 5x5 / 4x4 depthwise kernels split into 3x3
// parts, narrow maps widened, the pointwise correlation's MatMul as a 1x1 Conv) compute the
// reference graphs' function: only float summation order differs.
TEST_F(FlowTrackTest, FastGraphsComputeTheReferenceFunction) {
  WorldScene scene = BaseScene();
  scene.people.push_back(Person(1, 0, 5.0, 0.2));
  const RenderedFrame frame = Render(scene, 0);
  const cv::Rect2d box = frame.people[0].box_px;
  const cv::Point2d centre(box.x + 0.5 * box.width, box.y + 0.5 * box.height);
  const cv::Scalar pad = cv::mean(frame.bgr);
  const cv::Mat z_crop = CropSquare(frame.bgr, centre, 1.5 * box.height, kExemplarSizePx, pad);
  const cv::Mat x_crop = CropSquare(frame.bgr, centre + cv::Point2d(12, -5), 3.0 * box.height,
                                    kInstanceSizePx, pad);
  for (const NanoTrackVersion v :
       {NanoTrackVersion::kV1, NanoTrackVersion::kV2, NanoTrackVersion::kV3}) {
    NanoTrackNets fast("", v, NanoTrackGraph::kFast);
    NanoTrackNets reference("", v, NanoTrackGraph::kReference);
    const cv::Mat z = reference.Features(z_crop);
    const cv::Mat x = reference.Features(x_crop);
    EXPECT_LT(RelativeDifference(fast.Features(z_crop), z), 1e-5) << ToString(v);
    EXPECT_LT(RelativeDifference(fast.Features(x_crop), x), 1e-5) << ToString(v);
    const HeadOutput a = fast.Head(z, x);
    const HeadOutput b = reference.Head(z, x);
    EXPECT_LT(cv::norm(a.score, b.score, cv::NORM_INF), 1e-4) << ToString(v);
    EXPECT_GT(cv::norm(b.score, cv::NORM_INF), 0.5) << ToString(v);  // the walker is found
    for (const auto& [fa, fb] : {std::pair{a.left, b.left}, std::pair{a.top, b.top},
                                 std::pair{a.right, b.right}, std::pair{a.bottom, b.bottom}}) {
      EXPECT_LT(RelativeDifference(fa, fb), 1e-5) << ToString(v);
    }
  }
}

// The same, end to end: the default tracker gives the same boxes with either graph. Each box
// places the next crop, so the graphs' 1e-7 relative differences grow to a few hundredths of a
// pixel over these 12 frames (0.045 px at most when this was written); a wrong graph is off by
// pixels.
TEST_F(FlowTrackTest, DefaultTracksTheSameWithTheReferenceGraph) {
  WorldScene scene = BaseScene();
  scene.people.push_back(Person(1, 0, 6.0, 0.3));
  FlowTrackOptions reference_options;
  reference_options.graph = NanoTrackGraph::kReference;
  FlowTrackPP fast{FlowTrackOptions{}};
  FlowTrackPP reference(reference_options);
  const RenderedFrame first = Render(scene, 0);
  fast.Init(first.bgr, first.people[0].box_px);
  reference.Init(first.bgr, first.people[0].box_px);
  for (int k = 1; k <= 12; ++k) {
    scene.people[0].x_m = 6.0 - 0.1 * k;
    scene.people[0].y_m = 0.3 - 0.04 * k;
    const RenderedFrame frame = Render(scene, k);
    const TrackResult a = fast.Track(frame.bgr);
    const TrackResult b = reference.Track(frame.bgr);
    EXPECT_NEAR(a.box_px.x, b.box_px.x, 0.2) << "frame " << k;
    EXPECT_NEAR(a.box_px.y, b.box_px.y, 0.2) << "frame " << k;
    EXPECT_NEAR(a.box_px.width, b.box_px.width, 0.2) << "frame " << k;
    EXPECT_NEAR(a.box_px.height, b.box_px.height, 0.2) << "frame " << k;
    EXPECT_NEAR(a.score, b.score, 1e-3) << "frame " << k;
    EXPECT_GT(IoU(a.box_px, frame.people[0].box_px), 0.5) << "frame " << k;
  }
}

TEST_F(FlowTrackTest, FollowsWalkerThroughScaleChangeWithFlowAggregation) {
  FlowTrackOptions options;
  options.flow_frames = 2;
  options.flow_interval = 2;
  EXPECT_GT(MinIoUApproaching(renderer_, options), 0.55);
}

// The walker passes behind a tall box; returns the frame of re-acquisition (-1: never).
int RunOcclusion(const FrameRenderer& renderer, PersonDetector* confirm) {
  WorldScene scene = BaseScene();
  scene.people.push_back(Person(1, 0, 7.0, 1.6));
  BoxOccluder wall_piece;
  wall_piece.x_m = 5.0;
  wall_piece.y_m = 0.0;
  wall_piece.size_x_m = 0.3;
  wall_piece.size_y_m = 1.0;
  wall_piece.height_m = 2.2;
  scene.occluders.push_back(wall_piece);
  auto render = [&](int k) {
    return renderer.Render(scene, TestCamera(), TestRig(), kMountHeightM,
                           static_cast<std::uint64_t>(k));
  };
  FlowTrackOptions options;
  options.max_tiles_per_side = 2;
  const auto tracker = std::make_unique<FlowTrackPP>(options, confirm);
  const RenderedFrame first = render(0);
  tracker->Init(first.bgr, first.people[0].box_px);
  bool failed = false, hidden = false, grew = false;
  int recovered_at = -1;
  constexpr int kFrames = 60;
  for (int k = 1; k <= kFrames; ++k) {
    scene.people[0].y_m = 1.6 - 0.06 * k;
    const RenderedFrame frame = render(k);
    const TrackResult result = tracker->Track(frame.bgr);
    hidden = hidden || frame.people[0].visible_fraction < 0.01;
    failed = failed || result.state == TrackerState::kFailed;
    grew = grew || tracker->failed_frames() >= 2;
    if (result.state == TrackerState::kRecovered && recovered_at < 0) recovered_at = k;
    if (result.state == TrackerState::kRecovered) {
      EXPECT_GT(IoU(result.box_px, frame.people[0].box_px), 0.5)
          << "re-found elsewhere, frame " << k;
    }
  }
  EXPECT_TRUE(hidden) << "the scene must hide the walker completely";
  EXPECT_TRUE(failed) << "full occlusion must enter the failure state";
  EXPECT_TRUE(grew) << "the failed search must have grown over several frames";
  EXPECT_EQ(tracker->state(), TrackerState::kTracking);
  scene.people[0].y_m = 1.6 - 0.06 * kFrames;
  EXPECT_GT(IoU(tracker->box(), render(kFrames).people[0].box_px), 0.5);
  return recovered_at;
}

TEST_F(FlowTrackTest, RecoversAfterFullOcclusion) {
  EXPECT_GT(RunOcclusion(renderer_, nullptr), 0) << "the walker was never re-acquired";
}

TEST_F(FlowTrackTest, RecoversAfterFullOcclusionWithDetectorConfirmation) {
  const auto detector = MakePersonDetector(DetectorOptions{});
  EXPECT_GT(RunOcclusion(renderer_, detector.get()), 0) << "the walker was never re-acquired";
}

// person_01 (target) walks left to right at 6 m; person_02, same outfit and about the same image
// size, crosses just behind at 6.6 m. The outcome of such a crossing hinges on a few pixels, so it
// runs from five initial boxes a pixel or two apart; returns how many kept the target.
int KeptThroughLookAlikeCrossing(std::uint64_t renderer_seed, const FlowTrackOptions& options) {
  FrameRendererOptions render_options;
  render_options.seed = renderer_seed;
  const FrameRenderer renderer(render_options);
  WorldScene scene = BaseScene();
  scene.people.push_back(Person(1, 0, 6.0, 1.2));
  scene.people.push_back(Person(2, 1, 6.6, -1.6, 1.8));
  scene.people[1].mirror = true;
  constexpr int kFrames = 40;
  std::vector<RenderedFrame> frames;
  bool crossed = false;
  for (int k = 0; k <= kFrames; ++k) {
    scene.people[0].y_m = 1.2 - 0.06 * k;
    scene.people[1].y_m = -1.6 + 0.08 * k;
    frames.push_back(renderer.Render(scene, TestCamera(), TestRig(), kMountHeightM,
                                     static_cast<std::uint64_t>(k)));
    crossed = crossed || IoU(frames.back().people[0].box_px, frames.back().people[1].box_px) > 0.2;
  }
  EXPECT_TRUE(crossed) << "the two people must overlap in the image";
  const PersonTruth& target = frames.back().people[0];
  const PersonTruth& other = frames.back().people[1];
  EXPECT_LT(IoU(target.box_px, other.box_px), 0.05) << "they must have separated";
  int kept = 0;
  const std::vector<cv::Point2d> offsets = {{0, 0}, {1, 1}, {-1, -1}, {2, 0}, {0, -2}};
  for (const cv::Point2d& offset : offsets) {
    FlowTrackPP tracker(options);
    cv::Rect2d init = frames[0].people[0].box_px;
    init.x += offset.x;
    init.y += offset.y;
    tracker.Init(frames[0].bgr, init);
    for (int k = 1; k <= kFrames; ++k) tracker.Track(frames[static_cast<std::size_t>(k)].bgr);
    const bool ok =
        IoU(tracker.box(), target.box_px) > 0.5 && IoU(tracker.box(), other.box_px) < 0.1;
    kept += ok ? 1 : 0;
  }
  return kept;
}

TEST_F(FlowTrackTest, LookAlikeCrossingDoesNotStealTrack) {
  // Measured over renderer seeds 1-10 (5 runs each): K = 2 keeps the target in 49 of 50 runs,
  // K = 0 in 50 of 50; without coasting through the crossing 38 and 43 of 50 (seed 3: 2 of 5
  // with K = 2); without distractor suppression, which also finds the peaks coasting needs, 0.
  // The FlowTrack++ parts as built for the renderer (off by default since the real dev set).
  FlowTrackOptions options = ParseTrackerConfig(
      "default,backbone=v1,k=2,flow_search=1,smoothing=0.5,distractors=1,coast=1").tracker;
  for (const std::uint64_t seed : {std::uint64_t{1}, std::uint64_t{3}}) {
    const int kept = KeptThroughLookAlikeCrossing(seed, options);
    EXPECT_GE(kept, 4) << "renderer seed " << seed << ": kept the target in " << kept << " of 5";
  }
}

// S_t must fall when the person leaves: the head alone stays high on the background's edges.
TEST_F(FlowTrackTest, ScoreFallsWhenThePersonIsGoneWithTheAppearanceModel) {
  WorldScene scene = BaseScene();
  scene.people.push_back(Person(1, 0, 6.0, 0.5));
  FlowTrackOptions options;
  options.appearance_model = true;
  options.reidentify = true;
  FlowTrackPP tracker(options);
  const RenderedFrame first = Render(scene, 0);
  tracker.Init(first.bgr, first.people[0].box_px);
  for (int k = 1; k <= 8; ++k) {
    scene.people[0].y_m = 0.5 - 0.03 * k;
    const TrackResult r = tracker.Track(Render(scene, k).bgr);
    EXPECT_GE(r.score, options.th_high) << "frame " << k;
    EXPECT_NEAR(r.appearance, 0.5 * r.feature_similarity + 0.5 * r.colour_similarity, 1e-9);
  }
  scene.people.clear();
  const TrackResult gone = tracker.Track(Render(scene, 9).bgr);
  EXPECT_LT(gone.score, options.th_low) << "head " << gone.head_score << ", appearance "
                                        << gone.appearance;
  EXPECT_EQ(gone.state, TrackerState::kFailed);
}

TEST_F(FlowTrackTest, BadInputsThrowClearErrors) {
  FlowTrackPP tracker(FlowTrackOptions{});
  const cv::Mat frame(240, 320, CV_8UC3, cv::Scalar(90, 120, 100));
  EXPECT_THROW(tracker.Track(frame), std::logic_error);
  EXPECT_THROW(tracker.Init(cv::Mat(), {10, 10, 20, 40}), std::invalid_argument);
  EXPECT_THROW(tracker.Init(cv::Mat(240, 320, CV_8UC1, cv::Scalar(0)), {10, 10, 20, 40}),
               std::invalid_argument);
  EXPECT_THROW(tracker.Init(frame, {10, 10, 0, 40}), std::invalid_argument);
  EXPECT_THROW(tracker.Init(frame, {400, 300, 20, 40}), std::invalid_argument);
  EXPECT_THROW(tracker.Init(frame, {-100, 10, 20, 40}), std::invalid_argument);
  try {
    tracker.Init(frame, {10, 10, 20, -5});
    FAIL() << "a negative size must throw";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("size"), std::string::npos) << e.what();
  }
  tracker.Init(frame, {100, 60, 30, 80});
  EXPECT_THROW(tracker.Track(cv::Mat()), std::invalid_argument);
  const TrackResult result = tracker.Track(frame);  // a blank frame must not crash
  EXPECT_GE(result.score, 0.0);
  EXPECT_LE(result.score, 1.0);
}

TEST(FlowTrackOptionsTest, RejectsInvalidOptions) {
  FlowTrackOptions options;
  std::string error;
  EXPECT_TRUE(options.IsValid(&error)) << error;
  options.th_low = 0.7;
  options.th_high = 0.6;
  EXPECT_FALSE(options.IsValid(&error));
  EXPECT_NE(error.find("th_low"), std::string::npos);
  EXPECT_THROW(FlowTrackPP{options}, std::invalid_argument);
  options = FlowTrackOptions{};
  options.flow_frames = -1;
  EXPECT_FALSE(options.IsValid(nullptr));
}

TEST(FlowTrackOptionsTest, MissingModelNamesTheFile) {
  FlowTrackOptions options;
  options.model_dir = "/nonexistent/models";
  try {
    FlowTrackPP tracker(options);
    FAIL() << "missing models must throw";
  } catch (const std::runtime_error& e) {
    // The default is v3's fast graph (scripts/rewrite_onnx_speed.py).
    EXPECT_NE(std::string(e.what()).find("/nonexistent/models/nanotrack_backbone_fast.onnx"),
              std::string::npos)
        << e.what();
  }
}

}  // namespace
}  // namespace pantilt::perception
