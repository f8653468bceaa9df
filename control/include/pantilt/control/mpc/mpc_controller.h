// The receding-horizon follow controller: each step solves the MPC problem from the observed
// state and applies the first input. On a failed or late solve it applies, in order, the
// previous plan at the current time (if it still satisfies the hard limits), the reference
// servo law clamped into the hard limits, or a stop within the acceleration limits. Every
// command it returns is finite and inside the rate and increment limits by construction.
#pragma once

#include <memory>
#include <string>

#include <Eigen/Core>

#include "pantilt/control/controller.h"
#include "pantilt/control/mpc/mpc_solver.h"
#include "pantilt/control/servo_law.h"

namespace pantilt::control::mpc {

struct MpcControllerOptions {
  MpcProblem problem;
  MpcSolverOptions solver;
  // Gains of the reference law used as a fallback; its model is replaced by problem.model.
  ServoGains fallback_gains;

  bool IsValid(std::string* error) const;
};

enum class FallbackKind { kNone, kShiftedPlan, kReferenceLaw, kStop };
const char* ToString(FallbackKind f);

struct MpcStats {
  SolveStatus status = SolveStatus::kFailed;  // of the last solve (kFailed when skipped)
  FallbackKind fallback = FallbackKind::kNone;
  int iterations = 0;
  double solve_ms = 0.0;
  double cost = 0.0;
  double max_slack = 0.0;
  long solves = 0;     // since Reset
  long fallbacks = 0;  // since Reset
};

class MpcController final : public Controller {
 public:
  // Builds the backend options.solver.backend names. Throws std::invalid_argument.
  explicit MpcController(const MpcControllerOptions& options);
  // With a given solver (tests inject failing or late ones). Throws std::invalid_argument.
  MpcController(const MpcControllerOptions& options, std::unique_ptr<MpcSolver> solver);

  Command Compute(const Observation& observation) override;
  void Reset() override;
  std::string name() const override { return "mpc-" + solver_->name(); }
  ParameterList Parameters() const override;
  Diagnostics diagnostics() const override { return diagnostics_; }

  // Disturbance hook: the estimated image drift due to the person's motion (px/s for e_u, e_v,
  // e_v2), added to the predicted error rates from the next solve on. Non-finite is ignored.
  void SetImageDrift(const Eigen::Vector3d& drift_pxps);
  bool SetImageDrift(const std::array<double, 3>& d) override {
    SetImageDrift(Eigen::Vector3d(d[0], d[1], d[2]));
    return true;
  }
  // The command the motors actually received, when a layer after this controller (the limit
  // layer's position braking) changed it: increments of the next solve are taken against it.
  // Non-finite values are ignored.
  void NotifyApplied(const Command& applied) override;
  // Plans on predicted observations too, their image soft constraints weighted by
  // Observation::prediction_weight (MpcInput::fov_weight).
  bool FollowsPredictions() const override { return true; }
  // A new person height (from the height estimator): the model's lambdas change, so the
  // backend is rebuilt on it (a rare event: warm start and the solver's setup are lost once).
  bool SetHeightConstraint(const models::HeightConstraint& height) override;
  const MpcStats& stats() const { return stats_; }
  const MpcSolution& last_plan() const { return plan_; }
  const MpcControllerOptions& options() const { return options_; }

 private:
  InputVec Fallback(const Observation& obs, const InputVec& lo, const InputVec& hi);
  bool PlanInputAt(double t_s, const InputVec& lo, const InputVec& hi, InputVec* u) const;

  MpcControllerOptions options_;
  std::unique_ptr<MpcSolver> solver_;
  ServoLaw reference_;
  Eigen::Vector3d drift_pxps_ = Eigen::Vector3d::Zero();
  InputVec last_u_ = InputVec::Zero();
  MpcSolution plan_;
  double plan_time_s_ = 0.0;
  bool have_plan_ = false;
  double last_solve_t_s_ = 0.0;  // observation time of the previous solve, for the warm start
  bool have_solved_ = false;
  MpcStats stats_;
  Diagnostics diagnostics_;
};

}  // namespace pantilt::control::mpc
