// NanoTrack v1 networks (backbone as FeatureNet, head for classification and box regression)
// run through cv::dnn, plus the SiamRPN-style square crop they expect.
#pragma once

#include <string>

#include <opencv2/core.hpp>
#include <opencv2/dnn.hpp>

namespace pantilt::perception {

inline constexpr int kExemplarSizePx = 127;
inline constexpr int kInstanceSizePx = 255;
inline constexpr int kFeatureStridePx = 16;
inline constexpr int kScoreSize = 16;  // score and search-feature maps are 16 x 16
inline constexpr int kFeatureChannels = 48;
// The search crop's middle pixel (127 of 0 .. 254) and the score map's middle cell: whole
// numbers on purpose, the grid is anchored on pixels.
inline constexpr int kInstanceCentrePx = kInstanceSizePx / 2;
inline constexpr int kScoreCentre = kScoreSize / 2;

// Output of the head on one search crop, in search-crop pixels.
struct HeadOutput {
  cv::Mat score;                     // CV_32F kScoreSize x kScoreSize, foreground probability
  cv::Mat left, top, right, bottom;  // CV_32F maps: distances from each grid point
};

// Search-crop x (or y) of grid cell i: (i - 8) * 16 + 127.
inline double GridToCropPx(int i) {
  return (i - kScoreCentre) * kFeatureStridePx + kInstanceCentrePx;
}

class NanoTrackNets final {
 public:
  // Loads nanotrack_backbone_sim.onnx and nanotrack_head_sim.onnx from `model_dir` (empty:
  // assets/models/nanotrack-v1). Throws std::runtime_error naming a missing file.
  explicit NanoTrackNets(const std::string& model_dir);

  // Features of a BGR crop (127 x 127 -> 1x48x8x8, 255 x 255 -> 1x48x16x16), CV_32F, owned.
  cv::Mat Features(const cv::Mat& crop_bgr);
  HeadOutput Head(const cv::Mat& template_features, const cv::Mat& search_features);

 private:
  cv::dnn::Net backbone_;
  cv::dnn::Net head_;
};

// Square crop of side `side_px` centred on `centre_px`, resized to `out_size_px`; pixels outside
// the image take `pad`. Crop pixel q maps to image pixel (q - (out-1)/2) / scale + centre with
// scale = out / side.
cv::Mat CropSquare(const cv::Mat& image, const cv::Point2d& centre_px, double side_px,
                   int out_size_px, const cv::Scalar& pad);

}  // namespace pantilt::perception
