#include <cmath>
#include <stdexcept>
#include <string>

#include <gtest/gtest.h>
#include <opencv2/core.hpp>

#include "pantilt/perception/frame_renderer.h"
#include "scene_util.h"

namespace pantilt::perception {
namespace {

using testing::BaseScene;
using testing::kMountHeightM;
using testing::Person;
using testing::TestCamera;
using testing::TestRig;

bool SamePixels(const cv::Mat& a, const cv::Mat& b) {
  return a.size() == b.size() && a.type() == b.type() && cv::norm(a, b, cv::NORM_INF) == 0.0;
}

WorldScene Busy() {
  WorldScene scene = BaseScene();
  scene.people.push_back(Person(1, 0, 6.0, 0.3));
  scene.people.push_back(Person(2, 1, 9.0, -1.0, 1.8));
  scene.occluders.push_back({4.0, 2.0, 0.5, 0.8, 1.2});
  return scene;
}

TEST(FrameRendererTest, DeterministicForASeed) {
  FrameRendererOptions options;
  options.seed = 7;
  options.noise_sigma = 3.0;
  const FrameRenderer a(options), b(options);
  const RenderedFrame fa = a.Render(Busy(), TestCamera(), TestRig(), kMountHeightM, 3);
  const RenderedFrame fb = b.Render(Busy(), TestCamera(), TestRig(), kMountHeightM, 3);
  EXPECT_TRUE(SamePixels(fa.bgr, fb.bgr));
  const RenderedFrame other_frame = a.Render(Busy(), TestCamera(), TestRig(), kMountHeightM, 4);
  EXPECT_FALSE(SamePixels(fa.bgr, other_frame.bgr)) << "noise must depend on the frame index";
  options.seed = 8;
  const FrameRenderer c(options);
  EXPECT_FALSE(SamePixels(fa.bgr, c.Render(Busy(), TestCamera(), TestRig(), kMountHeightM, 3).bgr));
}

// Feet and head of the billboard project where the pinhole model puts them.
void ExpectBoxMatchesProjection(const models::RigPose<double>& rig) {
  const FrameRenderer renderer(FrameRendererOptions{});
  WorldScene scene = BaseScene();
  scene.people.push_back(Person(1, 2, 6.0, -0.5, 1.8));
  const RenderedFrame frame = renderer.Render(scene, TestCamera(), rig, kMountHeightM);
  ASSERT_EQ(frame.people.size(), 1u);
  const PersonTruth& truth = frame.people[0];
  ASSERT_TRUE(truth.in_front);
  double u_foot, v_foot, u_head, v_head;
  ASSERT_TRUE(models::Project(
      TestCamera(), models::WorldToCamera(rig, kMountHeightM, Eigen::Vector3d(6.0, -0.5, 0.0)),
      &u_foot, &v_foot));
  ASSERT_TRUE(models::Project(
      TestCamera(), models::WorldToCamera(rig, kMountHeightM, Eigen::Vector3d(6.0, -0.5, 1.8)),
      &u_head, &v_head));
  EXPECT_NEAR(truth.box_px.y + truth.box_px.height, v_foot, 1.5);
  EXPECT_NEAR(truth.box_px.y, v_head, 1.5);
  EXPECT_NEAR(truth.box_px.x + 0.5 * truth.box_px.width, 0.5 * (u_foot + u_head), 1.5);
  EXPECT_GT(truth.visible_fraction, 0.9);
  // The pixel at the box centre is the sprite, not the ground behind it.
  const cv::Mat empty = renderer.Render(BaseScene(), TestCamera(), rig, kMountHeightM).bgr;
  const cv::Point c(static_cast<int>(truth.box_px.x + 0.5 * truth.box_px.width),
                    static_cast<int>(truth.box_px.y + 0.4 * truth.box_px.height));
  EXPECT_GT(cv::norm(cv::Vec3d(frame.bgr.at<cv::Vec3b>(c)) - cv::Vec3d(empty.at<cv::Vec3b>(c))),
            20.0);
}

TEST(FrameRendererTest, TruthBoxMatchesPinholeProjection) { ExpectBoxMatchesProjection(TestRig()); }

TEST(FrameRendererTest, TruthBoxMatchesProjectionWithPanAndTilt) {
  models::RigPose<double> rig;
  rig.x_m = 0.5;
  rig.y_m = -0.2;
  rig.theta_rad = 0.1;
  rig.alpha_rad = -0.15;
  rig.beta_rad = 0.12;
  ExpectBoxMatchesProjection(rig);
}

TEST(FrameRendererTest, VisibleFractionReportsOcclusionAndOutOfView) {
  const FrameRenderer renderer(FrameRendererOptions{});
  WorldScene scene = BaseScene();
  scene.people.push_back(Person(1, 0, 8.0, 0.0));   // behind the box
  scene.people.push_back(Person(2, 1, 8.0, 1.2));   // half behind it
  scene.people.push_back(Person(3, 3, 5.0, 6.0));   // outside the field of view
  scene.people.push_back(Person(4, 4, -3.0, 0.0));  // behind the camera
  BoxOccluder box;
  box.x_m = 4.0;
  box.y_m = 0.0;
  box.size_x_m = 0.2;
  box.size_y_m = 1.2;
  box.height_m = 2.5;
  scene.occluders.push_back(box);
  const RenderedFrame frame = renderer.Render(scene, TestCamera(), TestRig(), kMountHeightM);
  EXPECT_LT(frame.people[0].visible_fraction, 0.02);
  EXPECT_GT(frame.people[1].visible_fraction, 0.2);
  EXPECT_LT(frame.people[1].visible_fraction, 0.9);
  EXPECT_EQ(frame.people[2].visible_fraction, 0.0);
  EXPECT_FALSE(frame.people[3].in_front);
  EXPECT_EQ(frame.people[3].visible_fraction, 0.0);
}

// A long panel whose centre lies farther from the camera than the person: drawing far to near by
// centre would paint the person over it; the depth test hides them.
TEST(FrameRendererTest, DepthTestHidesAPersonBehindAWidePanelWhateverItsCentre) {
  const FrameRenderer renderer(FrameRendererOptions{});
  BoxOccluder panel;
  panel.x_m = 4.0;
  panel.y_m = 3.5;  // spans y from -0.5 to 7.5: centre 5.3 m away
  panel.size_x_m = 0.1;
  panel.size_y_m = 8.0;
  panel.height_m = 2.5;
  WorldScene scene = BaseScene();
  scene.occluders.push_back(panel);
  scene.people.push_back(Person(1, 0, 4.6, 0.0));  // 4.6 m away, behind the panel
  scene.people.push_back(Person(2, 1, 3.5, 0.0));  // in front of it
  const RenderedFrame frame = renderer.Render(scene, TestCamera(), TestRig(), kMountHeightM);
  EXPECT_LT(frame.people[0].visible_fraction, 0.02);
  EXPECT_GT(frame.people[1].visible_fraction, 0.9);
  // The person in front is drawn over the panel: the pixel at their chest is not the panel's.
  WorldScene alone = scene;
  alone.people.clear();
  const cv::Mat empty = renderer.Render(alone, TestCamera(), TestRig(), kMountHeightM).bgr;
  const cv::Rect2d b = frame.people[1].box_px;
  const cv::Point chest(static_cast<int>(b.x + 0.5 * b.width),
                        static_cast<int>(b.y + 0.35 * b.height));
  const cv::Vec3d drawn = frame.bgr.at<cv::Vec3b>(chest), behind = empty.at<cv::Vec3b>(chest);
  EXPECT_GT(cv::norm(drawn - behind), 20.0);

  // The same panel as a box turned by 90 degrees hides exactly the same pixels.
  WorldScene turned = scene;
  turned.occluders.back().size_x_m = 8.0;
  turned.occluders.back().size_y_m = 0.1;
  turned.occluders.back().yaw_rad = M_PI / 2;
  const RenderedFrame t = renderer.Render(turned, TestCamera(), TestRig(), kMountHeightM);
  EXPECT_DOUBLE_EQ(t.people[0].visible_fraction, frame.people[0].visible_fraction);
  EXPECT_DOUBLE_EQ(t.people[1].visible_fraction, frame.people[1].visible_fraction);
}

TEST(FrameRendererTest, SkyAboveHorizonGroundBelow) {
  const FrameRenderer renderer(FrameRendererOptions{});
  const cv::Mat image = renderer.Render(WorldScene{}, TestCamera(), TestRig(), kMountHeightM).bgr;
  // With no tilt the horizon is the principal row: rows above are one flat colour per row.
  cv::Scalar mean, stddev;
  cv::meanStdDev(image.row(100), mean, stddev);
  EXPECT_LT(stddev[0], 1e-9);
  cv::meanStdDev(image.row(400), mean, stddev);
  EXPECT_GT(stddev[0], 2.0) << "the ground must be textured";
}

TEST(FrameRendererTest, RejectsBadInputs) {
  FrameRendererOptions options;
  options.ground_m_per_px = 0.0;
  EXPECT_THROW(FrameRenderer{options}, std::invalid_argument);
  options = FrameRendererOptions{};
  options.sprite_files = {"/nonexistent/sprite.png"};
  try {
    FrameRenderer renderer(options);
    FAIL() << "a missing sprite must throw";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent/sprite.png"), std::string::npos);
  }
  const FrameRenderer renderer(FrameRendererOptions{});
  EXPECT_EQ(renderer.sprite_count(), 6);
  WorldScene scene;
  scene.people.push_back(Person(1, 6, 5.0, 0.0));
  EXPECT_THROW(renderer.Render(scene, TestCamera(), TestRig(), kMountHeightM),
               std::invalid_argument);
  models::PinholeCamera bad = TestCamera();
  bad.fx_px = -1.0;
  EXPECT_THROW(renderer.Render(WorldScene{}, bad, TestRig(), kMountHeightM), std::invalid_argument);
}

}  // namespace
}  // namespace pantilt::perception
