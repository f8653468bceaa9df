// FlowTrack++ (paper Sec. II.D): NanoTrack v1 Siamese tracker with flow-guided feature
// aggregation, inference-time distractor suppression and the failure recovery of Algorithm 1.
#pragma once

#include <deque>
#include <memory>
#include <string>
#include <vector>

#include <opencv2/core.hpp>
#include <opencv2/video/tracking.hpp>

#include "pantilt/perception/appearance_model.h"
#include "pantilt/perception/detector.h"
#include "pantilt/perception/siamese.h"

namespace pantilt::perception {

enum class TrackerState {
  kTracking,   // normal local search
  kFailed,     // Algorithm 1 failure state: growing search, box held at the last good one
  kRecovered,  // the frame on which the failure state was left
};

const char* ToString(TrackerState state);

struct TrackResult {
  cv::Rect2d box_px;
  // S_t of Algorithm 1: the head's foreground probability at the chosen position times an
  // appearance gate in [0, 1] (see FlowTrackOptions::appearance_floor).
  double score = 0.0;
  double head_score = 0.0;  // the head's foreground probability alone
  // Similarity of the chosen window to the target: with the appearance model the weighted mix
  // of `feature_similarity` and `colour_similarity` over its learnt views, else the feature
  // cosine to the Init target.
  double appearance = 0.0;
  double feature_similarity = 0.0;
  double colour_similarity = 0.0;
  TrackerState state = TrackerState::kTracking;
};

// Defaults chosen on the real dev set (perception/README.md, ablation table): NanoTrack v3, and of
// the FlowTrack++ additions only Algorithm 1 recovery; the others lowered the mean AUC there and
// are off (the README says why for each).
struct FlowTrackOptions {
  NanoTrackVersion backbone = NanoTrackVersion::kV3;
  NanoTrackGraph graph = NanoTrackGraph::kFast;  // same function as the reference, faster
  std::string model_dir;  // empty: assets/models/nanotrack-<backbone>

  // Siamese branch (published NanoTrack settings).
  double context_amount = 0.5;
  double window_influence = 0.46;
  double penalty_k = 0.15;
  double size_lr = 0.39;

  // Smoothing of the image velocity that centres the next search (0: search where the target
  // was, as plain NanoTrack; 1: last displacement only).
  double velocity_smoothing = 0.0;
  // Centre the search on the median DIS flow of the target's pixels since the previous frame
  // (falls back on the smoothed velocity).
  bool flow_guided_search = false;

  // Flow aggregation: K stored frames (0 = plain NanoTrack), one stored every `flow_interval`.
  int flow_frames = 0;
  int flow_interval = 1;
  double attention_temperature = 0.2;  // softmax temperature on cosine similarity

  // Distractor suppression.
  bool suppress_distractors = false;
  int max_distractors = 8;
  double distractor_peak_ratio = 0.5;  // secondary peak kept when >= ratio x best score
  double distractor_min_score = 0.2;
  // Size learning rate multiplier for 10 frames after a distractor peak was seen.
  double distractor_size_lr_scale = 0.25;
  double distractor_penalty = 20.0;  // score x exp(-penalty x max(0, sim_distractor - sim_target))
  // Crossing look-alikes: while a distractor peak has been within `crossing_near_widths` target
  // widths of the target in the last 10 frames, the search centre coasts at the target's flow
  // velocity from before (the last frame with no distractor near), for at most
  // `crossing_max_coast_frames`. Two people overlapping mix their flow and the regressed box
  // spreads over both, so neither tells which of the two carries on the target's motion.
  double crossing_near_widths = 2.0;
  int crossing_max_coast_frames = 20;
  bool coast_crossings = false;

  // Appearance gate of S_t: similarity <= floor gives 0, >= full gives 1 (linear between). The
  // NanoTrack softmax alone stays near 0.9 on an occluder's edge and on other people; this gate
  // makes S_t fall.
  double appearance_floor = 0.5;
  double appearance_full = 0.8;
  // Online appearance model (appearance_model.h): S_t's similarity is taken over the learnt
  // views (backbone descriptor and body-part colours) instead of the Init descriptor alone. It
  // learns while S_t >= th_high and neither a distractor peak nor a re-identification rival has
  // been near for 10 frames.
  bool appearance_model = false;
  AppearanceOptions appearance;
  // Re-identification among candidates: up to `reid_candidates` local maxima of the penalised
  // score (>= reid_peak_ratio x the best) are compared with the model; each one's rank is its
  // penalised score x exp(-reid_strength x (best similarity - its similarity)).
  bool reidentify = false;
  int reid_candidates = 3;
  double reid_peak_ratio = 0.6;
  double reid_strength = 10.0;

  // Failure recovery (Algorithm 1).
  bool recovery = true;
  double th_low = 0.3;
  double th_high = 0.6;
  double growth_step = 0.5;    // s: search side grows by s x normal side per failed frame
  int max_tiles_per_side = 3;  // beyond this the tiles are enlarged (resized) instead
  double confirm_iou = 0.3;    // detector confirmation of a re-found person

  bool IsValid(std::string* error) const;
};

class FlowTrackPP final {
 public:
  // `confirm_detector` (optional, not owned, must outlive the tracker) must confirm a person
  // re-found while failed. Throws std::invalid_argument / std::runtime_error (missing models).
  explicit FlowTrackPP(const FlowTrackOptions& options, PersonDetector* confirm_detector = nullptr);

  // Throws std::invalid_argument for an empty or non-BGR frame, a zero-size or non-finite box,
  // or a box that does not overlap the image.
  void Init(const cv::Mat& bgr, const cv::Rect2d& box_px);
  // Throws std::logic_error before Init, std::invalid_argument for a bad frame.
  TrackResult Track(const cv::Mat& bgr);

  // Other people seen in the frame just tracked (e.g. detections other than the target): their
  // features join the distractor memory.
  void AddDistractors(const std::vector<cv::Rect2d>& boxes_px);

  bool initialized() const { return initialized_; }
  TrackerState state() const { return last_.state; }
  double score() const { return last_.score; }
  cv::Rect2d box() const;
  int distractor_count() const { return static_cast<int>(distractors_.size()); }
  int failed_frames() const { return failed_frames_; }

 private:
  struct Crop {
    cv::Point2d centre_px;
    double side_px = 0.0;
    double scale() const { return kInstanceSizePx / side_px; }
  };
  struct Memory {
    cv::Mat gray;      // full frame
    cv::Mat features;  // raw search features of its crop
    Crop crop;
  };
  struct Candidate {
    double score = -1.0;   // raw foreground probability at the chosen cell
    double pscore = -1.0;  // penalised score used for the choice
    double penalty = 0.0;
    double appearance = 0.0;   // similarity to the target (see TrackResult)
    double feature_similarity = 0.0, colour_similarity = 0.0, init_cosine = 0.0;
    double confidence = -1.0;  // S_t = score x appearance gate
    int rivals = 0;            // other candidates the re-identification compared it with
    int col = 0, row = 0;
    cv::Point2d centre_px;
    cv::Size2d size_px;
    cv::Mat descriptor;  // backbone descriptor of the target-sized window at the cell
    ColourSignature colour;
    cv::Rect2d box() const {
      return {centre_px.x - 0.5 * size_px.width, centre_px.y - 0.5 * size_px.height,
              size_px.width, size_px.height};
    }
  };

  double ContextSide() const;
  cv::Mat GreyIfUsed(const cv::Mat& bgr) const;  // empty when no DIS flow runs
  Candidate Choose(const cv::Mat& bgr, const HeadOutput& head, const cv::Mat& features,
                   const Crop& crop, bool with_window) const;
  // Fills the candidate's descriptor, similarities and S_t.
  void Describe(const cv::Mat& bgr, const cv::Mat& features, double tw, double th,
                Candidate* c) const;
  TrackResult Result(const Candidate& c, TrackerState state) const;
  cv::Mat Aggregate(const cv::Mat& gray, const Crop& crop, const cv::Mat& features);
  cv::Point2d PredictMotion(const cv::Mat& gray);
  TrackResult TrackNormal(const cv::Mat& bgr);
  TrackResult TrackFailed(const cv::Mat& bgr);
  bool Confirm(const cv::Mat& bgr, cv::Rect2d* box) const;
  void CollectPeaks(const HeadOutput& head, const cv::Mat& features, const Crop& crop,
                    const Candidate& best);
  void AddDistractor(const cv::Mat& descriptor);
  void Remember(const cv::Mat& gray, const cv::Mat& features, const Crop& crop);
  void ClampState(const cv::Size& image);

  FlowTrackOptions options_;
  PersonDetector* confirm_detector_;
  NanoTrackNets nets_;
  int score_size_;  // the backbone's score map side
  cv::Ptr<cv::DISOpticalFlow> flow_;
  cv::Mat window_;  // Hanning window, score_size_ x score_size_

  bool initialized_ = false;
  cv::Point2d centre_px_;
  cv::Point2d velocity_px_;
  cv::Mat previous_gray_;
  cv::Size2d size_px_;
  cv::Size image_size_;
  cv::Scalar pad_;
  cv::Mat template_features_;
  cv::Mat target_descriptor_;  // L2-normalised 48-vector
  std::vector<cv::Mat> distractors_;
  AppearanceModel appearance_;
  std::deque<Memory> memory_;
  int frame_index_ = 0;
  int last_distractor_frame_ = -1000;
  int last_near_distractor_frame_ = -1000;
  int last_rival_frame_ = -1000;  // last frame another score peak competed with the target
  cv::Point2d clear_velocity_px_;  // target flow per frame, smoothed, while no distractor is near
  cv::Point2d coast_anchor_px_;    // target centre on the last frame with no distractor near
  int coast_anchor_frame_ = 0;
  bool failure_state_ = false;
  int failed_frames_ = 0;
  TrackResult last_;
  cv::Mat last_features_;
  Crop last_crop_;
};

}  // namespace pantilt::perception
