// The value rules the estimators' IsValid share. Internal to pantilt_control.
#pragma once

#include <cmath>

namespace pantilt::control::internal {

inline bool PositiveFinite(double x) { return std::isfinite(x) && x > 0.0; }

}  // namespace pantilt::control::internal
