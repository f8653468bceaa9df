// The analytic image-error dynamics (eq10, eq11, eq1000) against finite differences of the
// forward model: projection of the person's two points composed with the rig kinematics.
#include <cmath>
#include <random>

#include <ceres/jet.h>
#include <gtest/gtest.h>

#include "pantilt/models/image_dynamics.h"
#include "pantilt/models/person_projection.h"

namespace pantilt::models {
namespace {

struct Scene {
  ImageErrorModel model;
  PersonBody body;
  double mount_height_m = 0.7;
  RigPose<double> rig;
  double person_x_m = 0.0;
  double person_y_m = 0.0;
};

bool ErrorsOf(const Scene& s, const RigPose<double>& rig, ImageErrorState<double>* e,
              PersonImage<double>* image = nullptr) {
  PersonImage<double> img;
  if (!ProjectPerson(s.model.camera, CameraMount{s.mount_height_m, s.model.mount}, rig,
                     s.person_x_m, s.person_y_m, s.body, &img)) {
    return false;
  }
  e->e_u_px = img.u_px - s.model.camera.cx_px;
  e->e_v_px = img.v_px - s.model.camera.cy_px;
  e->e_v2_px = img.v_px - img.v2_px - s.model.H_px;
  e->alpha_rad = rig.alpha_rad;
  e->beta_rad = rig.beta_rad;
  if (image != nullptr) *image = img;
  return true;
}

// The rig moved by `h` along its kinematics (unicycle base, pan and tilt integrators).
RigPose<double> Moved(const RigPose<double>& rig, const RigVelocity<double>& u, double h) {
  RigPose<double> out = rig;
  out.x_m += h * u.V_r_mps * std::cos(rig.theta_rad);
  out.y_m += h * u.V_r_mps * std::sin(rig.theta_rad);
  out.theta_rad += h * u.omega_r_radps;
  out.alpha_rad += h * u.omega_alpha_radps;
  out.beta_rad += h * u.omega_beta_radps;
  return out;
}

Eigen::Vector3d FiniteDifferenceRates(const Scene& s, const RigVelocity<double>& u) {
  constexpr double h = 1e-6;
  ImageErrorState<double> plus, minus;
  EXPECT_TRUE(ErrorsOf(s, Moved(s.rig, u, h), &plus));
  EXPECT_TRUE(ErrorsOf(s, Moved(s.rig, u, -h), &minus));
  return Eigen::Vector3d(plus.e_u_px - minus.e_u_px, plus.e_v_px - minus.e_v_px,
                         plus.e_v2_px - minus.e_v2_px) /
         (2.0 * h);
}

class RandomScenes {
 public:
  // `mount_offsets`: every scene's camera mount has random offsets (the pan axis up to 0.2 m off
  // the robot origin, the optical centre up to 0.1 m off the tilt axis).
  explicit RandomScenes(unsigned seed, bool mount_offsets = false)
      : rng_(seed), mount_offsets_(mount_offsets) {}

  Scene Next() {
    for (;;) {
      Scene s;
      s.model.camera.fx_px = U(150, 1500);
      s.model.camera.fy_px = s.model.camera.fx_px * U(0.9, 1.1);
      s.model.camera.width_px = 1920;
      s.model.camera.height_px = 1080;
      s.model.camera.cx_px = U(600, 1300);
      s.model.camera.cy_px = U(300, 800);
      s.model.H_px = U(50, 500);
      s.body.height_m = U(1.5, 2.0);
      s.mount_height_m = U(0.3, 0.7);
      s.model.height = HeightConstraint::FromBody(s.body, s.mount_height_m);
      if (mount_offsets_) {
        s.model.mount.pan_axis_forward_m = U(-0.2, 0.2);
        s.model.mount.pan_axis_left_m = U(-0.2, 0.2);
        s.model.mount.optical_forward_m = U(-0.1, 0.1);
        s.model.mount.optical_up_m = U(-0.1, 0.1);
      }
      s.rig.x_m = U(-5, 5);
      s.rig.y_m = U(-5, 5);
      s.rig.theta_rad = U(-M_PI, M_PI);
      s.rig.alpha_rad = U(-2.6, 2.6);  // large pan angles included
      s.rig.beta_rad = U(-0.5, 1.2);   // and steep tilt
      const double bearing = s.rig.theta_rad + s.rig.alpha_rad + U(-0.8, 0.8);
      const double distance = U(0.8, 8.0);
      s.person_x_m = s.rig.x_m + distance * std::cos(bearing);
      s.person_y_m = s.rig.y_m + distance * std::sin(bearing);
      ImageErrorState<double> e;
      if (ErrorsOf(s, s.rig, &e)) return s;
    }
  }

  RigVelocity<double> Inputs() {
    RigVelocity<double> u;
    u.V_r_mps = U(-1, 1);
    u.omega_r_radps = U(-2, 2);
    u.omega_alpha_radps = U(-2, 2);
    u.omega_beta_radps = U(-2, 2);
    return u;
  }

 private:
  double U(double lo, double hi) { return std::uniform_real_distribution<double>(lo, hi)(rng_); }
  std::mt19937_64 rng_;
  bool mount_offsets_;
};

double Tolerance(double value) { return 1e-6 * (1.0 + std::abs(value)); }

void ExpectErrorRatesMatchFiniteDifferences(RandomScenes scenes) {
  for (int trial = 0; trial < 2000; ++trial) {
    const Scene s = scenes.Next();
    const RigVelocity<double> u = scenes.Inputs();
    ImageErrorState<double> e;
    ASSERT_TRUE(ErrorsOf(s, s.rig, &e));
    const Eigen::Vector3d analytic = s.model.ErrorRates(e, u);
    const Eigen::Vector3d numeric = FiniteDifferenceRates(s, u);
    for (int i = 0; i < 3; ++i) {
      ASSERT_NEAR(analytic(i), numeric(i), Tolerance(numeric(i)))
          << "trial " << trial << " row " << i << " alpha " << e.alpha_rad << " beta "
          << e.beta_rad;
    }
  }
}

TEST(ImageDynamics, ErrorRatesMatchFiniteDifferencesOfTheForwardModel) {
  ExpectErrorRatesMatchFiniteDifferences(RandomScenes(7));
}

// The mount's lever arms: the pan axis off the robot origin, the optical centre off the tilt
// axis (rising with the tilt, which changes eq10's lambdas).
TEST(ImageDynamics, WithMountOffsetsErrorRatesMatchFiniteDifferencesOfTheForwardModel) {
  ExpectErrorRatesMatchFiniteDifferences(RandomScenes(17, true));
}

TEST(ImageDynamics, WithMountOffsetsEachInputMatchesItsOwnFiniteDifference) {
  RandomScenes scenes(19, true);
  int yaw_differs = 0;
  for (int trial = 0; trial < 300; ++trial) {
    const Scene s = scenes.Next();
    ImageErrorState<double> e;
    ASSERT_TRUE(ErrorsOf(s, s.rig, &e));
    const InteractionCoefficients<double> k = s.model.Coefficients(e);
    const Eigen::Matrix3d m = s.model.InteractionMatrix(k);
    // V_r, omega_r, omega_alpha, omega_beta.
    const Eigen::Vector3d columns[4] = {m.col(0), m.col(1) + s.model.YawLever(k), m.col(1),
                                        m.col(2)};
    const RigVelocity<double> unit[4] = {{1, 0, 0, 0}, {0, 1, 0, 0}, {0, 0, 1, 0}, {0, 0, 0, 1}};
    for (int col = 0; col < 4; ++col) {
      const Eigen::Vector3d numeric = FiniteDifferenceRates(s, unit[col]);
      for (int row = 0; row < 3; ++row) {
        ASSERT_NEAR(columns[col](row), numeric(row), Tolerance(numeric(row)))
            << "trial " << trial << " input " << col << " row " << row;
      }
    }
    // A pan axis off the robot origin: the base's yaw no longer moves the image as the pan does.
    if ((columns[1] - columns[2]).norm() > 1e-3 * columns[2].norm()) ++yaw_differs;
  }
  EXPECT_GT(yaw_differs, 250);
}

// Without offsets the lever terms vanish and the model is the paper's rig, bit for bit.
TEST(ImageDynamics, ZeroMountOffsetsLeaveNoLeverAndTheTiltZeroLambdas) {
  RandomScenes scenes(23);
  for (int trial = 0; trial < 100; ++trial) {
    const Scene s = scenes.Next();
    ImageErrorState<double> e;
    ASSERT_TRUE(ErrorsOf(s, s.rig, &e));
    const InteractionCoefficients<double> k = s.model.Coefficients(e);
    EXPECT_FALSE(k.lever.has_value());
    EXPECT_TRUE(s.model.YawLever(k).isZero(0.0));
    EXPECT_EQ(k.lambda1_per_m, s.model.height.lambda1_per_m);
    EXPECT_EQ(k.lambda2_per_m, s.model.height.lambda2_per_m);
  }
}

TEST(ImageDynamics, EachInteractionColumnMatchesItsOwnFiniteDifference) {
  RandomScenes scenes(11);
  for (int trial = 0; trial < 300; ++trial) {
    const Scene s = scenes.Next();
    ImageErrorState<double> e;
    ASSERT_TRUE(ErrorsOf(s, s.rig, &e));
    const Eigen::Matrix3d m = s.model.InteractionMatrix(s.model.Coefficients(e));
    const RigVelocity<double> unit[3] = {{1, 0, 0, 0}, {0, 0, 1, 0}, {0, 0, 0, 1}};
    for (int col = 0; col < 3; ++col) {
      const Eigen::Vector3d numeric = FiniteDifferenceRates(s, unit[col]);
      for (int row = 0; row < 3; ++row) {
        ASSERT_NEAR(m(row, col), numeric(row), Tolerance(numeric(row)))
            << "trial " << trial << " entry (" << row << "," << col << ")";
      }
    }
    // Base yaw and pan move the image identically: only their sum appears in eq11.
    const Eigen::Vector3d yaw = FiniteDifferenceRates(s, {0, 1, 0, 0});
    EXPECT_TRUE(yaw.isApprox(m.col(1), 1e-6));
  }
}

void ExpectInverseDepthIsEq10(RandomScenes scenes) {
  for (int trial = 0; trial < 300; ++trial) {
    const Scene s = scenes.Next();
    PersonImage<double> img;
    ImageErrorState<double> e;
    ASSERT_TRUE(ErrorsOf(s, s.rig, &e, &img));
    const CameraMount mount{s.mount_height_m, s.model.mount};
    const Eigen::Vector3d centre(s.person_x_m, s.person_y_m, s.body.centre_height_m());
    const Eigen::Vector3d head(s.person_x_m, s.person_y_m, s.body.head_height_m());
    const double z1 = WorldToCamera(s.rig, mount, centre).z();
    const double z2 = WorldToCamera(s.rig, mount, head).z();
    const double fy = s.model.camera.fy_px;
    const double cy = s.model.camera.cy_px;
    const double l1 = LambdaAtTilt(s.model.height.lambda1_per_m, s.model.mount, e.beta_rad);
    const double l2 = LambdaAtTilt(s.model.height.lambda2_per_m, s.model.mount, e.beta_rad);
    EXPECT_NEAR(InverseDepthFromHeight(img.v_px - cy, e.beta_rad, fy, l1), 1.0 / z1, 1e-9);
    EXPECT_NEAR(InverseDepthFromHeight(img.v2_px - cy, e.beta_rad, fy, l2), 1.0 / z2, 1e-9);
    // The head's column, which the box does not measure, follows from the height model.
    EXPECT_NEAR(s.model.Coefficients(e).head_x_px, img.head_u_px - s.model.camera.cx_px, 1e-6);
  }
}

TEST(ImageDynamics, InverseDepthFromHeightIsEq10) { ExpectInverseDepthIsEq10(RandomScenes(3)); }

// The optical centre rises with the tilt: lambda at tilt beta, not the tilt-0 value.
TEST(ImageDynamics, WithMountOffsetsInverseDepthIsEq10AtTheTiltsOwnHeight) {
  ExpectInverseDepthIsEq10(RandomScenes(29, true));
}

void ExpectJetDerivativesMatchFiniteDifferences(RandomScenes scenes) {
  using Jet = ceres::Jet<double, 5>;
  for (int trial = 0; trial < 200; ++trial) {
    const Scene s = scenes.Next();
    const RigVelocity<double> u = scenes.Inputs();
    ImageErrorState<double> e;
    ASSERT_TRUE(ErrorsOf(s, s.rig, &e));
    const double x[5] = {e.e_u_px, e.e_v_px, e.e_v2_px, e.alpha_rad, e.beta_rad};

    ImageErrorState<Jet> ej{Jet(x[0], 0), Jet(x[1], 1), Jet(x[2], 2), Jet(x[3], 3), Jet(x[4], 4)};
    const RigVelocity<Jet> uj{Jet(u.V_r_mps), Jet(u.omega_r_radps), Jet(u.omega_alpha_radps),
                              Jet(u.omega_beta_radps)};
    const Eigen::Matrix<Jet, 3, 1> rates = s.model.ErrorRates(ej, uj);
    const Eigen::Vector3d plain = s.model.ErrorRates(e, u);

    for (int j = 0; j < 5; ++j) {
      const double h = j < 3 ? 1e-4 : 1e-7;
      double xp[5], xm[5];
      std::copy(x, x + 5, xp);
      std::copy(x, x + 5, xm);
      xp[j] += h;
      xm[j] -= h;
      const ImageErrorState<double> sp{xp[0], xp[1], xp[2], xp[3], xp[4]};
      const ImageErrorState<double> sm{xm[0], xm[1], xm[2], xm[3], xm[4]};
      const Eigen::Vector3d fd = (s.model.ErrorRates(sp, u) - s.model.ErrorRates(sm, u)) / (2 * h);
      for (int i = 0; i < 3; ++i) {
        ASSERT_NEAR(rates(i).a, plain(i), 1e-12 * (1.0 + std::abs(plain(i))));
        ASSERT_NEAR(rates(i).v[j], fd(i), 1e-5 * (1.0 + std::abs(fd(i))))
            << "trial " << trial << " d rate " << i << " / d x" << j;
      }
    }
  }
}

TEST(ImageDynamics, RunsOnCeresJetWithDerivativesMatchingFiniteDifferences) {
  ExpectJetDerivativesMatchFiniteDifferences(RandomScenes(5));
}

TEST(ImageDynamics, WithMountOffsetsJetDerivativesMatchFiniteDifferences) {
  ExpectJetDerivativesMatchFiniteDifferences(RandomScenes(31, true));
}

// The paper prints Omega1 with e_v in its first factor. This test keeps the reason for the
// correction visible: with e_v the e_u rate is wrong whenever e_u != e_v and the robot moves.
TEST(ImageDynamics, PaperPrintedOmega1WithEvDisagreesWithTheForwardModel) {
  RandomScenes scenes(13);
  int disagreements = 0;
  for (int trial = 0; trial < 100; ++trial) {
    const Scene s = scenes.Next();
    ImageErrorState<double> e;
    ASSERT_TRUE(ErrorsOf(s, s.rig, &e));
    const double fx = s.model.camera.fx_px, fy = s.model.camera.fy_px;
    const double cb = std::cos(e.beta_rad), sb = std::sin(e.beta_rad);
    const double s1 = sb - e.e_v_px / fy * cb;
    const double printed = s1 * (e.e_v_px * cb * std::cos(e.alpha_rad) - fx * std::sin(e.alpha_rad));
    const double numeric = FiniteDifferenceRates(s, {1, 0, 0, 0})(0) / s.model.height.lambda1_per_m;
    if (std::abs(printed - numeric) > 1e-3 * (1 + std::abs(numeric))) ++disagreements;
  }
  EXPECT_GT(disagreements, 90);
}

}  // namespace
}  // namespace pantilt::models
