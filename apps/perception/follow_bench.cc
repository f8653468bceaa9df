// follow_bench: a rendered benchmark set with exact ground truth (scale change, fast motion, full
// occlusion, out-of-view and return, look-alike crossing, pillar pass) and one table comparing
// FlowTrack++ (K = 0 / K > 0, with and without recovery) with OpenCV's CSRT, KCF and MIL trackers.
// --write DIR also saves each sequence as an OTB folder (img/0001.png ..., groundtruth_rect.txt).
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <functional>
#include <iostream>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/tracking.hpp>
#include <opencv2/video/tracking.hpp>

#include "pantilt/perception/flowtrack.h"
#include "pantilt/perception/frame_renderer.h"
#include "pantilt/perception/otb_metrics.h"
#include "pantilt/perception/tracker_config.h"
#include "real_bench.h"
#include "cli_common.h"

namespace {

namespace fs = std::filesystem;
using namespace pantilt;
using namespace pantilt::perception;

struct Sequence {
  std::string name;
  std::vector<cv::Mat> frames;
  std::vector<cv::Rect2d> truth;  // clipped to the image; empty box where out of view
};

models::PinholeCamera Camera() {
  models::PinholeCamera c;
  c.fx_px = 500.0;
  c.fy_px = 500.0;
  return c;
}

WorldScene Room() {
  WorldScene s;
  s.walls = {
      {14.0, 8.0, 14.0, -8.0, 3.0}, {2.0, 8.0, 14.0, 8.0, 3.0}, {14.0, -8.0, 2.0, -8.0, 3.0}};
  s.occluders.push_back({9.0, -3.0, 0.6, 0.6, 1.0});
  return s;
}

PersonInstance Walker(int id, int sprite, double x, double y, double h = 1.75) {
  PersonInstance p;
  p.id = id;
  p.sprite = sprite;
  p.x_m = x;
  p.y_m = y;
  p.height_m = h;
  return p;
}

// Renders `frames` frames; `move(k, scene)` places everything for frame k. Person 0 is the target.
Sequence Render(const FrameRenderer& renderer, const std::string& name, int frames,
                WorldScene scene, const std::function<void(int, WorldScene*)>& move) {
  Sequence seq;
  seq.name = name;
  const models::PinholeCamera camera = Camera();
  const cv::Rect2d image(0, 0, camera.width_px, camera.height_px);
  for (int k = 0; k < frames; ++k) {
    move(k, &scene);
    const RenderedFrame f = renderer.Render(scene, camera, {}, 0.7, static_cast<std::uint64_t>(k));
    seq.frames.push_back(f.bgr);
    const cv::Rect2d box = f.people[0].box_px;
    const cv::Rect2d clipped = box & image;
    seq.truth.push_back(f.people[0].in_front && clipped.area() > 0.1 * box.area() ? clipped
                                                                                  : cv::Rect2d());
  }
  return seq;
}

std::vector<Sequence> BenchmarkSet(const FrameRenderer& r, int n) {
  std::vector<Sequence> set;
  WorldScene room = Room();
  room.people = {Walker(1, 0, 8.0, 0.3)};
  set.push_back(Render(r, "scale_change", n, room, [n](int k, WorldScene* s) {
    s->people[0].x_m = 8.0 - 4.5 * k / n;
    s->people[0].y_m = 0.3 - 0.6 * k / n;
  }));
  room.people = {Walker(1, 3, 6.0, 2.5)};
  set.push_back(Render(r, "fast_motion", n, room, [](int k, WorldScene* s) {
    // About 25 px per frame, turning round half-way.
    const double y = 2.5 - 0.3 * k;
    s->people[0].y_m = y > -2.5 ? y : -2.5 - (y + 2.5);
    s->people[0].mirror = y <= -2.5;
  }));
  WorldScene occluded = Room();
  occluded.people = {Walker(1, 0, 7.0, 1.8)};
  occluded.occluders.push_back({5.0, 0.0, 0.3, 1.0, 2.2});
  set.push_back(Render(r, "full_occlusion", n, occluded,
                       [](int k, WorldScene* s) { s->people[0].y_m = 1.8 - 0.06 * k; }));
  room.people = {Walker(1, 5, 5.0, -1.5, 1.7)};
  set.push_back(Render(r, "out_of_view_return", n, room, [n](int k, WorldScene* s) {
    // Out past the right image edge (y < -3.2 m at 5 m) and back.
    const double phase = 2.0 * k / n;
    s->people[0].y_m = phase < 1.0 ? -1.5 - 2.7 * phase : -4.2 + 2.7 * (phase - 1.0);
    s->people[0].mirror = phase >= 1.0;
  }));
  room.people = {Walker(1, 0, 6.0, 1.2), Walker(2, 1, 6.6, -1.6, 1.8)};
  room.people[1].mirror = true;
  set.push_back(Render(r, "lookalike_crossing", n, room, [](int k, WorldScene* s) {
    s->people[0].y_m = 1.2 - 0.06 * k;
    s->people[1].y_m = -1.6 + 0.08 * k;
  }));
  // The sim's `pillar` scenario in miniature: behind a pillar, then in front of a low crate.
  WorldScene pillar = Room();
  pillar.people = {Walker(1, 2, 6.0, 1.8)};
  pillar.occluders.push_back({4.0, 0.6, 0.7, 0.7, 2.5});
  pillar.occluders.push_back({6.6, -1.2, 0.5, 3.0, 0.9});
  set.push_back(Render(r, "pillar_pass", n, pillar,
                       [](int k, WorldScene* s) { s->people[0].y_m = 1.8 - 0.06 * k; }));
  return set;
}

// follow_track's defaults before the real dev set (perception/README.md, ablation).
constexpr const char* kPreDevSetDefaults =
    "default,backbone=v1,k=2,flow_search=1,smoothing=0.5,distractors=1,coast=1,recovery=1,"
    "appearance=0,reid=0";

// One tracker under test: Init on the first frame, then one box per frame.
struct Runner {
  std::string name;
  std::function<void(const cv::Mat&, const cv::Rect2d&)> init;
  std::function<cv::Rect2d(const cv::Mat&)> track;
};

// A tracker configuration by name (tracker_config.h); `no_coast` turns coasting off on top.
Runner FlowTrack(const std::string& spec, bool no_coast) {
  auto options = std::make_shared<FlowTrackOptions>(ParseTrackerConfig(spec).tracker);
  if (no_coast) options->coast_crossings = false;
  auto tracker = std::make_shared<std::unique_ptr<FlowTrackPP>>();
  const std::string name = spec;
  return {name,
          [options, tracker](const cv::Mat& f, const cv::Rect2d& b) {
            *tracker = std::make_unique<FlowTrackPP>(*options);
            (*tracker)->Init(f, b);
          },
          [tracker](const cv::Mat& f) { return (*tracker)->Track(f).box_px; }};
}

template <typename Create>
Runner OpenCv(const std::string& name, Create create) {
  auto tracker = std::make_shared<cv::Ptr<cv::Tracker>>();
  auto last = std::make_shared<cv::Rect>();
  return {name,
          [tracker, last, create](const cv::Mat& f, const cv::Rect2d& b) {
            *tracker = create();
            *last = cv::Rect(b);
            (*tracker)->init(f, *last);
          },
          [tracker, last](const cv::Mat& f) {
            cv::Rect box;
            if ((*tracker)->update(f, box)) *last = box;
            return cv::Rect2d(*last);
          }};
}

void WriteOtb(const Sequence& seq, const fs::path& dir) {
  fs::create_directories(dir / seq.name / "img");
  std::ostringstream gt;
  for (std::size_t i = 0; i < seq.frames.size(); ++i) {
    char name[32];
    std::snprintf(name, sizeof(name), "%04zu.png", i + 1);
    const fs::path image = dir / seq.name / "img" / name;
    if (!cv::imwrite(image.string(), seq.frames[i])) {
      throw std::runtime_error("cannot write " + image.string());
    }
    const cv::Rect2d& b = seq.truth[i];
    gt << b.x << ',' << b.y << ',' << b.width << ',' << b.height << '\n';
  }
  // The ground truth last, and whole: a sequence folder without it is no OTB sequence.
  pantilt::apps::WriteFileAtomically(dir / seq.name / "groundtruth_rect.txt", gt.str());
}

// The sequences named in a comma list (all when empty); an unknown name is an error.
std::vector<Sequence> Select(std::vector<Sequence> set, const std::string& names) {
  if (names.empty()) return set;
  std::vector<Sequence> chosen;
  std::stringstream in(names);
  std::string name;
  while (std::getline(in, name, ',')) {
    const auto it =
        std::find_if(set.begin(), set.end(), [&](const Sequence& s) { return s.name == name; });
    if (it == set.end()) {
      std::string known;
      for (const Sequence& s : set) known += " " + s.name;
      throw std::invalid_argument("--sequences: no sequence '" + name + "' (known:" + known + ")");
    }
    chosen.push_back(*it);
  }
  return chosen;
}

}  // namespace

int main(int argc, char** argv) {
  int frames = 60;
  std::string write_dir, sequences;
  bool quick = false, write_only = false, no_coast = false;
  std::uint64_t seed = 1;
  CLI::App app{"Rendered tracking benchmark: FlowTrack++ vs OpenCV trackers"};
  pantilt::apps::StandardFlags(app);
  app.add_option("--frames", frames, "frames per sequence")
      ->check(pantilt::apps::IntegerRange(2, 100000));
  app.add_option("--write", write_dir, "also save the sequences as OTB folders here (default: none)");
  app.add_flag("--write-only", write_only, "save the sequences (--write) and track nothing");
  app.add_option("--sequences", sequences, "comma list of sequences to use (default: all)");
  app.add_option("--seed", seed, "renderer seed: ground and wall textures, pixel noise")
      ->check(pantilt::apps::SeedValue());
  app.add_flag("--quick", quick, "the default and plain configurations and KCF only");
  app.add_flag("--no-coast", no_coast, "FlowTrack++ without coasting through crossings");
  apps::RealBenchArgs real;
  app.add_option("--mot", real.mot_path,
                 "real-video mode: MOT ground truth (e.g. ../shared/tracking-dev/"
                 "pets09_s2l1_dev_gt.txt); needs --video (default: none, the rendered "
                 "benchmark)");
  app.add_option("--video", real.video_path, "real-video mode: the annotated video (vtest.avi; default: none)");
  app.add_option("--ids", real.ids, "real-video mode: walker ids (default: all)")
      ->delimiter(',')
      ->default_str("");
  app.add_option("--config", real.configs,
                 "real-video mode: tracker configuration, repeatable (e.g. plain, default, "
                 "default,k=2,backbone=v3; default: plain and default)")
      ->default_str("");
  app.add_option("--json", real.json_path, "real-video mode: write every figure as JSON (default: none)");
  app.add_option("--boxes", real.boxes_dir, "real-video mode: write DIR/<row>/id<N>.csv boxes (default: none)");
  CLI11_PARSE(app, argc, argv);
  try {
    if (!real.mot_path.empty() || !real.video_path.empty()) {
      if (real.mot_path.empty() || real.video_path.empty()) {
        throw std::invalid_argument("the real-video mode needs both --mot and --video");
      }
      if (real.configs.empty()) real.configs = {"plain", "default"};
      return apps::RunRealBench(real);
    }
    if (write_only && write_dir.empty()) {
      throw std::invalid_argument("--write-only needs --write DIR");
    }
    cv::setNumThreads(1);
    FrameRendererOptions render_options;
    render_options.seed = seed;
    const FrameRenderer renderer{render_options};
    const std::vector<Sequence> set = Select(BenchmarkSet(renderer, frames), sequences);
    if (!write_dir.empty()) {
      for (const Sequence& s : set) WriteOtb(s, write_dir);
    }
    if (write_only) return 0;
    // The default, plain NanoTrack v1 and v3, and the FlowTrack++ defaults before the dev set.
    std::vector<Runner> runners = {FlowTrack("default", no_coast), FlowTrack("plain", no_coast)};
    if (!quick) {
      runners.push_back(FlowTrack("plain,backbone=v3", no_coast));
      runners.push_back(FlowTrack(kPreDevSetDefaults, no_coast));
      runners.push_back(FlowTrack(std::string(kPreDevSetDefaults) + ",recovery=0", no_coast));
      runners.push_back(OpenCv("CSRT", [] { return cv::TrackerCSRT::create(); }));
      runners.push_back(OpenCv("MIL", [] { return cv::TrackerMIL::create(); }));
    }
    runners.push_back(OpenCv("KCF", [] { return cv::TrackerKCF::create(); }));

    std::printf("AUC / precision@20px per sequence (%d frames each, 640x480, seed %llu, "
                "coasting %s, 1 thread)\n",
                frames, static_cast<unsigned long long>(seed),
                no_coast ? "off everywhere" : "as each configuration says");
    std::printf("| %-20s |", "tracker (config)");
    for (const Sequence& s : set) std::printf(" %-18s |", s.name.c_str());
    std::printf(" %-11s | %-8s |\n", "all", "ms/frame");
    std::printf("|%s|", std::string(22, '-').c_str());
    for (std::size_t i = 0; i < set.size(); ++i) std::printf("%s|", std::string(20, '-').c_str());
    std::printf("%s|%s|\n", std::string(13, '-').c_str(), std::string(10, '-').c_str());
    for (Runner& runner : runners) {
      std::vector<OtbMetrics> per_seq;
      double ms = 0.0;
      int tracked = 0;
      std::printf("| %-20s |", runner.name.c_str());
      for (const Sequence& s : set) {
        std::vector<cv::Rect2d> boxes = {s.truth[0]};
        runner.init(s.frames[0], s.truth[0]);
        for (std::size_t i = 1; i < s.frames.size(); ++i) {
          const auto t0 = std::chrono::steady_clock::now();
          boxes.push_back(runner.track(s.frames[i]));
          ms += std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0)
                    .count();
          ++tracked;
        }
        // The first frame is the initialisation: OTB one-pass evaluation skips it.
        const OtbMetrics m =
            EvaluateOtb(std::vector<cv::Rect2d>(boxes.begin() + 1, boxes.end()),
                        std::vector<cv::Rect2d>(s.truth.begin() + 1, s.truth.end()));
        per_seq.push_back(m);
        std::printf(" %.3f / %.3f      |", m.auc, m.precision_20px);
        std::fflush(stdout);
      }
      const OtbMetrics all = CombineOtb(per_seq);
      std::printf(" %.3f/%.3f | %8.1f |\n", all.auc, all.precision_20px, ms / tracked);
    }
    return 0;
  } catch (const std::exception& e) {
    std::cerr << "follow_bench: " << e.what() << "\n";
    return 1;
  }
}
