#include <algorithm>
#include <cmath>
#include <string>
#include <utility>

#include <Eigen/LU>
#include <gtest/gtest.h>

#include "pantilt/models/body.h"
#include "pantilt/models/camera.h"
#include "pantilt/models/frames.h"
#include "pantilt/models/person_projection.h"

namespace pantilt::models {
namespace {

constexpr double kMount_m = 0.7;

Eigen::Vector3d InCamera(double theta, double alpha, double beta, const Eigen::Vector3d& p) {
  RigPose<double> rig;
  rig.theta_rad = theta;
  rig.alpha_rad = alpha;
  rig.beta_rad = beta;
  return WorldToCamera(rig, kMount_m, p);
}

TEST(Camera, RejectsNonPositiveFocalLengthAndOutsidePrincipalPoint) {
  PinholeCamera cam;
  std::string why;
  EXPECT_TRUE(cam.IsValid(&why));
  cam.fx_px = 0.0;
  EXPECT_FALSE(cam.IsValid(&why));
  EXPECT_NE(why.find("fx_px"), std::string::npos);
  cam = PinholeCamera{};
  cam.cx_px = -1.0;
  EXPECT_FALSE(cam.IsValid(&why));
}

TEST(Camera, ProjectsNothingBehindTheCamera) {
  PinholeCamera cam;
  double u = -7.0, v = -7.0;
  EXPECT_FALSE(Project(cam, Eigen::Vector3d(0.1, 0.1, -1.0), &u, &v));
  EXPECT_EQ(u, -7.0);
  EXPECT_TRUE(Project(cam, Eigen::Vector3d(0.0, 0.0, 2.0), &u, &v));
  EXPECT_DOUBLE_EQ(u, cam.cx_px);
  EXPECT_DOUBLE_EQ(v, cam.cy_px);
}

TEST(Frames, AxesFollowTheDocumentedConventions) {
  // Straight ahead at the mount height lands on the optical axis.
  const Eigen::Vector3d ahead = InCamera(0, 0, 0, {2.0, 0.0, kMount_m});
  EXPECT_NEAR(ahead.x(), 0.0, 1e-12);
  EXPECT_NEAR(ahead.y(), 0.0, 1e-12);
  EXPECT_NEAR(ahead.z(), 2.0, 1e-12);
  // World +Y is to the robot's left: negative camera x, so u < cx.
  EXPECT_LT(InCamera(0, 0, 0, {2.0, 0.5, kMount_m}).x(), 0.0);
  // Above the camera: negative camera y, so v < cy.
  EXPECT_LT(InCamera(0, 0, 0, {2.0, 0.0, 1.5}).y(), 0.0);
  // Pan +90 deg (CCW) looks along world +Y.
  const Eigen::Vector3d left = InCamera(0, M_PI / 2, 0, {0.0, 3.0, kMount_m});
  EXPECT_NEAR(left.x(), 0.0, 1e-12);
  EXPECT_NEAR(left.z(), 3.0, 1e-12);
  // Robot heading and pan add: theta = 30 deg and alpha = 60 deg also look along +Y.
  EXPECT_NEAR(InCamera(M_PI / 6, M_PI / 3, 0, {0.0, 3.0, kMount_m}).x(), 0.0, 1e-12);
  // Tilt up by the elevation of a raised point centres it.
  const double elevation = std::atan2(1.0, 2.0);
  const Eigen::Vector3d up = InCamera(0, 0, elevation, {2.0, 0.0, kMount_m + 1.0});
  EXPECT_NEAR(up.y(), 0.0, 1e-12);
  EXPECT_NEAR(up.z(), std::sqrt(5.0), 1e-12);
}

TEST(Frames, RotationIsProperForLargeAngles) {
  for (double theta : {-3.0, 0.4, 2.9}) {
    for (double alpha : {-2.6, 0.0, 1.7}) {
      for (double beta : {-0.6, 0.3, 1.2}) {
        const Eigen::Matrix3d r = WorldFromCameraRotation(theta, alpha, beta);
        EXPECT_TRUE((r.transpose() * r).isApprox(Eigen::Matrix3d::Identity(), 1e-12));
        EXPECT_NEAR(r.determinant(), 1.0, 1e-12);
      }
    }
  }
}

// The mount's offsets by hand: the robot heads along +Y, the head pans a quarter turn left and
// looks straight up.
TEST(Frames, MountOffsetsPlaceTheOpticalCentreAsDocumented) {
  RigPose<double> rig{1.0, 2.0, M_PI / 2, M_PI / 2, M_PI / 2};
  CameraMount mount{0.7, {0.1, 0.02, 0.05, 0.03}};
  const Eigen::Vector3d c = CameraCentreInWorld(rig, mount);
  // Pan axis 0.1 m ahead (+Y) and 0.02 m left (-X) of the robot origin; the camera heads along
  // -X; looking up, the lens 0.05 m ahead of the tilt axis points up and the 0.03 m above it
  // points back (+X), so the optical centre is 0.05 - 0.03 = 0.02 m above its tilt-0 height.
  EXPECT_NEAR(c.x(), 1.0 - 0.02 + 0.03, 1e-12);
  EXPECT_NEAR(c.y(), 2.0 + 0.1, 1e-12);
  EXPECT_NEAR(c.z(), 0.7 + 0.02, 1e-12);
  // At tilt 0 the height is mount_height_m whatever the offsets.
  rig.beta_rad = 0.0;
  EXPECT_DOUBLE_EQ(CameraCentreInWorld(rig, mount).z(), 0.7);
  EXPECT_NEAR(CameraCentreInWorld(rig, mount).x(), 1.0 - 0.02 - 0.05, 1e-12);
  // No offsets: straight above the robot origin, the same bits as the height-only form.
  const Eigen::Vector3d plain = CameraCentreInWorld(rig, CameraMount{0.7, {}});
  EXPECT_EQ(plain, CameraCentreInWorld(rig, 0.7));
  EXPECT_EQ(plain, Eigen::Vector3d(1.0, 2.0, 0.7));
}

TEST(Frames, MaxLensRiseIsTheHighestOverTheTiltRange) {
  const MountOffsets mounts[] = {{0, 0, 0.05, 0.03}, {0, 0, -0.04, 0.06}, {0, 0, 0.08, -0.02},
                                 {0, 0, 0, 0.05},    {0, 0, 0.05, 0}};
  for (const MountOffsets& m : mounts) {
    for (const auto& [lo, hi] : {std::pair{-0.5, 1.0}, std::pair{-1.5, 1.5}, std::pair{0.2, 0.4}}) {
      double sampled = -1e9;
      for (int i = 0; i <= 20000; ++i) sampled = std::max(sampled, LensRise_m(m, lo + (hi - lo) * i / 20000.0));
      EXPECT_NEAR(MaxLensRise_m(m, lo, hi), sampled, 1e-8) << m.optical_forward_m << " " << lo;
    }
  }
}

TEST(Frames, MountOffsetsOutsideAMetreOrNotFiniteAreRejectedByName) {
  MountOffsets m;
  std::string why;
  EXPECT_TRUE(m.IsValid(&why));
  m.optical_up_m = 4.0;  // centimetres typed as metres
  EXPECT_FALSE(m.IsValid(&why));
  EXPECT_NE(why.find("optical_up_m"), std::string::npos) << why;
  m = MountOffsets{};
  m.pan_axis_left_m = std::nan("");
  EXPECT_FALSE(m.IsValid(&why));
  EXPECT_NE(why.find("pan_axis_left_m"), std::string::npos) << why;
}

TEST(HeightConstraint, PaperDefaultsGiveLambda5And091) {
  const HeightConstraint c = HeightConstraint::FromBody(PersonBody{1.8}, 0.7);
  EXPECT_NEAR(c.lambda1_per_m, 5.0, 1e-12);
  EXPECT_NEAR(c.lambda2_per_m, 0.909, 1e-3);
}

TEST(HeightConstraint, RejectsAPersonWhoseCentreIsBelowTheCamera) {
  EXPECT_THROW(HeightConstraint::FromBody(PersonBody{1.2}, 0.7), std::invalid_argument);
}

TEST(PersonProjection, HeadIsAboveCentreForAStandingPerson) {
  PinholeCamera cam;
  RigPose<double> rig;
  PersonImage<double> img;
  ASSERT_TRUE(ProjectPerson(cam, kMount_m, rig, 3.0, 0.0, PersonBody{1.8}, &img));
  EXPECT_LT(img.v2_px, img.v_px);
  EXPECT_NEAR(img.u_px, cam.cx_px, 1e-9);
  // Half height in pixels at 3 m, level camera: fy * (1.8 - 0.9) / 3.
  EXPECT_NEAR(img.v_px - img.v2_px, cam.fy_px * 0.9 / 3.0, 1e-9);
}

}  // namespace
}  // namespace pantilt::models
