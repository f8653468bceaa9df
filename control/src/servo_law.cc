#include "pantilt/control/servo_law.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace pantilt::control {

bool ServoLaw::Options::IsValid(std::string* error) const {
  auto fail = [error](const std::string& why) {
    if (error != nullptr) *error = why;
    return false;
  };
  if (!(gains.K1 > 0.0 && gains.K2 > 0.0 && gains.K3 > 0.0)) {
    return fail("gains K1, K2, K3 must be positive");
  }
  if (!(pan_deadband_rad >= 0.0)) return fail("pan deadband must be >= 0");
  if (!std::isfinite(pan_to_yaw_gain_per_s)) return fail("pan-to-yaw gain must be finite");
  std::string why;
  if (!model.camera.IsValid(&why)) return fail("camera: " + why);
  if (!model.height.IsValid(&why)) return fail("height constraint: " + why);
  if (!(model.H_px > 0.0)) return fail("target half height H_px must be positive");
  return true;
}

ServoLaw::ServoLaw(const Options& options) : options_(options) {
  std::string error;
  if (!options_.IsValid(&error)) throw std::invalid_argument("servo law: " + error);
}

Command ServoLaw::Compute(const Observation& obs) {
  diagnostics_ = Diagnostics{};
  Command cmd;
  if (!obs.valid) {
    diagnostics_.fallback = true;
    return cmd;
  }
  const auto& cam = options_.model.camera;
  models::ImageErrorState<double> state;
  state.e_u_px = obs.u_px - cam.cx_px;
  state.e_v_px = obs.v_px - cam.cy_px;
  state.e_v2_px = obs.v_px - obs.v2_px - options_.model.H_px;
  state.alpha_rad = obs.alpha_rad;
  state.beta_rad = obs.beta_rad;

  const double omega_r = BaseYawRateRule(obs.alpha_rad, options_.pan_deadband_rad,
                                         options_.pan_to_yaw_gain_per_s);
  // The base's share of the drift feed-forward: the part that would carry the pan away from its
  // centre (towards its stop) goes to the base yaw, which has no stop; a drift the pan takes
  // back towards the centre stays with the pan, the faster axis. Blended over
  // kDriftShareBlend_rad around the centre, so that the command does not jump there.
  constexpr double kDriftShareBlend_rad = 0.1;
  double base_share = 0.0;
  if (options_.drift_through_base_yaw && !drift_pxps_.isZero(0.0)) {
    const Eigen::Matrix3d m = options_.model.InteractionMatrix(options_.model.Coefficients(state));
    const Eigen::Vector3d pan_ff = m.partialPivLu().solve(Eigen::Vector3d(-drift_pxps_));
    const double outward = pan_ff(1) > 0.0 ? obs.alpha_rad : -obs.alpha_rad;
    base_share = std::isfinite(outward)
                     ? std::clamp(0.5 + outward / (2.0 * kDriftShareBlend_rad), 0.0, 1.0)
                     : 0.0;
  }
  const bool through_base = base_share > 0.0;  // > 0 only for a non-zero drift
  const Eigen::Vector3d pan_drift = through_base ? Eigen::Vector3d((1.0 - base_share) * drift_pxps_)
                                                 : Eigen::Vector3d(drift_pxps_);
  const auto u = SolveServoLaw(options_.model, state, options_.gains, omega_r,
                               options_.min_abs_det, pan_drift);
  if (!u) {
    diagnostics_.fallback = true;
    return cmd;
  }
  cmd.V_r_mps = u->V_r_mps;
  cmd.omega_r_radps = u->omega_r_radps;
  cmd.omega_alpha_radps = u->omega_alpha_radps;
  cmd.omega_beta_radps = u->omega_beta_radps;
  if (through_base) {
    // Linear in the right-hand side: the plain command plus the drift's share, by the base.
    if (const auto ff = DriftFeedForwardThroughBase(options_.model, state,
                                                    Eigen::Vector3d(base_share * drift_pxps_),
                                                    options_.min_abs_det)) {
      cmd.V_r_mps += ff->V_r_mps;
      cmd.omega_r_radps += ff->omega_r_radps;
      cmd.omega_beta_radps += ff->omega_beta_radps;
    }
  }
  return cmd;
}

bool ServoLaw::SetImageDrift(const std::array<double, 3>& d) {
  const Eigen::Vector3d drift(d[0], d[1], d[2]);
  drift_pxps_ = drift.allFinite() ? drift : Eigen::Vector3d::Zero();
  return true;
}

bool ServoLaw::SetHeightConstraint(const models::HeightConstraint& height) {
  if (!height.IsValid(nullptr)) return false;
  options_.model.height = height;
  return true;
}

ParameterList ServoLaw::Parameters() const {
  return {{"K1", options_.gains.K1},
          {"K2", options_.gains.K2},
          {"K3", options_.gains.K3},
          {"lambda1", options_.model.height.lambda1_per_m},
          {"lambda2", options_.model.height.lambda2_per_m},
          {"H_px", options_.model.H_px},
          {"pan_deadband_rad", options_.pan_deadband_rad},
          {"pan_to_yaw_gain_per_s", options_.pan_to_yaw_gain_per_s}};
}

}  // namespace pantilt::control
