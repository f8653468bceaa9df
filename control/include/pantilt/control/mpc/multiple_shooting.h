// The OCP (ocp.h) transcribed as a sparse NLP in multiple-shooting form, independent of any
// solver's API so that its derivatives are testable on their own; the Ipopt backend forwards
// to it. Every weight, bound and price comes from the Ocp.
//
// Variables, stage k = 0..N-1 at offset kStride * k: u_k (4), x_{k+1} (5), slack s_{k+1} (5).
// Constraints: dynamics x_{k+1} - F(x_k, u_k) = 0 (5N rows); soft rows C_i x - s_i <= hi_i and
// C_i x + s_i >= lo_i (10N rows); increments |u_k - u_{k-1}| <= accel dt (4(N-1) rows). The
// first input's increment against the last command is a variable bound.
#pragma once

#include <vector>

#include <Eigen/Core>

#include "pantilt/control/mpc/mpc_problem.h"
#include "pantilt/control/mpc/mpc_solver.h"
#include "pantilt/control/mpc/ocp.h"

namespace pantilt::control::mpc {

// Moves `count` blocks of `width` values starting at `base` by `stages` stages; see
// MultipleShootingNlp::ShiftVariables. `previous` and `shifted` may be the same array (blocks are
// written in ascending order and each reads only blocks at or after itself).
void ShiftBlocks(const double* previous, double* shifted, int base, int width, int count,
                 double stages);

class MultipleShootingNlp final {
 public:
  static constexpr int kStride = kNu + kNx + kNs;

  MultipleShootingNlp(const MpcProblem& problem, HessianMode hessian);

  void SetInput(const MpcInput& input) {
    input_ = input;
    cached_x_.clear();
  }
  const MpcInput& input() const { return input_; }
  const MpcProblem& problem() const { return ocp_.problem(); }
  const Ocp& ocp() const { return ocp_; }
  HessianMode hessian_mode() const { return hessian_; }

  int num_variables() const { return kStride * N(); }
  int num_constraints() const { return kNx * N() + 2 * kNs * N() + kNu * (N() - 1); }
  // Counted from the structure itself, so they follow any change of the row layout.
  int jacobian_nonzeros() const { return jacobian_nonzeros_; }
  int hessian_nonzeros() const { return hessian_nonzeros_; }

  void Bounds(double* x_l, double* x_u, double* g_l, double* g_u) const;
  double Objective(const double* x) const;
  void Gradient(const double* x, double* grad) const;
  void Constraints(const double* x, double* g);
  void JacobianStructure(int* rows, int* cols) const;
  void JacobianValues(const double* x, double* values);
  void HessianStructure(int* rows, int* cols) const;
  // Lower triangle of obj_factor * Hessian(f) + sum lambda_i Hessian(g_i). kExact adds the
  // dynamics' curvature -lambda_k' d2F(x_k, u_k) by forward differences of the exact (Jet)
  // stage Jacobian, reusing the Jacobian the constraint evaluation cached at x.
  void HessianValues(const double* x, double obj_factor, const double* lambda, double* values);

  // A start simulated from x0 with inputs held at the last command (clamped into bounds).
  void ColdStart(double* x) const;
  // The previous primal (or per-variable multiplier) vector moved `stages` (fractional) stages
  // earlier, blending neighbouring stages, the last stage held.
  void ShiftVariables(const double* previous, double* shifted, double stages) const;
  // Makes a shifted plan a start that satisfies every equality and every variable bound: each
  // input clamped into its box (the first one's moves with the last command), the states
  // re-simulated from the current x0, each slack raised to its row's violation. Shifted
  // unchanged, the plan starts from the previous x0's prediction: a dynamics residual of a few
  // px at stage 1, and a first input up to 0.36 m/s outside its new box, which Ipopt's bound
  // push turns into a residual of its own.
  void Resimulate(double* x) const;
  void ShiftConstraintMultipliers(const double* previous, double* shifted, double stages) const;

  // Unpacks a primal vector into a plan.
  void Extract(const double* x, MpcSolution* solution) const;

  int N() const { return ocp_.N(); }
  static int U(int k) { return kStride * k; }
  static int X(int k) { return kStride * (k - 1) + kNu; }  // x_k, k >= 1
  static int S(int k) { return kStride * (k - 1) + kNu + kNx; }

 private:
  StateVec StateAt(const double* x, int k) const;  // x_0 from the input
  InputVec InputAt(const double* x, int k) const;
  // The box of input k: the first input's moves with the last command, the others' is the rate.
  void InputBox(int k, InputVec* lower, InputVec* upper) const;
  void UpdateStages(const double* x);
  void AddCurvature(int k, const double* lambda, double* values, int* cursor);
  // Calls visit(row, col, value) for every Jacobian entry in the one order structure and
  // values share; values are those of the cached stages (UpdateStages first).
  template <typename Visit>
  void VisitJacobian(Visit visit) const;
  // Calls visit(row, col) for every lower-triangle Hessian entry, in HessianValues's order.
  template <typename Visit>
  void VisitHessianStructure(Visit visit) const;

  Ocp ocp_;
  HessianMode hessian_;
  MpcInput input_;
  int jacobian_nonzeros_ = 0;
  int hessian_nonzeros_ = 0;
  // Cache of F and its Jacobian, keyed by the primal vector.
  std::vector<double> cached_x_;
  std::vector<StateVec> f_;
  std::vector<Eigen::Matrix<double, kNx, kNx + kNu>> jac_;
};

}  // namespace pantilt::control::mpc
