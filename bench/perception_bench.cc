// Per-frame cost of the perception parts on one thread: detectors, FlowTrack++ (K = 0 and
// K > 0, each backbone, the named configurations, one failure-recovery frame), the stages of a
// tracking frame (backbone, head, DIS flow, crops, colour signature, JPEG decoding) and the frame
// renderer. Google Benchmark reports wall ("Time") and CPU time of the thread; the machine is
// shared, so read CPU time.
#include <string>
#include <vector>

#include <benchmark/benchmark.h>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/video/tracking.hpp>

#include "pantilt/perception/detector.h"
#include "pantilt/perception/flowtrack.h"
#include "pantilt/perception/frame_renderer.h"
#include "pantilt/perception/appearance_model.h"
#include "pantilt/perception/siamese.h"
#include "pantilt/perception/tracker_config.h"

namespace pantilt::perception {
namespace {

models::PinholeCamera Camera() {
  models::PinholeCamera c;
  c.fx_px = 500.0;
  c.fy_px = 500.0;
  return c;  // 640 x 480
}

WorldScene Scene(double target_y_m) {
  WorldScene s;
  s.walls = {
      {14.0, 8.0, 14.0, -8.0, 3.0}, {2.0, 8.0, 14.0, 8.0, 3.0}, {14.0, -8.0, 2.0, -8.0, 3.0}};
  s.occluders.push_back({5.0, -2.5, 0.6, 0.6, 1.2});
  PersonInstance target;
  target.id = 1;
  target.x_m = 6.0;
  target.y_m = target_y_m;
  PersonInstance other;
  other.id = 2;
  other.sprite = 3;
  other.x_m = 9.0;
  other.y_m = 2.0;
  s.people = {target, other};
  return s;
}

const FrameRenderer& Renderer() {
  static const FrameRenderer renderer{FrameRendererOptions{}};
  return renderer;
}

RenderedFrame Frame(int k) {
  return Renderer().Render(Scene(0.5 - 0.03 * k), Camera(), {}, 0.7, static_cast<std::uint64_t>(k));
}

void BM_Render640x480(benchmark::State& state) {
  cv::setNumThreads(1);
  const WorldScene scene = Scene(0.0);
  std::uint64_t k = 0;
  for (auto _ : state) benchmark::DoNotOptimize(Renderer().Render(scene, Camera(), {}, 0.7, k++));
}
BENCHMARK(BM_Render640x480)->Unit(benchmark::kMillisecond);

void BM_Detector(benchmark::State& state) {
  cv::setNumThreads(1);
  DetectorOptions options;
  options.model =
      state.range(0) == 0 ? DetectorModel::kYoloFastestBody : DetectorModel::kFastestDet;
  const auto detector = MakePersonDetector(options);
  const cv::Mat frame = Frame(0).bgr;
  detector->Detect(frame);  // first pass allocates
  for (auto _ : state) benchmark::DoNotOptimize(detector->Detect(frame));
  state.SetLabel(detector->Name());
}
BENCHMARK(BM_Detector)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond);

// One Track() call per iteration on a short pre-rendered walk, looped (the re-Init at the end
// of the walk is not timed). `threads` = OpenCV's thread count (the target is one core).
void TrackRenderedWalk(benchmark::State& state, const FlowTrackOptions& options, int threads = 1) {
  cv::setNumThreads(threads);
  constexpr int kFrames = 30;
  std::vector<RenderedFrame> frames;
  for (int k = 0; k <= kFrames; ++k) frames.push_back(Frame(k));
  FlowTrackPP tracker(options);
  tracker.Init(frames[0].bgr, frames[0].people[0].box_px);
  int k = 1;
  int failed = 0;
  for (auto _ : state) {
    const TrackResult r = tracker.Track(frames[static_cast<std::size_t>(k)].bgr);
    failed += r.state == TrackerState::kFailed ? 1 : 0;
    if (++k > kFrames) {
      state.PauseTiming();
      tracker.Init(frames[0].bgr, frames[0].people[0].box_px);
      k = 1;
      state.ResumeTiming();
    }
  }
  // A failure-state frame costs several tracking frames (BM_FlowTrackFailedFrame).
  state.counters["failed_frames"] = benchmark::Counter(failed, benchmark::Counter::kAvgIterations);
}

void BM_FlowTrack(benchmark::State& state) {
  FlowTrackOptions options;
  options.flow_frames = static_cast<int>(state.range(0));
  TrackRenderedWalk(state, options);
  state.SetLabel("K=" + std::to_string(options.flow_frames));
}
BENCHMARK(BM_FlowTrack)->Arg(0)->Arg(2)->Arg(4)->Unit(benchmark::kMillisecond);

// A frame in the failure state: the target is gone, so the search grows to whole-image tiles.
void BM_FlowTrackFailedFrame(benchmark::State& state) {
  cv::setNumThreads(1);
  FlowTrackOptions options;
  options.max_tiles_per_side = static_cast<int>(state.range(0));
  const RenderedFrame first = Frame(0);
  WorldScene empty = Scene(0.0);
  empty.people.clear();
  const cv::Mat gone = Renderer().Render(empty, Camera(), {}, 0.7).bgr;
  FlowTrackPP tracker(options);
  for (auto _ : state) {
    state.PauseTiming();
    tracker.Init(first.bgr, first.people[0].box_px);
    tracker.Track(gone);                              // enters the failure state
    for (int i = 0; i < 5; ++i) tracker.Track(gone);  // grow to the whole image
    state.ResumeTiming();
    benchmark::DoNotOptimize(tracker.Track(gone));
  }
  state.SetLabel("tiles<=" + std::to_string(options.max_tiles_per_side) + "^2");
}
BENCHMARK(BM_FlowTrackFailedFrame)->Arg(2)->Arg(3)->Unit(benchmark::kMillisecond)->Iterations(5);

// The named configurations of the dev-set tables (tracker_config.h), one Track() per iteration.
const std::vector<std::string>& Configs() {
  static const std::vector<std::string> configs = {
      "plain", "plain,backbone=v2", "plain,backbone=v3", "default", "default,backbone=v1",
      "default,graph=reference", "plain,graph=reference"};
  return configs;
}

void BM_TrackConfig(benchmark::State& state) {
  const std::string spec = Configs()[static_cast<std::size_t>(state.range(0))];
  TrackRenderedWalk(state, ParseTrackerConfig(spec).tracker);
  state.SetLabel(spec);
}
BENCHMARK(BM_TrackConfig)->DenseRange(0, 6)->Unit(benchmark::kMillisecond);

// The default on every core OpenCV's thread pool may use, against one thread ("CPU" then sums
// over this thread only; read the wall column).
void BM_TrackDefaultThreads(benchmark::State& state) {
  const int threads = state.range(0) == 0 ? cv::getNumberOfCPUs() : 1;
  TrackRenderedWalk(state, FlowTrackOptions{}, threads);
  cv::setNumThreads(1);
  state.SetLabel(std::to_string(threads) + " thread(s)");
}
BENCHMARK(BM_TrackDefaultThreads)->Arg(1)->Arg(0)->Unit(benchmark::kMillisecond)->UseRealTime();

// Start-up: reading and setting up the backbone and head (one search-crop pass and one head pass
// included, as OpenCV allocates on the first forward).
void BM_LoadNets(benchmark::State& state) {
  cv::setNumThreads(1);
  const auto graph = static_cast<NanoTrackGraph>(state.range(0));
  const cv::Mat crop(kInstanceSizePx, kInstanceSizePx, CV_8UC3, cv::Scalar(90, 120, 100));
  const cv::Mat exemplar(kExemplarSizePx, kExemplarSizePx, CV_8UC3, cv::Scalar(90, 120, 100));
  for (auto _ : state) {
    NanoTrackNets nets("", NanoTrackVersion::kV3, graph);
    const cv::Mat z = nets.Features(exemplar);
    benchmark::DoNotOptimize(nets.Head(z, nets.Features(crop)).score.data);
  }
  state.SetLabel(std::string("v3 ") + ToString(graph));
}
BENCHMARK(BM_LoadNets)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond);

// Stages of one tracking frame; the last argument picks the graph (0 fast, 1 reference).
void BM_StageBackbone(benchmark::State& state) {
  cv::setNumThreads(1);
  const auto version = static_cast<NanoTrackVersion>(state.range(0));
  const int size = static_cast<int>(state.range(1));
  const auto graph = static_cast<NanoTrackGraph>(state.range(2));
  NanoTrackNets nets("", version, graph);
  const cv::Mat frame = Frame(0).bgr;
  const cv::Mat crop = CropSquare(frame, {320, 240}, 200, size, cv::Scalar(100, 100, 100));
  nets.Features(crop);
  for (auto _ : state) benchmark::DoNotOptimize(nets.Features(crop));
  state.SetLabel(std::string(ToString(version)) + " " + std::to_string(size) + "x" +
                 std::to_string(size) + " " + ToString(graph));
}
BENCHMARK(BM_StageBackbone)
    ->ArgsProduct({{0, 1, 2}, {kExemplarSizePx, kInstanceSizePx}, {0, 1}})
    ->Unit(benchmark::kMillisecond);

void BM_StageHead(benchmark::State& state) {
  cv::setNumThreads(1);
  const auto version = static_cast<NanoTrackVersion>(state.range(0));
  const auto graph = static_cast<NanoTrackGraph>(state.range(1));
  NanoTrackNets nets("", version, graph);
  const cv::Mat frame = Frame(0).bgr;
  const cv::Mat z = nets.Features(CropSquare(frame, {320, 240}, 100, kExemplarSizePx, {}));
  const cv::Mat x = nets.Features(CropSquare(frame, {320, 240}, 200, kInstanceSizePx, {}));
  nets.Head(z, x);
  for (auto _ : state) benchmark::DoNotOptimize(nets.Head(z, x));
  state.SetLabel(std::string(ToString(version)) + " " + ToString(graph));
}
BENCHMARK(BM_StageHead)->ArgsProduct({{0, 1, 2}, {0, 1}})->Unit(benchmark::kMillisecond);

// DIS (ultrafast) between two 255 x 255 grey crops: once per frame for the flow-guided search,
// once more per stored frame (K) for the aggregation.
void BM_StageDisFlow255(benchmark::State& state) {
  cv::setNumThreads(1);
  cv::Mat a, b;
  cv::cvtColor(CropSquare(Frame(0).bgr, {320, 240}, 200, kInstanceSizePx, {}), a,
               cv::COLOR_BGR2GRAY);
  cv::cvtColor(CropSquare(Frame(1).bgr, {320, 240}, 200, kInstanceSizePx, {}), b,
               cv::COLOR_BGR2GRAY);
  const auto dis = cv::DISOpticalFlow::create(cv::DISOpticalFlow::PRESET_ULTRAFAST);
  cv::Mat flow;
  for (auto _ : state) {
    dis->calc(a, b, flow);
    benchmark::DoNotOptimize(flow.data);
  }
}
BENCHMARK(BM_StageDisFlow255)->Unit(benchmark::kMillisecond);

void BM_StageCropAndGrey(benchmark::State& state) {
  cv::setNumThreads(1);
  const cv::Mat frame = Frame(0).bgr;
  cv::Mat grey;
  for (auto _ : state) {
    benchmark::DoNotOptimize(CropSquare(frame, {320, 240}, 200, kInstanceSizePx, {}));
    cv::cvtColor(frame, grey, cv::COLOR_BGR2GRAY);
    benchmark::DoNotOptimize(grey.data);
  }
  state.SetLabel("255x255 search crop + 640x480 grey frame");
}
BENCHMARK(BM_StageCropAndGrey)->Unit(benchmark::kMicrosecond);

void BM_StageColourSignature(benchmark::State& state) {
  const RenderedFrame f = Frame(0);
  for (auto _ : state) benchmark::DoNotOptimize(ComputeColourSignature(f.bgr, f.people[0].box_px));
}
BENCHMARK(BM_StageColourSignature)->Unit(benchmark::kMicrosecond);

void BM_StageJpegDecode640x480(benchmark::State& state) {
  cv::setNumThreads(1);
  std::vector<uchar> jpeg;
  cv::imencode(".jpg", Frame(0).bgr, jpeg, {cv::IMWRITE_JPEG_QUALITY, 90});
  for (auto _ : state) benchmark::DoNotOptimize(cv::imdecode(jpeg, cv::IMREAD_COLOR));
  state.SetLabel(std::to_string(jpeg.size()) + " B");
}
BENCHMARK(BM_StageJpegDecode640x480)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace pantilt::perception

BENCHMARK_MAIN();
