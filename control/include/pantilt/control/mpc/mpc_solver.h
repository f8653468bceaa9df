// One interface over the MPC backends (Ipopt multiple shooting, Ceres single shooting).
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "pantilt/control/mpc/mpc_problem.h"

namespace pantilt::control::mpc {

enum class MpcBackend { kIpopt, kCeres };
enum class HessianMode { kGaussNewton, kExact };

enum class SolveStatus {
  kSolved,      // converged to tolerance
  // Stopped at the acceptable level with a usable plan. Ipopt: an iterate whose scaled overall
  // NLP error (dual infeasibility, constraint violation, complementarity) is below
  // acceptable_tol = 100 * tolerance, with constraint violation and complementarity below
  // Ipopt's acceptable_constr_viol_tol / acceptable_compl_inf_tol (1e-2); acceptable_iter = 1,
  // so the first such iterate ends the solve (hence "solved" is rare).
  kAcceptable,
  // Stopped by the iteration cap (max_iterations, Ceres: ceres_max_iterations) before the
  // acceptable level: the iterate is returned and used (real-time-iteration style), but it is
  // not a converged plan.
  kCapped,
  kDeadline,    // stopped by the per-solve deadline
  kFailed,      // no usable plan
};
const char* ToString(SolveStatus s);

struct MpcSolverOptions {
  MpcBackend backend = MpcBackend::kIpopt;
  // Per-solve wall-clock limit. 0 (the default) derives it from the control period:
  // kDeadlineShareOfPeriod of it (20 ms at 40 Hz), the rest of the period left to the tracker
  // and the bus. A given value must lie in (0, control period]: a solve allowed to run past
  // the period delays every command after it.
  double deadline_s = 0.0;
  // The first solve after construction or Reset() starts cold (no plan to warm start from, more
  // iterations; Ipopt also analyses the KKT structure then) and measured 20.4 ms against the
  // 20 ms deadline in every scenario. It runs once, when the track starts and the robot still
  // stands, so it gets its own budget: this, or when 0 kColdStartDeadlinePeriods control
  // periods. That one command comes late by up to that much; every later solve keeps
  // deadline_s.
  double cold_start_deadline_s = 0.0;
  // No wall-clock limit at all (the iteration caps still bound each solve): for runs whose
  // results must not depend on this machine's speed.
  bool untimed = false;
  // Ipopt: warm started, a solve converges in one or two iterations while tracking; during
  // an acquisition or a sudden turn the cap returns the iterate reached and the next solves
  // carry on from it (real-time-iteration style). Measured: with the cap at 5 instead of 50
  // the harness cost changes by +1 %, the p99 solve time at N = 20 halves, and the noisy
  // indoor/outdoor scenarios track better (indoor visible 0.56 -> 1.00; the converged plans
  // react to measurement noise and latency with larger swings).
  int max_iterations = 5;
  // Ceres: a few Levenberg-Marquardt steps per control period, warm started, converge over
  // successive periods (real-time-iteration style); on the harness 4 steps give the same
  // closed-loop cost as 10 or 50 within 1 %, 2 steps 50 % more. Active input bounds make full
  // convergence take 20-50 steps. 8, not 4: on a fast transient (a tall walker coming at the
  // robot, soak seed 162) four steps a period left the plan too far behind and lost the head
  // over the top; 200-seed soak, person out of image 0.43 % -> 0.05 % (README, Soak).
  int ceres_max_iterations = 8;
  double tolerance = 1e-4;  // Ipopt tol (cost is O(100)); Ceres function tolerance
  // Ipopt only: Lagrangian Hessian with the dynamics' curvature (kExact: central differences
  // of the Jet Jacobian) or without it (kGaussNewton: the cost's constant Hessian).
  HessianMode hessian = HessianMode::kGaussNewton;
  bool warm_start = true;
  // Ipopt only: the shifted warm start's states re-simulated from the new x0 through its
  // inputs (clamped into their boxes), so that the start satisfies the dynamics and the bounds
  // (MultipleShootingNlp::Resimulate). With the converging settings (priced speed increments,
  // exact Hessian) it takes indoor's capped share below 5 % (seeds 1-3: 5.3 / 4.3 / 4.9 ->
  // 4.9 / 3.6 / 4.6 %); with the default hard rows it moves tracking both ways by up to 2 %
  // (pan-limit e_u 6.45 -> 6.59 px), hence off by default. MPC README, "Solves that converge".
  bool resimulate_warm_start = false;
  int print_level = 0;  // Ipopt print_level / Ceres progress to stdout when > 0

  // The rules that need no other option.
  bool IsValid(std::string* error) const;
  // All rules, the deadline against the control period included.
  bool IsValid(double control_period_s, std::string* error) const;
};

constexpr double kDeadlineShareOfPeriod = 0.8;
constexpr double kColdStartDeadlinePeriods = 4.0;
// The deadline a solve runs under: options.deadline_s, or derived from the period when 0, or
// effectively none (1e6 s) when untimed; the first solve after construction or Reset()
// (cold_start) options.cold_start_deadline_s, or kColdStartDeadlinePeriods periods when 0.
double EffectiveDeadline_s(const MpcSolverOptions& options, double control_period_s,
                           bool cold_start = false);

struct MpcSolution {
  SolveStatus status = SolveStatus::kFailed;
  std::vector<InputVec> inputs;  // u_0 .. u_{N-1}
  std::vector<StateVec> states;  // x_0 .. x_N (predicted)
  int iterations = 0;
  double solve_ms = 0.0;
  double cost = 0.0;
  double max_slack = 0.0;  // largest soft-constraint violation along the plan (px or rad)
};

class MpcSolver {
 public:
  virtual ~MpcSolver() = default;
  // Warm starts from the previous call's solution shifted one stage (unless Reset since).
  virtual MpcSolution Solve(const MpcInput& input) = 0;
  virtual void Reset() = 0;
  virtual std::string name() const = 0;
  virtual const MpcProblem& problem() const = 0;
};

// Opt-in, process-wide, for the program's main(): keeps freed heap memory in the process
// (glibc trim/mmap thresholds raised) so that a solver's per-solve buffers do not page-fault
// anew each control period. Measured here: Ceres N = 20 solve 20 ms -> 5 ms on this VM, where
// page faults are expensive. Returns false when the allocator refused.
bool KeepHeapForRealTime();

// Throws std::invalid_argument for invalid problem or options.
std::unique_ptr<MpcSolver> MakeMpcSolver(const MpcProblem& problem,
                                         const MpcSolverOptions& options);
std::unique_ptr<MpcSolver> MakeIpoptSolver(const MpcProblem& problem,
                                           const MpcSolverOptions& options);
std::unique_ptr<MpcSolver> MakeCeresSolver(const MpcProblem& problem,
                                           const MpcSolverOptions& options);

}  // namespace pantilt::control::mpc
