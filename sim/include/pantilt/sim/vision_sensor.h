// The rendered camera in the loop: every control step renders the camera view of the simulated
// world (textured ground and walls, the scenario's occluders, people as real-person sprites at
// their 3D position and scale), the person detector starts the track (paper rule: centre stable
// within 10 px over 3 frames) and FlowTrack++ follows it; its box becomes the controller's
// observation.
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <string>

#include "pantilt/sim/scenario.h"
#include "pantilt/sim/sensor.h"

namespace pantilt::sim {

struct WorldState;

struct PixelBox {
  double x_px = 0.0, y_px = 0.0, width_px = 0.0, height_px = 0.0;
};

// One rendered frame: what the tracker reported and what was really there.
struct VisionFrame {
  std::uint64_t frame_index = 0;
  std::string tracker_state;  // detecting, started, tracking, failed, recovered
  bool has_box = false;       // the controller got this box (else an invalid observation)
  PixelBox box;
  double score = 0.0;
  bool target_in_front = false;  // the followed person is in front of the camera
  PixelBox target_truth;         // their exact projected box, not clipped to the image
  double target_visible_fraction = 0.0;  // share of their silhouette in view and unoccluded
};

struct VisionOptions {
  int flow_frames = 2;      // FlowTrack++ K (0: plain NanoTrack)
  std::string video_path;   // if set, the camera view with box, score and state (MJPG AVI)
  // Called after every frame (tests and tools look inside the loop with it).
  std::function<void(const VisionFrame&)> on_frame;
};

class VisionSensor final {
 public:
  // Throws std::runtime_error when a network or sprite cannot be loaded.
  VisionSensor(const Scenario& scenario, std::uint64_t seed, const VisionOptions& options);
  ~VisionSensor();

  Measurement Measure(const WorldState& world, std::uint64_t frame_index);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace pantilt::sim
