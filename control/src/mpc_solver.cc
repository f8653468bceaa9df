// Backend-independent parts of the solver interface: options, status names, the factory.
#include "pantilt/control/mpc/mpc_solver.h"

#include <cmath>
#include <string>

#include <malloc.h>

namespace pantilt::control::mpc {

bool MpcSolverOptions::IsValid(std::string* error) const {
  auto fail = [error](const char* why) {
    if (error != nullptr) *error = why;
    return false;
  };
  if (!(deadline_s >= 0.0) || !std::isfinite(deadline_s)) {
    return fail("deadline_s must be >= 0 (0: derived from the control period)");
  }
  if (!(cold_start_deadline_s >= 0.0) || !std::isfinite(cold_start_deadline_s)) {
    return fail("cold_start_deadline_s must be >= 0 (0: derived from the control period)");
  }
  if (max_iterations < 1 || ceres_max_iterations < 1) return fail("iteration caps must be >= 1");
  if (!(tolerance > 0.0) || !std::isfinite(tolerance)) return fail("tolerance must be > 0");
  return true;
}

bool MpcSolverOptions::IsValid(double control_period_s, std::string* error) const {
  if (!IsValid(error)) return false;
  if (!(control_period_s > 0.0) || !std::isfinite(control_period_s)) {
    if (error != nullptr) *error = "control period must be > 0";
    return false;
  }
  if (!untimed && deadline_s > control_period_s) {
    if (error != nullptr) {
      *error = "deadline_s (" + std::to_string(deadline_s) +
               " s) must not exceed the control period (" + std::to_string(control_period_s) +
               " s): a later solve delays every command after it (0 derives it, untimed lifts it)";
    }
    return false;
  }
  return true;
}

double EffectiveDeadline_s(const MpcSolverOptions& options, double control_period_s,
                           bool cold_start) {
  if (options.untimed) return 1e6;
  if (cold_start) {
    return options.cold_start_deadline_s > 0.0 ? options.cold_start_deadline_s
                                               : kColdStartDeadlinePeriods * control_period_s;
  }
  return options.deadline_s > 0.0 ? options.deadline_s
                                  : kDeadlineShareOfPeriod * control_period_s;
}

bool KeepHeapForRealTime() {
  constexpr int k256MiB = 256 << 20;
  // mallopt is MT-unsafe; main() calls this before it starts any thread.
  // NOLINTBEGIN(concurrency-mt-unsafe)
  return mallopt(M_MMAP_THRESHOLD, k256MiB) == 1 && mallopt(M_TRIM_THRESHOLD, k256MiB) == 1 &&
         mallopt(M_TOP_PAD, 64 << 20) == 1;
  // NOLINTEND(concurrency-mt-unsafe)
}

const char* ToString(SolveStatus s) {
  switch (s) {
    case SolveStatus::kSolved: return "solved";
    case SolveStatus::kAcceptable: return "acceptable";
    case SolveStatus::kCapped: return "capped";
    case SolveStatus::kDeadline: return "deadline";
    case SolveStatus::kFailed: return "failed";
  }
  return "unknown";
}

std::unique_ptr<MpcSolver> MakeMpcSolver(const MpcProblem& problem,
                                         const MpcSolverOptions& options) {
  return options.backend == MpcBackend::kCeres ? MakeCeresSolver(problem, options)
                                               : MakeIpoptSolver(problem, options);
}

}  // namespace pantilt::control::mpc
