// NanoTrack networks (v1, v2 or v3: backbone as FeatureNet, head for classification and box
// regression) run through cv::dnn, plus the SiamRPN-style square crop they expect.
#pragma once

#include <string>

#include <opencv2/core.hpp>
#include <opencv2/dnn.hpp>

namespace pantilt::perception {

inline constexpr int kExemplarSizePx = 127;
inline constexpr int kInstanceSizePx = 255;
inline constexpr int kFeatureStridePx = 16;
// Search features are 16 x 16 for every version; the score map is 16 x 16 (v1, v2) or 15 x 15
// (v3), and score cell i is taken to sit on feature cell i (the receptive fields' centres differ
// by under half a cell).
inline constexpr int kScoreSize = 16;  // v1 / v2 score map, and every version's search features
inline constexpr int kFeatureChannels = 48;  // v1 / v2
// The search crop's middle pixel (127 of 0 .. 254) and the score map's middle cell: whole
// numbers on purpose, the grid is anchored on pixels.
inline constexpr int kInstanceCentrePx = kInstanceSizePx / 2;
inline constexpr int kScoreCentre = kScoreSize / 2;

// Output of the head on one search crop, in search-crop pixels.
struct HeadOutput {
  cv::Mat score;                     // CV_32F score_size x score_size, foreground probability
  cv::Mat left, top, right, bottom;  // CV_32F maps: distances from each grid point
};

// Search-crop x (or y) of grid cell i of a score map `score_size` cells wide:
// (i - score_size / 2) * 16 + 127 (v1: (i - 8) * 16 + 127).
inline double GridToCropPx(int i, int score_size = kScoreSize) {
  return (i - score_size / 2) * kFeatureStridePx + kInstanceCentrePx;
}

enum class NanoTrackVersion { kV1, kV2, kV3 };
const char* ToString(NanoTrackVersion version);

// Which graph files run the networks. Both compute the same function (equal up to float
// summation order): `kReference` is the published graph (v2 / v3 heads with the Clip rewrite),
// `kFast` the same graph rewritten by scripts/rewrite_onnx_speed.py around OpenCV 4.6's slow
// depthwise and MatMul paths (about 0.6x the CPU time; perception/README.md "Speed").
enum class NanoTrackGraph { kFast, kReference };
const char* ToString(NanoTrackGraph graph);
NanoTrackGraph ParseNanoTrackGraph(const std::string& name);  // fast | reference

// What differs between the versions (read from their graphs).
struct NanoTrackGeometry {
  int channels = kFeatureChannels;  // feature channels: 48 (v1, v2), 96 (v3)
  int score_size = kScoreSize;      // score / box map side: 16 (v1, v2), 15 (v3)
};
NanoTrackGeometry GeometryOf(NanoTrackVersion version);

class NanoTrackNets final {
 public:
  // Loads the backbone and head of `version` from `model_dir` (empty:
  // assets/models/nanotrack-<version>): the fast graph nanotrack_{backbone,head}_fast.onnx, or
  // the reference graph (v1 / v2 nanotrack_{backbone,head}_sim.onnx, v3
  // nanotrack_{backbone,head}.onnx). Throws std::runtime_error naming a missing file.
  explicit NanoTrackNets(const std::string& model_dir,
                         NanoTrackVersion version = NanoTrackVersion::kV1,
                         NanoTrackGraph graph = NanoTrackGraph::kFast);

  // Features of a BGR crop (127 x 127 -> 1xCx8x8, 255 x 255 -> 1xCx16x16), CV_32F, owned.
  cv::Mat Features(const cv::Mat& crop_bgr);
  // Throws std::runtime_error when the head's maps do not have the version's geometry.
  HeadOutput Head(const cv::Mat& template_features, const cv::Mat& search_features);
  const NanoTrackGeometry& geometry() const { return geometry_; }

 private:
  NanoTrackGeometry geometry_;
  cv::dnn::Net backbone_;
  cv::dnn::Net head_;
};

// Square crop of side `side_px` centred on `centre_px`, resized to `out_size_px`; pixels outside
// the image take `pad`. Crop pixel q maps to image pixel (q - (out-1)/2) / scale + centre with
// scale = out / side.
cv::Mat CropSquare(const cv::Mat& image, const cv::Point2d& centre_px, double side_px,
                   int out_size_px, const cv::Scalar& pad);

}  // namespace pantilt::perception
