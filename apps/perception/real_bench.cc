#include "real_bench.h"

#include <time.h>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <memory>
#include <numeric>
#include <optional>
#include <stdexcept>

#include <nlohmann/json.hpp>
#include <opencv2/videoio.hpp>

#include "pantilt/perception/detector.h"
#include "pantilt/perception/flowtrack.h"
#include "pantilt/perception/mot_dev_set.h"
#include "pantilt/perception/tracker_config.h"
#include "cli_common.h"

namespace pantilt::apps {
namespace {

namespace fs = std::filesystem;
using namespace pantilt::perception;

double ThreadCpuMs() {
  timespec t{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
  return 1e3 * static_cast<double>(t.tv_sec) + 1e-6 * static_cast<double>(t.tv_nsec);
}

double WallMs() {
  return std::chrono::duration<double, std::milli>(
             std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

struct SequenceResult {
  OtbMetrics metrics;
  double success_50 = 0.0;
  CrossingFigures crossings;
  std::vector<cv::Rect2d> boxes;
  std::vector<TrackResult> results;
};

struct ConfigResult {
  std::string spec;
  std::vector<SequenceResult> sequences;
  double track_wall_ms = 0.0, track_cpu_ms = 0.0, decode_wall_ms = 0.0;
  int tracked_frames = 0, decoded_frames = 0, failed_frames = 0;
};

std::unique_ptr<PersonDetector> ConfirmDetector(const std::string& name) {
  if (name == "none") return nullptr;
  DetectorOptions o;
  o.model = name == "fastestdet" ? DetectorModel::kFastestDet : DetectorModel::kYoloFastestBody;
  return MakePersonDetector(o);
}

// Success at IoU > 0.5: threshold 10 of the 21 (0, 0.05, ..., 1).
double SuccessAtHalf(const OtbMetrics& m) {
  for (std::size_t t = 0; t < m.thresholds.size(); ++t) {
    if (std::abs(m.thresholds[t] - 0.5) < 1e-9) return m.success[t];
  }
  return 0.0;
}

// One pass over the video; every sequence's tracker runs on its own frames.
ConfigResult RunConfig(const std::string& spec, const std::vector<MotSequence>& sequences,
                       const std::string& video_path) {
  const TrackerConfig config = ParseTrackerConfig(spec);
  const std::unique_ptr<PersonDetector> detector = ConfirmDetector(config.confirm_detector);
  std::vector<std::unique_ptr<FlowTrackPP>> trackers(sequences.size());
  ConfigResult out;
  out.spec = spec;
  out.sequences.resize(sequences.size());
  int last_frame = 0;
  for (const MotSequence& s : sequences) last_frame = std::max(last_frame, s.last_frame);
  cv::VideoCapture capture(video_path);
  if (!capture.isOpened()) throw std::runtime_error("cannot open video '" + video_path + "'");
  cv::Mat frame;
  for (int f = 1; f <= last_frame; ++f) {
    const double d0 = WallMs();
    if (!capture.read(frame)) {
      throw std::runtime_error("video '" + video_path + "' ends at frame " + std::to_string(f - 1) +
                               ", the ground truth goes on to frame " + std::to_string(last_frame));
    }
    out.decode_wall_ms += WallMs() - d0;
    ++out.decoded_frames;
    for (std::size_t n = 0; n < sequences.size(); ++n) {
      const MotSequence& s = sequences[n];
      if (f < s.first_frame || f > s.last_frame) continue;
      SequenceResult& r = out.sequences[n];
      if (f == s.first_frame) {
        trackers[n] = std::make_unique<FlowTrackPP>(config.tracker, detector.get());
        trackers[n]->Init(frame, *s.truth[0]);
        r.boxes.push_back(*s.truth[0]);
        r.results.push_back(TrackResult{*s.truth[0], 1.0, 1.0, 1.0, 1.0, 1.0,
                                        TrackerState::kTracking});
        continue;
      }
      const double w0 = WallMs(), c0 = ThreadCpuMs();
      const TrackResult t = trackers[n]->Track(frame);
      out.track_cpu_ms += ThreadCpuMs() - c0;
      out.track_wall_ms += WallMs() - w0;
      ++out.tracked_frames;
      // In the failure state the robot gets no box (TrackPipeline), so neither does the score.
      const bool failed = t.state == TrackerState::kFailed;
      out.failed_frames += failed ? 1 : 0;
      r.boxes.push_back(failed ? cv::Rect2d() : t.box_px);
      r.results.push_back(t);
    }
  }
  for (std::size_t n = 0; n < sequences.size(); ++n) {
    SequenceResult& r = out.sequences[n];
    r.metrics = EvaluateMotSequence(sequences[n], r.boxes);
    r.success_50 = SuccessAtHalf(r.metrics);
    r.crossings = EvaluateCrossings(sequences[n], r.boxes);
  }
  return out;
}

double Mean(const std::vector<double>& v) {
  return v.empty() ? 0.0 : std::accumulate(v.begin(), v.end(), 0.0) / static_cast<double>(v.size());
}

void PrintHeader(const std::vector<MotSequence>& sequences) {
  std::printf("| configuration |");
  for (const MotSequence& s : sequences) std::printf(" id %d |", s.id);
  std::printf(" mean AUC | mean S@0.5 | mean P@20 | switches | kept / crossings | re-acq "
              "(mean delay) | failed frames | ms/frame wall | ms/frame CPU |\n|---|");
  for (std::size_t i = 0; i < sequences.size(); ++i) std::printf("---:|");
  std::printf("---:|---:|---:|---:|---:|---:|---:|---:|---:|\n");
}

nlohmann::json PrintRow(const ConfigResult& r, const std::vector<MotSequence>& sequences) {
  std::vector<double> auc, s50, p20;
  int switches = 0, kept = 0, crossings = 0, reacquired = 0;
  std::vector<int> delays;
  nlohmann::json per_seq = nlohmann::json::array();
  std::printf("| `%s` |", r.spec.c_str());
  for (std::size_t n = 0; n < r.sequences.size(); ++n) {
    const SequenceResult& s = r.sequences[n];
    std::printf(" %.3f |", s.metrics.auc);
    auc.push_back(s.metrics.auc);
    s50.push_back(s.success_50);
    p20.push_back(s.metrics.precision_20px);
    switches += s.crossings.switches;
    kept += s.crossings.kept;
    crossings += s.crossings.crossings;
    reacquired += s.crossings.reacquired;
    delays.insert(delays.end(), s.crossings.reacquire_delays.begin(),
                  s.crossings.reacquire_delays.end());
    per_seq.push_back({{"id", sequences[n].id},
                       {"scored_frames", s.metrics.frames},
                       {"auc", s.metrics.auc},
                       {"success_50", s.success_50},
                       {"precision_20px", s.metrics.precision_20px},
                       {"crossings", s.crossings.crossings},
                       {"kept", s.crossings.kept},
                       {"switches", s.crossings.switches},
                       {"lost_at_reappearance", s.crossings.lost_at_reappearance},
                       {"reacquired", s.crossings.reacquired},
                       {"reacquire_delays", s.crossings.reacquire_delays},
                       {"frames_on_other_person", s.crossings.switch_frames_total}});
  }
  const double wall = r.tracked_frames > 0 ? r.track_wall_ms / r.tracked_frames : 0.0;
  const double cpu = r.tracked_frames > 0 ? r.track_cpu_ms / r.tracked_frames : 0.0;
  std::vector<double> d(delays.begin(), delays.end());
  char delay_text[32] = "-";
  if (!d.empty()) std::snprintf(delay_text, sizeof(delay_text), "%.1f", Mean(d));
  std::printf(" **%.3f** | %.3f | %.3f | %d | %d / %d | %d (%s) | %d | %.1f | %.1f |\n", Mean(auc),
              Mean(s50), Mean(p20), switches, kept, crossings, reacquired, delay_text,
              r.failed_frames, wall, cpu);
  std::fflush(stdout);
  nlohmann::json j = {{"config", r.spec},
                      {"mean_auc", Mean(auc)},
                      {"mean_success_50", Mean(s50)},
                      {"mean_precision_20px", Mean(p20)},
                      {"switches", switches},
                      {"kept", kept},
                      {"crossings", crossings},
                      {"reacquired", reacquired},
                      {"failed_frames", r.failed_frames},
                      {"track_ms_per_frame_wall", wall},
                      {"track_ms_per_frame_cpu", cpu},
                      {"decode_ms_per_frame_wall",
                       r.decoded_frames > 0 ? r.decode_wall_ms / r.decoded_frames : 0.0},
                      {"sequences", per_seq}};
  j["mean_reacquire_delay"] = d.empty() ? nlohmann::json(nullptr) : nlohmann::json(Mean(d));
  return j;
}

void WriteBoxes(const ConfigResult& r, const std::vector<MotSequence>& sequences,
                const fs::path& dir) {
  fs::create_directories(dir);
  for (std::size_t n = 0; n < sequences.size(); ++n) {
    const fs::path path = dir / ("id" + std::to_string(sequences[n].id) + ".csv");
    std::ofstream out(path);
    if (!out) throw std::runtime_error("cannot write '" + path.string() + "'");
    out << "video_frame,x,y,w,h,state,score,head_score,appearance,feature,colour,iou\n";
    const SequenceResult& s = r.sequences[n];
    for (std::size_t k = 0; k < s.boxes.size(); ++k) {
      const cv::Rect2d& b = s.boxes[k];
      const TrackResult& t = s.results[k];
      const std::optional<cv::Rect2d>& truth = sequences[n].truth[k];
      out << sequences[n].first_frame + static_cast<int>(k) << ',' << b.x << ',' << b.y << ','
          << b.width << ',' << b.height << ',' << ToString(t.state) << ',' << t.score << ','
          << t.head_score << ',' << t.appearance << ',' << t.feature_similarity << ','
          << t.colour_similarity << ',';
      // IoU of the tracker's own box (also while failed) with the truth; empty without truth.
      if (truth) out << IoU(t.box_px, *truth);
      out << '\n';
    }
  }
}

}  // namespace

int RunRealBench(const RealBenchArgs& args) {
  if (args.configs.empty()) throw std::invalid_argument("--config: at least one is needed");
  for (const std::string& c : args.configs) ParseTrackerConfig(c);  // fail before the long runs
  if (!fs::exists(args.video_path)) {
    throw std::runtime_error("video '" + args.video_path + "' does not exist (see README: " +
                             "apt-get download opencv-doc)");
  }
  const std::vector<MotSequence> sequences = CutSequences(ReadMotFile(args.mot_path), args.ids);
  cv::setNumThreads(1);
  std::printf("AUC per sequence (OTB one-pass, first frame = init, flag-0 rows not scored, "
              "no box = failure); ms/frame: Track() only, 1 thread\n");
  PrintHeader(sequences);
  nlohmann::json all = nlohmann::json::array();
  for (std::size_t i = 0; i < args.configs.size(); ++i) {
    const ConfigResult r = RunConfig(args.configs[i], sequences, args.video_path);
    all.push_back(PrintRow(r, sequences));
    if (!args.boxes_dir.empty()) WriteBoxes(r, sequences, fs::path(args.boxes_dir) / std::to_string(i));
  }
  if (!args.json_path.empty()) WriteFileAtomically(args.json_path, all.dump(2) + "\n");
  return 0;
}

}  // namespace pantilt::apps
