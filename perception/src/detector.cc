#include "pantilt/perception/detector.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <stdexcept>

#include <opencv2/imgproc.hpp>

#include "pantilt/perception/assets.h"

namespace pantilt::perception {
namespace {

void CheckFrame(const cv::Mat& bgr) {
  if (bgr.empty()) throw std::invalid_argument("person detector: empty frame");
  if (bgr.type() != CV_8UC3) {
    throw std::invalid_argument("person detector: frame must be 8-bit BGR (CV_8UC3)");
  }
}

std::string ModelFile(const DetectorOptions& options, const std::string& default_dir,
                      const std::string& name) {
  if (options.model_dir.empty()) return AssetPath("models/" + default_dir + "/" + name);
  return RequireFile((std::filesystem::path(options.model_dir) / name).string());
}

void CheckOptions(const DetectorOptions& options) {
  std::string error;
  if (!options.IsValid(&error)) throw std::invalid_argument("DetectorOptions: " + error);
}

// Non-maximum suppression; returns the kept detections best first.
std::vector<Detection> Suppress(const std::vector<Detection>& raw, double threshold,
                                double nms_iou) {
  std::vector<cv::Rect2d> boxes;
  std::vector<float> scores;
  for (const Detection& d : raw) {
    boxes.push_back(d.box_px);
    scores.push_back(static_cast<float>(d.score));
  }
  std::vector<int> keep;
  cv::dnn::NMSBoxes(boxes, scores, static_cast<float>(threshold), static_cast<float>(nms_iou),
                    keep);
  std::vector<Detection> out;
  out.reserve(keep.size());
  for (int i : keep) out.push_back(raw[static_cast<std::size_t>(i)]);
  std::sort(out.begin(), out.end(),
            [](const Detection& a, const Detection& b) { return a.score > b.score; });
  return out;
}

// Box from a centre and size relative to the image, clipped to the image.
cv::Rect2d RelativeBox(double cx, double cy, double w, double h, const cv::Size& image) {
  const cv::Rect2d box((cx - 0.5 * w) * image.width, (cy - 0.5 * h) * image.height, w * image.width,
                       h * image.height);
  return box & cv::Rect2d(0, 0, image.width, image.height);
}

double Sigmoid(double x) { return 1.0 / (1.0 + std::exp(-x)); }

}  // namespace

bool DetectorOptions::IsValid(std::string* error) const {
  auto fail = [error](const char* message) {
    if (error != nullptr) *error = message;
    return false;
  };
  if (!(confidence_threshold > 0.0 && confidence_threshold < 1.0)) {
    return fail("confidence_threshold must lie in (0, 1)");
  }
  if (!(nms_iou > 0.0 && nms_iou <= 1.0)) return fail("nms_iou must lie in (0, 1]");
  return true;
}

double IoU(const cv::Rect2d& a, const cv::Rect2d& b) {
  const double inter = (a & b).area();
  const double uni = a.area() + b.area() - inter;
  return uni > 0.0 ? inter / uni : 0.0;
}

YoloFastestDetector::YoloFastestDetector(const DetectorOptions& options) : options_(options) {
  CheckOptions(options);
  const std::string cfg = ModelFile(options, "yolo-fastest-1.1-body", "yolo-fastest-1.1_body.cfg");
  const std::string weights =
      ModelFile(options, "yolo-fastest-1.1-body", "yolo-fastest-1.1_body.weights");
  net_ = cv::dnn::readNetFromDarknet(cfg, weights);
  net_.setPreferableBackend(cv::dnn::DNN_BACKEND_OPENCV);
  output_names_ = net_.getUnconnectedOutLayersNames();
}

std::vector<Detection> YoloFastestDetector::Detect(const cv::Mat& bgr) {
  CheckFrame(bgr);
  const cv::Mat blob =
      cv::dnn::blobFromImage(bgr, 1.0 / 255.0, cv::Size(320, 320), cv::Scalar(), true, false);
  net_.setInput(blob);
  std::vector<cv::Mat> outputs;
  net_.forward(outputs, output_names_);
  std::vector<Detection> raw;
  for (const cv::Mat& out : outputs) {
    // Rows: cx, cy, w, h, objectness, class score (already objectness x class probability).
    for (int r = 0; r < out.rows; ++r) {
      const float* row = out.ptr<float>(r);
      const double score = row[5];
      if (score < options_.confidence_threshold) continue;
      raw.push_back({RelativeBox(row[0], row[1], row[2], row[3], bgr.size()), score});
    }
  }
  return Suppress(raw, options_.confidence_threshold, options_.nms_iou);
}

FastestDetDetector::FastestDetDetector(const DetectorOptions& options) : options_(options) {
  CheckOptions(options);
  net_ = cv::dnn::readNetFromONNX(ModelFile(options, "fastestdet", "FastestDet.onnx"));
  net_.setPreferableBackend(cv::dnn::DNN_BACKEND_OPENCV);
}

std::vector<Detection> FastestDetDetector::Detect(const cv::Mat& bgr) {
  CheckFrame(bgr);
  const cv::Mat blob =
      cv::dnn::blobFromImage(bgr, 1.0 / 255.0, cv::Size(352, 352), cv::Scalar(), false, false);
  net_.setInput(blob);
  const cv::Mat out = net_.forward();  // 1 x 85 x H x W
  const int rows = out.size[2];
  const int cols = out.size[3];
  const int plane = rows * cols;
  const float* data = out.ptr<float>();
  std::vector<Detection> raw;
  for (int i = 0; i < rows; ++i) {
    for (int j = 0; j < cols; ++j) {
      const int k = i * cols + j;
      const double obj = data[k];
      const double cls = data[5 * plane + k];  // COCO class 0: person
      if (obj <= 0.0 || cls <= 0.0) continue;
      const double score = std::pow(obj, 0.6) * std::pow(cls, 0.4);
      if (score < options_.confidence_threshold) continue;
      const double cx = (j + std::tanh(data[plane + k])) / cols;
      const double cy = (i + std::tanh(data[2 * plane + k])) / rows;
      const double w = Sigmoid(data[3 * plane + k]);
      const double h = Sigmoid(data[4 * plane + k]);
      raw.push_back({RelativeBox(cx, cy, w, h, bgr.size()), score});
    }
  }
  return Suppress(raw, options_.confidence_threshold, options_.nms_iou);
}

std::unique_ptr<PersonDetector> MakePersonDetector(const DetectorOptions& options) {
  switch (options.model) {
    case DetectorModel::kYoloFastestBody:
      return std::make_unique<YoloFastestDetector>(options);
    case DetectorModel::kFastestDet:
      return std::make_unique<FastestDetDetector>(options);
  }
  throw std::invalid_argument("DetectorOptions: unknown model");
}

}  // namespace pantilt::perception
