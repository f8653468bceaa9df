#include <cstdlib>
#include <stdexcept>
#include <string>

#include <gtest/gtest.h>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "pantilt/perception/assets.h"
#include "pantilt/perception/detector.h"
#include "pantilt/perception/frame_renderer.h"
#include "scene_util.h"

namespace pantilt::perception {
namespace {

using testing::BaseScene;
using testing::kMountHeightM;
using testing::Person;
using testing::TestCamera;
using testing::TestRig;

class DetectorTest : public ::testing::TestWithParam<DetectorModel> {
 protected:
  static void SetUpTestSuite() { cv::setNumThreads(1); }
};

// Three people at different depths and sides, one of them partly off-centre.
RenderedFrame ThreePeople() {
  WorldScene scene = BaseScene();
  scene.people.push_back(Person(1, 0, 6.0, 0.0));
  scene.people.push_back(Person(2, 3, 8.0, 2.0));
  scene.people.push_back(Person(3, 5, 5.0, -1.8, 1.7));
  const FrameRenderer renderer(FrameRendererOptions{});
  return renderer.Render(scene, TestCamera(), TestRig(), kMountHeightM);
}

TEST_P(DetectorTest, FindsEveryRenderedPerson) {
  DetectorOptions options;
  options.model = GetParam();
  const auto detector = MakePersonDetector(options);
  const RenderedFrame frame = ThreePeople();
  const std::vector<Detection> detections = detector->Detect(frame.bgr);
  for (const PersonTruth& truth : frame.people) {
    double best = 0.0;
    for (const Detection& d : detections) best = std::max(best, IoU(d.box_px, truth.box_px));
    EXPECT_GT(best, 0.6) << detector->Name() << " missed person " << truth.id;
  }
  EXPECT_LE(detections.size(), 4u) << "spurious detections";
  for (std::size_t i = 1; i < detections.size(); ++i) {
    EXPECT_GE(detections[i - 1].score, detections[i].score) << "not sorted best first";
  }
}

// A real photograph, where Debian's python-matplotlib-data package is installed: Grace Hopper's
// portrait, the person filling the frame.
TEST_P(DetectorTest, FindsThePersonInARealPhoto) {
  const std::string photo = "/usr/share/matplotlib/mpl-data/sample_data/grace_hopper.jpg";
  const cv::Mat image = cv::imread(photo, cv::IMREAD_COLOR);
  if (image.empty()) GTEST_SKIP() << photo << " is not installed (python-matplotlib-data)";
  DetectorOptions options;
  options.model = GetParam();
  const std::vector<Detection> detections = MakePersonDetector(options)->Detect(image);
  ASSERT_FALSE(detections.empty());
  EXPECT_GT(detections[0].score, 0.6);
  EXPECT_GT(IoU(detections[0].box_px, cv::Rect2d(0, 0, image.cols, image.rows)), 0.7);
}

TEST_P(DetectorTest, EmptySceneGivesNoConfidentPerson) {
  DetectorOptions options;
  options.model = GetParam();
  options.confidence_threshold = 0.5;
  const auto detector = MakePersonDetector(options);
  const FrameRenderer renderer(FrameRendererOptions{});
  const RenderedFrame frame = renderer.Render(BaseScene(), TestCamera(), TestRig(), kMountHeightM);
  EXPECT_TRUE(detector->Detect(frame.bgr).empty());
}

TEST_P(DetectorTest, RejectsBadFrames) {
  DetectorOptions options;
  options.model = GetParam();
  const auto detector = MakePersonDetector(options);
  EXPECT_THROW(detector->Detect(cv::Mat()), std::invalid_argument);
  EXPECT_THROW(detector->Detect(cv::Mat(100, 100, CV_8UC1, cv::Scalar(0))), std::invalid_argument);
}

INSTANTIATE_TEST_SUITE_P(BothModels, DetectorTest,
                         ::testing::Values(DetectorModel::kYoloFastestBody,
                                           DetectorModel::kFastestDet),
                         [](const ::testing::TestParamInfo<DetectorModel>& info) {
                           return info.param == DetectorModel::kYoloFastestBody
                                      ? std::string("YoloFastest")
                                      : std::string("FastestDet");
                         });

TEST(DetectorOptionsTest, RejectsInvalidOptions) {
  DetectorOptions options;
  std::string error;
  EXPECT_TRUE(options.IsValid(&error));
  options.confidence_threshold = 1.5;
  EXPECT_FALSE(options.IsValid(&error));
  EXPECT_NE(error.find("confidence_threshold"), std::string::npos);
  EXPECT_THROW(MakePersonDetector(options), std::invalid_argument);
}

TEST(DetectorOptionsTest, MissingModelFolderNamesTheFile) {
  DetectorOptions options;
  options.model_dir = "/nonexistent/yolo";
  try {
    MakePersonDetector(options);
    FAIL() << "a missing model must throw";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent/yolo/yolo-fastest-1.1_body.cfg"),
              std::string::npos)
        << e.what();
  }
}

TEST(AssetsTest, EnvironmentOverridesTheRoot) {
  // NOLINTNEXTLINE(concurrency-mt-unsafe): this test runs on one thread
  ASSERT_EQ(setenv("PANTILT_ASSETS_DIR", "/nonexistent/assets", 1), 0);
  EXPECT_EQ(AssetsRoot(), "/nonexistent/assets");
  try {
    AssetPath("models/x.onnx");
    FAIL() << "a missing asset must throw";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent/assets/models/x.onnx"), std::string::npos);
  }
  ASSERT_EQ(unsetenv("PANTILT_ASSETS_DIR"), 0);  // NOLINT(concurrency-mt-unsafe): one thread
  EXPECT_NO_THROW(AssetPath("sprites/person_01.png"));
}

TEST(IoUTest, KnownOverlaps) {
  EXPECT_DOUBLE_EQ(IoU({0, 0, 10, 10}, {0, 0, 10, 10}), 1.0);
  EXPECT_DOUBLE_EQ(IoU({0, 0, 10, 10}, {5, 0, 10, 10}), 50.0 / 150.0);
  EXPECT_DOUBLE_EQ(IoU({0, 0, 10, 10}, {20, 20, 5, 5}), 0.0);
  EXPECT_DOUBLE_EQ(IoU({0, 0, 0, 0}, {0, 0, 0, 0}), 0.0);
}
}  // namespace
}  // namespace pantilt::perception
