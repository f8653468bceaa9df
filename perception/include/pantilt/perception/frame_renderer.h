// Renders a camera frame of a simple world (textured ground, walls, box occluders, people as
// RGBA sprite billboards) with exact ground-truth boxes. Walls, boxes and people are depth-tested
// per pixel, so whatever is nearer hides what is behind it whatever their sizes. Deterministic:
// the same options (seed) and inputs give identical pixels.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "pantilt/models/camera.h"
#include "pantilt/models/frames.h"

namespace pantilt::perception {

// A vertical wall from (x0, y0) to (x1, y1) on the ground, `height_m` tall.
struct Wall {
  double x0_m = 0.0, y0_m = 0.0, x1_m = 1.0, y1_m = 0.0;
  double height_m = 2.5;
};

// A box standing on the ground, centred at (x, y); its size_x side runs along the world X axis
// turned by yaw_rad (counter-clockwise, about the vertical).
struct BoxOccluder {
  double x_m = 0.0, y_m = 0.0;
  double size_x_m = 0.5, size_y_m = 0.5, height_m = 1.0;
  cv::Scalar bgr{60, 90, 140};
  double yaw_rad = 0.0;
};

// A person standing at (x, y): the sprite is scaled so its feet touch the ground there and its
// top is `height_m` above it, on a billboard facing the camera.
struct PersonInstance {
  int id = 0;
  int sprite = 0;  // index into the renderer's sprites
  double x_m = 0.0, y_m = 0.0;
  double height_m = 1.75;
  bool mirror = false;  // flip left-right (walking the other way)
};

struct WorldScene {
  std::vector<Wall> walls;
  std::vector<BoxOccluder> occluders;
  std::vector<PersonInstance> people;
};

struct PersonTruth {
  int id = 0;
  bool in_front = false;  // billboard entirely in front of the camera
  cv::Rect2d box_px;      // projected person box, not clipped to the image
  double visible_fraction =
      0.0;  // share of the silhouette visible in the frame (in view and unoccluded)
};

struct RenderedFrame {
  cv::Mat bgr;                      // CV_8UC3, camera size
  std::vector<PersonTruth> people;  // same order as WorldScene::people
};

struct FrameRendererOptions {
  std::uint64_t seed = 1;
  double ground_m_per_px = 0.03;  // ground texture resolution
  double wall_m_per_px = 0.02;
  double noise_sigma = 0.0;  // per-pixel Gaussian noise, seeded by (seed, frame index)
  // Sprite files (RGBA PNG); empty: assets/sprites/person_01.png ... person_06.png.
  std::vector<std::string> sprite_files;

  bool IsValid(std::string* error) const;
};

class FrameRenderer final {
 public:
  // Throws std::invalid_argument for invalid options, std::runtime_error for a missing or
  // non-RGBA sprite file.
  explicit FrameRenderer(const FrameRendererOptions& options);

  // Throws std::invalid_argument for an invalid camera or a person with an unknown sprite.
  RenderedFrame Render(const WorldScene& scene, const models::PinholeCamera& camera,
                       const models::RigPose<double>& rig, double mount_height_m,
                       std::uint64_t frame_index = 0) const;

  int sprite_count() const { return static_cast<int>(sprites_.size()); }

 private:
  struct Sprite {
    cv::Mat rgba;
    cv::Mat rgba_mirrored;
    double fill = 1.0;  // share of opaque pixels
  };

  FrameRendererOptions options_;
  cv::Mat ground_texture_;
  cv::Mat wall_texture_;
  std::vector<Sprite> sprites_;
};

}  // namespace pantilt::perception
