// The MPC's options and data (horizon, stage length, weights, limits, margins; the measured
// state of one solve) and the RK4 stage map on models::ImageErrorModel. The problem these
// define is declared once in ocp.h, which every backend transcribes.
//
// Inputs u_k = [V_r, omega_r, omega_alpha, omega_beta], k = 0..N-1; states
// x_k = [e_u, e_v, e_v2, alpha, beta], k = 1..N (x_0 is measured).
#pragma once

#include <string>
#include <vector>

#include <Eigen/Core>

#include "pantilt/control/command_limiter.h"
#include "pantilt/control/controller.h"
#include "pantilt/models/image_dynamics.h"

namespace pantilt::control::mpc {

constexpr int kNx = 5;  // e_u, e_v, e_v2 (px), alpha, beta (rad)
constexpr int kNu = 4;  // V_r (m/s), omega_r, omega_alpha, omega_beta (rad/s)
constexpr int kNs = 5;  // soft constraints per stage, see Ocp::soft() (ocp.h)
constexpr int kNsImage = 3;  // the first kNs: centre column, centre row, head top in view

using StateVec = Eigen::Matrix<double, kNx, 1>;
using InputVec = Eigen::Matrix<double, kNu, 1>;

struct MpcWeights {
  // Stage error weights; terminal weight is terminal_scale times these.
  double q_e_u_per_px2 = 1e-2;
  double q_e_v_per_px2 = 1e-2;
  double q_e_v2_per_px2 = 1e-2;
  double q_alpha_per_rad2 = 0.5;  // pan back to centre (replaces the c4 rule)
  double q_beta_per_rad2 = 0.0;
  double terminal_scale = 5.0;
  // Input weights.
  double r_V_per_mps2 = 0.1;
  double r_omega_r_per_radps2 = 0.05;
  double r_omega_alpha_per_radps2 = 0.05;
  double r_omega_beta_per_radps2 = 0.05;
  // Input increment weights (per step).
  double s_V_per_mps2 = 1.0;
  double s_omega_r_per_radps2 = 0.5;
  double s_omega_alpha_per_radps2 = 0.5;
  double s_omega_beta_per_radps2 = 0.5;
  // Slack penalties: image constraints (px), joint constraints (rad).
  double fov_slack_l1_per_px = 1.0;
  double fov_slack_l2_per_px2 = 0.1;
  double joint_slack_l1_per_rad = 1e3;
  double joint_slack_l2_per_rad2 = 1e4;
};

// How the plan's speed increments inside the horizon (k >= 1) are held to the base's
// acceleration. kHard: |V_k - V_{k-1}| <= accel * dt_s, a hard row per stage. kPriced: no row,
// only the increment price s_V (raise it, e.g. 30 per (m/s)^2, so that the plan stays near the
// limit). The first input keeps its hard box in both (FirstInputBounds): only it is applied.
// Why kPriced exists: with kHard the speed plan is bang-bang on most stages and each noisy x0
// moves where it stops accelerating, so a dozen rows change activity every period and the
// warm-started interior point caps at 5 iterations in 60-75 % of noisy solves (README, mpc).
enum class SpeedIncrements { kHard, kPriced };

struct MpcProblem {
  models::ImageErrorModel model;
  int horizon = 20;        // N stages
  double dt_s = 0.05;      // stage length
  MpcWeights weights;
  // Rates, accelerations, pan/tilt ranges and the command period (first increment), shared
  // with the limit layer so both enforce the same numbers.
  CommandLimits limits;
  double fov_margin_u_px = 20.0;  // centre column keeps this far from the left/right borders
  double fov_margin_v_px = 10.0;  // centre row and head top keep this far from top/bottom
  SpeedIncrements speed_increments = SpeedIncrements::kHard;

  bool IsValid(std::string* error) const;
};

// The rule MpcProblem::IsValid applies to dt_s (exposed for config loaders to name the key):
// a stage is a whole number (>= 1) of control periods.
bool StageFitsControlPeriod(double dt_s, double control_period_s, std::string* error);

// One solve's data: the measured state, the command applied last (increments are against it)
// and the disturbance hook: an estimate of the image drift the person's own motion causes,
// added to the predicted error rates (px/s), held constant over the horizon.
struct MpcInput {
  StateVec x0 = StateVec::Zero();
  InputVec last_u = InputVec::Zero();
  Eigen::Vector3d image_drift_pxps = Eigen::Vector3d::Zero();
  // Time since the previous solve: the warm start moves the previous plan this far along its
  // time axis. A stage (dt_s) is often longer than a control period, so a whole-stage shift
  // would start every solve half a stage off the optimum.
  double since_previous_s = 0.0;
  // Scales the prices of the image soft constraints (the first kNsImage of Ocp::soft()): 1 on a
  // seen box; while the person is only predicted, the limit layer's weight in (0, 1], which
  // falls as the prediction's uncertainty grows.
  double fov_weight = 1.0;
};

// Continuous dynamics with the drift, templated for Jets.
template <typename T>
Eigen::Matrix<T, kNx, 1> ContinuousDynamics(const models::ImageErrorModel& model,
                                            const Eigen::Matrix<T, kNx, 1>& x,
                                            const Eigen::Matrix<T, kNu, 1>& u,
                                            const Eigen::Vector3d& drift) {
  models::ImageErrorState<T> s;
  s.e_u_px = x(0);
  s.e_v_px = x(1);
  s.e_v2_px = x(2);
  s.alpha_rad = x(3);
  s.beta_rad = x(4);
  models::RigVelocity<T> v;
  v.V_r_mps = u(0);
  v.omega_r_radps = u(1);
  v.omega_alpha_radps = u(2);
  v.omega_beta_radps = u(3);
  Eigen::Matrix<T, kNx, 1> d = model.StateDerivative(s, v);
  for (int i = 0; i < 3; ++i) d(i) += T(drift(i));
  return d;
}

// One RK4 stage with the input held (zero-order hold, as the motors see it).
template <typename T>
Eigen::Matrix<T, kNx, 1> Rk4Step(const models::ImageErrorModel& model,
                                 const Eigen::Matrix<T, kNx, 1>& x,
                                 const Eigen::Matrix<T, kNu, 1>& u,
                                 const Eigen::Vector3d& drift, double dt_s) {
  const T h(dt_s);
  const auto k1 = ContinuousDynamics(model, x, u, drift);
  const Eigen::Matrix<T, kNx, 1> x2 = x + (T(0.5) * h) * k1;
  const auto k2 = ContinuousDynamics(model, x2, u, drift);
  const Eigen::Matrix<T, kNx, 1> x3 = x + (T(0.5) * h) * k2;
  const auto k3 = ContinuousDynamics(model, x3, u, drift);
  const Eigen::Matrix<T, kNx, 1> x4 = x + h * k3;
  const auto k4 = ContinuousDynamics(model, x4, u, drift);
  return x + (h / T(6)) * (k1 + T(2) * k2 + T(2) * k3 + k4);
}

// The stage map and its Jacobian [dF/dx | dF/du] (5 x 9), from ceres::Jet.
StateVec StageWithJacobian(const models::ImageErrorModel& model, const StateVec& x,
                           const InputVec& u, const Eigen::Vector3d& drift, double dt_s,
                           Eigen::Matrix<double, kNx, kNx + kNu>* jacobian);

// Rate and acceleration limits in the problem's input order.
InputVec MaxRates(const CommandLimits& l);
InputVec MaxAccels(const CommandLimits& l);

// Hard bounds of the first input: rate limits intersected with one control period's
// acceleration from the last command (a last command outside the rate limits is pulled in).
void FirstInputBounds(const MpcProblem& p, const InputVec& last_u, InputVec* lower,
                      InputVec* upper);

// The state from an observation, as the servo law forms it.
StateVec StateFromObservation(const models::ImageErrorModel& model, const Observation& obs);

}  // namespace pantilt::control::mpc
