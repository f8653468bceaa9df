#include "pantilt/control/estimation/person_height_estimator.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <memory>
#include <stdexcept>
#include <utility>
#include <vector>

#include <Eigen/Dense>
#include <Eigen/SparseCholesky>
#include <Eigen/SparseCore>
#include <ceres/ceres.h>

#include "internal/checks.h"
#include "internal/solver_logging.h"

namespace pantilt::control::estimation {
namespace {

using internal::PositiveFinite;


models::CameraMount Mount(const PersonHeightEstimator::Options& o) {
  return {o.mount_height_m, o.mount_offsets};
}

// Whitened reprojection residual of one window sample.
struct BoxResidual {
  HeightSample sample;
  double dt_s;  // sample time minus the window's reference time
  models::PinholeCamera camera;
  models::CameraMount mount;
  double inv_std_px;

  template <typename T>
  bool operator()(const T* height, const T* ground, const T* velocity, const T* offset,
                  T* residual) const {
    const T position[2] = {ground[0] + velocity[0] * dt_s, ground[1] + velocity[1] * dt_s};
    T predicted[3];
    if (!PredictBoxFeatures(camera, mount, sample.rig, height[0], position, offset[0],
                            predicted)) {
      return false;
    }
    const double measured[3] = {sample.u_px, sample.v_px, sample.v2_px};
    for (int i = 0; i < 3; ++i) residual[i] = (predicted[i] - T(measured[i])) * T(inv_std_px);
    return true;
  }
};

// The same with the person off the constant-velocity track by a per-sample deviation.
struct BoxResidualOffTrack {
  BoxResidual on_track;

  template <typename T>
  bool operator()(const T* height, const T* ground, const T* velocity, const T* offset,
                  const T* deviation, T* residual) const {
    const T position[2] = {ground[0] + deviation[0], ground[1] + deviation[1]};
    return on_track(height, position, velocity, offset, residual);
  }
};

// Random-walk velocity for the deviations: their second difference, whitened.
struct PathSmoothness {
  double dt_a_s, dt_b_s;
  double inv_std;

  template <typename T>
  bool operator()(const T* q0, const T* q1, const T* q2, T* residual) const {
    for (int i = 0; i < 2; ++i) {
      residual[i] = ((q2[i] - q1[i]) / T(dt_b_s) - (q1[i] - q0[i]) / T(dt_a_s)) * T(inv_std);
    }
    return true;
  }
};

// The marginalised samples' prior, on the parameter blocks in the order of LinearPrior.
struct LinearPriorResidual {
  Eigen::Matrix<double, 6, 6> sqrt_info;
  Eigen::Matrix<double, 6, 1> mean;

  template <typename T>
  bool operator()(const T* height, const T* ground, const T* velocity, const T* offset,
                  T* residual) const {
    const T theta[6] = {height[0], ground[0], ground[1], velocity[0], velocity[1], offset[0]};
    for (int i = 0; i < 6; ++i) {
      residual[i] = T(0);
      for (int j = 0; j < 6; ++j) residual[i] += T(sqrt_info(i, j)) * (theta[j] - T(mean(j)));
    }
    return true;
  }
};

// A square root of a positive semi-definite information matrix (negative round-off clamped).
Eigen::Matrix<double, 6, 6> SqrtInformation(const Eigen::Matrix<double, 6, 6>& info) {
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix<double, 6, 6>> eig(
      0.5 * (info + info.transpose()));
  const Eigen::Matrix<double, 6, 1> d = eig.eigenvalues().cwiseMax(0.0).cwiseSqrt();
  return d.asDiagonal() * eig.eigenvectors().transpose();
}

template <int N>
struct GaussianPrior {
  Eigen::Matrix<double, N, 1> mean;
  double inv_std;

  template <typename T>
  bool operator()(const T* x, T* residual) const {
    for (int i = 0; i < N; ++i) residual[i] = (x[i] - T(mean(i))) * T(inv_std);
    return true;
  }
};

template <int N>
ceres::CostFunction* MakePrior(const Eigen::Matrix<double, N, 1>& mean, double std) {
  return new ceres::AutoDiffCostFunction<GaussianPrior<N>, N, N>(
      new GaussianPrior<N>{mean, 1.0 / std});
}

// How far the camera was from where it was in the other samples. Samples without a baseline
// carry no height information (one view does not fix it), and folding them into
// the linearised prior would only turn the curvature of the unobservable direction into false
// confidence.
double BaselineTo(const HeightSample& s, const std::deque<HeightSample>& a,
                  const std::deque<HeightSample>& b) {
  double best = 0.0;
  for (const auto* set : {&a, &b}) {
    for (const HeightSample& o : *set) {
      best = std::max(best, std::hypot(o.rig.x_m - s.rig.x_m, o.rig.y_m - s.rig.y_m));
    }
  }
  return best;
}

// The robust weight rho'(s) of a whitened squared residual s, for counting outliers.
double RobustWeight(RobustLoss loss, double scale, double s) {
  const double c2 = scale * scale;
  if (loss == RobustLoss::kCauchy) return 1.0 / (1.0 + s / c2);
  return s <= c2 ? 1.0 : scale / std::sqrt(s);
}

// The leverage h of each box residual row at the solution: the share of the row's own noise
// that the fit absorbs (a linearised least-squares residual has variance sigma^2 (1 - h)). With
// the per-sample path deviations the fit spends a good part of each sample's three rows, so the
// raw residuals read the noise low; dividing each by sqrt(1 - h) undoes that. Rows in the order
// of `boxes`, three per block; empty when the Jacobian cannot be had.
Eigen::VectorXd BoxRowLeverages(ceres::Problem& problem,
                                const std::vector<ceres::ResidualBlockId>& boxes) {
  ceres::Problem::EvaluateOptions evaluate;
  std::vector<double*> blocks;
  problem.GetParameterBlocks(&blocks);
  for (double* b : blocks) {
    if (!problem.IsParameterBlockConstant(b)) evaluate.parameter_blocks.push_back(b);
  }
  std::vector<ceres::ResidualBlockId> all;
  problem.GetResidualBlocks(&all);
  evaluate.residual_blocks = boxes;
  for (ceres::ResidualBlockId id : all) {
    if (std::find(boxes.begin(), boxes.end(), id) == boxes.end()) {
      evaluate.residual_blocks.push_back(id);
    }
  }
  ceres::CRSMatrix crs;
  if (!problem.Evaluate(evaluate, nullptr, nullptr, nullptr, &crs)) return {};
  const Eigen::Map<const Eigen::SparseMatrix<double, Eigen::RowMajor, int>> j(
      crs.num_rows, crs.num_cols, static_cast<Eigen::Index>(crs.values.size()), crs.rows.data(),
      crs.cols.data(), crs.values.data());
  // The information matrix is an arrowhead (the six global unknowns) around the path's band: a
  // sparse Cholesky P A P^T = L L^T costs a tenth of a dense one, and h_i = |L^-1 P j_i|^2.
  const Eigen::SparseMatrix<double> information = j.transpose() * j;
  const Eigen::SimplicialLLT<Eigen::SparseMatrix<double>> llt(information);
  if (llt.info() != Eigen::Success) return {};
  const auto box_rows = static_cast<Eigen::Index>(3 * boxes.size());
  Eigen::MatrixXd solved =
      llt.permutationP() * Eigen::MatrixXd(j.topRows(box_rows)).transpose();
  llt.matrixL().solveInPlace(solved);
  return solved.colwise().squaredNorm().transpose();
}

ceres::LossFunction* MakeLoss(RobustLoss loss, double scale) {
  if (loss == RobustLoss::kCauchy) return new ceres::CauchyLoss(scale);
  return new ceres::HuberLoss(scale);
}

std::optional<models::HeightConstraint> ConstraintFor(double height_m, double mount_height_m) {
  models::PersonBody body;
  body.height_m = height_m;
  const double above_centre_m = body.centre_height_m() - mount_height_m;
  const double above_head_m = body.head_height_m() - mount_height_m;
  if (!(above_centre_m > 0.0 && above_head_m > 0.0)) return std::nullopt;
  models::HeightConstraint c;
  c.lambda1_per_m = 1.0 / above_centre_m;
  c.lambda2_per_m = 1.0 / above_head_m;
  return c;
}

bool FiniteSample(const HeightSample& s) {
  return std::isfinite(s.t_s) && std::isfinite(s.u_px) && std::isfinite(s.v_px) &&
         std::isfinite(s.v2_px) && std::isfinite(s.rig.x_m) && std::isfinite(s.rig.y_m) &&
         std::isfinite(s.rig.theta_rad) && std::isfinite(s.rig.alpha_rad) &&
         std::isfinite(s.rig.beta_rad);
}

}  // namespace

bool PersonHeightEstimator::Options::IsValid(std::string* error) const {
  auto fail = [error](const std::string& why) {
    if (error != nullptr) *error = why;
    return false;
  };
  std::string why;
  if (!camera.IsValid(&why)) return fail("camera: " + why);
  if (!PositiveFinite(mount_height_m)) return fail("mount_height_m must be > 0");
  if (!mount_offsets.IsValid(&why)) return fail("mount offsets: " + why);
  if (!PositiveFinite(min_height_m) || !(max_height_m > min_height_m) ||
      !std::isfinite(max_height_m)) {
    return fail("need 0 < min_height_m < max_height_m");
  }
  if (!(prior_height_m >= min_height_m && prior_height_m <= max_height_m)) {
    return fail("prior_height_m must lie within [min_height_m, max_height_m]");
  }
  if (!PositiveFinite(prior_height_std_m)) return fail("prior_height_std_m must be > 0");
  if (!PositiveFinite(pixel_std_px)) return fail("pixel_std_px must be > 0");
  if (!(std::isfinite(max_pixel_std_px) && max_pixel_std_px >= pixel_std_px)) {
    return fail("max_pixel_std_px must be >= pixel_std_px");
  }
  if (!PositiveFinite(loss_scale)) return fail("loss_scale must be > 0");
  if (!PositiveFinite(vertical_offset_prior_std_rad)) {
    return fail("vertical_offset_prior_std_rad must be > 0");
  }
  if (!(std::isfinite(vertical_offset_prior_mean_rad) &&
        std::abs(vertical_offset_prior_mean_rad) <= 0.2)) {
    return fail("vertical_offset_prior_mean_rad must lie within [-0.2, 0.2]");
  }
  if (!PositiveFinite(velocity_prior_std_mps)) return fail("velocity_prior_std_mps must be > 0");
  if (!PositiveFinite(window_s)) return fail("window_s must be > 0");
  if (!(std::isfinite(sample_period_s) && sample_period_s >= 0.0)) {
    return fail("sample_period_s must be >= 0");
  }
  if (!(std::isfinite(solve_period_s) && solve_period_s >= 0.0)) {
    return fail("solve_period_s must be >= 0");
  }
  if (max_iterations < 1) return fail("max_iterations must be >= 1");
  if (!(std::isfinite(min_half_height_px) && min_half_height_px >= 0.0)) {
    return fail("min_half_height_px must be >= 0");
  }
  if (!PositiveFinite(confident_std_m)) return fail("confident_std_m must be > 0");
  if (!PositiveFinite(confident_std_fraction)) return fail("confident_std_fraction must be > 0");
  if (!(model_error_std_fraction >= 0.0 && model_error_std_fraction < 1.0)) {
    return fail("model_error_std_fraction must lie in [0, 1)");
  }
  if (!(std::isfinite(min_baseline_m) && min_baseline_m >= 0.0)) {
    return fail("min_baseline_m must be >= 0");
  }
  if (min_samples < 1) return fail("min_samples must be >= 1");
  if (!(max_outlier_fraction >= 0.0 && max_outlier_fraction <= 1.0)) {
    return fail("max_outlier_fraction must lie in [0, 1]");
  }
  if (!(std::isfinite(box_latency_s) && box_latency_s >= 0.0 && box_latency_s < 0.5)) {
    return fail("box_latency_s must lie in [0, 0.5)");
  }
  if (!(std::isfinite(person_position_process_std_m_per_sqrt_s) &&
        person_position_process_std_m_per_sqrt_s >= 0.0 &&
        std::isfinite(person_velocity_process_std_mps_per_sqrt_s) &&
        person_velocity_process_std_mps_per_sqrt_s >= 0.0)) {
    return fail("person process noise must be finite and >= 0");
  }
  if (!PositiveFinite(path_velocity_random_walk_std_mps_per_sqrt_s)) {
    return fail("path_velocity_random_walk_std_mps_per_sqrt_s must be > 0");
  }
  if (!PositiveFinite(reset_after_lost_s)) return fail("reset_after_lost_s must be > 0");
  return true;
}

PersonHeightEstimator::PersonHeightEstimator(const Options& options) : options_(options) {
  std::string error;
  if (!options_.IsValid(&error)) throw std::invalid_argument("person height estimator: " + error);
  internal::RouteSolverLoggingToSpdlog();
  Reset();
}

void PersonHeightEstimator::Reset() {
  window_.clear();
  dropped_.clear();
  rig_history_.clear();
  prior_ = LinearPrior{};
  prior_baseline_m_ = 0.0;
  last_solution_.reset();
  last_sample_t_s_.reset();
  last_solve_t_s_.reset();
  last_valid_t_s_.reset();
  pixel_std_px_ = options_.pixel_std_px;
  estimate_ = HeightEstimate{};
  estimate_.pixel_std_px = pixel_std_px_;
  estimate_.height_m = options_.prior_height_m;
  estimate_.height_std_m = options_.prior_height_std_m;
  estimate_.vertical_offset_px = options_.camera.fy_px * options_.vertical_offset_prior_mean_rad;
  estimate_.vertical_offset_std_px = options_.camera.fy_px * options_.vertical_offset_prior_std_rad;
  estimate_.accepted_height_m = options_.prior_height_m;
  estimate_.constraint = ConstraintFor(options_.prior_height_m, options_.mount_height_m);
}

const HeightEstimate& PersonHeightEstimator::Update(const Observation& obs) {
  if (!std::isfinite(obs.t_s)) return estimate_;
  const double t = obs.t_s;
  HeightSample sample;
  sample.t_s = t;
  sample.u_px = obs.u_px;
  sample.v_px = obs.v_px;
  sample.v2_px = obs.v2_px;
  sample.rig.x_m = obs.odom_x_m;
  sample.rig.y_m = obs.odom_y_m;
  sample.rig.theta_rad = obs.odom_theta_rad;
  sample.rig.alpha_rad = obs.alpha_rad;
  sample.rig.beta_rad = obs.beta_rad;
  rig_history_.push_back(sample);
  while (rig_history_.size() > 2 && rig_history_[1].t_s < t - options_.box_latency_s - 0.5) {
    rig_history_.pop_front();
  }
  if (options_.box_latency_s > 0.0) {
    sample.t_s = t - options_.box_latency_s;
    if (!RigAt(sample.t_s, &sample.rig)) sample.t_s = std::numeric_limits<double>::quiet_NaN();
  }
  const bool usable = obs.valid && FiniteSample(sample);
  if (usable) {
    last_valid_t_s_ = t;
  } else if (last_valid_t_s_ && t - *last_valid_t_s_ > options_.reset_after_lost_s) {
    // Whoever the tracker finds next may be someone else: keep only what the lead latched.
    const double accepted = estimate_.accepted_height_m;
    const bool ever = estimate_.ever_confident;
    Reset();
    estimate_.accepted_height_m = accepted;
    estimate_.ever_confident = ever;
  }
  const bool sample_due =
      !last_sample_t_s_ || t - *last_sample_t_s_ >= options_.sample_period_s - 1e-9;
  if (usable && sample_due && AddSample(sample)) last_sample_t_s_ = t;
  DropOlderThan(t - options_.window_s);
  const bool solve_due =
      !last_solve_t_s_ || t - *last_solve_t_s_ >= options_.solve_period_s - 1e-9;
  if (solve_due && !window_.empty()) {
    Solve();
    last_solve_t_s_ = t;
  }
  return estimate_;
}

bool PersonHeightEstimator::AddSample(const HeightSample& sample) {
  if (!FiniteSample(sample)) return false;
  if (!(sample.v_px - sample.v2_px >= options_.min_half_height_px)) return false;
  if (!window_.empty() && !(sample.t_s > window_.back().t_s)) return false;
  window_.push_back(sample);
  DropOlderThan(sample.t_s - options_.window_s);
  return true;
}

void PersonHeightEstimator::DropOlderThan(double t_s) {
  while (!window_.empty() && window_.front().t_s < t_s) {
    if (options_.marginalize) dropped_.push_back(window_.front());
    window_.pop_front();
  }
}

// Moves the prior to another reference time: the ground position is re-expressed along the
// velocity, and the position and velocity information decays by their random walks.
void PersonHeightEstimator::MovePrior(double t_ref_s) {
  if (!prior_.active || t_ref_s == prior_.t_ref_s) return;
  const double dt = t_ref_s - prior_.t_ref_s;
  // theta_old = T theta_new: ground_old = ground_new - velocity * dt.
  Eigen::Matrix<double, 6, 6> T = Eigen::Matrix<double, 6, 6>::Identity();
  T(1, 3) = T(2, 4) = -dt;
  Eigen::Matrix<double, 6, 6> T_inv = Eigen::Matrix<double, 6, 6>::Identity();
  T_inv(1, 3) = T_inv(2, 4) = dt;
  const Eigen::Matrix<double, 6, 6> S = prior_.sqrt_info * T;
  prior_.mean = T_inv * prior_.mean;
  prior_.linearization = T_inv * prior_.linearization;
  Eigen::Matrix<double, 6, 6> info = S.transpose() * S;
  if (dt > 0.0) {
    // Woodbury on the diffusing block: (info^-1 + G Q G^T)^-1, well defined for a singular info.
    const double qp = options_.person_position_process_std_m_per_sqrt_s;
    const double qv = options_.person_velocity_process_std_mps_per_sqrt_s;
    Eigen::Matrix<double, 6, 4> G = Eigen::Matrix<double, 6, 4>::Zero();
    G.block<4, 4>(1, 0).setIdentity();
    Eigen::Vector4d q(qp * qp * dt, qp * qp * dt, qv * qv * dt, qv * qv * dt);
    q = q.cwiseMax(1e-12);
    const Eigen::Matrix4d inner =
        Eigen::Matrix4d(q.cwiseInverse().asDiagonal()) + G.transpose() * info * G;
    info -= info * G * inner.ldlt().solve(G.transpose() * info);
  }
  prior_.sqrt_info = SqrtInformation(info);
  prior_.t_ref_s = t_ref_s;
  if (!prior_.sqrt_info.allFinite() || !prior_.mean.allFinite()) prior_ = LinearPrior{};
}

// Folds the samples that left the window into the prior, linearised at the last solution with
// their robust weights there, then moves the prior to the new window's reference time.
void PersonHeightEstimator::Marginalize(double t_ref_s) {
  if (!dropped_.empty() && last_solution_) {
    const Solution& now = *last_solution_;
    const double t0 = last_solution_t_s_;
    MovePrior(t0);
    const Vector6d theta0 = prior_.active ? prior_.linearization : ToVector(now);
    std::vector<PriorRow> rows;
    if (prior_.active) {
      for (int i = 0; i < 6; ++i) {
        PriorRow row;
        row << prior_.sqrt_info.row(i), prior_.sqrt_info.row(i).dot(prior_.mean);
        rows.push_back(row);
      }
    }
    for (const HeightSample& s : dropped_) {
      const double baseline_m = BaselineTo(s, window_, dropped_);
      if (baseline_m < options_.min_baseline_m) continue;
      if (AppendLinearizedSample(s, t0, theta0, now, &rows)) {
        prior_baseline_m_ = std::max(prior_baseline_m_, baseline_m);
      }
    }
    if (!rows.empty()) FoldIntoPrior(rows, theta0, t0);
  }
  dropped_.clear();
  MovePrior(t_ref_s);
}

// Rows [J | J theta0 - r] of one sample, linearised at theta0 and scaled by its robust weight.
bool PersonHeightEstimator::AppendLinearizedSample(const HeightSample& s, double t0,
                                                   const Vector6d& theta0, const Solution& now,
                                                   std::vector<PriorRow>* rows) const {
  ceres::AutoDiffCostFunction<BoxResidual, 3, 1, 2, 2, 1> cost(new BoxResidual{
      s, s.t_s - t0, options_.camera, Mount(options_), 1.0 / pixel_std_px_});
  const Solution lin = FromVector(theta0);
  const double* params[4] = {&lin.height_m, lin.ground_m, lin.velocity_mps, &lin.offset_px};
  // cppcheck-suppress unassignedVariable ; Evaluate writes them through jacobians
  double r[3], jh[3], jg[6], jv[6], jb[3];
  double* jacobians[4] = {jh, jg, jv, jb};
  if (!cost.Evaluate(params, r, jacobians)) return false;
  // The robust weight from the current estimate, which knows best what is an outlier.
  const double* current[4] = {&now.height_m, now.ground_m, now.velocity_mps, &now.offset_px};
  double r_now[3];
  if (!cost.Evaluate(current, r_now, nullptr)) return false;
  const double s2 = r_now[0] * r_now[0] + r_now[1] * r_now[1] + r_now[2] * r_now[2];
  const double w = std::sqrt(RobustWeight(options_.loss, options_.loss_scale, s2));
  for (int i = 0; i < 3; ++i) {
    Eigen::Matrix<double, 1, 6> j;
    j << jh[i], jg[2 * i], jg[2 * i + 1], jv[2 * i], jv[2 * i + 1], jb[i];
    PriorRow row;
    row << w * j, w * (j.dot(theta0) - r[i]);
    rows->push_back(row);
  }
  return true;
}

void PersonHeightEstimator::FoldIntoPrior(const std::vector<PriorRow>& rows,
                                          const Vector6d& theta0, double t0) {
  Eigen::MatrixXd stacked(rows.size(), 7);
  for (std::size_t i = 0; i < rows.size(); ++i) stacked.row(i) = rows[i];
  const Eigen::MatrixXd a = stacked.leftCols(6);
  const Eigen::VectorXd c = stacked.col(6);
  LinearPrior next;
  next.active = true;
  next.t_ref_s = t0;
  next.sqrt_info = SqrtInformation(a.transpose() * a);
  // The least-squares point nearest the linearisation point: directions the samples never saw
  // keep its values (they carry no weight anyway).
  next.mean = theta0 + a.completeOrthogonalDecomposition().solve(c - a * theta0);
  next.linearization = theta0;
  if (next.sqrt_info.allFinite() && next.mean.allFinite()) prior_ = next;
}

PersonHeightEstimator::Vector6d PersonHeightEstimator::ToVector(const Solution& x) {
  Vector6d v;
  v << x.height_m, x.ground_m[0], x.ground_m[1], x.velocity_mps[0], x.velocity_mps[1],
      x.offset_px;
  return v;
}

PersonHeightEstimator::Solution PersonHeightEstimator::FromVector(const Vector6d& v) {
  return Solution{v(0), {v(1), v(2)}, {v(3), v(4)}, v(5)};
}

// From the newest box: the head-top ray met with the plane at the prior height.
PersonHeightEstimator::Solution PersonHeightEstimator::InitialGuess() const {
  const HeightSample& s = window_.back();
  const Eigen::Matrix3d r =
      models::WorldFromCameraRotation(s.rig.theta_rad, s.rig.alpha_rad, s.rig.beta_rad);
  const Eigen::Vector3d ray = r * Eigen::Vector3d((s.u_px - options_.camera.cx_px) /
                                                      options_.camera.fx_px,
                                                  (s.v2_px - options_.camera.cy_px) /
                                                      options_.camera.fy_px,
                                                  1.0);
  const double rise_m = options_.prior_height_m - options_.mount_height_m;
  const double horizontal = std::hypot(ray.x(), ray.y());
  double distance_m = 2.0;
  if (ray.z() > 1e-3 && horizontal > 1e-6) distance_m = rise_m * horizontal / ray.z();
  distance_m = std::clamp(distance_m, 0.5, 15.0);
  const Eigen::Vector2d direction =
      horizontal > 1e-6 ? Eigen::Vector2d(ray.x(), ray.y()) / horizontal
                        : Eigen::Vector2d(std::cos(s.rig.theta_rad + s.rig.alpha_rad),
                                          std::sin(s.rig.theta_rad + s.rig.alpha_rad));
  Solution g{};
  g.height_m = options_.prior_height_m;
  g.ground_m[0] = s.rig.x_m + distance_m * direction.x();
  g.ground_m[1] = s.rig.y_m + distance_m * direction.y();
  g.velocity_mps[0] = g.velocity_mps[1] = 0.0;
  g.offset_px = options_.camera.fy_px * options_.vertical_offset_prior_mean_rad;
  return g;
}

bool PersonHeightEstimator::SolveFrom(Solution* x, Spread* spread, int* outliers,
                                      double* residual_scale) const {
  const double t_ref = window_.back().t_s;
  ceres::Problem problem;
  const double inv_std = 1.0 / pixel_std_px_;
  std::vector<ceres::ResidualBlockId> boxes;
  // Per-sample deviations from the constant-velocity track (smooth_path only). The two newest
  // stay at zero: the track's position and velocity already say where the person is now.
  std::vector<std::array<double, 2>> deviation(window_.size(), {0.0, 0.0});
  for (std::size_t k = 0; k < window_.size(); ++k) {
    const HeightSample& s = window_[k];
    const BoxResidual on_track{s, s.t_s - t_ref, options_.camera, Mount(options_),
                               inv_std};
    ceres::LossFunction* loss = MakeLoss(options_.loss, options_.loss_scale);
    if (!options_.smooth_path) {
      boxes.push_back(problem.AddResidualBlock(
          new ceres::AutoDiffCostFunction<BoxResidual, 3, 1, 2, 2, 1>(new BoxResidual(on_track)),
          loss, &x->height_m, x->ground_m, x->velocity_mps, &x->offset_px));
      continue;
    }
    boxes.push_back(problem.AddResidualBlock(
        new ceres::AutoDiffCostFunction<BoxResidualOffTrack, 3, 1, 2, 2, 1, 2>(
            new BoxResidualOffTrack{on_track}),
        loss, &x->height_m, x->ground_m, x->velocity_mps, &x->offset_px, deviation[k].data()));
    if (k + 2 >= window_.size()) problem.SetParameterBlockConstant(deviation[k].data());
  }
  const double q = options_.path_velocity_random_walk_std_mps_per_sqrt_s;
  for (std::size_t k = 1; options_.smooth_path && k + 1 < window_.size(); ++k) {
    const double dt_a = window_[k].t_s - window_[k - 1].t_s;
    const double dt_b = window_[k + 1].t_s - window_[k].t_s;
    problem.AddResidualBlock(new ceres::AutoDiffCostFunction<PathSmoothness, 2, 2, 2, 2>(
                                 new PathSmoothness{dt_a, dt_b,
                                                    1.0 / (q * std::sqrt(0.5 * (dt_a + dt_b)))}),
                             nullptr, deviation[k - 1].data(), deviation[k].data(),
                             deviation[k + 1].data());
  }
  problem.AddResidualBlock(MakePrior<1>(Eigen::Matrix<double, 1, 1>(options_.prior_height_m),
                                        options_.prior_height_std_m),
                           nullptr, &x->height_m);
  problem.AddResidualBlock(
      MakePrior<1>(Eigen::Matrix<double, 1, 1>(options_.camera.fy_px *
                                               options_.vertical_offset_prior_mean_rad),
                   options_.camera.fy_px * options_.vertical_offset_prior_std_rad),
      nullptr, &x->offset_px);
  if (options_.estimate_velocity) {
    problem.AddResidualBlock(MakePrior<2>(Eigen::Vector2d::Zero(), options_.velocity_prior_std_mps),
                             nullptr, x->velocity_mps);
  } else {
    x->velocity_mps[0] = x->velocity_mps[1] = 0.0;
    problem.SetParameterBlockConstant(x->velocity_mps);
  }
  if (prior_.active) {
    problem.AddResidualBlock(new ceres::AutoDiffCostFunction<LinearPriorResidual, 6, 1, 2, 2, 1>(
                                 new LinearPriorResidual{prior_.sqrt_info, prior_.mean}),
                             nullptr, &x->height_m, x->ground_m, x->velocity_mps, &x->offset_px);
  }
  problem.SetParameterLowerBound(&x->height_m, 0, options_.min_height_m);
  problem.SetParameterUpperBound(&x->height_m, 0, options_.max_height_m);

  // A start where some sample is behind the camera would make Ceres give up at once (and log it):
  // let the caller try another start instead.
  double start_cost = 0.0;
  if (!problem.Evaluate(ceres::Problem::EvaluateOptions{}, &start_cost, nullptr, nullptr,
                        nullptr)) {
    return false;
  }

  ceres::Solver::Options solver_options;
  // The smooth path has two unknowns per sample, coupled only to their neighbours: sparse.
  solver_options.linear_solver_type =
      options_.smooth_path ? ceres::SPARSE_NORMAL_CHOLESKY : ceres::DENSE_QR;
  solver_options.max_num_iterations = options_.max_iterations;
  solver_options.logging_type = ceres::SILENT;
  solver_options.minimizer_progress_to_stdout = false;
  solver_options.num_threads = 1;
  ceres::Solver::Summary summary;
  ceres::Solve(solver_options, &problem, &summary);
  if (!summary.IsSolutionUsable() || !std::isfinite(x->height_m) ||
      !std::isfinite(x->ground_m[0]) || !std::isfinite(x->ground_m[1]) ||
      !std::isfinite(x->velocity_mps[0]) || !std::isfinite(x->velocity_mps[1]) ||
      !std::isfinite(x->offset_px)) {
    return false;
  }

  *outliers = 0;
  std::vector<double> abs_residuals;
  abs_residuals.reserve(3 * boxes.size());
  const Eigen::VectorXd leverage = BoxRowLeverages(problem, boxes);
  for (std::size_t b = 0; b < boxes.size(); ++b) {
    double r[3];
    if (!problem.EvaluateResidualBlock(boxes[b], false, nullptr, r, nullptr)) continue;
    const double s = r[0] * r[0] + r[1] * r[1] + r[2] * r[2];
    if (RobustWeight(options_.loss, options_.loss_scale, s) < 0.5) ++*outliers;
    for (int i = 0; i < 3; ++i) {
      const auto row = static_cast<Eigen::Index>(3 * b + i);
      const double h = row < leverage.size() ? std::clamp(leverage(row), 0.0, 0.9) : 0.0;
      abs_residuals.push_back(std::abs(r[i]) / std::sqrt(1.0 - h));
    }
  }
  // Robust scale of the leverage-corrected whitened residuals (1.4826 MAD: 1 for Gaussian noise
  // as assumed).
  *residual_scale = std::numeric_limits<double>::quiet_NaN();
  if (abs_residuals.size() >= 3 * static_cast<std::size_t>(options_.min_samples)) {
    auto mid = abs_residuals.begin() + static_cast<std::ptrdiff_t>(abs_residuals.size() / 2);
    std::nth_element(abs_residuals.begin(), mid, abs_residuals.end());
    *residual_scale = 1.4826 * *mid;
  }

  ceres::Covariance::Options cov_options;
  cov_options.algorithm_type = options_.smooth_path ? ceres::SPARSE_QR : ceres::DENSE_SVD;
  cov_options.num_threads = 1;
  ceres::Covariance covariance(cov_options);
  const std::vector<std::pair<const double*, const double*>> blocks = {
      {&x->height_m, &x->height_m}, {&x->offset_px, &x->offset_px}};
  double height_var = std::numeric_limits<double>::quiet_NaN();
  double offset_var = std::numeric_limits<double>::quiet_NaN();
  if (covariance.Compute(blocks, &problem)) {
    covariance.GetCovarianceBlock(&x->height_m, &x->height_m, &height_var);
    covariance.GetCovarianceBlock(&x->offset_px, &x->offset_px, &offset_var);
  }
  // Without a covariance the window says nothing we can trust: report the priors' spread.
  auto std_or = [](double var, double prior_std) {
    return std::isfinite(var) && var >= 0.0 ? std::sqrt(var) : prior_std;
  };
  spread->height_m = std_or(height_var, options_.prior_height_std_m);
  spread->offset_px =
      std_or(offset_var, options_.camera.fy_px * options_.vertical_offset_prior_std_rad);
  // Errors no residual shows (encoder quantisation, the latency interpolation, the walker model's
  // bias over a turn): a floor relative to the height.
  const double floor_m = options_.model_error_std_fraction * x->height_m;
  spread->height_m = std::hypot(spread->height_m, floor_m);
  const int dof = summary.num_residuals_reduced - summary.num_effective_parameters_reduced;
  if (options_.scale_std_by_residuals && dof > 0) {
    const double scale = std::sqrt(2.0 * summary.final_cost / dof);
    if (std::isfinite(scale) && scale > 1.0) {
      spread->height_m *= scale;
      spread->offset_px *= scale;
    }
  }
  return true;
}

bool PersonHeightEstimator::Solve() {
  if (window_.empty()) return false;
  const double t_ref = window_.back().t_s;
  Marginalize(t_ref);
  Spread spread;
  int outliers = 0;
  double residual_scale = std::numeric_limits<double>::quiet_NaN();
  bool ok = false;
  Solution x{};
  if (last_solution_) {
    // Warm start: carry the person along their velocity to the new reference time.
    x = *last_solution_;
    const double dt = t_ref - last_solution_t_s_;
    x.ground_m[0] += x.velocity_mps[0] * dt;
    x.ground_m[1] += x.velocity_mps[1] * dt;
    ok = SolveFrom(&x, &spread, &outliers, &residual_scale);
  }
  if (!ok) {
    x = InitialGuess();
    ok = SolveFrom(&x, &spread, &outliers, &residual_scale);
  }
  if (!ok) return false;
  last_solution_ = x;
  last_solution_t_s_ = t_ref;
  estimate_.pixel_std_px = pixel_std_px_;
  Publish(x, spread, outliers);
  if (options_.adapt_pixel_std && std::isfinite(residual_scale)) {
    // Halfway (in variance) towards what the residuals say, for the next solve.
    const double seen_px = pixel_std_px_ * residual_scale;
    pixel_std_px_ = std::clamp(std::sqrt(0.5 * (pixel_std_px_ * pixel_std_px_ + seen_px * seen_px)),
                               options_.pixel_std_px, options_.max_pixel_std_px);
  }
  return true;
}

// Linear interpolation of the recorded poses (headings and joint angles are continuous).
bool PersonHeightEstimator::RigAt(double t_s, models::RigPose<double>* rig) const {
  for (std::size_t i = 1; i < rig_history_.size(); ++i) {
    const HeightSample& a = rig_history_[i - 1];
    const HeightSample& b = rig_history_[i];
    if (t_s < a.t_s || t_s > b.t_s || !(b.t_s > a.t_s)) continue;
    const double w = (t_s - a.t_s) / (b.t_s - a.t_s);
    auto lerp = [w](double x, double y) { return x + w * (y - x); };
    rig->x_m = lerp(a.rig.x_m, b.rig.x_m);
    rig->y_m = lerp(a.rig.y_m, b.rig.y_m);
    rig->theta_rad = lerp(a.rig.theta_rad, b.rig.theta_rad);
    rig->alpha_rad = lerp(a.rig.alpha_rad, b.rig.alpha_rad);
    rig->beta_rad = lerp(a.rig.beta_rad, b.rig.beta_rad);
    return true;
  }
  return false;
}

double PersonHeightEstimator::Baseline() const {
  double best = 0.0;
  for (std::size_t i = 0; i < window_.size(); ++i) {
    for (std::size_t j = i + 1; j < window_.size(); ++j) {
      best = std::max(best, std::hypot(window_[i].rig.x_m - window_[j].rig.x_m,
                                       window_[i].rig.y_m - window_[j].rig.y_m));
    }
  }
  return best;
}

void PersonHeightEstimator::Publish(const Solution& x, const Spread& spread, int outliers) {
  const double height_std_m = spread.height_m;
  HeightEstimate& e = estimate_;
  e.solved = true;
  e.t_s = window_.back().t_s;
  e.height_m = x.height_m;
  e.height_std_m = height_std_m;
  e.vertical_offset_px = x.offset_px;
  e.vertical_offset_std_px = spread.offset_px;
  e.person_m = Eigen::Vector2d(x.ground_m[0], x.ground_m[1]);
  e.person_velocity_mps = Eigen::Vector2d(x.velocity_mps[0], x.velocity_mps[1]);
  e.baseline_m = std::max(Baseline(), prior_baseline_m_);
  e.samples = static_cast<int>(window_.size());
  e.outliers = outliers;
  ++e.solves;
  e.confident = height_std_m < options_.confident_std_m &&
                height_std_m < options_.confident_std_fraction * x.height_m &&
                e.baseline_m >= options_.min_baseline_m &&
                e.samples - outliers >= options_.min_samples &&
                outliers <= options_.max_outlier_fraction * e.samples;
  if (e.confident) {
    e.accepted_height_m = x.height_m;
    e.ever_confident = true;
  }
  const auto constraint = ConstraintFor(e.accepted_height_m, options_.mount_height_m);
  e.constraint = constraint;
}

}  // namespace pantilt::control::estimation
