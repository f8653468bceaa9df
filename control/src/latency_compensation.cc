#include "pantilt/control/latency_compensation.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace pantilt::control {
namespace {

using State = Eigen::Matrix<double, 5, 1>;

double WrapPi(double a) { return std::remainder(a, 2.0 * M_PI); }

State Rk4Step(const models::ImageErrorModel& model, const State& x,
              const models::RigVelocity<double>& u, double h_s) {
  auto f = [&](const State& s) {
    const models::ImageErrorState<double> e{s(0), s(1), s(2), s(3), s(4)};
    return model.StateDerivative(e, u);
  };
  const State k1 = f(x);
  const State k2 = f(x + 0.5 * h_s * k1);
  const State k3 = f(x + 0.5 * h_s * k2);
  const State k4 = f(x + h_s * k3);
  return x + h_s / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
}

// Integrates x over [t0, t1] at constant velocity u in steps of at most max_step_s.
State Integrate(const models::ImageErrorModel& model, State x, const models::RigVelocity<double>& u,
                double t0_s, double t1_s, double max_step_s) {
  const double span = t1_s - t0_s;
  if (!(span > 0.0)) return x;
  const int n = std::max(1, static_cast<int>(std::ceil(span / max_step_s - 1e-9)));
  for (int i = 0; i < n; ++i) x = Rk4Step(model, x, u, span / n);
  return x;
}

}  // namespace

MotionSample MotionSample::Of(const Observation& o) {
  return {o.t_s, o.alpha_rad, o.beta_rad, o.odom_x_m, o.odom_y_m, o.odom_theta_rad};
}

void MotionHistory::Add(const MotionSample& sample) {
  if (!samples_.empty() && !(sample.t_s > samples_.back().t_s)) return;
  samples_.push_back(sample);
  while (samples_.size() > 2 && samples_[1].t_s <= sample.t_s - keep_s_) samples_.pop_front();
}

models::RigVelocity<double> VelocityBetween(const MotionSample& a, const MotionSample& b) {
  const double dt = b.t_s - a.t_s;
  models::RigVelocity<double> v;
  if (!(dt > 0.0)) return v;
  const double dtheta = WrapPi(b.odom_theta_rad - a.odom_theta_rad);
  const double mid = a.odom_theta_rad + 0.5 * dtheta;
  const double dx = b.odom_x_m - a.odom_x_m, dy = b.odom_y_m - a.odom_y_m;
  v.V_r_mps = (dx * std::cos(mid) + dy * std::sin(mid)) / dt;
  v.omega_r_radps = dtheta / dt;
  v.omega_alpha_radps = (b.alpha_rad - a.alpha_rad) / dt;
  v.omega_beta_radps = (b.beta_rad - a.beta_rad) / dt;
  return v;
}

PredictedFeatures PredictFeatures(const models::ImageErrorModel& model,
                                  const MotionHistory& history, double u_px, double v_px,
                                  double v2_px, double capture_t_s, double now_t_s,
                                  double max_step_s) {
  PredictedFeatures out{u_px, v_px, v2_px, capture_t_s, true};
  const auto& h = history.samples();
  if (h.empty() || !(now_t_s > capture_t_s)) return out;
  if (h.size() < 2) {
    out.from_t_s = now_t_s;
    return out;
  }
  const double cx = model.camera.cx_px, cy = model.camera.cy_px;
  // Start: the capture, or the oldest sample when the capture is older than the history.
  const double t0 = std::clamp(capture_t_s, h.front().t_s, now_t_s);
  std::size_t i = 0;  // segment [h[i], h[i+1]] holds t0 (the last one extends to now)
  while (i + 2 < h.size() && h[i + 1].t_s <= t0) ++i;
  const MotionSample& a = h[i];
  const MotionSample& b = h[i + 1];
  const double w = std::clamp((t0 - a.t_s) / (b.t_s - a.t_s), 0.0, 1.0);
  State x;
  x << u_px - cx, v_px - cy, v_px - v2_px - model.H_px, a.alpha_rad + w * (b.alpha_rad - a.alpha_rad),
      a.beta_rad + w * (b.beta_rad - a.beta_rad);
  double t = t0;
  for (std::size_t k = i; k + 1 < h.size() && t < now_t_s; ++k) {
    const bool last = k + 2 == h.size();
    const double t_end = last ? now_t_s : std::min(h[k + 1].t_s, now_t_s);
    x = Integrate(model, x, VelocityBetween(h[k], h[k + 1]), t, t_end, max_step_s);
    t = std::max(t, t_end);
  }
  out.from_t_s = t0;
  out.ok = x.allFinite();
  if (!out.ok) return out;
  out.u_px = x(0) + cx;
  out.v_px = x(1) + cy;
  out.v2_px = out.v_px - x(2) - model.H_px;
  return out;
}

LatencyCompensatingController::LatencyCompensatingController(std::unique_ptr<Controller> inner,
                                                             const Options& options)
    : inner_(std::move(inner)), options_(options), history_(options.history_s) {
  if (!inner_) throw std::invalid_argument("LatencyCompensatingController: null controller");
  std::string why;
  if (!options_.model.height.IsValid(&why)) {
    throw std::invalid_argument("LatencyCompensatingController: " + why);
  }
  if (!(options_.history_s > 0.0)) {
    throw std::invalid_argument("LatencyCompensatingController: history_s must be positive");
  }
}

Command LatencyCompensatingController::Compute(const Observation& observation) {
  history_.Add(MotionSample::Of(observation));
  if (!observation.valid || !(observation.age_s > 0.0)) return inner_->Compute(observation);
  const PredictedFeatures p =
      PredictFeatures(options_.model, history_, observation.u_px, observation.v_px,
                      observation.v2_px, observation.t_s - observation.age_s, observation.t_s);
  if (!p.ok) return inner_->Compute(observation);  // outside the model: take the box as it is
  Observation now = observation;
  now.u_px = p.u_px;
  now.v_px = p.v_px;
  now.v2_px = p.v2_px;
  now.age_s = 0.0;
  return inner_->Compute(now);
}

void LatencyCompensatingController::Reset() {
  history_.Clear();
  inner_->Reset();
}

ParameterList LatencyCompensatingController::Parameters() const {
  ParameterList p = inner_->Parameters();
  p.emplace_back("latency_compensation", 1.0);
  return p;
}

bool LatencyCompensatingController::SetHeightConstraint(const models::HeightConstraint& h) {
  options_.model.height = h;
  return inner_->SetHeightConstraint(h);
}

}  // namespace pantilt::control
