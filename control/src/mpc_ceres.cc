// Ceres backend: the OCP (ocp.h) as a nonlinear least-squares problem in single shooting over
// the inputs. The state residuals of the whole horizon come from one forward simulation with
// per-stage Jet Jacobians chained into input sensitivities (O(N^2) small products, one
// simulation), instead of a whole-horizon autodiff that would redo the simulation per block.
// Input bounds hold through a box manifold (below) rather than Ceres parameter bounds: with
// bounds active, Ceres's projected Levenberg-Marquardt took 30-50 iterations where the same
// problem without bounds took 2-3. Where this transcription differs from the Ocp (no L1 slack
// price, increments as penalties) is listed in BackendDifferences() (ocp.h).
#include <algorithm>
#include <chrono>
#include <cmath>
#include <memory>
#include <stdexcept>
#include <vector>

#include <ceres/ceres.h>

#include "pantilt/control/mpc/ceres_costs.h"
#include "pantilt/control/mpc/mpc_solver.h"
#include "pantilt/control/mpc/multiple_shooting.h"
#include "pantilt/control/mpc/ocp.h"
#include "internal/solver_logging.h"

namespace pantilt::control::mpc {
namespace {

using Clock = std::chrono::steady_clock;

// Per-solve data the cost functions read.
struct SolveData {
  MpcInput input;
};

constexpr int kStateResiduals = kNx + kNs;  // weighted state, soft-constraint penalty

class TrajectoryCost final : public ceres::CostFunction {
 public:
  TrajectoryCost(const MpcProblem& p, const MpcInput* input) : ocp_(p), input_(input) {
    for (int i = 0; i < kNs; ++i) sqrt_l2_(i) = std::sqrt(ocp_.soft()[i].l2);
    for (int k = 0; k < ocp_.N(); ++k) mutable_parameter_block_sizes()->push_back(kNu);
    set_num_residuals(kStateResiduals * ocp_.N());
  }

  bool Evaluate(double const* const* u, double* residuals, double** jacobians) const override {
    const int n = ocp_.N();
    // sens[j] = d x_k / d u_j for the current stage k.
    std::vector<Eigen::Matrix<double, kNx, kNu>> sens(n);
    Eigen::Matrix<double, kNx, kNx + kNu> jac;
    StateVec x = input_->x0;
    for (int k = 0; k < n; ++k) {
      const InputVec uk = Eigen::Map<const InputVec>(u[k]);
      x = ocp_.StepWithJacobian(x, uk, input_->image_drift_pxps,
                                jacobians != nullptr ? &jac : nullptr);
      if (!x.allFinite()) return false;
      const StateVec sqrt_q = ocp_.StateWeight(k + 1).cwiseSqrt();
      double* r = residuals + kStateResiduals * k;
      Eigen::Map<StateVec> state_rows(r);
      state_rows = sqrt_q.cwiseProduct(x);
      Eigen::Matrix<double, kNs, 1> dpen = Eigen::Matrix<double, kNs, 1>::Zero();
      for (int i = 0; i < kNs; ++i) {
        const SoftConstraint& sc = ocp_.soft()[i];
        const double price = sqrt_l2_(i) * std::sqrt(Ocp::SoftWeight(i, *input_));
        const double c = sc.Value(x);
        double v = 0.0;
        if (c > sc.upper) {
          v = c - sc.upper;
          dpen(i) = price;
        } else if (c < sc.lower) {
          v = sc.lower - c;
          dpen(i) = -price;
        }
        r[kNx + i] = price * v;
      }
      if (jacobians == nullptr) continue;
      const auto a = jac.leftCols<kNx>();
      for (int j = 0; j < k; ++j) sens[j] = (a * sens[j]).eval();
      sens[k] = jac.rightCols<kNu>();
      for (int j = 0; j < n; ++j) {
        if (jacobians[j] == nullptr) continue;
        Eigen::Map<Eigen::Matrix<double, kStateResiduals, kNu, Eigen::RowMajor>> block(
            jacobians[j] + kStateResiduals * kNu * k);
        if (j > k) {
          block.setZero();
          continue;
        }
        block.topRows<kNx>() = sqrt_q.asDiagonal() * sens[j];
        for (int i = 0; i < kNs; ++i) {
          block.row(kNx + i) = dpen(i) * ocp_.soft()[i].row * sens[j];
        }
      }
    }
    return true;
  }

 private:
  Ocp ocp_;
  const MpcInput* input_;
  Eigen::Matrix<double, kNs, 1> sqrt_l2_;
};

// R on u_k, S on u_k - u_{k-1}, and a smooth penalty on increments beyond accel * dt
// (the first increment is a parameter bound instead).
class InputStageCost final : public ceres::SizedCostFunction<3 * kNu, kNu, kNu> {
 public:
  InputStageCost(const InputVec& sqrt_r, const InputVec& sqrt_s, const InputVec& max_step,
                 double sqrt_penalty)
      : sqrt_r_(sqrt_r), sqrt_s_(sqrt_s), max_step_(max_step), sqrt_penalty_(sqrt_penalty) {}

  bool Evaluate(double const* const* p, double* residuals, double** jacobians) const override {
    const Eigen::Map<const InputVec> prev(p[0]);
    const Eigen::Map<const InputVec> u(p[1]);
    const InputVec du = u - prev;
    Eigen::Map<Eigen::Matrix<double, 3 * kNu, 1>> r(residuals);
    InputVec dpen;
    for (int j = 0; j < kNu; ++j) {
      r(j) = sqrt_r_(j) * u(j);
      r(kNu + j) = sqrt_s_(j) * du(j);
      const double excess = std::abs(du(j)) - max_step_(j);
      r(2 * kNu + j) = excess > 0.0 ? sqrt_penalty_ * excess : 0.0;
      dpen(j) = excess > 0.0 ? sqrt_penalty_ * (du(j) > 0.0 ? 1.0 : -1.0) : 0.0;
    }
    for (int b = 0; b < 2; ++b) {
      if (jacobians == nullptr || jacobians[b] == nullptr) continue;
      Eigen::Map<Eigen::Matrix<double, 3 * kNu, kNu, Eigen::RowMajor>> jb(jacobians[b]);
      const double sign = b == 0 ? -1.0 : 1.0;
      jb.setZero();
      if (b == 1) jb.topRows<kNu>() = sqrt_r_.asDiagonal();
      jb.middleRows<kNu>(kNu) = sign * sqrt_s_.asDiagonal().toDenseMatrix();
      jb.bottomRows<kNu>() = sign * dpen.asDiagonal().toDenseMatrix();
    }
    return true;
  }

 private:
  InputVec sqrt_r_, sqrt_s_, max_step_;
  double sqrt_penalty_;
};

// Stage 0: R on u_0 and S against the last applied command (data, not a parameter).
class FirstInputCost final : public ceres::SizedCostFunction<2 * kNu, kNu> {
 public:
  FirstInputCost(const InputVec& sqrt_r, const InputVec& sqrt_s, const SolveData* data)
      : sqrt_r_(sqrt_r), sqrt_s_(sqrt_s), data_(data) {}

  bool Evaluate(double const* const* p, double* residuals, double** jacobians) const override {
    const Eigen::Map<const InputVec> u(p[0]);
    Eigen::Map<Eigen::Matrix<double, 2 * kNu, 1>> r(residuals);
    r.head<kNu>() = sqrt_r_.cwiseProduct(u);
    r.tail<kNu>() = sqrt_s_.cwiseProduct(u - data_->input.last_u);
    if (jacobians != nullptr && jacobians[0] != nullptr) {
      Eigen::Map<Eigen::Matrix<double, 2 * kNu, kNu, Eigen::RowMajor>> j(jacobians[0]);
      j.topRows<kNu>() = sqrt_r_.asDiagonal();
      j.bottomRows<kNu>() = sqrt_s_.asDiagonal();
    }
    return true;
  }

 private:
  InputVec sqrt_r_, sqrt_s_;
  const SolveData* data_;
};

// Inputs as points of an open box: Plus moves along u = c + h tanh(theta), so every iterate
// stays strictly inside [lo, hi] and the optimizer sees no bound at all. An axis with lo == hi
// is frozen at that value.
class BoxManifold final : public ceres::Manifold {
 public:
  void SetBounds(const InputVec& lo, const InputVec& hi) {
    centre_ = 0.5 * (lo + hi);
    half_ = 0.5 * (hi - lo);
  }
  int AmbientSize() const override { return kNu; }
  int TangentSize() const override { return kNu; }

  bool Plus(const double* x, const double* delta, double* x_plus_delta) const override {
    for (int j = 0; j < kNu; ++j) {
      x_plus_delta[j] =
          Frozen(j) ? centre_(j) : centre_(j) + half_(j) * std::tanh(Theta(x, j) + delta[j]);
    }
    return true;
  }
  bool PlusJacobian(const double* x, double* jacobian) const override {
    Eigen::Map<Eigen::Matrix<double, kNu, kNu, Eigen::RowMajor>> j(jacobian);
    j.setZero();
    for (int i = 0; i < kNu; ++i) {
      if (Frozen(i)) continue;
      const double t = (x[i] - centre_(i)) / half_(i);
      j(i, i) = half_(i) * std::max(1.0 - t * t, 0.0);
    }
    return true;
  }
  bool Minus(const double* y, const double* x, double* y_minus_x) const override {
    for (int j = 0; j < kNu; ++j) y_minus_x[j] = Frozen(j) ? 0.0 : Theta(y, j) - Theta(x, j);
    return true;
  }
  bool MinusJacobian(const double* x, double* jacobian) const override {
    Eigen::Map<Eigen::Matrix<double, kNu, kNu, Eigen::RowMajor>> j(jacobian);
    j.setZero();
    for (int i = 0; i < kNu; ++i) {
      if (Frozen(i)) continue;
      const double t = (x[i] - centre_(i)) / half_(i);
      j(i, i) = 1.0 / (half_(i) * std::max(1.0 - t * t, 1e-12));
    }
    return true;
  }

  // A value strictly inside the box (tanh never reaches the edge).
  double Interior(int j, double v) const {
    if (Frozen(j)) return centre_(j);
    const double margin = 1e-6 * half_(j);
    return std::clamp(v, centre_(j) - half_(j) + margin, centre_(j) + half_(j) - margin);
  }

 private:
  bool Frozen(int j) const { return !(half_(j) > 1e-12); }
  double Theta(const double* x, int j) const {
    const double t = std::clamp((x[j] - centre_(j)) / half_(j), -1.0 + 1e-15, 1.0 - 1e-15);
    return std::atanh(t);
  }

  InputVec centre_ = InputVec::Zero();
  InputVec half_ = InputVec::Ones();
};

class CeresSolver final : public MpcSolver {
 public:
  CeresSolver(const MpcProblem& problem, const MpcSolverOptions& options)
      : ocp_(problem), options_(options) {
    std::string error;
    if (!options_.IsValid(problem.limits.control_period_s, &error)) {
      throw std::invalid_argument("mpc solver: " + error);
    }
    deadline_s_ = EffectiveDeadline_s(options_, problem.limits.control_period_s);
    cold_start_deadline_s_ =
        EffectiveDeadline_s(options_, problem.limits.control_period_s, /*cold_start=*/true);
    internal::RouteSolverLoggingToSpdlog();
    Build();
  }

  MpcSolution Solve(const MpcInput& input) override {
    const auto start = Clock::now();
    data_.input = input;
    const int n = ocp_.N();
    InputVec lo0, hi0;
    ocp_.FirstInputBounds(input.last_u, &lo0, &hi0);
    first_box_.SetBounds(lo0, hi0);
    StartPoint();
    ceres::Solver::Options so = solver_options_;
    so.max_solver_time_in_seconds = first_solve_ ? cold_start_deadline_s_ : deadline_s_;
    first_solve_ = false;
    // The trust region is warm started too: from the default huge radius the first few
    // Gauss-Newton-like steps are rejected, which with a small iteration cap can leave the
    // inputs where they started, period after period.
    so.initial_trust_region_radius = radius_;
    // A cold start is far from the optimum; the deadline still bounds it.
    if (!(options_.warm_start && have_solution_)) {
      so.max_num_iterations = std::max(so.max_num_iterations, kColdStartIterations);
    }
    ceres::Solver::Summary summary;
    ceres::Solve(so, problem_.get(), &summary);
    if (!summary.iterations.empty()) {
      radius_ = std::clamp(4.0 * summary.iterations.back().trust_region_radius, 1e-2,
                           kInitialRadius);
    }

    MpcSolution sol;
    sol.iterations = static_cast<int>(summary.iterations.size()) - 1;
    sol.status = Classify(summary);
    have_solution_ = sol.status != SolveStatus::kFailed;
    if (have_solution_) {
      sol.inputs.resize(n);
      for (int k = 0; k < n; ++k) sol.inputs[k] = Eigen::Map<const InputVec>(Block(k));
      sol.cost = ocp_.Cost(input, sol.inputs, &sol.states, &sol.max_slack);
      if (!std::isfinite(sol.cost)) {
        sol.status = SolveStatus::kFailed;
        have_solution_ = false;
      }
    }
    sol.solve_ms = std::chrono::duration<double, std::milli>(Clock::now() - start).count();
    return sol;
  }

  void Reset() override {
    have_solution_ = false;
    first_solve_ = true;
    radius_ = kInitialRadius;
  }
  std::string name() const override { return "ceres"; }
  const MpcProblem& problem() const override { return ocp_.problem(); }

 private:
  double* Block(int k) { return params_.data() + kNu * k; }

  void Build() {
    const int n = ocp_.N();
    params_.assign(kNu * n, 0.0);
    ceres::Problem::Options po;
    po.manifold_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
    problem_ = std::make_unique<ceres::Problem>(po);
    const InputVec sqrt_r = ocp_.input_weight().cwiseSqrt();
    const InputVec sqrt_s = ocp_.increment_weight().cwiseSqrt();
    const InputVec& max_rate = ocp_.max_rate();
    std::vector<double*> blocks;
    if (n > 0) blocks.reserve(static_cast<std::size_t>(n));
    for (int k = 0; k < n; ++k) blocks.push_back(Block(k));
    problem_->AddResidualBlock(new TrajectoryCost(ocp_.problem(), &data_.input), nullptr, blocks);
    problem_->AddResidualBlock(new FirstInputCost(sqrt_r, sqrt_s, &data_), nullptr, Block(0));
    for (int k = 1; k < n; ++k) {
      problem_->AddResidualBlock(MakeInputStageCost(ocp_.problem()).release(), nullptr, Block(k - 1),
                                 Block(k));
    }
    rate_box_.SetBounds(-max_rate, max_rate);
    problem_->SetManifold(Block(0), &first_box_);
    for (int k = 1; k < n; ++k) problem_->SetManifold(Block(k), &rate_box_);
    solver_options_.linear_solver_type = ceres::DENSE_NORMAL_CHOLESKY;
    solver_options_.trust_region_strategy_type = ceres::LEVENBERG_MARQUARDT;
    solver_options_.max_num_iterations = options_.ceres_max_iterations;
    solver_options_.function_tolerance = options_.tolerance;
    solver_options_.gradient_tolerance = 1e-3 * options_.tolerance;
    solver_options_.parameter_tolerance = 1e-8;
    solver_options_.num_threads = 1;
    solver_options_.minimizer_progress_to_stdout = options_.print_level > 0;
    solver_options_.logging_type =
        options_.print_level > 0 ? ceres::PER_MINIMIZER_ITERATION : ceres::SILENT;
  }

  void StartPoint() {
    const int n = ocp_.N();
    if (options_.warm_start && have_solution_) {
      ShiftBlocks(params_.data(), params_.data(), 0, kNu, n,
                  data_.input.since_previous_s / ocp_.dt_s());
    } else {
      for (int k = 0; k < n; ++k) Eigen::Map<InputVec>(Block(k)) = data_.input.last_u;
    }
    // The manifolds' charts exist only strictly inside their boxes.
    for (int k = 0; k < n; ++k) {
      Eigen::Map<InputVec> u(Block(k));
      const BoxManifold& box = k == 0 ? first_box_ : rate_box_;
      for (int j = 0; j < kNu; ++j) u(j) = box.Interior(j, std::isfinite(u(j)) ? u(j) : 0.0);
    }
  }

  SolveStatus Classify(const ceres::Solver::Summary& s) const {
    if (!std::isfinite(s.final_cost)) return SolveStatus::kFailed;
    switch (s.termination_type) {
      case ceres::CONVERGENCE: return SolveStatus::kSolved;
      case ceres::NO_CONVERGENCE:
        return s.message.find("time") != std::string::npos ? SolveStatus::kDeadline
                                                           : SolveStatus::kCapped;
      default: return SolveStatus::kFailed;
    }
  }

  Ocp ocp_;
  MpcSolverOptions options_;
  SolveData data_;
  std::vector<double> params_;
  BoxManifold first_box_, rate_box_;  // outlive problem_, which refers to them
  std::unique_ptr<ceres::Problem> problem_;
  ceres::Solver::Options solver_options_;
  bool have_solution_ = false;
  double deadline_s_ = 0.0;
  double cold_start_deadline_s_ = 0.0;
  bool first_solve_ = true;  // since construction or Reset(): the cold start's own budget
  static constexpr double kInitialRadius = 1e4;  // Ceres's default
  static constexpr int kColdStartIterations = 30;
  double radius_ = kInitialRadius;
};

}  // namespace

std::unique_ptr<ceres::CostFunction> MakeTrajectoryCost(const MpcProblem& problem,
                                                        const MpcInput* input) {
  return std::make_unique<TrajectoryCost>(problem, input);
}

std::unique_ptr<ceres::CostFunction> MakeInputStageCost(const MpcProblem& p) {
  const Ocp ocp(p);
  return std::make_unique<InputStageCost>(ocp.input_weight().cwiseSqrt(),
                                          ocp.increment_weight().cwiseSqrt(), ocp.max_increment(),
                                          std::sqrt(CeresIncrementExcessL2(p)));
}

std::unique_ptr<MpcSolver> MakeCeresSolver(const MpcProblem& problem,
                                           const MpcSolverOptions& options) {
  return std::make_unique<CeresSolver>(problem, options);
}

}  // namespace pantilt::control::mpc
