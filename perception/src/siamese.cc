#include "pantilt/perception/siamese.h"

#include <cmath>
#include <filesystem>
#include <stdexcept>

#include <opencv2/imgproc.hpp>

#include "pantilt/perception/assets.h"

namespace pantilt::perception {
namespace {

std::string NetFile(const std::string& dir, NanoTrackVersion version, NanoTrackGraph graph,
                    const std::string& part) {
  // v3 is published without the onnx-simplifier suffix.
  const char* suffix = graph == NanoTrackGraph::kFast     ? "_fast.onnx"
                       : version == NanoTrackVersion::kV3 ? ".onnx"
                                                          : "_sim.onnx";
  const std::string name = std::string("nanotrack_") + part + suffix;
  if (dir.empty()) return AssetPath(std::string("models/nanotrack-") + ToString(version) + "/" + name);
  return RequireFile((std::filesystem::path(dir) / name).string());
}

}  // namespace

const char* ToString(NanoTrackVersion version) {
  switch (version) {
    case NanoTrackVersion::kV1:
      return "v1";
    case NanoTrackVersion::kV2:
      return "v2";
    case NanoTrackVersion::kV3:
      return "v3";
  }
  return "unknown";
}

const char* ToString(NanoTrackGraph graph) {
  return graph == NanoTrackGraph::kFast ? "fast" : "reference";
}

NanoTrackGraph ParseNanoTrackGraph(const std::string& name) {
  if (name == "fast") return NanoTrackGraph::kFast;
  if (name == "reference") return NanoTrackGraph::kReference;
  throw std::invalid_argument("unknown NanoTrack graph '" + name + "' (fast or reference)");
}

NanoTrackGeometry GeometryOf(NanoTrackVersion version) {
  if (version == NanoTrackVersion::kV3) return {96, 15};
  return {kFeatureChannels, kScoreSize};
}

NanoTrackNets::NanoTrackNets(const std::string& model_dir, NanoTrackVersion version,
                             NanoTrackGraph graph)
    : geometry_(GeometryOf(version)),
      backbone_(cv::dnn::readNetFromONNX(NetFile(model_dir, version, graph, "backbone"))),
      head_(cv::dnn::readNetFromONNX(NetFile(model_dir, version, graph, "head"))) {
  backbone_.setPreferableBackend(cv::dnn::DNN_BACKEND_OPENCV);
  head_.setPreferableBackend(cv::dnn::DNN_BACKEND_OPENCV);
}

cv::Mat NanoTrackNets::Features(const cv::Mat& crop_bgr) {
  // The networks take raw 0-255 RGB, NCHW.
  const cv::Mat blob =
      cv::dnn::blobFromImage(crop_bgr, 1.0, crop_bgr.size(), cv::Scalar(), true, false, CV_32F);
  backbone_.setInput(blob);
  return backbone_.forward().clone();
}

HeadOutput NanoTrackNets::Head(const cv::Mat& template_features, const cv::Mat& search_features) {
  head_.setInput(template_features, "input1");
  head_.setInput(search_features, "input2");
  std::vector<cv::Mat> outs;
  head_.forward(outs, std::vector<std::string>{"output1", "output2"});
  const int n = geometry_.score_size;
  const int plane = n * n;
  if (outs[0].total() != static_cast<std::size_t>(2 * plane) ||
      outs[1].total() != static_cast<std::size_t>(4 * plane)) {
    throw std::runtime_error("NanoTrack head: expected 2 + 4 maps of " + std::to_string(n) + " x " +
                             std::to_string(n));
  }
  const float* cls = outs[0].ptr<float>();
  const float* box = outs[1].ptr<float>();
  HeadOutput h;
  h.score.create(n, n, CV_32F);
  float* s = h.score.ptr<float>();
  for (int k = 0; k < plane; ++k) {
    // Two-way softmax; channel 1 is the foreground.
    s[k] = 1.0f / (1.0f + std::exp(cls[k] - cls[plane + k]));
  }
  auto channel = [&](int c) {
    return cv::Mat(n, n, CV_32F, const_cast<float*>(box + c * plane)).clone();
  };
  h.left = channel(0);
  h.top = channel(1);
  h.right = channel(2);
  h.bottom = channel(3);
  return h;
}

cv::Mat CropSquare(const cv::Mat& image, const cv::Point2d& centre_px, double side_px,
                   int out_size_px, const cv::Scalar& pad) {
  const double scale = out_size_px / side_px;
  const double half = 0.5 * (out_size_px - 1);
  const cv::Matx23d m(scale, 0.0, half - scale * centre_px.x, 0.0, scale,
                      half - scale * centre_px.y);
  cv::Mat out;
  cv::warpAffine(image, out, m, cv::Size(out_size_px, out_size_px), cv::INTER_LINEAR,
                 cv::BORDER_CONSTANT, pad);
  return out;
}

}  // namespace pantilt::perception
