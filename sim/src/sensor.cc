#include "pantilt/sim/sensor.h"

#include <cmath>
#include <stdexcept>

namespace pantilt::sim {

bool SensorOptions::IsValid(std::string* error) const {
  auto fail = [error](const char* why) {
    if (error != nullptr) *error = why;
    return false;
  };
  if (!(noise_px >= 0.0) || !std::isfinite(noise_px)) return fail("noise_px must be >= 0");
  if (!(latency_s >= 0.0) || latency_s > 5.0) return fail("latency_s must be in [0, 5]");
  if (!(rate_hz >= 0.0) || !std::isfinite(rate_hz)) return fail("rate_hz must be >= 0");
  if (model == SensorModel::kIdeal && (latency_s > 0.0 || rate_hz > 0.0)) {
    return fail("the ideal sensor has no latency or rate: use model noisy or vision");
  }
  if (!(dropout_prob >= 0.0 && dropout_prob <= 1.0)) return fail("dropout_prob must be in [0, 1]");
  for (const auto& [t0, t1] : occlusions_s) {
    if (!(t0 <= t1)) return fail("each occlusion interval needs t0 <= t1");
  }
  return true;
}

Sensor::Sensor(const SensorOptions& options, const models::PinholeCamera& camera, Rng rng)
    : options_(options), camera_(camera), rng_(rng) {
  std::string error;
  if (!options_.IsValid(&error)) throw std::invalid_argument("sensor: " + error);
}

void Sensor::Record(const TrueFeatures& truth) {
  history_.push_back(truth);
  const double keep_s = (options_.model == SensorModel::kNoisy ? options_.latency_s : 0.0) + 0.1;
  while (history_.size() > 2 && history_[1].t_s < truth.t_s - keep_s) history_.pop_front();
}

const TrueFeatures* Sensor::Delayed(double t_s) const {
  const double latency = options_.model == SensorModel::kNoisy ? options_.latency_s : 0.0;
  const double wanted = t_s - latency + 1e-9;
  const TrueFeatures* best = nullptr;
  for (const auto& f : history_) {
    if (f.t_s <= wanted) best = &f;
  }
  return best;
}

bool Sensor::Occluded(double t_s) const {
  for (const auto& [t0, t1] : options_.occlusions_s) {
    if (t_s >= t0 && t_s <= t1) return true;
  }
  return false;
}

Measurement Sensor::Measure(double t_s) {
  Measurement m;
  const TrueFeatures* f = Delayed(t_s);
  // Draw the noise every frame, seen or not, so one dropout does not shift the later stream.
  const bool noisy = options_.model == SensorModel::kNoisy;
  const double nu = noisy ? options_.noise_px * rng_.Normal() : 0.0;
  const double nv = noisy ? options_.noise_px * rng_.Normal() : 0.0;
  const double nv2 = noisy ? options_.noise_px * rng_.Normal() : 0.0;
  const bool dropped = noisy && rng_.Bernoulli(options_.dropout_prob);
  if (f == nullptr || !f->visible || dropped || Occluded(f->t_s)) return m;
  m.valid = true;
  m.u_px = f->image.u_px + nu;
  m.v_px = f->image.v_px + nv;
  m.v2_px = f->image.v2_px + nv2;
  m.score = 1.0;
  return m;
}

}  // namespace pantilt::sim
