#include "pantilt/control/estimation/image_drift_estimator.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

#include <Eigen/LU>
#include <ceres/jet.h>

#include "internal/checks.h"

namespace pantilt::control::estimation {
namespace {

using internal::PositiveFinite;

using Vector6d = Eigen::Matrix<double, 6, 1>;
using Matrix6d = Eigen::Matrix<double, 6, 6>;

bool AllFinite(const Eigen::MatrixXd& m) { return m.allFinite(); }


constexpr double kInnovationDof = 3.0;

// Weight of a new sample in an exponentially weighted mean with time constant tau_s.
double EwmaWeight(double dt_s, double tau_s) { return 1.0 - std::exp(-dt_s / tau_s); }

// The (1 - p) quantile of chi-square(k) / k, Wilson-Hilferty: chi2/k is nearly normal after a
// cube root, (chi2/k)^(1/3) ~ N(1 - 2/(9k), 2/(9k)); z is the standard normal quantile of 1 - p.
double ChiSquareMeanQuantile(double k, double z) {
  const double c = 2.0 / (9.0 * k);
  const double r = 1.0 - c + z * std::sqrt(c);
  return r * r * r;
}

}  // namespace

DriftInputs DriftInputsFrom(const Observation& obs, const models::ImageErrorModel& model) {
  DriftInputs in;
  in.e_px = Eigen::Vector3d(obs.u_px - model.camera.cx_px, obs.v_px - model.camera.cy_px,
                            obs.v_px - obs.v2_px - model.H_px);
  in.valid = obs.valid && in.e_px.allFinite();
  in.alpha_rad = obs.alpha_rad;
  in.beta_rad = obs.beta_rad;
  in.rates.V_r_mps = obs.base_speed_mps;
  in.rates.omega_r_radps = obs.base_yaw_rate_radps;
  in.rates.omega_alpha_radps = obs.alpha_rate_radps;
  in.rates.omega_beta_radps = obs.beta_rate_radps;
  return in;
}

bool ExplainedErrorRate(const models::ImageErrorModel& model, const Eigen::Vector3d& e_px,
                        double alpha_rad, double beta_rad,
                        const models::RigVelocity<double>& rates, Eigen::Vector3d* rate_pxps,
                        Eigen::Matrix3d* jacobian_per_s) {
  using Jet = ceres::Jet<double, 3>;
  models::ImageErrorState<Jet> s;
  s.e_u_px = Jet(e_px(0), 0);
  s.e_v_px = Jet(e_px(1), 1);
  s.e_v2_px = Jet(e_px(2), 2);
  s.alpha_rad = Jet(alpha_rad);
  s.beta_rad = Jet(beta_rad);
  models::RigVelocity<Jet> u;
  u.V_r_mps = Jet(rates.V_r_mps);
  u.omega_r_radps = Jet(rates.omega_r_radps);
  u.omega_alpha_radps = Jet(rates.omega_alpha_radps);
  u.omega_beta_radps = Jet(rates.omega_beta_radps);
  const Eigen::Matrix<Jet, 3, 1> r = model.ErrorRates(s, u);
  Eigen::Vector3d value;
  Eigen::Matrix3d jac;
  for (int i = 0; i < 3; ++i) {
    value(i) = r(i).a;
    jac.row(i) = r(i).v.transpose();
  }
  // eq10 breaks down when a tracked point is at or below the horizon (s <= 0): the depth is
  // then meaningless even where the numbers stay finite.
  const double y1 = e_px(1) / model.camera.fy_px;
  const double y2 = (e_px(1) - e_px(2) - model.H_px) / model.camera.fy_px;
  if (!(models::ElevationTerm(y1, beta_rad) > 0.0 && models::ElevationTerm(y2, beta_rad) > 0.0)) {
    return false;
  }
  if (!value.allFinite() || !jac.allFinite()) return false;
  *rate_pxps = value;
  if (jacobian_per_s != nullptr) *jacobian_per_s = jac;
  return true;
}

bool ImageDriftEstimator::Options::IsValid(std::string* error) const {
  auto fail = [error](const std::string& why) {
    if (error != nullptr) *error = why;
    return false;
  };
  std::string why;
  if (!model.camera.IsValid(&why)) return fail("camera: " + why);
  if (!model.height.IsValid(&why)) return fail("height constraint: " + why);
  if (!PositiveFinite(model.H_px)) return fail("H_px must be positive");
  if (!PositiveFinite(measurement_std_px)) return fail("measurement_std_px must be > 0");
  if (!(std::isfinite(error_process_std_px_per_sqrt_s) && error_process_std_px_per_sqrt_s >= 0)) {
    return fail("error_process_std_px_per_sqrt_s must be >= 0");
  }
  if (!PositiveFinite(drift_process_std_pxps_per_sqrt_s)) {
    return fail("drift_process_std_pxps_per_sqrt_s must be > 0");
  }
  if (!PositiveFinite(initial_drift_std_pxps)) return fail("initial_drift_std_pxps must be > 0");
  if (!std::isfinite(innovation_gate_chi2)) return fail("innovation_gate_chi2 must be finite");
  if (max_consecutive_rejections < 1) return fail("max_consecutive_rejections must be >= 1");
  if (!PositiveFinite(reset_after_lost_s)) return fail("reset_after_lost_s must be > 0");
  if (!PositiveFinite(max_step_s)) return fail("max_step_s must be > 0");
  if (!PositiveFinite(consistency_time_constant_s)) {
    return fail("consistency_time_constant_s must be > 0");
  }
  if (!(std::isfinite(noise_level_time_constant_s) &&
        noise_level_time_constant_s > consistency_time_constant_s)) {
    return fail("noise_level_time_constant_s must be finite and > consistency_time_constant_s");
  }
  if (!PositiveFinite(inconsistency_z)) return fail("inconsistency_z must be > 0");
  if (!(std::isfinite(max_process_noise_scale) && max_process_noise_scale >= 1.0)) {
    return fail("max_process_noise_scale must be >= 1");
  }
  if (!(std::isfinite(feedforward_ramp_s) && feedforward_ramp_s >= 0.0)) {
    return fail("feedforward_ramp_s must be >= 0");
  }
  if (!std::isfinite(feedforward_margin_horizon_s)) {
    return fail("feedforward_margin_horizon_s must be finite");
  }
  if (!std::isfinite(feedforward_max_size_ratio)) {
    return fail("feedforward_max_size_ratio must be finite");
  }
  if (!PositiveFinite(input_history_s)) return fail("input_history_s must be > 0");
  return true;
}

ImageDriftEstimator::ImageDriftEstimator(const Options& options) : options_(options) {
  std::string error;
  if (!options_.IsValid(&error)) throw std::invalid_argument("image drift estimator: " + error);
}

void ImageDriftEstimator::SetHeightConstraint(const models::HeightConstraint& height) {
  std::string error;
  if (!height.IsValid(&error)) throw std::invalid_argument("image drift estimator: " + error);
  options_.model.height = height;
}

void ImageDriftEstimator::Reset() {
  x_.setZero();
  P_.setZero();
  consecutive_rejections_ = 0;
  nis_fast_ = nis_slow_ = kInnovationDof;
  consistent_ = false;
  process_noise_scale_ = 1.0;
  estimate_ = DriftEstimate{};
}

namespace {

// The rig inputs at t_s, linear between the history's neighbours (the oldest or newest outside).
DriftInputs InputsAt(const std::deque<std::pair<double, DriftInputs>>& history, double t_s) {
  if (t_s <= history.front().first) return history.front().second;
  for (std::size_t k = 1; k < history.size(); ++k) {
    const auto& [t1, b] = history[k];
    if (t_s > t1) continue;
    const auto& [t0, a] = history[k - 1];
    const double s = t1 > t0 ? (t_s - t0) / (t1 - t0) : 1.0;
    auto mix = [s](double x, double y) { return x + s * (y - x); };
    DriftInputs in = b;
    in.alpha_rad = mix(a.alpha_rad, b.alpha_rad);
    in.beta_rad = mix(a.beta_rad, b.beta_rad);
    in.rates.V_r_mps = mix(a.rates.V_r_mps, b.rates.V_r_mps);
    in.rates.omega_r_radps = mix(a.rates.omega_r_radps, b.rates.omega_r_radps);
    in.rates.omega_alpha_radps = mix(a.rates.omega_alpha_radps, b.rates.omega_alpha_radps);
    in.rates.omega_beta_radps = mix(a.rates.omega_beta_radps, b.rates.omega_beta_radps);
    return in;
  }
  return history.back().second;
}

}  // namespace

const DriftEstimate& ImageDriftEstimator::Update(const Observation& observation) {
  const DriftInputs now = DriftInputsFrom(observation, options_.model);
  const double t_s = observation.t_s;
  if (!options_.date_boxes_by_age || !std::isfinite(t_s)) return Update(t_s, now);
  // A new run (time went back) or a gap: the history is not this rig's recent motion.
  if (!history_.empty() && !(t_s > history_.back().first &&
                             t_s - history_.back().first <= options_.max_step_s)) {
    history_.clear();
    last_filter_t_s_ = -std::numeric_limits<double>::infinity();
  }
  history_.emplace_back(t_s, now);
  while (history_.size() > 2 && history_.front().first < t_s - options_.input_history_s) {
    history_.pop_front();
  }
  if (now.valid && std::isfinite(observation.age_s) && observation.age_s >= 0.0) {
    last_age_s_ = std::min(observation.age_s, options_.input_history_s);
  }
  // Capture times are monotone; a box older than the last one seen only corrects.
  const double capture_t_s = std::max(t_s - last_age_s_, last_filter_t_s_);
  DriftInputs at_capture = InputsAt(history_, capture_t_s);
  at_capture.valid = now.valid;
  at_capture.e_px = now.e_px;
  last_filter_t_s_ = capture_t_s;
  return Update(capture_t_s, at_capture);
}

const DriftEstimate& ImageDriftEstimator::Update(double t_s, const DriftInputs& in) {
  if (!std::isfinite(t_s)) return estimate_;
  if (estimate_.initialized) {
    const double dt = t_s - last_t_s_;
    const bool lost_too_long = t_s - last_box_t_s_ > options_.reset_after_lost_s;
    if (!(dt >= 0.0) || dt > options_.max_step_s || lost_too_long) {
      Reset();
    } else if (dt > 0.0) {
      Predict(dt, in);
    }
  }
  estimate_.updated = false;
  if (in.valid) {
    // Too many rejections in a row restart the filter, as the first box does.
    if (!estimate_.initialized) {  // NOLINT(bugprone-branch-clone)
      Initialize(t_s, in);
    } else if (double nis = 0.0; Correct(in.e_px, &nis)) {
      last_box_t_s_ = t_s;
      consecutive_rejections_ = 0;
      estimate_.updated = true;
      UpdateConsistency(t_s, nis);
    } else if (++consecutive_rejections_ >= options_.max_consecutive_rejections) {
      Initialize(t_s, in);
    } else {
      // A gated box is an innovation far outside the bound: the model does not hold now.
      UpdateConsistency(t_s, options_.innovation_gate_chi2);
    }
  }
  last_inputs_ = in;
  last_t_s_ = t_s;
  Publish(t_s);
  // No box this step: nothing is fed forward. The drift is what the boxes said about the
  // person's image motion; without one, the limit layer's lost-target rules (their own
  // world-frame prediction, or points predicted from it) own the search, and a drift kept from
  // before the loss would be counted twice on the predicted points.
  if (!in.valid) estimate_.feedforward_weight = 0.0;
  return estimate_;
}

void ImageDriftEstimator::Initialize(double t_s, const DriftInputs& in) {
  x_.setZero();
  x_.head<3>() = in.e_px;
  P_.setZero();
  const double r = options_.measurement_std_px;
  const double d0 = options_.initial_drift_std_pxps;
  P_.diagonal() << r * r, r * r, r * r, d0 * d0, d0 * d0, d0 * d0;
  last_box_t_s_ = t_s;
  consecutive_rejections_ = 0;
  // The noise level is kept across a re-initialisation (it is the sensor's); the consistency
  // history is not (the filter starts afresh), so the feed-forward ramps in again from here.
  nis_fast_ = kInnovationDof;
  last_nis_t_s_ = t_s;
  consistent_ = true;
  consistent_since_s_ = t_s;
  process_noise_scale_ = 1.0;
  estimate_.initialized = true;
  estimate_.updated = true;
  estimate_.nis = 0.0;
}

double ImageDriftEstimator::ConsistencyBound(double dt_s) const {
  const double a = EwmaWeight(dt_s, options_.consistency_time_constant_s);
  // An EWMA of iid samples has the variance of a plain mean of (2 - a) / a samples.
  const double effective_samples = (2.0 - a) / a;
  return ChiSquareMeanQuantile(kInnovationDof * effective_samples, options_.inconsistency_z);
}

// The NIS of a consistent filter is chi-square(3) with mean 3 times the ratio of the true to the
// assumed noise variance. The long window learns that level; the short window's mean over it
// stays below ConsistencyBound unless the model stops holding (a walker stopping, starting or
// turning faster than the drift's random walk allows). Then the drift's process noise is scaled
// by the ratio (the level at which the innovations would be consistent again) and the
// feed-forward is withheld until the ratio is back below the bound.
void ImageDriftEstimator::UpdateConsistency(double t_s, double nis) {
  const double dt = std::max(t_s - last_nis_t_s_, 1e-6);
  last_nis_t_s_ = t_s;
  const double clipped = std::min(nis, options_.innovation_gate_chi2 > 0.0
                                           ? options_.innovation_gate_chi2
                                           : std::numeric_limits<double>::max());
  nis_fast_ += EwmaWeight(dt, options_.consistency_time_constant_s) * (clipped - nis_fast_);
  nis_slow_ += EwmaWeight(dt, options_.noise_level_time_constant_s) * (clipped - nis_slow_);
  const double ratio = nis_fast_ / std::max(nis_slow_, kInnovationDof);
  const bool consistent = ratio <= ConsistencyBound(dt);
  if (consistent && !consistent_) consistent_since_s_ = t_s;
  consistent_ = consistent;
  process_noise_scale_ =
      consistent ? 1.0 : std::clamp(ratio, 1.0, options_.max_process_noise_scale);
  estimate_.nis = nis;
}

// Heun's method over the step, using the rates measured at both ends, so that fast camera motion
// does not leak into the drift as discretisation error. The covariance uses the Euler Jacobian.
void ImageDriftEstimator::Predict(double dt, const DriftInputs& in) {
  const Eigen::Vector3d e = x_.head<3>();
  const Eigen::Vector3d d = x_.tail<3>();
  Eigen::Vector3d f0 = Eigen::Vector3d::Zero();
  Eigen::Matrix3d j0 = Eigen::Matrix3d::Zero();
  const bool model0 = ExplainedErrorRate(options_.model, e, last_inputs_.alpha_rad,
                                         last_inputs_.beta_rad, last_inputs_.rates, &f0, &j0);
  const Eigen::Vector3d e_euler = e + dt * (f0 + d);
  Eigen::Vector3d f1 = f0;
  if (!ExplainedErrorRate(options_.model, e_euler, in.alpha_rad, in.beta_rad, in.rates, &f1,
                          nullptr)) {
    f1 = f0;
  }
  const Eigen::Vector3d e_next = e + 0.5 * dt * (f0 + f1) + dt * d;
  Matrix6d F = Matrix6d::Identity();
  if (model0) F.topLeftCorner<3, 3>() += dt * j0;
  F.topRightCorner<3, 3>() = dt * Eigen::Matrix3d::Identity();
  Matrix6d Q = Matrix6d::Zero();
  const double qe = options_.error_process_std_px_per_sqrt_s;
  const double qd =
      options_.drift_process_std_pxps_per_sqrt_s * std::sqrt(process_noise_scale_);
  Q.diagonal() << qe * qe * dt, qe * qe * dt, qe * qe * dt, qd * qd * dt, qd * qd * dt,
      qd * qd * dt;
  const Matrix6d P_next = F * P_ * F.transpose() + Q;
  if (!e_next.allFinite() || !AllFinite(P_next)) {
    // Never let a non-finite model value in: keep the state, only grow the uncertainty.
    P_ += Q;
    return;
  }
  x_.head<3>() = e_next;
  P_ = 0.5 * (P_next + P_next.transpose());
}

bool ImageDriftEstimator::Correct(const Eigen::Vector3d& z, double* nis) {
  const Eigen::Vector3d innovation = z - x_.head<3>();
  const double r = options_.measurement_std_px;
  const Eigen::Matrix3d S = P_.topLeftCorner<3, 3>() + r * r * Eigen::Matrix3d::Identity();
  const Eigen::Matrix3d S_inv = S.inverse();
  if (!S_inv.allFinite()) return false;
  const double chi2 = innovation.dot(S_inv * innovation);
  *nis = chi2;
  if (options_.innovation_gate_chi2 > 0.0 && !(chi2 <= options_.innovation_gate_chi2)) {
    return false;
  }
  const Eigen::Matrix<double, 6, 3> K = P_.leftCols<3>() * S_inv;
  Matrix6d I_KH = Matrix6d::Identity();
  I_KH.leftCols<3>() -= K;
  // Joseph form: stays symmetric positive definite under round-off.
  const Matrix6d P_next =
      I_KH * P_ * I_KH.transpose() + (r * r) * K * K.transpose();
  const Vector6d x_next = x_ + K * innovation;
  if (!x_next.allFinite() || !AllFinite(P_next)) return false;
  x_ = x_next;
  P_ = 0.5 * (P_next + P_next.transpose());
  return true;
}

void ImageDriftEstimator::Publish(double t_s) {
  estimate_.t_s = t_s;
  if (!estimate_.initialized) {
    estimate_.error_px.setZero();
    estimate_.drift_pxps.setZero();
    estimate_.drift_covariance.setZero();
    estimate_.time_since_box_s = 0.0;
    estimate_.nis = 0.0;
    estimate_.nis_ratio = 1.0;
    estimate_.consistent = false;
    estimate_.process_noise_scale = 1.0;
    estimate_.feedforward_weight = 0.0;
    estimate_.consistency_weight = 0.0;
    estimate_.margin_weight = 0.0;
    estimate_.acquired = false;
    return;
  }
  estimate_.error_px = x_.head<3>();
  estimate_.drift_pxps = x_.tail<3>();
  estimate_.drift_covariance = P_.bottomRightCorner<3, 3>();
  estimate_.time_since_box_s = t_s - last_box_t_s_;
  estimate_.nis_ratio = nis_fast_ / std::max(nis_slow_, kInnovationDof);
  estimate_.consistent = consistent_;
  estimate_.process_noise_scale = process_noise_scale_;
  const double ramp = options_.feedforward_ramp_s;
  const double since = t_s - consistent_since_s_;
  estimate_.consistency_weight =
      !consistent_ ? 0.0 : (ramp > 0.0 ? std::clamp(since / ramp, 0.0, 1.0) : 1.0);
  estimate_.margin_weight =
      options_.feedforward_margin_horizon_s > 0.0
          ? FeedForwardMarginWeight(options_.model, estimate_.error_px, estimate_.drift_pxps,
                                    options_.feedforward_margin_horizon_s)
          : 1.0;
  const double kappa = options_.feedforward_max_size_ratio;
  const double size_ratio = (options_.model.H_px + estimate_.error_px(2)) / options_.model.H_px;
  estimate_.acquired = kappa <= 1.0 || (size_ratio <= kappa && size_ratio * kappa >= 1.0);
  estimate_.feedforward_weight =
      estimate_.acquired ? std::min(estimate_.consistency_weight, estimate_.margin_weight) : 0.0;
}

double FeedForwardMarginWeight(const models::ImageErrorModel& model, const Eigen::Vector3d& e_px,
                               const Eigen::Vector3d& drift_pxps, double horizon_s) {
  if (!e_px.allFinite() || !drift_pxps.allFinite() || !(horizon_s > 0.0)) return 0.0;
  const auto& cam = model.camera;
  // Image coordinates of the centre (u, v) and head top (v2), and their rate under -drift.
  const double u = cam.cx_px + e_px(0);
  const double v = cam.cy_px + e_px(1);
  const double v2 = v - (e_px(2) + model.H_px);
  const double rate_u = -drift_pxps(0);
  const double rate_v = -drift_pxps(1);
  const double rate_v2 = -(drift_pxps(1) - drift_pxps(2));
  auto cap = [horizon_s](double p, double rate, double size) {
    if (rate == 0.0) return 1.0;
    const double margin = rate > 0.0 ? size - p : p;
    if (!(margin > 0.0)) return 0.0;
    return std::min(1.0, margin / (std::abs(rate) * horizon_s));
  };
  return std::min({cap(u, rate_u, cam.width_px), cap(v, rate_v, cam.height_px),
                   cap(v2, rate_v2, cam.height_px)});
}

std::optional<Eigen::Vector3d> ServoDriftFeedForward(const models::ImageErrorModel& model,
                                                     const models::ImageErrorState<double>& state,
                                                     const Eigen::Vector3d& drift_pxps,
                                                     double min_abs_det) {
  if (!drift_pxps.allFinite()) return std::nullopt;
  const Eigen::Matrix3d m = model.InteractionMatrix(model.Coefficients(state));
  const double det = m.determinant();
  if (!(std::abs(det) >= min_abs_det)) return std::nullopt;
  const Eigen::Vector3d delta = -m.inverse() * drift_pxps;
  if (!delta.allFinite()) return std::nullopt;
  return delta;
}

}  // namespace pantilt::control::estimation
