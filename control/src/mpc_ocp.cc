#include "pantilt/control/mpc/ocp.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

namespace pantilt::control::mpc {
namespace {

const MpcProblem& Checked(const MpcProblem& p) {
  std::string error;
  if (!p.IsValid(&error)) throw std::invalid_argument("mpc problem: " + error);
  return p;
}

SoftConstraint Soft(const char* name, int a, int b, double lower, double upper, double l1,
                    double l2) {
  SoftConstraint c;
  c.name = name;
  c.row(a) = 1.0;
  if (b >= 0) c.row(b) = -1.0;
  c.lower = lower;
  c.upper = upper;
  c.l1 = l1;
  c.l2 = l2;
  return c;
}

}  // namespace

double SoftConstraint::Violation(const StateVec& x) const {
  const double c = Value(x);
  return std::max({0.0, c - upper, lower - c});
}

Ocp::Ocp(const MpcProblem& problem) : problem_(Checked(problem)) {
  const MpcWeights& w = problem_.weights;
  q_ << w.q_e_u_per_px2, w.q_e_v_per_px2, w.q_e_v2_per_px2, w.q_alpha_per_rad2,
      w.q_beta_per_rad2;
  q_terminal_ = w.terminal_scale * q_;
  r_ << w.r_V_per_mps2, w.r_omega_r_per_radps2, w.r_omega_alpha_per_radps2,
      w.r_omega_beta_per_radps2;
  s_ << w.s_V_per_mps2, w.s_omega_r_per_radps2, w.s_omega_alpha_per_radps2,
      w.s_omega_beta_per_radps2;
  max_rate_ = MaxRates(problem_.limits);
  max_increment_ = MaxAccels(problem_.limits) * problem_.dt_s;
  if (problem_.speed_increments == SpeedIncrements::kPriced) {
    max_increment_(0) = std::numeric_limits<double>::infinity();  // s_V prices them instead
  }

  const auto& cam = problem_.model.camera;
  const double mu = problem_.fov_margin_u_px;
  const double mv = problem_.fov_margin_v_px;
  const double H = problem_.model.H_px;
  const double fl1 = w.fov_slack_l1_per_px, fl2 = w.fov_slack_l2_per_px2;
  const double jl1 = w.joint_slack_l1_per_rad, jl2 = w.joint_slack_l2_per_rad2;
  const auto& l = problem_.limits;
  // Column u = cx + e_u inside [mu, W - mu]; centre row v = cy + e_v and head top
  // v2 = cy + e_v - e_v2 - H inside [mv, height - mv]; pan and tilt inside their ranges.
  soft_ = {Soft("centre column in view", 0, -1, mu - cam.cx_px, cam.width_px - mu - cam.cx_px,
                fl1, fl2),
           Soft("centre row in view", 1, -1, mv - cam.cy_px, cam.height_px - mv - cam.cy_px, fl1,
                fl2),
           Soft("head top in view", 1, 2, mv - cam.cy_px + H, cam.height_px - mv - cam.cy_px + H,
                fl1, fl2),
           Soft("pan range", 3, -1, l.pan_min_rad, l.pan_max_rad, jl1, jl2),
           Soft("tilt range", 4, -1, l.tilt_min_rad, l.tilt_max_rad, jl1, jl2)};
}

StateVec Ocp::Step(const StateVec& x, const InputVec& u, const Eigen::Vector3d& drift) const {
  return Rk4Step<double>(problem_.model, x, u, drift, problem_.dt_s);
}

StateVec Ocp::StepWithJacobian(const StateVec& x, const InputVec& u,
                               const Eigen::Vector3d& drift,
                               Eigen::Matrix<double, kNx, kNx + kNu>* jacobian) const {
  return StageWithJacobian(problem_.model, x, u, drift, problem_.dt_s, jacobian);
}

void Ocp::FirstInputBounds(const InputVec& last_u, InputVec* lower, InputVec* upper) const {
  mpc::FirstInputBounds(problem_, last_u, lower, upper);
}

double Ocp::Cost(const MpcInput& in, const std::vector<InputVec>& inputs,
                 std::vector<StateVec>* states, double* max_violation,
                 double* max_hard_excess) const {
  InputVec lo0, hi0;
  FirstInputBounds(in.last_u, &lo0, &hi0);
  double cost = 0.0;
  double worst = 0.0;
  double hard = 0.0;
  StateVec x = in.x0;
  InputVec prev = in.last_u;
  if (states != nullptr) states->assign(1, x);
  const int n = static_cast<int>(inputs.size());
  for (int k = 0; k < n; ++k) {
    const InputVec& u = inputs[k];
    const InputVec du = u - prev;
    cost += (r_.array() * u.array().square()).sum() + (s_.array() * du.array().square()).sum();
    for (int j = 0; j < kNu; ++j) {
      hard = std::max(hard, std::abs(u(j)) - max_rate_(j));
      if (k == 0) {
        hard = std::max({hard, lo0(j) - u(j), u(j) - hi0(j)});
      } else {
        hard = std::max(hard, std::abs(du(j)) - max_increment_(j));
      }
    }
    prev = u;
    x = Step(x, u, in.image_drift_pxps);
    if (states != nullptr) states->push_back(x);
    cost += (StateWeight(k + 1).array() * x.array().square()).sum();
    for (int i = 0; i < kNs; ++i) {
      const double v = soft_[i].Violation(x);
      worst = std::max(worst, v);
      cost += SoftWeight(i, in) * soft_[i].Price(v);
    }
  }
  if (max_violation != nullptr) *max_violation = worst;
  if (max_hard_excess != nullptr) *max_hard_excess = std::max(0.0, hard);
  return cost;
}

double CeresIncrementExcessL2(const MpcProblem& problem) {
  return problem.weights.joint_slack_l2_per_rad2;
}

const std::vector<BackendDifference>& BackendDifferences() {
  static const std::vector<BackendDifference> list = {
      {"soft constraints: l1 v + l2 v^2 of the violation v",
       "per stage the state written as its soft values c x = w + s_hi - s_lo, w inside [lower, "
       "upper] and slacks s_hi, s_lo >= 0 each priced: variable bounds, no rows; the price is "
       "exact",
       "residual sqrt(l2) v only: the L1 term is not smooth at v = 0, which least squares "
       "cannot hold, so a violated constraint is priced l2 v^2 alone",
       "same optimum while no soft constraint is violated; with one violated Ceres's plan "
       "violates it further: measured cost +5.3 %, violation 0.175 vs 0.134 "
       "(agreement_test: ActiveSoftConstraintWithL1IsWhereCeresDiffers)"},
      {"increments |u_k - u_{k-1}| <= max_increment for k >= 1 (the speed axis's is infinite "
       "with SpeedIncrements::kPriced, so both backends then price it by S alone)",
       "hard linear constraint rows",
       "penalty CeresIncrementExcessL2 * excess^2 beyond max_increment",
       "same optimum while no increment limit binds; when one binds Ceres exceeds it: "
       "measured 0.0078 beyond the limit, cost -0.36 % (below what the Ocp allows) "
       "(agreement_test: ActiveIncrementLimitIsWhereCeresDiffers)"},
      {"input boxes |u_k| <= max_rate and the first-input box",
       "variable bounds (interior point: reached up to its own tolerance)",
       "u = c + h tanh(theta) manifold: strictly inside the box, the bound approached "
       "asymptotically",
       "same first input at an active rate bound (1e-6 apart), but an input an early step "
       "pushed onto a bound stays there (the chart's derivative vanishes at it): measured "
       "V_r at the opposite bound on the last 2 of 15 stages, cost +1.9 % "
       "(agreement_test: SameOptimumAtAnActiveRateBound)"},
  };
  return list;
}

}  // namespace pantilt::control::mpc
