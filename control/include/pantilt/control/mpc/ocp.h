// The optimal control problem, declared once. Every number a backend needs (dimensions, the
// stage map, every cost term with its weight, every hard and soft constraint with its bounds
// and price) comes from an Ocp, and Ocp::Cost is the objective the backends are judged by.
// Each backend transcribes this object (multiple_shooting.h for Ipopt, ceres_costs.h for
// Ceres); what a backend cannot express the way it is declared here is listed, with the
// measured consequence, in BackendDifferences() and nowhere else.
//
//   minimise  sum_{k=1..N} |x_k|^2_{Q_k} + sum_{k=0..N-1} (|u_k|^2_R + |u_k - u_{k-1}|^2_S)
//             + sum_{k=1..N} sum_i w_i (l1_i v_ik + l2_i v_ik^2)
//   subject to x_{k+1} = F(x_k, u_k) (RK4, zero-order hold, drift added to the error rates)
//              |u_k| <= max_rate;  |u_k - u_{k-1}| <= max_increment for k >= 1 (the speed
//              axis's is infinite with SpeedIncrements::kPriced: priced by S alone);
//              u_0 in FirstInputBounds(u_{-1}) (rate box within one control period's accel)
//   where     v_ik = max(0, c_i x_k - upper_i, lower_i - c_i x_k) (soft constraint i violated)
//   Q_k = Q for k < N and terminal_scale * Q at k = N; u_{-1} = the last applied command;
//   w_i = MpcInput::fov_weight for the image constraints (i < kNsImage), 1 for the joints.
#pragma once

#include <array>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "pantilt/control/mpc/mpc_problem.h"

namespace pantilt::control::mpc {

// A linear state constraint lower <= row * x <= upper, priced l1 * v + l2 * v^2 by its
// violation v: the L1 term makes the penalty exact (no violation at all while one is
// avoidable at a marginal cost below l1), the L2 term keeps the optimum unique.
struct SoftConstraint {
  std::string name;
  Eigen::Matrix<double, 1, kNx> row = Eigen::Matrix<double, 1, kNx>::Zero();
  double lower = 0.0;
  double upper = 0.0;
  double l1 = 0.0;
  double l2 = 0.0;

  double Value(const StateVec& x) const { return row.dot(x); }
  double Violation(const StateVec& x) const;
  double Price(double violation) const { return l1 * violation + l2 * violation * violation; }
};

class Ocp {
 public:
  // Throws std::invalid_argument when the problem is not valid.
  explicit Ocp(const MpcProblem& problem);

  const MpcProblem& problem() const { return problem_; }
  int N() const { return problem_.horizon; }
  double dt_s() const { return problem_.dt_s; }

  // Stage map x_{k+1} = F(x_k, u_k) and its Jacobian [dF/dx | dF/du] (from ceres::Jet).
  StateVec Step(const StateVec& x, const InputVec& u, const Eigen::Vector3d& drift) const;
  StateVec StepWithJacobian(const StateVec& x, const InputVec& u, const Eigen::Vector3d& drift,
                            Eigen::Matrix<double, kNx, kNx + kNu>* jacobian) const;

  // Diagonal weights. StateWeight(k) is Q_k for the state x_k, k = 1..N.
  const StateVec& StateWeight(int k) const { return k == N() ? q_terminal_ : q_; }
  const InputVec& input_weight() const { return r_; }
  const InputVec& increment_weight() const { return s_; }

  // Hard limits.
  const InputVec& max_rate() const { return max_rate_; }
  // per stage, k >= 1; +inf on the speed axis with SpeedIncrements::kPriced
  const InputVec& max_increment() const { return max_increment_; }
  void FirstInputBounds(const InputVec& last_u, InputVec* lower, InputVec* upper) const;

  // Soft constraints, the same on every state x_1..x_N.
  const std::array<SoftConstraint, kNs>& soft() const { return soft_; }
  // w_i of the objective: the weight of soft constraint i's price in this solve.
  static double SoftWeight(int i, const MpcInput& in) { return i < kNsImage ? in.fov_weight : 1.0; }

  // The objective of an input sequence simulated from in.x0 (the states it gives are written
  // to *states, x_0..x_N, when asked). The largest soft-constraint violation goes to
  // *max_violation, the largest hard-limit excess (rates, increments, first-input box) to
  // *max_hard_excess.
  double Cost(const MpcInput& in, const std::vector<InputVec>& inputs,
              std::vector<StateVec>* states = nullptr, double* max_violation = nullptr,
              double* max_hard_excess = nullptr) const;

 private:
  MpcProblem problem_;
  StateVec q_, q_terminal_;
  InputVec r_, s_, max_rate_, max_increment_;
  std::array<SoftConstraint, kNs> soft_;
};

// One element of the OCP that a backend transcribes differently from its declaration.
struct BackendDifference {
  const char* element;   // what the Ocp declares
  const char* ipopt;     // how the multiple-shooting NLP holds it
  const char* ceres;     // how the Ceres least-squares problem holds it
  const char* measured;  // what the difference does to the optimum (tests/mpc/agreement_test)
};
// The complete list: an element not listed is transcribed exactly by both backends.
const std::vector<BackendDifference>& BackendDifferences();

// Ceres's price of an increment beyond max_increment (it has no hard increment constraint):
// priced like a joint-range violation, a hard limit in spirit.
double CeresIncrementExcessL2(const MpcProblem& problem);

}  // namespace pantilt::control::mpc
