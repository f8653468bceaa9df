#include "pantilt/sim/scenario.h"

#include <algorithm>
#include <cmath>
#include <string>
#include <utility>

namespace pantilt::sim {

bool TiltZeroErrorIsValid(double error_rad, SensorModel sensor, std::string* why) {
  // A larger pitch error is a mis-built rig, not a calibration tolerance.
  constexpr double kMaxTiltZeroErrorRad = 0.2;
  if (!(std::abs(error_rad) <= kMaxTiltZeroErrorRad)) {
    *why = "must be finite and at most 0.2 rad in magnitude";
    return false;
  }
  if (error_rad != 0.0 && sensor == SensorModel::kVision) {
    *why = "the rendered camera does not model it (ideal and noisy sensors only)";
    return false;
  }
  return true;
}

bool WorldOccluder::IsValid(std::string* error) const {
  auto fail = [error](const char* why) {
    if (error != nullptr) *error = why;
    return false;
  };
  if (!center_m.allFinite() || !std::isfinite(yaw_rad)) {
    return fail("center_m and yaw_rad must be finite");
  }
  if (!(size_m.x() > 0.0 && size_m.y() > 0.0) || !size_m.allFinite()) {
    return fail("size_m must be positive");
  }
  if (!(height_m > 0.0) || !std::isfinite(height_m)) return fail("height_m must be positive");
  for (int c : color_rgb) {
    if (c < 0 || c > 255) return fail("color_rgb values must lie in [0, 255]");
  }
  return true;
}

bool WorldRoom::IsValid(std::string* error) const {
  auto fail = [error](const char* why) {
    if (error != nullptr) *error = why;
    return false;
  };
  if (!center_m.allFinite()) return fail("center_m must be finite");
  if (!(size_m.x() > 0.0 && size_m.y() > 0.0) || !size_m.allFinite()) {
    return fail("size_m must be positive");
  }
  if (!(wall_height_m > 0.0) || !std::isfinite(wall_height_m)) {
    return fail("wall_height_m must be positive");
  }
  return true;
}

bool WorldRoom::Contains(const Eigen::Vector2d& p, double margin_m) const {
  const Eigen::Vector2d d = (p - center_m).cwiseAbs();
  return d.x() <= 0.5 * size_m.x() - margin_m && d.y() <= 0.5 * size_m.y() - margin_m;
}

std::vector<WorldOccluder> WorldRoom::WallBoxes() const {
  // Thin enough not to matter, thick enough for the slab test; outside, so that a person
  // standing against a wall is not inside it.
  constexpr double kThickness_m = 0.05;
  const double hx = 0.5 * size_m.x(), hy = 0.5 * size_m.y();
  const double t = kThickness_m;
  auto wall = [&](double cx, double cy, double sx, double sy) {
    WorldOccluder o;
    o.center_m = center_m + Eigen::Vector2d(cx, cy);
    o.size_m = {sx, sy};
    o.height_m = wall_height_m;
    return o;
  };
  return {wall(0.0, -hy - 0.5 * t, 2.0 * hx + 2.0 * t, t),
          wall(0.0, hy + 0.5 * t, 2.0 * hx + 2.0 * t, t),
          wall(-hx - 0.5 * t, 0.0, t, 2.0 * hy),
          wall(hx + 0.5 * t, 0.0, t, 2.0 * hy)};
}

namespace {

// A world point in the occluder's own frame: origin at its base centre, x along size_m.x().
Eigen::Vector3d ToOccluderFrame(const WorldOccluder& o, const Eigen::Vector3d& p) {
  const double c = std::cos(o.yaw_rad), s = std::sin(o.yaw_rad);
  const double dx = p.x() - o.center_m.x(), dy = p.y() - o.center_m.y();
  return {c * dx + s * dy, -s * dx + c * dy, p.z()};
}

// Slab test of the segment a -> b against the axis-aligned box [lo, hi].
bool SegmentHitsBox(const Eigen::Vector3d& a, const Eigen::Vector3d& b, const Eigen::Vector3d& lo,
                    const Eigen::Vector3d& hi) {
  double t0 = 0.0, t1 = 1.0;
  const Eigen::Vector3d d = b - a;
  for (int k = 0; k < 3; ++k) {
    if (std::abs(d[k]) < 1e-12) {
      if (a[k] < lo[k] || a[k] > hi[k]) return false;
      continue;
    }
    double ta = (lo[k] - a[k]) / d[k], tb = (hi[k] - a[k]) / d[k];
    if (ta > tb) std::swap(ta, tb);
    t0 = std::max(t0, ta);
    t1 = std::min(t1, tb);
    if (t0 > t1) return false;
  }
  return true;
}

}  // namespace

bool WorldOccluder::Contains(const Eigen::Vector3d& p) const {
  const Eigen::Vector3d q = ToOccluderFrame(*this, p);
  return std::abs(q.x()) <= 0.5 * size_m.x() && std::abs(q.y()) <= 0.5 * size_m.y() &&
         q.z() >= 0.0 && q.z() <= height_m;
}

bool SightBlocked(const std::vector<WorldOccluder>& occluders, const Eigen::Vector3d& from_m,
                  const Eigen::Vector3d& to_m) {
  for (const WorldOccluder& o : occluders) {
    const Eigen::Vector3d hi(0.5 * o.size_m.x(), 0.5 * o.size_m.y(), o.height_m);
    const Eigen::Vector3d lo(-hi.x(), -hi.y(), 0.0);
    if (SegmentHitsBox(ToOccluderFrame(o, from_m), ToOccluderFrame(o, to_m), lo, hi)) return true;
  }
  return false;
}

double HiddenFraction(const std::vector<WorldOccluder>& occluders,
                      const Eigen::Vector3d& camera_centre_m, const Eigen::Vector2d& person_m,
                      double height_m) {
  if (occluders.empty()) return 0.0;
  constexpr int kColumns = 5, kRows = 9;
  constexpr double kWidthPerHeight = 0.3;
  // Like the rendered billboard: the silhouette's width is square to the horizontal sight line.
  Eigen::Vector3d side(-(person_m.y() - camera_centre_m.y()), person_m.x() - camera_centre_m.x(),
                       0.0);
  if (side.norm() < 1e-9) return 0.0;
  side *= kWidthPerHeight * height_m / side.norm();
  int hidden = 0;
  for (int i = 0; i < kColumns; ++i) {
    for (int j = 0; j < kRows; ++j) {
      const Eigen::Vector3d p = Eigen::Vector3d(person_m.x(), person_m.y(), 0.0) +
                                ((i + 0.5) / kColumns - 0.5) * side +
                                Eigen::Vector3d(0.0, 0.0, (j + 0.5) / kRows * height_m);
      hidden += SightBlocked(occluders, camera_centre_m, p) ? 1 : 0;
    }
  }
  return hidden / static_cast<double>(kColumns * kRows);
}

bool Scenario::IsValid(std::string* error) const {
  auto fail = [error](const std::string& why) {
    if (error != nullptr) *error = why;
    return false;
  };
  if (!(duration_s > 0.0)) return fail("duration_s must be positive");
  if (!(physics_hz > 0.0) || !(control_hz > 0.0)) return fail("rates must be positive");
  const double ratio = physics_hz / control_hz;
  if (ratio < 1.0 || std::abs(ratio - std::round(ratio)) > 1e-9) {
    return fail("physics_hz must be a whole multiple of control_hz");
  }
  if (!(settle_s >= 0.0)) return fail("settle_s must be >= 0");
  std::string why;
  // As the controllers and drivers will see it: they derive before they build (a scenario
  // changed by hand need not call Derive() first).
  robot::RobotConfig derived = *this;
  derived.Derive();
  if (!derived.IsValid(&why)) return fail(why);
  const auto& init = rig.initial;
  if (!(person.body.height_m > 0.0)) return fail("person.height_m must be positive");
  try {
    models::HeightConstraint::FromBody(person.body, rig.mount_height_m);
  } catch (const std::invalid_argument& e) {
    return fail(e.what());
  }
  for (const auto& other : others) {
    if (!(other.body.height_m > 0.0)) return fail("others: height_m must be positive");
  }
  if (!person.trajectory.IsValid(&why)) return fail("person.trajectory: " + why);
  for (const auto& other : others) {
    if (!other.trajectory.IsValid(&why)) return fail("others: trajectory: " + why);
  }
  if (!sensor.IsValid(&why)) return fail("sensor: " + why);
  const Eigen::Vector3d camera_start = models::CameraCentreInWorld(init, rig.mount());
  for (std::size_t i = 0; i < occluders.size(); ++i) {
    const std::string which = "world.occluders[" + std::to_string(i) + "]: ";
    if (!occluders[i].IsValid(&why)) return fail(which + why);
    // The simulator has no collisions; a camera starting inside a box would see nothing at all.
    if (occluders[i].Contains(camera_start)) return fail(which + "the robot starts inside it");
  }
  if (!TiltZeroErrorIsValid(tilt_zero_error_rad, sensor.model, &why)) {
    return fail("world.tilt_zero_error_rad: " + why);
  }
  if (!room.IsValid(&why)) return fail("world.room: " + why);
  if (!room.Contains({init.x_m, init.y_m})) return fail("world.room: the robot starts outside it");
  if (!room.Contains(Person(person, Rng(0)).position_m())) {
    return fail("world.room: the person starts outside it");
  }
  for (const auto& other : others) {
    if (!room.Contains(Person(other, Rng(0)).position_m())) {
      return fail("world.room: a person in 'others' starts outside it");
    }
  }
  return true;
}

}  // namespace pantilt::sim
