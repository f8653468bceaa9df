// Robot, pan, tilt and camera frames (definitions and figure in models/README.md).
//
// World: X, Y on the ground, Z up. Robot: origin between the wheels, heading theta CCW from
// world X. Pan frame "b": heading psi = theta + alpha (alpha CCW-positive relative to the robot),
// axes x_b right, y_b down, z_b forward and horizontal. Camera frame "c": the pan frame tilted by
// beta about x_b, beta > 0 looking up. The camera mount (CameraMount) places the optical centre:
// the pan axis may stand off the robot origin and the optical centre off the tilt axis; with
// every offset 0 the optical centre sits on both joint axes straight above the robot origin.
#pragma once

#include <cmath>
#include <string>

#include <Eigen/Core>

namespace pantilt::models {

// Everything that places the camera in the world.
template <typename T>
struct RigPose {
  T x_m{0};
  T y_m{0};
  T theta_rad{0};  // robot heading, CCW from world X
  T alpha_rad{0};  // pan, CCW-positive relative to the robot heading
  T beta_rad{0};   // tilt, positive looking up
};

// The camera mount's offsets (models/README.md, "Frames"), in metres. The pan axis is vertical;
// the tilt axis is horizontal, crosses the pan axis and turns with it.
struct MountOffsets {
  double pan_axis_forward_m = 0.0;  // pan axis ahead of the robot origin (along X_r)
  double pan_axis_left_m = 0.0;     // pan axis left of the robot origin (along Y_r)
  double optical_forward_m = 0.0;   // optical centre ahead of the tilt axis at tilt 0
  double optical_up_m = 0.0;        // optical centre above the tilt axis at tilt 0

  bool IsZero() const {
    return pan_axis_forward_m == 0.0 && pan_axis_left_m == 0.0 && optical_forward_m == 0.0 &&
           optical_up_m == 0.0;
  }
  // False (with a reason) for an offset that is not finite or longer than a mount can be
  // (kMaxOffset_m): a typo in centimetres for metres must not pass.
  bool IsValid(std::string* error) const;
  static constexpr double kMaxOffset_m = 1.0;
};

struct CameraMount {
  double height_m = 0.7;  // optical centre above the ground at tilt 0
  MountOffsets offsets;
};

// The optical centre relative to the point where the tilt axis crosses the pan axis, at tilt
// beta: how far ahead of the pan axis (horizontal, along the camera heading) ...
template <typename T>
T LensAhead_m(const MountOffsets& o, const T& beta_rad) {
  using std::cos;
  using std::sin;
  return T(o.optical_forward_m) * cos(beta_rad) - T(o.optical_up_m) * sin(beta_rad);
}

// ... and how much higher than at tilt 0 (tilting up lifts a lens that sits ahead of the axis).
template <typename T>
T LensRise_m(const MountOffsets& o, const T& beta_rad) {
  using std::cos;
  using std::sin;
  return T(o.optical_forward_m) * sin(beta_rad) + T(o.optical_up_m) * (cos(beta_rad) - T(1));
}

// The most LensRise_m reaches for a tilt in [min_beta_rad, max_beta_rad].
double MaxLensRise_m(const MountOffsets& offsets, double min_beta_rad, double max_beta_rad);

// Columns are the camera axes x_c, y_c, z_c expressed in the world frame.
template <typename T>
Eigen::Matrix<T, 3, 3> WorldFromCameraRotation(const T& theta_rad, const T& alpha_rad,
                                               const T& beta_rad) {
  using std::cos;
  using std::sin;
  const T psi = theta_rad + alpha_rad;
  const Eigen::Matrix<T, 3, 1> x_b(sin(psi), -cos(psi), T(0));
  const Eigen::Matrix<T, 3, 1> y_b(T(0), T(0), T(-1));
  const Eigen::Matrix<T, 3, 1> z_b(cos(psi), sin(psi), T(0));
  Eigen::Matrix<T, 3, 3> r;
  r.col(0) = x_b;
  r.col(1) = cos(beta_rad) * y_b + sin(beta_rad) * z_b;
  r.col(2) = -sin(beta_rad) * y_b + cos(beta_rad) * z_b;
  return r;
}

template <typename T>
Eigen::Matrix<T, 3, 1> CameraCentreInWorld(const RigPose<T>& rig, const CameraMount& mount) {
  // Without offsets, exactly the paper's rig (no arithmetic on zeros: same bits as before).
  if (mount.offsets.IsZero()) return Eigen::Matrix<T, 3, 1>(rig.x_m, rig.y_m, T(mount.height_m));
  using std::cos;
  using std::sin;
  const MountOffsets& o = mount.offsets;
  const T c = cos(rig.theta_rad);
  const T s = sin(rig.theta_rad);
  const T psi = rig.theta_rad + rig.alpha_rad;
  const T ahead = LensAhead_m(o, rig.beta_rad);
  return Eigen::Matrix<T, 3, 1>(
      rig.x_m + T(o.pan_axis_forward_m) * c - T(o.pan_axis_left_m) * s + ahead * cos(psi),
      rig.y_m + T(o.pan_axis_forward_m) * s + T(o.pan_axis_left_m) * c + ahead * sin(psi),
      T(mount.height_m) + LensRise_m(o, rig.beta_rad));
}

// A mount without offsets: the optical centre straight above the robot origin.
template <typename T>
Eigen::Matrix<T, 3, 1> CameraCentreInWorld(const RigPose<T>& rig, double mount_height_m) {
  return CameraCentreInWorld(rig, CameraMount{mount_height_m, {}});
}

// A world point expressed in the camera frame.
template <typename T>
Eigen::Matrix<T, 3, 1> WorldToCamera(const RigPose<T>& rig, const CameraMount& mount,
                                     const Eigen::Matrix<T, 3, 1>& p_world) {
  const Eigen::Matrix<T, 3, 3> world_r_camera =
      WorldFromCameraRotation(rig.theta_rad, rig.alpha_rad, rig.beta_rad);
  return world_r_camera.transpose() * (p_world - CameraCentreInWorld(rig, mount));
}

template <typename T>
Eigen::Matrix<T, 3, 1> WorldToCamera(const RigPose<T>& rig, double mount_height_m,
                                     const Eigen::Matrix<T, 3, 1>& p_world) {
  return WorldToCamera(rig, CameraMount{mount_height_m, {}}, p_world);
}

}  // namespace pantilt::models
