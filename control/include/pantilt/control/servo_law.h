// The paper's closed-form servo law, kept as the reference controller: eq11 set equal to
// de/dt = -K e (eq100) and solved for V_r, omega_alpha, omega_beta (c1-c3), with the base yaw
// rate from the pan angle (c4).
#pragma once

#include <cmath>
#include <optional>

#include <Eigen/Core>
#include <Eigen/LU>

#include "pantilt/control/controller.h"
#include "pantilt/models/image_dynamics.h"

namespace pantilt::control {

struct ServoGains {
  double K1 = 1.0;  // e_u decay rate, 1/s
  double K2 = 1.0;  // e_v decay rate, 1/s
  double K3 = 1.0;  // e_v2 decay rate, 1/s
};

// c4: the base turns only once the pan is far off centre. The printed rule jumps from 0 to
// gain * deadband at the deadband edge; kept as printed because it is the reference.
inline double BaseYawRateRule(double alpha_rad, double deadband_rad, double gain_per_s) {
  return std::abs(alpha_rad) < deadband_rad ? 0.0 : gain_per_s * alpha_rad;
}

// c1-c3 by Cramer's rule on the 3x3 system M [V, omega_alpha, omega_beta] = -K e - (M_w + Y) omega_r
// (Y: the mount's yaw lever, zero without offsets).
// Returns nothing when |det M| < min_abs_det (the person at the horizon, or a degenerate
// geometry): there the law has no finite solution.
// With `drift_pxps` (the person's own image motion) the law targets de/dt = -K e net of it, so
// it cancels the drift instead of lagging behind it.
template <typename T>
std::optional<models::RigVelocity<T>> SolveServoLaw(const models::ImageErrorModel& model,
                                                    const models::ImageErrorState<T>& state,
                                                    const ServoGains& gains, const T& omega_r,
                                                    double min_abs_det,
                                                    const Eigen::Matrix<T, 3, 1>& drift_pxps =
                                                        Eigen::Matrix<T, 3, 1>::Zero()) {
  const models::InteractionCoefficients<T> k = model.Coefficients(state);
  const Eigen::Matrix<T, 3, 3> m = model.InteractionMatrix(k);
  // The base's yaw turns the camera as the pan does, and moves a pan axis that stands off the
  // robot origin (the mount's yaw lever).
  Eigen::Matrix<T, 3, 1> per_omega_r = m.col(1);
  if (k.lever) per_omega_r += model.YawLever(k);
  const Eigen::Matrix<T, 3, 1> rhs =
      Eigen::Matrix<T, 3, 1>(-T(gains.K1) * state.e_u_px, -T(gains.K2) * state.e_v_px,
                             -T(gains.K3) * state.e_v2_px) -
      per_omega_r * omega_r - drift_pxps;
  const T det = m.determinant();
  using std::abs;
  if (!(abs(det) >= T(min_abs_det))) return std::nullopt;
  Eigen::Matrix<T, 3, 1> x;
  for (int i = 0; i < 3; ++i) {
    Eigen::Matrix<T, 3, 3> mi = m;
    mi.col(i) = rhs;
    x(i) = mi.determinant() / det;
  }
  models::RigVelocity<T> u;
  u.V_r_mps = x(0);
  u.omega_r_radps = omega_r;
  u.omega_alpha_radps = x(1);
  u.omega_beta_radps = x(2);
  return u;
}

// The drift feed-forward delivered by the base instead of the pan. The image errors see the pan
// and the base yaw alike (eq11 has omega_alpha + omega_r, plus the mount's yaw lever), so the
// person's own bearing rate can be cancelled by turning the base: solve
//   [M_V, M_omega_r (+ lever), M_omega_beta] [dV, d_omega_r, d_omega_beta]^T = -drift
// and add the result to the plain law's command. The pan is then left to the feedback on e_u:
// a walker who circles the robot is followed by the base, which has no joint limit, and the
// feed-forward never carries the pan towards its stop. Returns nothing when the system is
// singular; then apply no correction.
template <typename T>
std::optional<models::RigVelocity<T>> DriftFeedForwardThroughBase(
    const models::ImageErrorModel& model, const models::ImageErrorState<T>& state,
    const Eigen::Matrix<T, 3, 1>& drift_pxps, double min_abs_det) {
  const models::InteractionCoefficients<T> k = model.Coefficients(state);
  Eigen::Matrix<T, 3, 3> m = model.InteractionMatrix(k);
  if (k.lever) m.col(1) += model.YawLever(k);
  const T det = m.determinant();
  using std::abs;
  if (!(abs(det) >= T(min_abs_det))) return std::nullopt;
  const Eigen::Matrix<T, 3, 1> x = m.partialPivLu().solve(Eigen::Matrix<T, 3, 1>(-drift_pxps));
  models::RigVelocity<T> u;
  u.V_r_mps = x(0);
  u.omega_r_radps = x(1);
  u.omega_alpha_radps = T(0);
  u.omega_beta_radps = x(2);
  return u;
}

class ServoLaw final : public Controller {
 public:
  struct Options {
    models::ImageErrorModel model;
    ServoGains gains;
    double pan_deadband_rad = M_PI / 6.0;  // c4
    double pan_to_yaw_gain_per_s = 0.1;    // c4
    // |det M| below this (px^3 / m) means no usable solution; M scales like f^3 * lambda.
    double min_abs_det = 1e-6;
    // Where the image drift's feed-forward goes. true: the share that would carry the pan away
    // from its centre goes to the base yaw (DriftFeedForwardThroughBase), the rest to the pan
    // (blended over 0.1 rad around the centre; ServoLaw::Compute); false: all to the pan
    // (SolveServoLaw's drift argument), as before.
    bool drift_through_base_yaw = true;

    bool IsValid(std::string* error) const;
  };

  explicit ServoLaw(const Options& options);

  Command Compute(const Observation& observation) override;
  void Reset() override { drift_pxps_.setZero(); }
  std::string name() const override { return "servo"; }
  ParameterList Parameters() const override;
  Diagnostics diagnostics() const override { return diagnostics_; }
  bool SetImageDrift(const std::array<double, 3>& drift_pxps) override;
  bool SetHeightConstraint(const models::HeightConstraint& height) override;

 private:
  Options options_;
  Eigen::Vector3d drift_pxps_ = Eigen::Vector3d::Zero();
  Diagnostics diagnostics_;
};

}  // namespace pantilt::control
