#include "pantilt/control/estimation/estimating_controller.h"

#include <cmath>
#include <stdexcept>

namespace pantilt::control::estimation {

EstimatingController::EstimatingController(std::unique_ptr<Controller> inner,
                                           const Options& options)
    : inner_(std::move(inner)), options_(options), applied_height_m_(options.initial_height_m) {
  if (!inner_) throw std::invalid_argument("estimating controller: no inner controller");
  if (!(options_.reapply_tolerance_m >= 0.0)) {
    throw std::invalid_argument("estimating controller: reapply_tolerance_m must be >= 0");
  }
  if (options_.drift) drift_.emplace(*options_.drift);
  if (options_.height) height_.emplace(*options_.height);
}

Command EstimatingController::Compute(const Observation& obs) {
  std::array<double, 3> drift{Diagnostics::kNaN, Diagnostics::kNaN, Diagnostics::kNaN};
  double weight = Diagnostics::kNaN;
  if (drift_) {
    const DriftEstimate& d = drift_->Update(obs);
    if (d.initialized) drift = {d.drift_pxps(0), d.drift_pxps(1), d.drift_pxps(2)};
    if (options_.drift_feedforward) {
      // The estimator's weight withholds the drift while it is not to be trusted (README).
      const double w = d.initialized ? d.feedforward_weight : 0.0;
      weight = w;
      inner_->SetImageDrift({w * d.drift_pxps(0), w * d.drift_pxps(1), w * d.drift_pxps(2)});
    }
  }
  const HeightEstimate* h = height_ ? &height_->Update(obs) : nullptr;
  // Every confident estimate is taken (NaN applied: nothing taken yet).
  if (h != nullptr && h->ever_confident && h->constraint &&
      !(std::abs(h->accepted_height_m - applied_height_m_) <= options_.reapply_tolerance_m)) {
    // Both the controller and the drift filter's model take the confident height.
    if (inner_->SetHeightConstraint(*h->constraint)) {
      if (drift_) drift_->SetHeightConstraint(*h->constraint);
      applied_height_m_ = h->accepted_height_m;
    }
  }
  const Command cmd = inner_->Compute(obs);
  diagnostics_ = inner_->diagnostics();
  diagnostics_.drift_pxps = drift;
  diagnostics_.drift_weight = weight;
  if (h != nullptr) {
    diagnostics_.height_estimate_m = h->height_m;
    diagnostics_.height_std_m = h->height_std_m;
    diagnostics_.height_confident = h->confident;
    diagnostics_.height_applied_m = applied_height_m_;
  }
  return cmd;
}

void EstimatingController::Reset() {
  inner_->Reset();
  if (drift_) drift_->Reset();
  if (height_) height_->Reset();
  applied_height_m_ = options_.initial_height_m;
  diagnostics_ = Diagnostics{};
}

ParameterList EstimatingController::Parameters() const {
  ParameterList p = inner_->Parameters();
  p.push_back({"drift_feedforward", options_.drift_feedforward ? 1.0 : 0.0});
  p.push_back({"height_estimation", height_ ? 1.0 : 0.0});
  if (height_) {
    p.push_back({"height_prior_m", height_->options().prior_height_m});
    p.push_back({"height_prior_std_m", height_->options().prior_height_std_m});
  }
  return p;
}

}  // namespace pantilt::control::estimation
