#include "pantilt/sim/vision_sensor.h"

#include <cstdio>
#include <optional>
#include <stdexcept>

#include <opencv2/core/utility.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include "pantilt/models/frames.h"
#include "pantilt/perception/frame_renderer.h"
#include "pantilt/perception/track_pipeline.h"
#include "pantilt/sim/simulator.h"

namespace pantilt::sim {
namespace {

// The scenario's room (world.room), so the background has structure to track against, with
// the scenario's occluders in it.
perception::WorldScene Room(const Scenario& s) {
  perception::WorldScene scene;
  const double x0 = s.room.center_m.x() - 0.5 * s.room.size_m.x();
  const double x1 = s.room.center_m.x() + 0.5 * s.room.size_m.x();
  const double y0 = s.room.center_m.y() - 0.5 * s.room.size_m.y();
  const double y1 = s.room.center_m.y() + 0.5 * s.room.size_m.y();
  const double h = s.room.wall_height_m;
  scene.walls = {{x0, y0, x1, y0, h}, {x1, y0, x1, y1, h}, {x1, y1, x0, y1, h}, {x0, y1, x0, y0, h}};
  for (const WorldOccluder& o : s.occluders) {
    perception::BoxOccluder box;
    box.x_m = o.center_m.x();
    box.y_m = o.center_m.y();
    box.size_x_m = o.size_m.x();
    box.size_y_m = o.size_m.y();
    box.height_m = o.height_m;
    box.yaw_rad = o.yaw_rad;
    box.bgr = cv::Scalar(o.color_rgb[2], o.color_rgb[1], o.color_rgb[0]);
    scene.occluders.push_back(box);
  }
  return scene;
}

PixelBox ToPixelBox(const cv::Rect2d& r) { return {r.x, r.y, r.width, r.height}; }

}  // namespace

struct VisionSensor::Impl {
  Scenario scenario;
  perception::FrameRenderer renderer;
  perception::TrackPipeline pipeline;
  perception::WorldScene scene;
  std::optional<cv::VideoWriter> video;
  std::function<void(const VisionFrame&)> on_frame;

  Impl(const Scenario& s, std::uint64_t seed, const VisionOptions& o)
      : scenario(s),
        renderer([&] {
          perception::FrameRendererOptions r;
          r.seed = seed;
          r.noise_sigma = 2.0;
          return r;
        }()),
        pipeline(cv::Size(s.camera.width_px, s.camera.height_px), [&] {
          // The rendered world's own tuning (K flow frames on top of the real-video defaults).
          perception::FlowTrackOptions t;
          t.flow_frames = o.flow_frames;
          return t;
        }()),
        scene(Room(s)),
        on_frame(o.on_frame) {
    if (!o.video_path.empty()) {
      video.emplace(o.video_path, cv::VideoWriter::fourcc('M', 'J', 'P', 'G'), s.control_hz,
                    cv::Size(s.camera.width_px, s.camera.height_px));
      if (!video->isOpened()) throw std::runtime_error("cannot write video " + o.video_path);
    }
  }

  void Populate(const WorldState& w) {
    scene.people.clear();
    for (std::size_t i = 0; i < w.people_m.size(); ++i) {
      perception::PersonInstance p;
      p.id = static_cast<int>(i);
      // The followed person is sprite 0; the next one (sprite 1) is their look-alike.
      p.sprite = static_cast<int>(i % static_cast<std::size_t>(renderer.sprite_count()));
      p.x_m = w.people_m[i].x();
      p.y_m = w.people_m[i].y();
      p.height_m = i == 0 ? scenario.person.body.height_m : scenario.others[i - 1].body.height_m;
      scene.people.push_back(p);
    }
  }

  void Overlay(cv::Mat& frame, const std::optional<cv::Rect2d>& box, double score,
               const std::string& state) {
    if (box) cv::rectangle(frame, *box, cv::Scalar(0, 255, 0), 2);
    char text[96];
    std::snprintf(text, sizeof text, "%s  score %.2f", state.c_str(), score);
    cv::putText(frame, text, {10, 24}, cv::FONT_HERSHEY_SIMPLEX, 0.7, cv::Scalar(0, 0, 255), 2);
  }

  Measurement Measure(const WorldState& w, std::uint64_t frame_index) {
    Populate(w);
    // The renderer puts the optical centre at (x, y, mount height) straight above the pose it
    // is given; with the mount's offsets that point is elsewhere, so hand it the optical
    // centre's own position (the camera's orientation depends on the angles only).
    const Eigen::Vector3d centre_m = models::CameraCentreInWorld(w.rig, scenario.rig.mount());
    models::RigPose<double> at_centre = w.rig;
    at_centre.x_m = centre_m.x();
    at_centre.y_m = centre_m.y();
    perception::RenderedFrame frame =
        renderer.Render(scene, scenario.camera, at_centre, centre_m.z(), frame_index);
    const perception::TrackPipelineResult r = pipeline.Update(frame.bgr);
    Measurement m;
    m.score = r.score;
    if (r.box_px) {
      m.valid = true;
      m.u_px = r.box_px->x + 0.5 * r.box_px->width;
      m.v_px = r.box_px->y + 0.5 * r.box_px->height;
      m.v2_px = r.box_px->y;
    }
    if (on_frame) Report(frame_index, r, frame);
    if (video) {
      Overlay(frame.bgr, r.box_px, m.score, r.state);
      video->write(frame.bgr);
    }
    return m;
  }

  void Report(std::uint64_t frame_index, const perception::TrackPipelineResult& r,
              const perception::RenderedFrame& frame) const {
    VisionFrame f;
    f.frame_index = frame_index;
    f.tracker_state = r.state;
    f.has_box = r.box_px.has_value();
    if (r.box_px) f.box = ToPixelBox(*r.box_px);
    f.score = r.score;
    const perception::PersonTruth& target = frame.people.front();
    f.target_in_front = target.in_front;
    f.target_truth = ToPixelBox(target.box_px);
    f.target_visible_fraction = target.visible_fraction;
    on_frame(f);
  }
};

VisionSensor::VisionSensor(const Scenario& scenario, std::uint64_t seed,
                           const VisionOptions& options) {
  // One thread: the same frames then give bit-identical network outputs run after run.
  cv::setNumThreads(1);
  impl_ = std::make_unique<Impl>(scenario, seed, options);
}

VisionSensor::~VisionSensor() = default;

Measurement VisionSensor::Measure(const WorldState& world, std::uint64_t frame_index) {
  return impl_->Measure(world, frame_index);
}

}  // namespace pantilt::sim
