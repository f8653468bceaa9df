// Image-error dynamics of the two tracked points under robot, pan and tilt motion: the paper's
// eq6 (errors), eq10 (depth from the height constraint), eq1000 (coefficients) and eq11 (rates),
// re-derived in the frames of models/README.md. Templated on the scalar so that the same code
// runs on double and on ceres::Jet. README.md lists every place where the paper's print differs.
#pragma once

#include <cmath>
#include <optional>

#include <Eigen/Core>

#include "pantilt/models/body.h"
#include "pantilt/models/camera.h"
#include "pantilt/models/frames.h"

namespace pantilt::models {

// eq6 errors plus the joint angles: the state the controllers regulate.
template <typename T>
struct ImageErrorState {
  T e_u_px{0};   // u - cx: centre point, horizontal
  T e_v_px{0};   // v - cy: centre point, vertical
  T e_v2_px{0};  // v - v2 - H: half box height minus its target H
  T alpha_rad{0};
  T beta_rad{0};
};

template <typename T>
struct RigVelocity {
  T V_r_mps{0};            // base forward speed
  T omega_r_radps{0};      // base yaw rate, CCW-positive
  T omega_alpha_radps{0};  // pan rate, CCW-positive
  T omega_beta_radps{0};   // tilt rate, positive looking up
};

// eq1000, in the roles eq11 gives them:
//   de_u/dt  = lambda1 V Omega1 + A w + B w_beta
//   de_v/dt  = lambda1 V Omega2 + C w + D w_beta
//   de_v2/dt = lambda1 V Omega2 + C w + D w_beta - lambda2 V Omega3 - E w - F w_beta
// with w = omega_alpha + omega_r. The head-top point's own u offset, head_x_px, is derived from
// the height model (the paper's u2 - u0, which the box does not measure). A mount with offsets
// (MountOffsets) adds its lever arms: the optical centre moves when the base yaws (the pan axis
// off the robot origin), when the head pans or tilts (the optical centre off the joint axes),
// and it rises with the tilt, which changes lambda1 and lambda2 (models/README.md).
template <typename T>
struct InteractionCoefficients {
  T Omega1, Omega2, Omega3;
  T A, B, C, D, E, F;
  T head_x_px;
  T lambda1_per_m, lambda2_per_m;  // eq10's lambdas at this tilt (LambdaAtTilt)
  // The lever arms' image rates of [e_u, e_v, e_v2] per unit [omega_r, w, omega_beta]; none
  // without offsets (so the paper's rig pays nothing for them in the MPC's inner loop).
  std::optional<Eigen::Matrix<T, 3, 3>> lever;
};

// The elevation term of a tracked point, proportional to the sine of its ray's angle above the
// horizontal: s = sin(beta) - y cos(beta), y = (v - cy) / fy. eq10 reads 1/z = lambda * s, so a
// point above the camera has a positive depth exactly when s > 0.
template <typename T>
T ElevationTerm(const T& y_normalized, const T& beta_rad) {
  using std::cos;
  using std::sin;
  return sin(beta_rad) - y_normalized * cos(beta_rad);
}

// eq10 in inverse form (finite at the horizon): 1 / z_c of a point `1 / lambda` metres above the
// optical centre seen at image row offset v - cy.
template <typename T>
T InverseDepthFromHeight(const T& v_offset_px, const T& beta_rad, double fy_px,
                         double lambda_per_m) {
  return T(lambda_per_m) * ElevationTerm(v_offset_px / T(fy_px), beta_rad);
}

// eq10's lambda at tilt beta: `height` gives 1/lambda at tilt 0; a lens ahead of or above the
// tilt axis rises by LensRise_m(beta) as the head tilts, and the point is that much less above it.
template <typename T>
T LambdaAtTilt(double lambda_per_m, const MountOffsets& mount, const T& beta_rad) {
  if (mount.IsZero()) return T(lambda_per_m);
  return T(lambda_per_m) / (T(1) - T(lambda_per_m) * LensRise_m(mount, beta_rad));
}

// Everything the dynamics need besides the state: intrinsics, target half height, heights (at
// tilt 0) and the camera mount's offsets.
struct ImageErrorModel {
  PinholeCamera camera;
  double H_px = 100.0;
  HeightConstraint height;
  MountOffsets mount;

  template <typename T>
  InteractionCoefficients<T> Coefficients(const ImageErrorState<T>& s) const;

  // [de_u, de_v, de_v2] = M * [V_r, omega_alpha + omega_r, omega_beta] + Y * omega_r, where Y
  // (YawLever) is zero unless the pan axis stands off the robot origin.
  template <typename T>
  Eigen::Matrix<T, 3, 3> InteractionMatrix(const InteractionCoefficients<T>& k) const;
  template <typename T>
  Eigen::Matrix<T, 3, 1> YawLever(const InteractionCoefficients<T>& k) const;

  // eq11.
  template <typename T>
  Eigen::Matrix<T, 3, 1> ErrorRates(const ImageErrorState<T>& s, const RigVelocity<T>& u) const;

  // d/dt of [e_u, e_v, e_v2, alpha, beta]: eq11 plus the joint integrators.
  template <typename T>
  Eigen::Matrix<T, 5, 1> StateDerivative(const ImageErrorState<T>& s,
                                         const RigVelocity<T>& u) const;
};

// ---------------------------------------------------------------------------------------------

template <typename T>
InteractionCoefficients<T> ImageErrorModel::Coefficients(const ImageErrorState<T>& s) const {
  using std::cos;
  using std::sin;
  const T fx(camera.fx_px);
  const T fy(camera.fy_px);
  const T cb = cos(s.beta_rad);
  const T sb = sin(s.beta_rad);
  const T ca = cos(s.alpha_rad);
  const T sa = sin(s.alpha_rad);

  // Centre point, normalized.
  const T x1 = s.e_u_px / fx;
  const T y1 = s.e_v_px / fy;
  const T s1 = ElevationTerm(y1, s.beta_rad);
  // Head-top point: v2 = v - e_v2 - H. Both points share the horizontal offset in the pan frame,
  // so x2 = x1 * z1 / z2, with each depth from eq10.
  const T y2 = (s.e_v_px - s.e_v2_px - T(H_px)) / fy;
  const T s2 = ElevationTerm(y2, s.beta_rad);
  const T l1 = LambdaAtTilt(height.lambda1_per_m, mount, s.beta_rad);
  const T l2 = LambdaAtTilt(height.lambda2_per_m, mount, s.beta_rad);
  const T x2 = x1 * (l2 * s2) / (l1 * s1);

  // Every field is assigned below; zeroing Jets first would cost in the MPC's inner loop.
  InteractionCoefficients<T> k;  // NOLINT(cppcoreguidelines-pro-type-member-init)
  k.Omega1 = fx * s1 * (x1 * cb * ca - sa);
  k.Omega2 = -fy * ca * s1 * s1;
  k.Omega3 = -fy * ca * s2 * s2;
  k.A = fx * ((T(1) + x1 * x1) * cb + y1 * sb);
  k.B = fx * x1 * y1;
  k.C = -fy * x1 * s1;
  k.D = fy * (T(1) + y1 * y1);
  k.E = -fy * x2 * s2;
  k.F = fy * (T(1) + y2 * y2);
  k.head_x_px = fx * x2;
  k.lambda1_per_m = l1;
  k.lambda2_per_m = l2;
  if (mount.IsZero()) return k;
  // The lever arms move the optical centre: its velocity, per unit [omega_r, w, omega_beta],
  // first in the pan frame (x right, y down, z forward), then in the camera frame; each tracked
  // point's image moves by rho (x v_z - v_x), rho (y v_z - v_y) with rho = 1 / z = lambda s.
  const T pf(mount.pan_axis_forward_m);
  const T pl(mount.pan_axis_left_m);
  const T ahead = LensAhead_m(mount, s.beta_rad);  // lens ahead of the pan axis
  const T above = T(mount.optical_forward_m) * sb + T(mount.optical_up_m) * cb;  // of tilt axis
  Eigen::Matrix<T, 3, 3> pan_velocity;
  pan_velocity << -(pl * sa + pf * ca), -ahead, T(0),  //
      T(0), T(0), -ahead,                              //
      pf * sa - pl * ca, T(0), -above;
  Eigen::Matrix<T, 3, 3> camera_from_pan;
  camera_from_pan << T(1), T(0), T(0),  //
      T(0), cb, sb,                     //
      T(0), -sb, cb;
  const T rho1 = l1 * s1;
  const T rho2 = l2 * s2;
  Eigen::Matrix<T, 3, 3> image_rates;
  image_rates << -fx * rho1, T(0), fx * rho1 * x1,  //
      T(0), -fy * rho1, fy * rho1 * y1,             //
      T(0), fy * (rho2 - rho1), fy * (rho1 * y1 - rho2 * y2);
  k.lever.emplace(image_rates * (camera_from_pan * pan_velocity));
  return k;
}

template <typename T>
Eigen::Matrix<T, 3, 3> ImageErrorModel::InteractionMatrix(
    const InteractionCoefficients<T>& k) const {
  const T& l1 = k.lambda1_per_m;
  const T& l2 = k.lambda2_per_m;
  Eigen::Matrix<T, 3, 3> m;
  m << l1 * k.Omega1, k.A, k.B,                                   //
      l1 * k.Omega2, k.C, k.D,                                    //
      l1 * k.Omega2 - l2 * k.Omega3, k.C - k.E, k.D - k.F;
  if (k.lever) m.template rightCols<2>() += k.lever->template rightCols<2>();
  return m;
}

template <typename T>
Eigen::Matrix<T, 3, 1> ImageErrorModel::YawLever(const InteractionCoefficients<T>& k) const {
  if (!k.lever) return Eigen::Matrix<T, 3, 1>::Zero();
  return k.lever->col(0);
}

template <typename T>
Eigen::Matrix<T, 3, 1> ImageErrorModel::ErrorRates(const ImageErrorState<T>& s,
                                                   const RigVelocity<T>& u) const {
  const Eigen::Matrix<T, 3, 1> inputs(u.V_r_mps, u.omega_alpha_radps + u.omega_r_radps,
                                      u.omega_beta_radps);
  const InteractionCoefficients<T> k = Coefficients(s);
  if (!k.lever) return InteractionMatrix(k) * inputs;
  return InteractionMatrix(k) * inputs + YawLever(k) * u.omega_r_radps;
}

template <typename T>
Eigen::Matrix<T, 5, 1> ImageErrorModel::StateDerivative(const ImageErrorState<T>& s,
                                                        const RigVelocity<T>& u) const {
  Eigen::Matrix<T, 5, 1> d;
  d.template head<3>() = ErrorRates(s, u);
  d(3) = u.omega_alpha_radps;
  d(4) = u.omega_beta_radps;
  return d;
}

}  // namespace pantilt::models
