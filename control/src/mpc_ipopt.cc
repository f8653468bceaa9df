// Ipopt backend: the multiple-shooting NLP through Ipopt's C++ TNLP, one IpoptApplication per
// solver, warm started from the previous primal-dual point shifted one stage.
#include <algorithm>
#include <chrono>
#include <mutex>
#include <stdexcept>
#include <vector>

#include <IpIpoptApplication.hpp>
#include <IpTNLP.hpp>

#include "pantilt/control/mpc/mpc_solver.h"
#include "pantilt/control/mpc/multiple_shooting.h"

namespace pantilt::control::mpc {
namespace {

using Ipopt::Index;
using Ipopt::Number;
using Clock = std::chrono::steady_clock;

// Sequential MUMPS keeps global state: one Ipopt solve at a time in the whole process.
std::mutex& IpoptMutex() {
  static std::mutex m;
  return m;
}

class MpcTnlp final : public Ipopt::TNLP {
 public:
  MpcTnlp(const MpcProblem& problem, HessianMode hessian, bool resimulate)
      : nlp_(problem, hessian), resimulate_(resimulate) {
    x_.resize(nlp_.num_variables());
    z_l_.resize(nlp_.num_variables());
    z_u_.resize(nlp_.num_variables());
    lambda_.resize(nlp_.num_constraints());
  }

  MultipleShootingNlp& nlp() { return nlp_; }

  // Prepares the start point; returns whether it is a warm start.
  bool Prepare(const MpcInput& input, double deadline_s, bool warm) {
    nlp_.SetInput(input);
    deadline_ = Clock::now() + std::chrono::duration_cast<Clock::duration>(
                                   std::chrono::duration<double>(deadline_s));
    deadline_hit_ = false;
    iterations_ = 0;
    warm_ = warm && have_solution_;
    if (warm_) {
      const double stages = input.since_previous_s / nlp_.problem().dt_s;
      std::vector<double> tmp(x_.size());
      nlp_.ShiftVariables(x_.data(), tmp.data(), stages);
      x_ = tmp;
      if (resimulate_) nlp_.Resimulate(x_.data());
      nlp_.ShiftVariables(z_l_.data(), tmp.data(), stages);
      z_l_ = tmp;
      nlp_.ShiftVariables(z_u_.data(), tmp.data(), stages);
      z_u_ = tmp;
      std::vector<double> lt(lambda_.size());
      nlp_.ShiftConstraintMultipliers(lambda_.data(), lt.data(), stages);
      lambda_ = lt;
    } else {
      nlp_.ColdStart(x_.data());
    }
    have_solution_ = false;
    return warm_;
  }

  void Forget() { have_solution_ = false; }
  bool deadline_hit() const { return deadline_hit_; }
  double mu() const { return mu_; }
  int iterations() const { return iterations_; }
  bool have_solution() const { return have_solution_; }
  const std::vector<double>& x() const { return x_; }

  bool get_nlp_info(Index& n, Index& m, Index& nnz_jac_g, Index& nnz_h_lag,
                    IndexStyleEnum& index_style) override {
    n = nlp_.num_variables();
    m = nlp_.num_constraints();
    nnz_jac_g = nlp_.jacobian_nonzeros();
    nnz_h_lag = nlp_.hessian_nonzeros();
    index_style = C_STYLE;
    return true;
  }

  bool get_bounds_info(Index, Number* x_l, Number* x_u, Index, Number* g_l,
                       Number* g_u) override {
    nlp_.Bounds(x_l, x_u, g_l, g_u);
    return true;
  }

  bool get_starting_point(Index n, bool init_x, Number* x, bool init_z, Number* z_L,
                          Number* z_U, Index m, bool init_lambda, Number* lambda) override {
    if (init_x) std::copy(x_.begin(), x_.begin() + n, x);
    if (init_z) {
      std::copy(z_l_.begin(), z_l_.begin() + n, z_L);
      std::copy(z_u_.begin(), z_u_.begin() + n, z_U);
    }
    if (init_lambda) std::copy(lambda_.begin(), lambda_.begin() + m, lambda);
    return true;
  }

  bool eval_f(Index, const Number* x, bool, Number& obj_value) override {
    obj_value = nlp_.Objective(x);
    return std::isfinite(obj_value);
  }

  bool eval_grad_f(Index, const Number* x, bool, Number* grad_f) override {
    nlp_.Gradient(x, grad_f);
    return true;
  }

  bool eval_g(Index, const Number* x, bool, Index m, Number* g) override {
    nlp_.Constraints(x, g);
    return AllFinite(g, m);
  }

  bool eval_jac_g(Index, const Number* x, bool, Index, Index nele_jac, Index* iRow,
                  Index* jCol, Number* values) override {
    if (values == nullptr) {
      nlp_.JacobianStructure(iRow, jCol);
      return true;
    }
    nlp_.JacobianValues(x, values);
    return AllFinite(values, nele_jac);
  }

  bool eval_h(Index, const Number* x, bool, Number obj_factor, Index, const Number* lambda,
              bool, Index nele_hess, Index* iRow, Index* jCol, Number* values) override {
    if (values == nullptr) {
      nlp_.HessianStructure(iRow, jCol);
      return true;
    }
    nlp_.HessianValues(x, obj_factor, lambda, values);
    return AllFinite(values, nele_hess);
  }

  void finalize_solution(Ipopt::SolverReturn, Index n, const Number* x, const Number* z_L,
                         const Number* z_U, Index m, const Number*, const Number* lambda,
                         Number, const Ipopt::IpoptData*,
                         Ipopt::IpoptCalculatedQuantities*) override {
    if (!AllFinite(x, n)) return;
    x_.assign(x, x + n);
    z_l_.assign(z_L, z_L + n);
    z_u_.assign(z_U, z_U + n);
    lambda_.assign(lambda, lambda + m);
    have_solution_ = true;
  }

  bool intermediate_callback(Ipopt::AlgorithmMode, Index iter, Number, Number, Number,
                             Number mu, Number, Number, Number, Number, Index,
                             const Ipopt::IpoptData*, Ipopt::IpoptCalculatedQuantities*) override {
    iterations_ = iter;
    mu_ = mu;
    if (Clock::now() > deadline_) {
      deadline_hit_ = true;
      return false;
    }
    return true;
  }

 private:
  static bool AllFinite(const Number* v, Index n) {
    for (Index i = 0; i < n; ++i) {
      if (!std::isfinite(v[i])) return false;
    }
    return true;
  }

  MultipleShootingNlp nlp_;
  bool resimulate_;
  std::vector<double> x_, z_l_, z_u_, lambda_;
  bool have_solution_ = false;
  bool warm_ = false;
  bool deadline_hit_ = false;
  int iterations_ = 0;
  double mu_ = 0.1;
  Clock::time_point deadline_;
};

class IpoptSolver final : public MpcSolver {
 public:
  IpoptSolver(const MpcProblem& problem, const MpcSolverOptions& options)
      : options_(options),
        tnlp_(new MpcTnlp(problem, options.hessian, options.resimulate_warm_start)),
        app_(IpoptApplicationFactory()) {
    std::string error;
    if (!options_.IsValid(problem.limits.control_period_s, &error)) {
      throw std::invalid_argument("mpc solver: " + error);
    }
    deadline_s_ = EffectiveDeadline_s(options_, problem.limits.control_period_s);
    cold_start_deadline_s_ =
        EffectiveDeadline_s(options_, problem.limits.control_period_s, /*cold_start=*/true);
    Configure();
  }

  MpcSolution Solve(const MpcInput& input) override {
    std::lock_guard<std::mutex> lock(IpoptMutex());
    const auto start = Clock::now();
    const bool warm =
        tnlp_->Prepare(input, first_solve_ ? cold_start_deadline_s_ : deadline_s_,
                       options_.warm_start);
    first_solve_ = false;
    app_->Options()->SetStringValue("warm_start_init_point", warm ? "yes" : "no");
    // From a shifted optimum the barrier starts almost at its final value; from an iterate a
    // deadline or the iteration cap cut short, at the value it had reached (a small mu there
    // stalls the next solve: measured, every later solve then missed its deadline too).
    app_->Options()->SetNumericValue("mu_init", warm ? next_warm_mu_ : 0.1);
    // Re-optimizing reuses the application, its options and the TNLP; MUMPS's symbolic
    // analysis is still redone in every solve (about 240 us at N = 20, a tenth of a typical
    // solve: MPC README, "A smaller KKT system").
    const Ipopt::ApplicationReturnStatus rs =
        optimized_once_ ? app_->ReOptimizeTNLP(tnlp_) : app_->OptimizeTNLP(tnlp_);
    optimized_once_ = true;
    MpcSolution sol;
    sol.iterations = tnlp_->iterations();
    sol.status = Classify(rs);
    const bool cut_short =
        sol.status == SolveStatus::kDeadline || rs == Ipopt::Maximum_Iterations_Exceeded;
    next_warm_mu_ = cut_short ? std::max(tnlp_->mu(), kConvergedMu) : kConvergedMu;
    if (tnlp_->have_solution() && sol.status != SolveStatus::kFailed) {
      tnlp_->nlp().Extract(tnlp_->x().data(), &sol);
    } else {
      tnlp_->Forget();
    }
    if (sol.status == SolveStatus::kFailed) tnlp_->Forget();
    sol.solve_ms = std::chrono::duration<double, std::milli>(Clock::now() - start).count();
    return sol;
  }

  void Reset() override {
    tnlp_->Forget();
    first_solve_ = true;
  }
  std::string name() const override {
    return options_.hessian == HessianMode::kExact ? "ipopt-exact" : "ipopt";
  }
  const MpcProblem& problem() const override { return tnlp_->nlp().problem(); }

 private:
  SolveStatus Classify(Ipopt::ApplicationReturnStatus rs) const {
    if (tnlp_->deadline_hit()) return SolveStatus::kDeadline;
    switch (rs) {
      case Ipopt::Solve_Succeeded: return SolveStatus::kSolved;
      case Ipopt::Solved_To_Acceptable_Level: return SolveStatus::kAcceptable;
      case Ipopt::Maximum_Iterations_Exceeded: return SolveStatus::kCapped;
      default: return SolveStatus::kFailed;
    }
  }

  void Configure() {
    auto opts = app_->Options();
    opts->SetIntegerValue("print_level", options_.print_level);
    opts->SetStringValue("sb", "yes");
    opts->SetNumericValue("tol", options_.tolerance);
    // One iterate at 100x the tolerance is good enough for a plan that is re-solved 25 ms
    // later: measured on the harness, it saves a third of the iterations and changes the
    // closed-loop cost by 0.06 %.
    opts->SetNumericValue("acceptable_tol", 1e2 * options_.tolerance);
    opts->SetIntegerValue("acceptable_iter", 1);
    opts->SetIntegerValue("max_iter", options_.max_iterations);
    opts->SetStringValue("linear_solver", "mumps");
    // The KKT system is small and banded: the default 1000 % workspace reserve, the
    // max-transversal scaling and MUMPS's own iterative scaling (8 % of a solve, measured)
    // cost more (page faults, analysis) than they save; Ipopt's gradient-based NLP scaling
    // stays. Iteration counts and plans unchanged (MPC README, "A smaller KKT system").
    opts->SetIntegerValue("mumps_mem_percent", 50);
    opts->SetIntegerValue("mumps_permuting_scaling", 0);
    opts->SetIntegerValue("mumps_scaling", 0);
    opts->SetIntegerValue("mumps_pivot_order", 0);
    // Refine only when the residual asks for it: saves a back-solve per iteration, measured
    // 2.4 -> 1.6 ms per iteration at N = 20 here, with unchanged iteration counts.
    opts->SetIntegerValue("min_refinement_steps", 0);
    // The adaptive oracle's extra linear solves cost more than the few monotone iterations a
    // warm start needs.
    opts->SetStringValue("mu_strategy", "monotone");
    opts->SetStringValue("jac_d_constant", "yes");
    if (options_.hessian == HessianMode::kGaussNewton) {
      opts->SetStringValue("hessian_constant", "yes");
    }
    // Warm start: keep the shifted point nearly where it is.
    opts->SetNumericValue("warm_start_bound_push", 1e-6);
    opts->SetNumericValue("warm_start_bound_frac", 1e-6);
    opts->SetNumericValue("warm_start_slack_bound_push", 1e-6);
    opts->SetNumericValue("warm_start_slack_bound_frac", 1e-6);
    opts->SetNumericValue("warm_start_mult_bound_push", 1e-6);
    if (app_->Initialize() != Ipopt::Solve_Succeeded) {
      throw std::runtime_error("mpc: Ipopt failed to initialize");
    }
  }

  MpcSolverOptions options_;
  Ipopt::SmartPtr<MpcTnlp> tnlp_;
  Ipopt::SmartPtr<Ipopt::IpoptApplication> app_;
  bool optimized_once_ = false;
  double deadline_s_ = 0.0;
  double cold_start_deadline_s_ = 0.0;
  bool first_solve_ = true;  // since construction or Reset(): the cold start's own budget
  static constexpr double kConvergedMu = 1e-5;
  double next_warm_mu_ = kConvergedMu;
};

}  // namespace

std::unique_ptr<MpcSolver> MakeIpoptSolver(const MpcProblem& problem,
                                           const MpcSolverOptions& options) {
  return std::make_unique<IpoptSolver>(problem, options);
}

}  // namespace pantilt::control::mpc
