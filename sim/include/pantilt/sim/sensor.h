// What the tracker would report: the followed person's box features, from the exact
// projection, optionally with pixel noise, latency, dropouts and occlusions.
#pragma once

#include <deque>
#include <string>
#include <utility>
#include <vector>

#include "pantilt/models/camera.h"
#include "pantilt/models/person_projection.h"
#include "pantilt/sim/rng.h"

namespace pantilt::sim {

// kVision: the rendered camera with detector and tracker (VisionSensor), not this class.
enum class SensorModel { kIdeal, kNoisy, kVision };

struct SensorOptions {
  SensorModel model = SensorModel::kIdeal;
  // noisy and vision (the perception pipeline of a real robot):
  double latency_s = 0.0;  // the box describes the image this long ago (capture to delivery)
  // Boxes delivered per second; between deliveries the controller gets the latest one again,
  // older by then (Observation::age_s). 0, or a rate at or above the control rate: a box every
  // control step.
  double rate_hz = 0.0;
  // noisy only:
  double noise_px = 1.0;       // std of the Gaussian added to u, v and v2
  double dropout_prob = 0.0;   // chance per frame that the tracker reports nothing
  // both models: intervals [t0, t1] in which something hides the person
  std::vector<std::pair<double, double>> occlusions_s;

  bool IsValid(std::string* error) const;
};

// The exact image of the followed person at one instant.
struct TrueFeatures {
  double t_s = 0.0;
  bool in_front = false;  // both points have an image
  bool in_image = false;  // both points inside the image
  // In the image and not hidden: no more than kHiddenFractionNoBox of the silhouette behind the
  // room's walls and the occluders, and outside every sensor.occlusions_s window.
  bool visible = false;
  models::PersonImage<double> image;
};

struct Measurement {
  bool valid = false;
  double u_px = 0.0;
  double v_px = 0.0;
  double v2_px = 0.0;
  double score = 0.0;
};

class Sensor final {
 public:
  Sensor(const SensorOptions& options, const models::PinholeCamera& camera, Rng rng);

  // Called at every physics step so latency is resolved at physics resolution.
  void Record(const TrueFeatures& truth);
  Measurement Measure(double t_s);
  // Inside one of sensor.occlusions_s.
  bool Occluded(double t_s) const;

 private:
  const TrueFeatures* Delayed(double t_s) const;

  SensorOptions options_;
  models::PinholeCamera camera_;
  Rng rng_;
  std::deque<TrueFeatures> history_;
};

}  // namespace pantilt::sim
