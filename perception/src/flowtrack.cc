#include "pantilt/perception/flowtrack.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <vector>

#include <opencv2/imgproc.hpp>

namespace pantilt::perception {
namespace {

// Search features are 16 x 16 for every backbone (siamese.h).
constexpr int kFeatureSize = kScoreSize;
constexpr int kPlane = kFeatureSize * kFeatureSize;
constexpr double kMinSizePx = 8.0;
constexpr int kDistractorMemoryFrames = 10;

void CheckFrame(const cv::Mat& bgr, const char* who) {
  if (bgr.empty()) throw std::invalid_argument(std::string(who) + ": empty frame");
  if (bgr.type() != CV_8UC3) {
    throw std::invalid_argument(std::string(who) + ": frame must be 8-bit BGR (CV_8UC3)");
  }
}

double SizeWithContext(double w, double h) {
  const double pad = 0.5 * (w + h);
  return std::sqrt((w + pad) * (h + pad));
}

double Change(double r) { return std::max(r, 1.0 / r); }

// Inverse of GridToCropPx, continuous.
double CropPxToGrid(double q, int score_size) {
  return (q - kInstanceCentrePx) / kFeatureStridePx + score_size / 2;
}

int Channels(const cv::Mat& features) { return features.size[1]; }

// Mean feature vector over the cells within `half_w`, `half_h` cells of (col, row), L2-normalised.
cv::Mat Descriptor(const cv::Mat& features, int col, int row, int half_w, int half_h) {
  const int channels = Channels(features);
  cv::Mat d = cv::Mat::zeros(1, channels, CV_32F);
  const float* f = features.ptr<float>();
  float* out = d.ptr<float>();
  for (int i = std::max(0, row - half_h); i <= std::min(kFeatureSize - 1, row + half_h); ++i) {
    for (int j = std::max(0, col - half_w); j <= std::min(kFeatureSize - 1, col + half_w); ++j) {
      for (int c = 0; c < channels; ++c) out[c] += f[c * kPlane + i * kFeatureSize + j];
    }
  }
  const double n = cv::norm(d);
  if (n > 0.0) d /= n;
  return d;
}

// Per-position L2-normalised features, kPlane x channels.
cv::Mat NormalisedColumns(const cv::Mat& features) {
  const cv::Mat planes(Channels(features), kPlane, CV_32F,
                       const_cast<float*>(features.ptr<float>()));
  cv::Mat cols = planes.t();
  for (int k = 0; k < kPlane; ++k) {
    cv::Mat row = cols.row(k);
    const double n = cv::norm(row);
    if (n > 0.0) row /= n;
  }
  return cols;
}

// Checked before the networks load, so bad options fail fast with their own message.
const FlowTrackOptions& Validated(const FlowTrackOptions& options) {
  std::string error;
  if (!options.IsValid(&error)) throw std::invalid_argument("FlowTrackOptions: " + error);
  return options;
}

cv::Mat HanningWindow(int n) {
  cv::Mat h(n, 1, CV_32F);
  for (int i = 0; i < n; ++i) {
    h.at<float>(i) = static_cast<float>(0.5 - 0.5 * std::cos(2.0 * CV_PI * i / (n - 1)));
  }
  return h * h.t();
}

}  // namespace

const char* ToString(TrackerState state) {
  switch (state) {
    case TrackerState::kTracking:
      return "tracking";
    case TrackerState::kFailed:
      return "failed";
    case TrackerState::kRecovered:
      return "recovered";
  }
  return "unknown";
}

bool FlowTrackOptions::IsValid(std::string* error) const {
  auto fail = [error](const char* message) {
    if (error != nullptr) *error = message;
    return false;
  };
  if (!(context_amount >= 0.0)) return fail("context_amount must be non-negative");
  if (!(window_influence >= 0.0 && window_influence <= 1.0)) {
    return fail("window_influence must lie in [0, 1]");
  }
  if (!(penalty_k >= 0.0)) return fail("penalty_k must be non-negative");
  if (!(size_lr >= 0.0 && size_lr <= 1.0)) return fail("size_lr must lie in [0, 1]");
  if (flow_frames < 0) return fail("flow_frames (K) must be non-negative");
  if (flow_interval < 1) return fail("flow_interval must be at least 1");
  if (!(attention_temperature > 0.0)) return fail("attention_temperature must be positive");
  if (max_distractors < 0) return fail("max_distractors must be non-negative");
  if (!(distractor_peak_ratio > 0.0 && distractor_peak_ratio <= 1.0)) {
    return fail("distractor_peak_ratio must lie in (0, 1]");
  }
  if (!(distractor_penalty >= 0.0)) return fail("distractor_penalty must be non-negative");
  if (!(distractor_size_lr_scale >= 0.0 && distractor_size_lr_scale <= 1.0)) {
    return fail("distractor_size_lr_scale must lie in [0, 1]");
  }
  if (!(crossing_near_widths >= 0.0)) return fail("crossing_near_widths must be non-negative");
  if (crossing_max_coast_frames < 0) return fail("crossing_max_coast_frames must be non-negative");
  if (!(appearance_floor < appearance_full && appearance_full <= 1.0)) {
    return fail("appearance_floor must be below appearance_full <= 1");
  }
  if (!(th_low >= 0.0 && th_low < th_high && th_high <= 1.0)) {
    return fail("thresholds must satisfy 0 <= th_low < th_high <= 1");
  }
  if (!(velocity_smoothing >= 0.0 && velocity_smoothing <= 1.0)) {
    return fail("velocity_smoothing must lie in [0, 1]");
  }
  if (!(growth_step > 0.0)) return fail("growth_step (s) must be positive");
  if (max_tiles_per_side < 1) return fail("max_tiles_per_side must be at least 1");
  if (!(confirm_iou > 0.0 && confirm_iou <= 1.0)) return fail("confirm_iou must lie in (0, 1]");
  if (!appearance.IsValid(error)) return false;
  if (reid_candidates < 1) return fail("reid_candidates must be at least 1");
  if (!(reid_peak_ratio > 0.0 && reid_peak_ratio <= 1.0)) {
    return fail("reid_peak_ratio must lie in (0, 1]");
  }
  if (!(reid_strength >= 0.0)) return fail("reid_strength must be non-negative");
  return true;
}

FlowTrackPP::FlowTrackPP(const FlowTrackOptions& options, PersonDetector* confirm_detector)
    : options_(Validated(options)),
      confirm_detector_(confirm_detector),
      nets_(options.model_dir, options.backbone, options.graph),
      score_size_(nets_.geometry().score_size),
      flow_(cv::DISOpticalFlow::create(cv::DISOpticalFlow::PRESET_ULTRAFAST)),
      window_(HanningWindow(score_size_)),
      appearance_(options.appearance) {}

cv::Mat FlowTrackPP::GreyIfUsed(const cv::Mat& bgr) const {
  // Only DIS flow reads the grey frames; plain NanoTrack (the default) skips the conversion.
  cv::Mat gray;
  if (options_.flow_guided_search || options_.flow_frames > 0) {
    cv::cvtColor(bgr, gray, cv::COLOR_BGR2GRAY);
  }
  return gray;
}

cv::Rect2d FlowTrackPP::box() const {
  return {centre_px_.x - 0.5 * size_px_.width, centre_px_.y - 0.5 * size_px_.height, size_px_.width,
          size_px_.height};
}

double FlowTrackPP::ContextSide() const {
  return SizeWithContext(size_px_.width, size_px_.height) * kInstanceSizePx / kExemplarSizePx;
}

void FlowTrackPP::Init(const cv::Mat& bgr, const cv::Rect2d& box_px) {
  CheckFrame(bgr, "FlowTrackPP::Init");
  if (!(std::isfinite(box_px.x) && std::isfinite(box_px.y) && std::isfinite(box_px.width) &&
        std::isfinite(box_px.height))) {
    throw std::invalid_argument("FlowTrackPP::Init: box has non-finite coordinates");
  }
  if (!(box_px.width > 0.0 && box_px.height > 0.0)) {
    throw std::invalid_argument("FlowTrackPP::Init: box has zero or negative size");
  }
  if ((box_px & cv::Rect2d(0, 0, bgr.cols, bgr.rows)).area() <= 0.0) {
    throw std::invalid_argument("FlowTrackPP::Init: box lies outside the image");
  }
  image_size_ = bgr.size();
  centre_px_ = {box_px.x + 0.5 * box_px.width, box_px.y + 0.5 * box_px.height};
  size_px_ = {box_px.width, box_px.height};
  pad_ = cv::mean(bgr);
  const double side_z = SizeWithContext(size_px_.width, size_px_.height);
  template_features_ = nets_.Features(CropSquare(bgr, centre_px_, side_z, kExemplarSizePx, pad_));
  // The target's own appearance at search resolution, for the distractor test.
  const Crop crop{centre_px_, ContextSide()};
  const cv::Mat search =
      nets_.Features(CropSquare(bgr, centre_px_, crop.side_px, kInstanceSizePx, pad_));
  const int half_w =
      static_cast<int>(std::lround(0.25 * size_px_.width * crop.scale() / kFeatureStridePx));
  const int half_h =
      static_cast<int>(std::lround(0.25 * size_px_.height * crop.scale() / kFeatureStridePx));
  target_descriptor_ = Descriptor(search, score_size_ / 2, score_size_ / 2, half_w, half_h);
  appearance_.Reset(target_descriptor_, ComputeColourSignature(bgr, box_px), 0);
  distractors_.clear();
  memory_.clear();
  const cv::Mat gray = GreyIfUsed(bgr);
  frame_index_ = 0;
  last_distractor_frame_ = -1000;
  last_near_distractor_frame_ = -1000;
  last_rival_frame_ = -1000;
  clear_velocity_px_ = {0.0, 0.0};
  coast_anchor_px_ = centre_px_;
  coast_anchor_frame_ = 0;
  Remember(gray, search, crop);
  failure_state_ = false;
  failed_frames_ = 0;
  velocity_px_ = {0.0, 0.0};
  previous_gray_ = gray;
  last_ = TrackResult{box(), 1.0, 1.0, 1.0, 1.0, 1.0, TrackerState::kTracking};
  last_features_ = search;
  last_crop_ = crop;
  initialized_ = true;
}

TrackResult FlowTrackPP::Track(const cv::Mat& bgr) {
  if (!initialized_) throw std::logic_error("FlowTrackPP::Track called before Init");
  CheckFrame(bgr, "FlowTrackPP::Track");
  image_size_ = bgr.size();
  ++frame_index_;
  last_ = failure_state_ ? TrackFailed(bgr) : TrackNormal(bgr);
  return last_;
}

FlowTrackPP::Candidate FlowTrackPP::Choose(const cv::Mat& bgr, const HeadOutput& head,
                                           const cv::Mat& features, const Crop& crop,
                                           bool with_window) const {
  const double scale = crop.scale();
  const double tw = size_px_.width * scale;
  const double th = size_px_.height * scale;
  const double target_size = SizeWithContext(tw, th);
  const bool suppress = options_.suppress_distractors && !distractors_.empty();
  const cv::Mat cols = NormalisedColumns(features);
  const cv::Mat sim_target = cols * target_descriptor_.t();
  cv::Mat sim_distractor;
  if (suppress) {
    sim_distractor = cv::Mat(kPlane, 1, CV_32F, cv::Scalar(-1.0f));
    for (const cv::Mat& d : distractors_) sim_distractor = cv::max(sim_distractor, cols * d.t());
  }
  const int n = score_size_;
  cv::Mat pscore(n, n, CV_32F);
  std::vector<Candidate> cells(static_cast<std::size_t>(n * n));
  for (int i = 0; i < n; ++i) {
    for (int j = 0; j < n; ++j) {
      const double gx = GridToCropPx(j, n);
      const double gy = GridToCropPx(i, n);
      const double x1 = gx - head.left.at<float>(i, j);
      const double y1 = gy - head.top.at<float>(i, j);
      const double x2 = gx + head.right.at<float>(i, j);
      const double y2 = gy + head.bottom.at<float>(i, j);
      const double w = std::max(1.0, x2 - x1);
      const double h = std::max(1.0, y2 - y1);
      const double sc = Change(SizeWithContext(w, h) / target_size);
      const double rc = Change((tw / th) / (w / h));
      const double penalty = std::exp(-(rc * sc - 1.0) * options_.penalty_k);
      const double score = head.score.at<float>(i, j);
      double p = penalty * score;
      if (suppress) {
        const int k = i * kFeatureSize + j;
        const double excess = sim_distractor.at<float>(k) - sim_target.at<float>(k);
        p *= std::exp(-options_.distractor_penalty * std::max(0.0, excess));
      }
      if (with_window) {
        p = p * (1.0 - options_.window_influence) +
            window_.at<float>(i, j) * options_.window_influence;
      }
      pscore.at<float>(i, j) = static_cast<float>(p);
      Candidate& c = cells[static_cast<std::size_t>(i * n + j)];
      c.pscore = p;
      c.score = score;
      c.penalty = penalty;
      c.col = j;
      c.row = i;
      c.centre_px = {crop.centre_px.x + (0.5 * (x1 + x2) - kInstanceCentrePx) / scale,
                     crop.centre_px.y + (0.5 * (y1 + y2) - kInstanceCentrePx) / scale};
      c.size_px = {w / scale, h / scale};
    }
  }
  // Candidates: the best cell, and with re-identification the next local maxima of the
  // penalised score that come close to it (another person the head also likes).
  std::vector<Candidate> candidates;
  cv::Point top;
  double top_p = 0.0;
  cv::minMaxLoc(pscore, nullptr, &top_p, nullptr, &top);
  candidates.push_back(cells[static_cast<std::size_t>(top.y * n + top.x)]);
  if (options_.reidentify && options_.reid_candidates > 1) {
    cv::Mat dilated;
    cv::dilate(pscore, dilated, cv::Mat());
    std::vector<Candidate> peaks;
    for (int i = 0; i < n; ++i) {
      for (int j = 0; j < n; ++j) {
        const float p = pscore.at<float>(i, j);
        if ((i == top.y && j == top.x) || p < dilated.at<float>(i, j)) continue;
        if (p < options_.reid_peak_ratio * top_p) continue;
        peaks.push_back(cells[static_cast<std::size_t>(i * n + j)]);
      }
    }
    std::sort(peaks.begin(), peaks.end(),
              [](const Candidate& a, const Candidate& b) { return a.pscore > b.pscore; });
    for (const Candidate& c : peaks) {
      if (static_cast<int>(candidates.size()) >= options_.reid_candidates) break;
      candidates.push_back(c);
    }
  }
  double best_match = 0.0;
  for (Candidate& c : candidates) {
    Describe(bgr, features, tw, th, &c);
    best_match = std::max(best_match, c.appearance);
  }
  // A look-alike the head prefers is refused when it matches the learnt views less well.
  Candidate* best = &candidates.front();
  double best_rank = -1.0;
  for (Candidate& c : candidates) {
    const double rank =
        c.pscore * std::exp(-options_.reid_strength * std::max(0.0, best_match - c.appearance));
    if (rank > best_rank) {
      best_rank = rank;
      best = &c;
    }
  }
  best->rivals = static_cast<int>(candidates.size()) - 1;
  return *best;
}

void FlowTrackPP::Describe(const cv::Mat& bgr, const cv::Mat& features, double tw, double th,
                           Candidate* c) const {
  c->descriptor = Descriptor(features, c->col, c->row,
                             static_cast<int>(std::lround(0.25 * tw / kFeatureStridePx)),
                             static_cast<int>(std::lround(0.25 * th / kFeatureStridePx)));
  c->init_cosine = c->descriptor.dot(target_descriptor_);
  if (options_.appearance_model) {
    c->colour = ComputeColourSignature(bgr, c->box());
    const AppearanceModel::Match m = appearance_.Compare(c->descriptor, c->colour);
    c->feature_similarity = m.feature;
    c->colour_similarity = m.colour;
    c->appearance = m.combined;
  } else {
    // The head's softmax stays high on occluder edges, so S_t also asks whether the window at
    // the chosen cell still looks like the target did at Init.
    c->feature_similarity = c->init_cosine;
    c->appearance = c->init_cosine;
  }
  const double gate = std::clamp((c->appearance - options_.appearance_floor) /
                                     (options_.appearance_full - options_.appearance_floor),
                                 0.0, 1.0);
  c->confidence = c->score * gate;
}

cv::Mat FlowTrackPP::Aggregate(const cv::Mat& gray, const Crop& crop, const cv::Mat& features) {
  const cv::Scalar pad_gray(0.299 * pad_[2] + 0.587 * pad_[1] + 0.114 * pad_[0]);
  const cv::Mat current = CropSquare(gray, crop.centre_px, crop.side_px, kInstanceSizePx, pad_gray);
  std::vector<cv::Mat> warped{features};
  for (const Memory& m : memory_) {
    // The stored frame cropped to the current search region, so the flow only carries motion.
    const cv::Mat stored =
        CropSquare(m.gray, crop.centre_px, crop.side_px, kInstanceSizePx, pad_gray);
    cv::Mat flow;
    flow_->calc(current, stored, flow);  // current(q) ~ stored(q + flow(q))
    cv::blur(flow, flow, cv::Size(kFeatureStridePx - 1, kFeatureStridePx - 1));
    cv::Mat map_x(kFeatureSize, kFeatureSize, CV_32F), map_y(kFeatureSize, kFeatureSize, CV_32F);
    for (int i = 0; i < kFeatureSize; ++i) {
      for (int j = 0; j < kFeatureSize; ++j) {
        const int qx = std::clamp(static_cast<int>(GridToCropPx(j, kFeatureSize)), 0, kInstanceSizePx - 1);
        const int qy = std::clamp(static_cast<int>(GridToCropPx(i, kFeatureSize)), 0, kInstanceSizePx - 1);
        const cv::Vec2f f = flow.at<cv::Vec2f>(qy, qx);
        // Current crop -> image -> the stored frame's own crop -> its feature cell.
        const double px =
            (GridToCropPx(j, kFeatureSize) + f[0] - kInstanceCentrePx) / crop.scale() + crop.centre_px.x;
        const double py =
            (GridToCropPx(i, kFeatureSize) + f[1] - kInstanceCentrePx) / crop.scale() + crop.centre_px.y;
        map_x.at<float>(i, j) = static_cast<float>(CropPxToGrid(
            (px - m.crop.centre_px.x) * m.crop.scale() + kInstanceCentrePx, kFeatureSize));
        map_y.at<float>(i, j) = static_cast<float>(CropPxToGrid(
            (py - m.crop.centre_px.y) * m.crop.scale() + kInstanceCentrePx, kFeatureSize));
      }
    }
    cv::Mat out(features.dims, features.size.p, CV_32F);
    for (int c = 0; c < Channels(features); ++c) {
      const cv::Mat src(kFeatureSize, kFeatureSize, CV_32F,
                        const_cast<float*>(m.features.ptr<float>()) + c * kPlane);
      cv::Mat dst(kFeatureSize, kFeatureSize, CV_32F, out.ptr<float>() + c * kPlane);
      cv::remap(src, dst, map_x, map_y, cv::INTER_LINEAR, cv::BORDER_REPLICATE);
    }
    warped.push_back(out);
  }
  // Attention: softmax over frames, per position, of the cosine similarity to the current frame.
  const cv::Mat current_cols = NormalisedColumns(features);
  std::vector<cv::Mat> weights;
  cv::Mat total = cv::Mat::zeros(kPlane, 1, CV_32F);
  for (const cv::Mat& f : warped) {
    const cv::Mat cosine = NormalisedColumns(f).mul(current_cols);
    cv::Mat sim;
    cv::reduce(cosine, sim, 1, cv::REDUCE_SUM);
    cv::Mat w;
    cv::exp(sim / options_.attention_temperature, w);
    total += w;
    weights.push_back(w);
  }
  cv::Mat fused = cv::Mat::zeros(features.dims, features.size.p, CV_32F);
  float* out = fused.ptr<float>();
  for (std::size_t n = 0; n < warped.size(); ++n) {
    const float* f = warped[n].ptr<float>();
    const float* w = weights[n].ptr<float>();
    const float* t = total.ptr<float>();
    for (int c = 0; c < Channels(features); ++c) {
      for (int k = 0; k < kPlane; ++k) out[c * kPlane + k] += f[c * kPlane + k] * w[k] / t[k];
    }
  }
  return fused;
}

cv::Point2d FlowTrackPP::PredictMotion(const cv::Mat& gray) {
  if (!options_.flow_guided_search || previous_gray_.empty() ||
      previous_gray_.size() != gray.size()) {
    return velocity_px_;
  }
  const Crop crop{centre_px_, ContextSide()};
  const cv::Mat before =
      CropSquare(previous_gray_, crop.centre_px, crop.side_px, kInstanceSizePx, 0);
  const cv::Mat after = CropSquare(gray, crop.centre_px, crop.side_px, kInstanceSizePx, 0);
  cv::Mat flow;
  flow_->calc(before, after, flow);  // before(q) ~ after(q + flow(q))
  // The median over the inner part of the box follows the person, not the background behind.
  const double half_w = 0.3 * size_px_.width * crop.scale();
  const double half_h = 0.35 * size_px_.height * crop.scale();
  const int centre = kInstanceCentrePx;
  const cv::Rect inner =
      cv::Rect(static_cast<int>(centre - half_w), static_cast<int>(centre - half_h),
               std::max(1, static_cast<int>(2 * half_w)),
               std::max(1, static_cast<int>(2 * half_h))) &
      cv::Rect(0, 0, kInstanceSizePx, kInstanceSizePx);
  std::vector<float> dx, dy;
  for (int y = inner.y; y < inner.y + inner.height; y += 2) {
    for (int x = inner.x; x < inner.x + inner.width; x += 2) {
      const cv::Vec2f f = flow.at<cv::Vec2f>(y, x);
      dx.push_back(f[0]);
      dy.push_back(f[1]);
    }
  }
  if (dx.empty()) return velocity_px_;
  auto median = [](std::vector<float>* v) {
    std::nth_element(v->begin(), v->begin() + static_cast<long>(v->size() / 2), v->end());
    return static_cast<double>((*v)[v->size() / 2]);
  };
  return {median(&dx) / crop.scale(), median(&dy) / crop.scale()};
}

TrackResult FlowTrackPP::TrackNormal(const cv::Mat& bgr) {
  const cv::Mat gray = GreyIfUsed(bgr);
  // The search (and its cosine window) centres on where the target's own pixels moved (or, with
  // no previous frame, a constant-velocity guess), so that when two people cross, the one that
  // carries on the target's motion is favoured.
  const cv::Point2d motion = PredictMotion(gray);
  // Next to a look-alike that flow mixes both people's motion and the box drifts to the pair's
  // midpoint, so the search coasts on the target's earlier velocity until they have parted.
  const bool coasting =
      options_.coast_crossings &&
      frame_index_ - last_near_distractor_frame_ <= kDistractorMemoryFrames &&
      frame_index_ - coast_anchor_frame_ <= options_.crossing_max_coast_frames;
  const cv::Point2d search_centre =
      coasting ? coast_anchor_px_ + clear_velocity_px_ * (frame_index_ - coast_anchor_frame_)
               : centre_px_ + motion;
  const Crop crop{search_centre, ContextSide()};
  const cv::Mat features =
      nets_.Features(CropSquare(bgr, crop.centre_px, crop.side_px, kInstanceSizePx, pad_));
  const cv::Mat fused =
      (options_.flow_frames > 0 && !memory_.empty()) ? Aggregate(gray, crop, features) : features;
  const HeadOutput head = nets_.Head(template_features_, fused);
  const Candidate best = Choose(bgr, head, fused, crop, true);
  last_features_ = fused;
  last_crop_ = crop;
  const bool lost = options_.recovery && best.confidence <= options_.th_low;
  if (!lost) {
    // Next to a look-alike the regressed box tends to spread over both people: adapt slower.
    const bool distractor_near = frame_index_ - last_distractor_frame_ <= kDistractorMemoryFrames;
    const double lr = best.penalty * best.score * options_.size_lr *
                      (distractor_near ? options_.distractor_size_lr_scale : 1.0);
    const double a = options_.velocity_smoothing;
    velocity_px_ = velocity_px_ * (1.0 - a) + (best.centre_px - centre_px_) * a;
    centre_px_ = best.centre_px;
    size_px_ = {size_px_.width * (1.0 - lr) + best.size_px.width * lr,
                size_px_.height * (1.0 - lr) + best.size_px.height * lr};
    ClampState(bgr.size());
    if (best.confidence >= options_.th_high) CollectPeaks(head, fused, crop, best);
    // Only clear, confident views are learnt: next to a look-alike the window may hold both.
    if (best.rivals > 0) last_rival_frame_ = frame_index_;
    const bool crowded = frame_index_ - last_near_distractor_frame_ <= kDistractorMemoryFrames ||
                         frame_index_ - last_rival_frame_ <= kDistractorMemoryFrames;
    if (options_.appearance_model && best.confidence >= options_.th_high && !crowded) {
      appearance_.Learn(best.descriptor, best.colour, frame_index_);
    }
    if (!coasting) {
      clear_velocity_px_ = clear_velocity_px_ * (1.0 - a) + motion * a;
      coast_anchor_px_ = centre_px_;
      coast_anchor_frame_ = frame_index_;
    }
  }
  if (frame_index_ % options_.flow_interval == 0) Remember(gray, features, crop);
  previous_gray_ = gray;
  if (lost) {
    velocity_px_ = {0.0, 0.0};
    last_near_distractor_frame_ = -1000;
    previous_gray_.release();
    failure_state_ = true;
    failed_frames_ = 0;
    memory_.clear();  // the stored frames would bring the occluder back in
    return Result(best, TrackerState::kFailed);
  }
  return Result(best, TrackerState::kTracking);
}

TrackResult FlowTrackPP::TrackFailed(const cv::Mat& bgr) {
  ++failed_frames_;
  const double side = ContextSide();
  const double grown = side * (1.0 + options_.growth_step * failed_frames_);
  const double region_w = std::min(grown, static_cast<double>(bgr.cols));
  const double region_h = std::min(grown, static_cast<double>(bgr.rows));
  auto tiles = [&](double extent) {
    const int n = static_cast<int>(std::ceil(2.0 * extent / side - 1.0 - 1e-9));
    return std::clamp(n, 1, options_.max_tiles_per_side);
  };
  const int nx = tiles(region_w);
  const int ny = tiles(region_h);
  // Tiles overlap by half; beyond the tile budget they grow (the crop is then resized).
  const double tile = std::max({side, 2.0 * region_w / (nx + 1), 2.0 * region_h / (ny + 1)});
  auto region_centre = [](double c, double extent, double limit) {
    return extent >= limit ? 0.5 * limit : std::clamp(c, 0.5 * extent, limit - 0.5 * extent);
  };
  const double rcx = region_centre(centre_px_.x, region_w, bgr.cols);
  const double rcy = region_centre(centre_px_.y, region_h, bgr.rows);
  auto tile_centre = [tile](double rc, double extent, int n, int k) {
    if (n == 1) return rc;
    const double first = rc - 0.5 * extent + 0.5 * tile;
    const double last = rc + 0.5 * extent - 0.5 * tile;
    return first + (last - first) * k / (n - 1);
  };
  Candidate best;
  for (int ty = 0; ty < ny; ++ty) {
    for (int tx = 0; tx < nx; ++tx) {
      const Crop crop{{tile_centre(rcx, region_w, nx, tx), tile_centre(rcy, region_h, ny, ty)},
                      tile};
      const cv::Mat features =
          nets_.Features(CropSquare(bgr, crop.centre_px, crop.side_px, kInstanceSizePx, pad_));
      const HeadOutput head = nets_.Head(template_features_, features);
      const Candidate c = Choose(bgr, head, features, crop, false);
      if (c.confidence > best.confidence) {
        best = c;
        last_features_ = features;
        last_crop_ = crop;
      }
    }
  }
  if (best.confidence < options_.th_high)
    return Result(best, TrackerState::kFailed);
  cv::Rect2d found(best.centre_px.x - 0.5 * best.size_px.width,
                   best.centre_px.y - 0.5 * best.size_px.height, best.size_px.width,
                   best.size_px.height);
  if (confirm_detector_ != nullptr && !Confirm(bgr, &found)) {
    return Result(best, TrackerState::kFailed);
  }
  centre_px_ = {found.x + 0.5 * found.width, found.y + 0.5 * found.height};
  if (confirm_detector_ != nullptr) size_px_ = found.size();
  ClampState(bgr.size());
  clear_velocity_px_ = {0.0, 0.0};
  coast_anchor_px_ = centre_px_;
  coast_anchor_frame_ = frame_index_;
  failure_state_ = false;
  failed_frames_ = 0;
  return Result(best, TrackerState::kRecovered);
}

TrackResult FlowTrackPP::Result(const Candidate& c, TrackerState state) const {
  TrackResult r;
  r.box_px = box();
  r.score = c.confidence;
  r.head_score = c.score;
  r.appearance = c.appearance;
  r.feature_similarity = c.feature_similarity;
  r.colour_similarity = c.colour_similarity;
  r.state = state;
  return r;
}

bool FlowTrackPP::Confirm(const cv::Mat& bgr, cv::Rect2d* box) const {
  double best_iou = 0.0;
  cv::Rect2d best_box;
  for (const Detection& d : confirm_detector_->Detect(bgr)) {
    const double iou = IoU(d.box_px, *box);
    if (iou > best_iou) {
      best_iou = iou;
      best_box = d.box_px;
    }
  }
  if (best_iou < options_.confirm_iou) return false;
  *box = best_box;
  return true;
}

void FlowTrackPP::CollectPeaks(const HeadOutput& head, const cv::Mat& features, const Crop& crop,
                               const Candidate& best) {
  if (!options_.suppress_distractors || options_.max_distractors == 0) return;
  const double scale = crop.scale();
  const double bx = (best.centre_px.x - crop.centre_px.x) * scale + kInstanceCentrePx;
  const double by = (best.centre_px.y - crop.centre_px.y) * scale + kInstanceCentrePx;
  const double half_w = 0.5 * size_px_.width * scale;
  const double half_h = 0.5 * size_px_.height * scale;
  const double floor =
      std::max(options_.distractor_min_score, options_.distractor_peak_ratio * best.score);
  cv::Mat dilated;
  cv::dilate(head.score, dilated, cv::Mat());
  for (int i = 0; i < score_size_; ++i) {
    for (int j = 0; j < score_size_; ++j) {
      const float s = head.score.at<float>(i, j);
      if (s < floor || s < dilated.at<float>(i, j)) continue;
      const bool outside = std::abs(GridToCropPx(j, score_size_) - bx) > half_w + kFeatureStridePx ||
                           std::abs(GridToCropPx(i, score_size_) - by) > half_h + kFeatureStridePx;
      if (!outside) continue;
      last_distractor_frame_ = frame_index_;
      const double near_px = options_.crossing_near_widths * size_px_.width * scale;
      if (std::abs(GridToCropPx(j, score_size_) - bx) < near_px) {
        last_near_distractor_frame_ = frame_index_;
      }
      AddDistractor(Descriptor(features, j, i,
                               static_cast<int>(std::lround(0.5 * half_w / kFeatureStridePx)),
                               static_cast<int>(std::lround(0.5 * half_h / kFeatureStridePx))));
    }
  }
}

void FlowTrackPP::AddDistractors(const std::vector<cv::Rect2d>& boxes_px) {
  if (!initialized_ || options_.max_distractors == 0) return;
  const double scale = last_crop_.scale();
  for (const cv::Rect2d& b : boxes_px) {
    const double qx = (b.x + 0.5 * b.width - last_crop_.centre_px.x) * scale + kInstanceCentrePx;
    const double qy = (b.y + 0.5 * b.height - last_crop_.centre_px.y) * scale + kInstanceCentrePx;
    const int col = static_cast<int>(std::lround(CropPxToGrid(qx, score_size_)));
    const int row = static_cast<int>(std::lround(CropPxToGrid(qy, score_size_)));
    if (col < 0 || row < 0 || col >= score_size_ || row >= score_size_) continue;
    if (IoU(b, box()) > 0.3) continue;  // that is the target itself
    AddDistractor(
        Descriptor(last_features_, col, row,
                   static_cast<int>(std::lround(0.25 * b.width * scale / kFeatureStridePx)),
                   static_cast<int>(std::lround(0.25 * b.height * scale / kFeatureStridePx))));
  }
}

void FlowTrackPP::AddDistractor(const cv::Mat& descriptor) {
  // A near copy of a stored distractor refreshes it instead of taking another slot.
  for (cv::Mat& d : distractors_) {
    if (d.dot(descriptor) > 0.95) {
      d = descriptor;
      return;
    }
  }
  distractors_.push_back(descriptor);
  if (static_cast<int>(distractors_.size()) > options_.max_distractors) {
    distractors_.erase(distractors_.begin());
  }
}

void FlowTrackPP::Remember(const cv::Mat& gray, const cv::Mat& features, const Crop& crop) {
  if (options_.flow_frames == 0) return;
  memory_.push_back({gray, features, crop});
  while (static_cast<int>(memory_.size()) > options_.flow_frames) memory_.pop_front();
}

void FlowTrackPP::ClampState(const cv::Size& image) {
  centre_px_.x = std::clamp(centre_px_.x, 0.0, static_cast<double>(image.width));
  centre_px_.y = std::clamp(centre_px_.y, 0.0, static_cast<double>(image.height));
  size_px_.width = std::clamp(size_px_.width, kMinSizePx, static_cast<double>(image.width));
  size_px_.height = std::clamp(size_px_.height, kMinSizePx, static_cast<double>(image.height));
}

}  // namespace pantilt::perception
