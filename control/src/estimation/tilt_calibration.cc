#include "pantilt/control/estimation/tilt_calibration.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "internal/checks.h"

namespace pantilt::control::estimation {
namespace {

using internal::PositiveFinite;


constexpr int kMaxPasses = 12;  // the noise estimate halves its distance to the truth per pass

// The rig's estimator, told the height and a standing person, with a wide offset prior and a
// window that holds every sample.
PersonHeightEstimator::Options CalibrationEstimator(const PersonHeightEstimator::Options& rig,
                                                    const TiltCalibrationOptions& o,
                                                    double span_s) {
  PersonHeightEstimator::Options e = rig;
  e.prior_height_m = o.person_height_m;
  e.prior_height_std_m = o.person_height_std_m;
  e.min_height_m = std::min(e.min_height_m, o.person_height_m);
  e.max_height_m = std::max(e.max_height_m, o.person_height_m);
  e.vertical_offset_prior_mean_rad = 0.0;
  e.vertical_offset_prior_std_rad = o.uncalibrated_std_rad;
  e.estimate_velocity = false;
  e.smooth_path = false;
  e.marginalize = false;
  e.window_s = span_s + 1.0;
  e.solve_period_s = span_s + 1.0;  // one solve, at the end
  e.min_samples = o.min_samples;
  e.reset_after_lost_s = span_s + 1.0;
  return e;
}

}  // namespace

bool TiltCalibrationOptions::IsValid(std::string* error) const {
  auto fail = [error](const char* why) {
    if (error != nullptr) *error = why;
    return false;
  };
  if (!(std::isfinite(person_height_m) && person_height_m >= 0.5 && person_height_m <= 2.5)) {
    return fail("person_height_m must lie within [0.5, 2.5]");
  }
  if (!PositiveFinite(person_height_std_m)) return fail("person_height_std_m must be > 0");
  if (!PositiveFinite(uncalibrated_std_rad)) return fail("uncalibrated_std_rad must be > 0");
  if (min_samples < 3) return fail("min_samples must be >= 3");
  if (!(max_outlier_fraction >= 0.0 && max_outlier_fraction < 1.0)) {
    return fail("max_outlier_fraction must lie within [0, 1)");
  }
  return true;
}

TiltCalibration CalibrateTiltZero(const PersonHeightEstimator::Options& rig,
                                  const TiltCalibrationOptions& options,
                                  const std::vector<Observation>& observations) {
  std::string error;
  if (!options.IsValid(&error)) throw std::invalid_argument("tilt calibration: " + error);
  TiltCalibration result;
  if (observations.empty()) {
    result.why_not = "no observations";
    return result;
  }
  const double span_s = observations.back().t_s - observations.front().t_s;
  if (!(span_s >= 0.0)) throw std::invalid_argument("tilt calibration: observations out of order");
  PersonHeightEstimator estimator(CalibrationEstimator(rig, options, span_s));
  for (const Observation& obs : observations) estimator.Update(obs);
  // Each solve learns the box noise from the last one's residuals (halfway): repeat until it
  // settles, so that the robust weights and the std belong to the noise of these boxes.
  double last_pixel_std_px = 0.0;
  for (int pass = 0; pass < kMaxPasses; ++pass) {
    if (!estimator.Solve()) {
      result.why_not = "no usable box (or the fit failed)";
      return result;
    }
    const double now = estimator.estimate().pixel_std_px;
    if (std::abs(now - last_pixel_std_px) < 0.01 * now) break;
    last_pixel_std_px = now;
  }
  const HeightEstimate& e = estimator.estimate();
  const double fy = rig.camera.fy_px;
  result.tilt_zero_rad = e.vertical_offset_px / fy;
  result.tilt_zero_std_rad = e.vertical_offset_std_px / fy;
  result.samples = e.samples;
  result.outliers = e.outliers;
  result.pixel_std_px = e.pixel_std_px;
  result.distance_m = std::hypot(e.person_m.x() - observations.back().odom_x_m,
                                 e.person_m.y() - observations.back().odom_y_m);
  if (e.samples < options.min_samples) {
    result.why_not = "too few boxes: " + std::to_string(e.samples) + ", " +
                     std::to_string(options.min_samples) + " needed";
  } else if (e.outliers > options.max_outlier_fraction * e.samples) {
    result.why_not = std::to_string(e.outliers) + " of " + std::to_string(e.samples) +
                     " boxes do not fit a standing person of that height (did they move?)";
  } else if (e.samples - e.outliers < options.min_samples) {
    result.why_not = "too few inlier boxes: " + std::to_string(e.samples - e.outliers) + ", " +
                     std::to_string(options.min_samples) + " needed";
  } else {
    result.ok = true;
  }
  return result;
}

}  // namespace pantilt::control::estimation
