#include "pantilt/control/mpc/mpc_controller.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <stdexcept>

namespace pantilt::control::mpc {
namespace {

ServoLaw::Options ReferenceOptions(const MpcControllerOptions& o) {
  ServoLaw::Options r;
  r.model = o.problem.model;
  r.gains = o.fallback_gains;
  return r;
}

const MpcControllerOptions& Checked(const MpcControllerOptions& o) {
  std::string error;
  if (!o.IsValid(&error)) throw std::invalid_argument("mpc controller: " + error);
  return o;
}

bool Usable(const Observation& obs) {
  return obs.valid && std::isfinite(obs.u_px) && std::isfinite(obs.v_px) &&
         std::isfinite(obs.v2_px) && std::isfinite(obs.alpha_rad) &&
         std::isfinite(obs.beta_rad) && std::isfinite(obs.t_s) && obs.v2_px < obs.v_px;
}

bool Inside(const InputVec& u, const InputVec& lo, const InputVec& hi) {
  return u.allFinite() && (u.array() >= lo.array()).all() && (u.array() <= hi.array()).all();
}

InputVec Clamp(const InputVec& u, const InputVec& lo, const InputVec& hi) {
  InputVec out;
  for (int j = 0; j < kNu; ++j) {
    const double v = std::isfinite(u(j)) ? u(j) : 0.0;
    out(j) = std::clamp(v, lo(j), hi(j));
  }
  return out;
}

Command ToCommand(const InputVec& u) { return Command{u(0), u(1), u(2), u(3)}; }

}  // namespace

bool MpcControllerOptions::IsValid(std::string* error) const {
  std::string why;
  if (!problem.IsValid(&why)) {
    if (error != nullptr) *error = "problem: " + why;
    return false;
  }
  if (!solver.IsValid(problem.limits.control_period_s, &why)) {
    if (error != nullptr) *error = "solver: " + why;
    return false;
  }
  if (!ReferenceOptions(*this).IsValid(&why)) {
    if (error != nullptr) *error = "fallback law: " + why;
    return false;
  }
  return true;
}

const char* ToString(FallbackKind f) {
  switch (f) {
    case FallbackKind::kNone: return "none";
    case FallbackKind::kShiftedPlan: return "shifted_plan";
    case FallbackKind::kReferenceLaw: return "reference_law";
    case FallbackKind::kStop: return "stop";
  }
  return "unknown";
}

MpcController::MpcController(const MpcControllerOptions& options)
    : MpcController(options, MakeMpcSolver(Checked(options).problem, options.solver)) {}

MpcController::MpcController(const MpcControllerOptions& options,
                             std::unique_ptr<MpcSolver> solver)
    : options_(Checked(options)), solver_(std::move(solver)),
      reference_(ReferenceOptions(options)) {
  if (!solver_) throw std::invalid_argument("mpc controller: no solver");
  if (solver_->problem().horizon != options_.problem.horizon) {
    throw std::invalid_argument("mpc controller: solver horizon differs from the options");
  }
}

Command MpcController::Compute(const Observation& obs) {
  const auto start = std::chrono::steady_clock::now();
  diagnostics_ = Diagnostics{};
  InputVec lo, hi;
  FirstInputBounds(options_.problem, last_u_, &lo, &hi);

  InputVec u;
  bool solved = false;
  bool ran_solver = false;
  stats_.status = SolveStatus::kFailed;
  stats_.iterations = 0;
  if (Usable(obs)) {
    MpcInput in;
    in.x0 = StateFromObservation(options_.problem.model, obs);
    in.last_u = last_u_;
    in.image_drift_pxps = drift_pxps_;
    in.since_previous_s = have_solved_ ? obs.t_s - last_solve_t_s_ : 0.0;
    if (obs.predicted && std::isfinite(obs.prediction_weight)) {
      in.fov_weight = std::clamp(obs.prediction_weight, 1e-6, 1.0);
    }
    const MpcSolution sol = solver_->Solve(in);
    ran_solver = true;
    have_solved_ = true;
    last_solve_t_s_ = obs.t_s;
    ++stats_.solves;
    stats_.status = sol.status;
    stats_.iterations = sol.iterations;
    stats_.cost = sol.cost;
    stats_.max_slack = sol.max_slack;
    const bool usable_status =
        sol.status == SolveStatus::kSolved || sol.status == SolveStatus::kAcceptable ||
        sol.status == SolveStatus::kCapped;
    // A tiny tolerance: the interior point keeps bounds up to its own round-off.
    if (usable_status && !sol.inputs.empty() &&
        Inside(sol.inputs[0], lo.array() - 1e-9, hi.array() + 1e-9)) {
      u = Clamp(sol.inputs[0], lo, hi);
      plan_ = sol;
      plan_time_s_ = obs.t_s;
      have_plan_ = true;
      solved = true;
    }
  }
  stats_.fallback = FallbackKind::kNone;
  if (!solved) {
    u = Fallback(obs, lo, hi);
    ++stats_.fallbacks;
    diagnostics_.fallback = true;
  }
  u = Clamp(u, lo, hi);  // the hard limits, whatever path produced u
  last_u_ = u;
  stats_.solve_ms =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start)
          .count();
  diagnostics_.solve_ms = stats_.solve_ms;
  // A step that ran no solve (unusable observation) has no solver status.
  diagnostics_.solver_status = ran_solver ? ToString(stats_.status) : "";
  diagnostics_.iterations = stats_.iterations;
  return ToCommand(u);
}

bool MpcController::PlanInputAt(double t_s, const InputVec& lo, const InputVec& hi,
                                InputVec* u) const {
  if (!have_plan_ || !std::isfinite(t_s) || t_s < plan_time_s_) return false;
  const double stages = (t_s - plan_time_s_) / options_.problem.dt_s;
  const int k = static_cast<int>(std::floor(stages + 1e-9));
  if (k < 0 || k >= static_cast<int>(plan_.inputs.size())) return false;
  if (!Inside(plan_.inputs[k], lo, hi)) return false;
  *u = plan_.inputs[k];
  return true;
}

InputVec MpcController::Fallback(const Observation& obs, const InputVec& lo,
                                 const InputVec& hi) {
  InputVec u;
  if (Usable(obs) && PlanInputAt(obs.t_s, lo, hi, &u)) {
    stats_.fallback = FallbackKind::kShiftedPlan;
    return u;
  }
  if (Usable(obs)) {
    const Command ref = reference_.Compute(obs);
    if (!reference_.diagnostics().fallback) {
      stats_.fallback = FallbackKind::kReferenceLaw;
      return Clamp(InputVec(ref.V_r_mps, ref.omega_r_radps, ref.omega_alpha_radps,
                            ref.omega_beta_radps),
                   lo, hi);
    }
  }
  stats_.fallback = FallbackKind::kStop;
  return Clamp(InputVec::Zero(), lo, hi);  // decelerate towards rest within the limits
}

void MpcController::Reset() {
  solver_->Reset();
  last_u_.setZero();
  plan_ = MpcSolution{};
  have_plan_ = false;
  have_solved_ = false;
  stats_ = MpcStats{};
  diagnostics_ = Diagnostics{};
}

void MpcController::SetImageDrift(const Eigen::Vector3d& drift_pxps) {
  if (drift_pxps.allFinite()) drift_pxps_ = drift_pxps;
}

bool MpcController::SetHeightConstraint(const models::HeightConstraint& height) {
  if (!height.IsValid(nullptr)) return false;
  options_.problem.model.height = height;
  solver_ = MakeMpcSolver(options_.problem, options_.solver);
  reference_.SetHeightConstraint(height);
  have_plan_ = false;
  have_solved_ = false;
  return true;
}

void MpcController::NotifyApplied(const Command& applied) {
  const InputVec u(applied.V_r_mps, applied.omega_r_radps, applied.omega_alpha_radps,
                   applied.omega_beta_radps);
  if (u.allFinite()) last_u_ = u;
}

ParameterList MpcController::Parameters() const {
  const MpcProblem& p = options_.problem;
  const MpcWeights& w = p.weights;
  return {{"horizon", p.horizon},
          {"dt_s", p.dt_s},
          {"q_e_u_per_px2", w.q_e_u_per_px2},
          {"q_e_v_per_px2", w.q_e_v_per_px2},
          {"q_e_v2_per_px2", w.q_e_v2_per_px2},
          {"q_alpha_per_rad2", w.q_alpha_per_rad2},
          {"q_beta_per_rad2", w.q_beta_per_rad2},
          {"terminal_scale", w.terminal_scale},
          {"r_V_per_mps2", w.r_V_per_mps2},
          {"r_omega_r_per_radps2", w.r_omega_r_per_radps2},
          {"r_omega_alpha_per_radps2", w.r_omega_alpha_per_radps2},
          {"r_omega_beta_per_radps2", w.r_omega_beta_per_radps2},
          {"s_V_per_mps2", w.s_V_per_mps2},
          {"s_omega_r_per_radps2", w.s_omega_r_per_radps2},
          {"s_omega_alpha_per_radps2", w.s_omega_alpha_per_radps2},
          {"s_omega_beta_per_radps2", w.s_omega_beta_per_radps2},
          {"fov_slack_l1_per_px", w.fov_slack_l1_per_px},
          {"fov_slack_l2_per_px2", w.fov_slack_l2_per_px2},
          {"joint_slack_l1_per_rad", w.joint_slack_l1_per_rad},
          {"joint_slack_l2_per_rad2", w.joint_slack_l2_per_rad2},
          {"fov_margin_u_px", p.fov_margin_u_px},
          {"fov_margin_v_px", p.fov_margin_v_px},
          {"speed_increments_priced", p.speed_increments == SpeedIncrements::kPriced ? 1.0 : 0.0},
          {"deadline_s",
           EffectiveDeadline_s(options_.solver, options_.problem.limits.control_period_s)},
          {"cold_start_deadline_s",
           EffectiveDeadline_s(options_.solver, options_.problem.limits.control_period_s,
                               /*cold_start=*/true)},
          {"max_iterations", options_.solver.max_iterations},
          {"resimulate_warm_start", options_.solver.resimulate_warm_start ? 1.0 : 0.0},
          {"tolerance", options_.solver.tolerance}};
}

}  // namespace pantilt::control::mpc
