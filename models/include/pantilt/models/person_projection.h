// Ground truth: where a person standing at a world position appears in the image.
#pragma once

#include <Eigen/Core>

#include "pantilt/models/body.h"
#include "pantilt/models/camera.h"
#include "pantilt/models/frames.h"

namespace pantilt::models {

// Projections of the centre point (u, v) and the head-top point (head_u, v2).
template <typename T>
struct PersonImage {
  T u_px{0};
  T v_px{0};
  T head_u_px{0};
  T v2_px{0};
};

// False when either point is behind the camera (no image exists).
template <typename T>
bool ProjectPerson(const PinholeCamera& camera, const CameraMount& mount, const RigPose<T>& rig,
                   const T& person_x_m, const T& person_y_m, const PersonBody& body,
                   PersonImage<T>* image) {
  const Eigen::Matrix<T, 3, 1> centre(person_x_m, person_y_m, T(body.centre_height_m()));
  const Eigen::Matrix<T, 3, 1> head(person_x_m, person_y_m, T(body.head_height_m()));
  PersonImage<T> out;
  if (!Project(camera, WorldToCamera(rig, mount, centre), &out.u_px, &out.v_px)) {
    return false;
  }
  if (!Project(camera, WorldToCamera(rig, mount, head), &out.head_u_px, &out.v2_px)) {
    return false;
  }
  *image = out;
  return true;
}

// A mount without offsets.
template <typename T>
bool ProjectPerson(const PinholeCamera& camera, double mount_height_m, const RigPose<T>& rig,
                   const T& person_x_m, const T& person_y_m, const PersonBody& body,
                   PersonImage<T>* image) {
  return ProjectPerson(camera, CameraMount{mount_height_m, {}}, rig, person_x_m, person_y_m, body,
                       image);
}

}  // namespace pantilt::models
