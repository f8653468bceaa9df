// follow_track: runs the person detector (unless --init) and FlowTrack++ on a video file or an
// OTB-style image folder; writes DIR/boxes.csv (frame,x,y,w,h,score,state; first frame = 1),
// DIR/summary.json and optionally an overlay video.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <memory>
#include <optional>
#include <sstream>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include "pantilt/perception/detector.h"
#include "pantilt/perception/flowtrack.h"
#include "pantilt/perception/track_starter.h"
#include "pantilt/perception/tracker_config.h"
#include "cli_common.h"

namespace {

namespace fs = std::filesystem;
using namespace pantilt::perception;

struct Args {
  std::string input;
  std::string init;
  std::string out_dir;
  std::string detector = "yolo";
  std::string config = "default";
  std::string backbone;
  int flow_frames = -1;  // -1: the configuration's
  int flow_interval = -1;
  bool no_recovery = false;
  bool no_distractors = false;
  bool no_coast = false;
  bool confirm = false;
  bool no_flow_search = false;
  double size_lr = -1.0;
  double distractor_penalty = -1.0;
  double peak_ratio = -1.0;
  std::string video;
  int max_frames = 0;
};

// Frames of a video file, or of the sorted images in a folder (or its img/ subfolder).
class FrameSource {
 public:
  explicit FrameSource(const std::string& input) {
    if (fs::is_directory(input)) {
      const fs::path dir =
          fs::is_directory(fs::path(input) / "img") ? fs::path(input) / "img" : fs::path(input);
      for (const auto& e : fs::directory_iterator(dir)) {
        std::string ext = e.path().extension().string();
        std::transform(ext.begin(), ext.end(), ext.begin(), ::tolower);
        if (ext == ".jpg" || ext == ".jpeg" || ext == ".png" || ext == ".bmp") {
          files_.push_back(e.path().string());
        }
      }
      std::sort(files_.begin(), files_.end());
      if (files_.empty()) throw std::runtime_error("no images in folder '" + dir.string() + "'");
    } else {
      if (!fs::exists(input)) throw std::runtime_error("input '" + input + "' does not exist");
      capture_.open(input);
      if (!capture_.isOpened()) throw std::runtime_error("cannot open video '" + input + "'");
    }
  }
  bool Next(cv::Mat* frame) {
    if (!files_.empty()) {
      if (next_ >= files_.size()) return false;
      *frame = cv::imread(files_[next_++], cv::IMREAD_COLOR);
      if (frame->empty()) throw std::runtime_error("cannot read image '" + files_[next_ - 1] + "'");
      return true;
    }
    return capture_.read(*frame);
  }
  double fps() const { return files_.empty() ? capture_.get(cv::CAP_PROP_FPS) : 30.0; }

 private:
  std::vector<std::string> files_;
  std::size_t next_ = 0;
  cv::VideoCapture capture_;
};

cv::Rect2d ParseBox(const std::string& text) {
  double x, y, w, h;
  char c1, c2, c3;
  std::istringstream in(text);
  if (!(in >> x >> c1 >> y >> c2 >> w >> c3 >> h) || c1 != ',' || c2 != ',' || c3 != ',' ||
      !(in >> std::ws).eof()) {
    throw std::invalid_argument("--init expects x,y,w,h, got '" + text + "'");
  }
  if (!(std::isfinite(x) && std::isfinite(y) && w > 0.0 && h > 0.0 && std::isfinite(w) &&
        std::isfinite(h))) {
    throw std::invalid_argument("--init needs a positive width and height, got '" + text + "'");
  }
  return {x, y, w, h};
}

void DrawOverlay(cv::Mat* frame, const cv::Rect2d& box, double score, const std::string& state) {
  const cv::Scalar colour = state == "failed"      ? cv::Scalar(0, 0, 255)
                            : state == "detecting" ? cv::Scalar(200, 200, 0)
                                                   : cv::Scalar(0, 220, 0);
  if (box.area() > 0) cv::rectangle(*frame, box, colour, 2);
  char text[96];
  std::snprintf(text, sizeof(text), "%s  score %.2f", state.c_str(), score);
  cv::putText(*frame, text, {8, 22}, cv::FONT_HERSHEY_SIMPLEX, 0.6, colour, 2);
}

int Run(const Args& args) {
  cv::setNumThreads(1);
  // Bad arguments fail before any output is written.
  std::optional<cv::Rect2d> init;
  if (!args.init.empty()) init = ParseBox(args.init);
  const TrackerConfig config = ParseTrackerConfig(args.config);
  // A configuration that names a confirming detector implies --confirm with it.
  const bool confirm = args.confirm || config.confirm_detector != "none";
  const std::string detector_name =
      config.confirm_detector != "none" ? config.confirm_detector : args.detector;
  FlowTrackOptions options = config.tracker;
  if (!args.backbone.empty()) options.backbone = ParseNanoTrackVersion(args.backbone);
  if (args.flow_frames >= 0) options.flow_frames = args.flow_frames;
  if (args.flow_interval >= 1) options.flow_interval = args.flow_interval;
  if (args.no_recovery) options.recovery = false;
  if (args.no_distractors) options.suppress_distractors = false;
  if (args.no_coast) options.coast_crossings = false;
  if (args.no_flow_search) options.flow_guided_search = false;
  if (args.size_lr >= 0.0) options.size_lr = args.size_lr;
  if (args.distractor_penalty >= 0.0) options.distractor_penalty = args.distractor_penalty;
  if (args.peak_ratio > 0.0) options.distractor_peak_ratio = args.peak_ratio;
  std::string error;
  if (!options.IsValid(&error)) throw std::invalid_argument(error);
  FrameSource source(args.input);
  // Renamed with the results, never half a video; its folder is made (and taken back on failure).
  std::optional<pantilt::apps::StagedFile> video;
  if (!args.video.empty()) video.emplace(args.video, "--video");
  // boxes.csv and summary.json appear only when the whole input was tracked.
  pantilt::apps::OutputFolder out(args.out_dir);
  std::ofstream csv(out.Stage("boxes.csv"));
  if (!csv)
    throw std::runtime_error("cannot write " + (fs::path(args.out_dir) / "boxes.csv").string());
  csv << "frame,x,y,w,h,score,state\n";

  DetectorOptions det_options;
  det_options.model =
      detector_name == "fastestdet" ? DetectorModel::kFastestDet : DetectorModel::kYoloFastestBody;
  std::unique_ptr<PersonDetector> detector;
  if (args.init.empty() || confirm) detector = MakePersonDetector(det_options);
  FlowTrackPP tracker(options, confirm ? detector.get() : nullptr);
  std::optional<TrackStarter> starter;

  cv::VideoWriter writer;
  cv::Mat frame;
  int index = 0, tracked = 0;
  double track_ms = 0.0;
  while ((args.max_frames == 0 || index < args.max_frames) && source.Next(&frame)) {
    ++index;
    cv::Rect2d box;
    double score = 0.0;
    std::string state = "detecting";
    if (!tracker.initialized()) {
      if (!init) {
        if (!starter) starter.emplace(TrackStarterOptions{}, frame.size());
        init = starter->Update(detector->Detect(frame));
      }
      if (init) {
        tracker.Init(frame, *init);
        box = *init;
        score = 1.0;
        state = "tracking";
      }
    } else {
      const auto t0 = std::chrono::steady_clock::now();
      const TrackResult r = tracker.Track(frame);
      track_ms +=
          std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
      ++tracked;
      box = r.box_px;
      score = r.score;
      state = ToString(r.state);
    }
    csv << index << ',' << box.x << ',' << box.y << ',' << box.width << ',' << box.height << ','
        << score << ',' << state << '\n';
    if (!args.video.empty()) {
      if (!writer.isOpened()) {
        const double fps = source.fps() > 0 ? source.fps() : 30.0;
        writer.open(video->Path().string(), cv::VideoWriter::fourcc('M', 'J', 'P', 'G'), fps, frame.size());
        if (!writer.isOpened()) throw std::runtime_error("cannot write video '" + args.video + "'");
      }
      DrawOverlay(&frame, box, score, state);
      writer.write(frame);
    }
  }
  if (index == 0) throw std::runtime_error("no frames read from '" + args.input + "'");
  const double ms = tracked > 0 ? track_ms / tracked : 0.0;
  // No tracked frame: no timing (null, not 0).
  const nlohmann::json ms_json = tracked > 0 ? nlohmann::json(ms) : nlohmann::json(nullptr);
  const nlohmann::json fps_json =
      tracked > 0 && ms > 0 ? nlohmann::json(1000.0 / ms) : nlohmann::json(nullptr);
  nlohmann::json summary = {{"frames", index},
                            {"tracked_frames", tracked},
                            {"tracker_ms_per_frame", ms_json},
                            {"fps", fps_json},
                            {"config", args.config},
                            {"backbone", ToString(options.backbone)},
                            {"graph", ToString(options.graph)},
                            {"flow_frames", options.flow_frames},
                            {"recovery", options.recovery}};
  if (!csv.flush()) {
    throw std::runtime_error("cannot write " + (fs::path(args.out_dir) / "boxes.csv").string());
  }
  csv.close();
  out.Write("summary.json", summary.dump(2) + "\n");
  writer.release();
  out.Commit();
  if (video) video->Commit();
  std::cout << "frames " << index << ", tracked " << tracked << ", tracker " << ms
            << " ms/frame -> " << (fs::path(args.out_dir) / "boxes.csv").string() << "\n";
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  Args args;
  CLI::App app{"Person detection and FlowTrack++ tracking on a video or image folder"};
  pantilt::apps::StandardFlags(app);
  app.add_option("--input", args.input, "video file or OTB-style image folder")->required();
  app.add_option("--init", args.init, "initial box x,y,w,h (skips the detector start rule; default: none, the "
                 "detector starts the track)");
  app.add_option("--out", args.out_dir, "output folder for boxes.csv and summary.json")->required();
  app.add_option("--detector", args.detector, "yolo | fastestdet")
      ->check(CLI::IsMember({"yolo", "fastestdet"}));
  app.add_option("--config", args.config,
                 "tracker configuration: default | plain, then key=value overrides "
                 "(perception/README.md), e.g. default,k=2");
  app.add_option("--backbone", args.backbone, "NanoTrack backbone v1 | v2 | v3 (default: --config's)");
  app.add_option("--k", args.flow_frames, "flow aggregation frames K (0 = none; default: --config's)")
      ->check(pantilt::apps::IntegerRange(0, 64))
      ->default_str("");
  app.add_option("--interval", args.flow_interval,
                 "store one frame for aggregation every N (default: --config's)")
      ->check(pantilt::apps::IntegerRange(1, 1000))
      ->default_str("");
  app.add_flag("--no-recovery", args.no_recovery, "disable Algorithm 1 failure recovery");
  app.add_flag("--no-distractors", args.no_distractors, "disable distractor suppression");
  app.add_flag("--no-coast", args.no_coast,
               "do not coast at the target's earlier velocity while a look-alike is near");
  app.add_flag("--no-flow-search", args.no_flow_search,
               "centre the search on the smoothed velocity, not the target's flow");
  // The defaults are --config's; -1 in Args only means "not given".
  app.add_option("--size-lr", args.size_lr, "box size learning rate (default: --config's, 0.39)")
      ->check(pantilt::apps::FiniteRange(0.0, 1.0))
      ->default_str("");
  app.add_option("--distractor-penalty", args.distractor_penalty,
                 "strength of the distractor penalty (default: --config's, 20)")
      ->check(pantilt::apps::FiniteRange(0.0, 1e6))
      ->default_str("");
  app.add_option("--peak-ratio", args.peak_ratio,
                 "secondary peaks above this share of the best become distractors (default: "
                 "--config's, 0.5)")
      ->check(pantilt::apps::FiniteRange(1e-6, 1.0))
      ->default_str("");
  app.add_flag("--confirm", args.confirm, "the detector must confirm a re-found person");
  app.add_option("--video", args.video, "write an overlay video (MJPG AVI) to this file (default: none)");
  app.add_option("--max-frames", args.max_frames, "stop after this many frames (default: all)")
      ->check(pantilt::apps::IntegerRange(1, 2147483647))
      ->default_str("");
  CLI11_PARSE(app, argc, argv);
  try {
    return Run(args);
  } catch (const std::exception& e) {
    std::cerr << "follow_track: " << e.what() << "\n";
    return 1;
  }
}
