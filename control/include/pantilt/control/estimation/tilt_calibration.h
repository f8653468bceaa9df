// The tilt zero from a person of known height: how far the camera looks above what the tilt
// encoder reads (plus the tracker's box-top bias, which the height estimator cannot tell from
// it). A person of measured height stands still in front of the robot; the robot stands or
// drives. One view of a known height fixes the distance and the vertical offset together, so
// the window of boxes gives the offset to a few milliradians (the height's own tolerance sets
// the floor: at 3 m, 1 cm of height is about 1.7 mrad). Its result goes into the rig as
// controller.estimation.tilt_zero_rad and tilt_zero_std_rad, the prior of the height
// estimator's vertical offset. See README.md in this folder.
#pragma once

#include <string>
#include <vector>

#include "pantilt/control/controller.h"
#include "pantilt/control/estimation/person_height_estimator.h"

namespace pantilt::control::estimation {

struct TiltCalibrationOptions {
  double person_height_m = 0.0;       // measured, shoes on
  double person_height_std_m = 0.01;  // how well it was measured
  // The offset's prior before calibration: wide, so that the boxes alone decide.
  double uncalibrated_std_rad = 0.25;
  int min_samples = 20;              // inlier boxes the result needs
  double max_outlier_fraction = 0.1; // more: the person moved, or the tracker lost them
  bool IsValid(std::string* error) const;
};

struct TiltCalibration {
  bool ok = false;
  std::string why_not;  // when !ok: what the data lacks
  double tilt_zero_rad = 0.0;
  double tilt_zero_std_rad = 0.0;
  double distance_m = 0.0;  // the person from the camera, at the last sample
  int samples = 0;
  int outliers = 0;
  double pixel_std_px = 0.0;  // the box noise the fit found
};

// `rig` is the rig's height-estimator options (camera, mount, box latency, noise floor); the
// person's height, the walker model and the offset prior are replaced by the calibration's. The
// observations are in time order; a box that is not valid is skipped. Throws
// std::invalid_argument for invalid options.
TiltCalibration CalibrateTiltZero(const PersonHeightEstimator::Options& rig,
                                  const TiltCalibrationOptions& options,
                                  const std::vector<Observation>& observations);

}  // namespace pantilt::control::estimation
