#include "pantilt/perception/otb_metrics.h"

#include <cmath>
#include <fstream>
#include <sstream>
#include <stdexcept>

#include "pantilt/perception/detector.h"

namespace pantilt::perception {
namespace {

constexpr int kThresholds = 21;

std::vector<double> Thresholds() {
  std::vector<double> t;
  t.reserve(kThresholds);
  for (int i = 0; i < kThresholds; ++i) t.push_back(i / static_cast<double>(kThresholds - 1));
  return t;
}

bool HasArea(const cv::Rect2d& b) {
  return std::isfinite(b.x) && std::isfinite(b.y) && b.width > 0.0 && b.height > 0.0;
}

}  // namespace

OtbMetrics EvaluateOtb(const std::vector<cv::Rect2d>& predicted,
                       const std::vector<cv::Rect2d>& ground_truth) {
  if (predicted.size() != ground_truth.size()) {
    throw std::invalid_argument("EvaluateOtb: " + std::to_string(predicted.size()) +
                                " predictions for " + std::to_string(ground_truth.size()) +
                                " ground-truth boxes");
  }
  OtbMetrics m;
  m.thresholds = Thresholds();
  m.success.assign(m.thresholds.size(), 0.0);
  int precise = 0;
  for (std::size_t i = 0; i < predicted.size(); ++i) {
    const cv::Rect2d& gt = ground_truth[i];
    if (!HasArea(gt)) continue;
    ++m.frames;
    const cv::Rect2d& p = predicted[i];
    if (!HasArea(p)) continue;
    const double iou = IoU(p, gt);
    for (std::size_t t = 0; t < m.thresholds.size(); ++t) {
      if (iou > m.thresholds[t]) m.success[t] += 1.0;
    }
    const double error = std::hypot(p.x + 0.5 * p.width - gt.x - 0.5 * gt.width,
                                    p.y + 0.5 * p.height - gt.y - 0.5 * gt.height);
    if (error <= 20.0) ++precise;
  }
  if (m.frames == 0) return m;
  double sum = 0.0;
  for (double& s : m.success) {
    s /= m.frames;
    sum += s;
  }
  m.auc = sum / static_cast<double>(m.success.size());
  m.precision_20px = precise / static_cast<double>(m.frames);
  return m;
}

OtbMetrics CombineOtb(const std::vector<OtbMetrics>& sequences) {
  OtbMetrics m;
  m.thresholds = Thresholds();
  m.success.assign(m.thresholds.size(), 0.0);
  for (const OtbMetrics& s : sequences) {
    m.frames += s.frames;
    for (std::size_t t = 0; t < m.success.size() && t < s.success.size(); ++t) {
      m.success[t] += s.success[t] * s.frames;
    }
    m.precision_20px += s.precision_20px * s.frames;
  }
  if (m.frames == 0) return m;
  double sum = 0.0;
  for (double& s : m.success) {
    s /= m.frames;
    sum += s;
  }
  m.auc = sum / static_cast<double>(m.success.size());
  m.precision_20px /= m.frames;
  return m;
}

std::vector<cv::Rect2d> ReadBoxFile(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error("cannot open box file '" + path + "'");
  std::vector<cv::Rect2d> boxes;
  std::string line;
  int number = 0;
  while (std::getline(in, line)) {
    ++number;
    for (char& c : line) {
      if (c == ',' || c == '\t' || c == ';') c = ' ';
    }
    std::istringstream fields(line);
    double x, y, w, h;
    if (!(fields >> x)) continue;  // blank line
    if (!(fields >> y >> w >> h)) {
      throw std::runtime_error(path + ":" + std::to_string(number) + ": expected x,y,w,h");
    }
    boxes.emplace_back(x, y, w, h);
  }
  return boxes;
}

}  // namespace pantilt::perception
