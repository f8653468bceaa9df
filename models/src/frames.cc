#include "pantilt/models/frames.h"

#include <algorithm>
#include <cmath>
#include <sstream>

namespace pantilt::models {

bool MountOffsets::IsValid(std::string* error) const {
  const struct {
    const char* name;
    double value;
  } offsets[] = {{"pan_axis_forward_m", pan_axis_forward_m},
                 {"pan_axis_left_m", pan_axis_left_m},
                 {"optical_forward_m", optical_forward_m},
                 {"optical_up_m", optical_up_m}};
  for (const auto& o : offsets) {
    if (std::isfinite(o.value) && std::abs(o.value) <= kMaxOffset_m) continue;
    if (error != nullptr) {
      std::ostringstream msg;
      msg << o.name << " = " << o.value << " m: a mount offset must be finite and within +-"
          << kMaxOffset_m << " m";
      *error = msg.str();
    }
    return false;
  }
  return true;
}

double MaxLensRise_m(const MountOffsets& o, double min_beta_rad, double max_beta_rad) {
  double most = std::max(LensRise_m(o, min_beta_rad), LensRise_m(o, max_beta_rad));
  // Inside the range the rise peaks where its derivative, LensAhead_m, vanishes.
  const double stationary = std::atan2(o.optical_forward_m, o.optical_up_m);
  for (const double beta : {stationary - 2.0 * M_PI, stationary - M_PI, stationary,
                            stationary + M_PI}) {
    if (beta > min_beta_rad && beta < max_beta_rad) most = std::max(most, LensRise_m(o, beta));
  }
  return most;
}

}  // namespace pantilt::models
