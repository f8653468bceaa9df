// The OCP (ocp.h) transcribed as a sparse NLP in multiple-shooting form, independent of any
// solver's API so that its derivatives are testable on their own; the Ipopt backend forwards
// to it. Every weight, bound and price comes from the Ocp.
//
// Variables, stage k = 0..N-1 at offset kStride * k: u_k (4), then the state x_{k+1} written
// through its soft-constraint values y = C x (C: the Ocp's soft rows, square and invertible)
// as y = w + s_hi - s_lo, with w (5) bounded by the soft bounds and s_hi, s_lo (5 each) >= 0,
// priced l1 s + l2 s^2. So a soft constraint costs three bounded variables and no row: an
// inequality row costs Ipopt two dimensions of its KKT system (its own slack and multiplier),
// and MUMPS's time grows with that dimension (MPC README, "A smaller KKT system").
// Constraints: dynamics x_{k+1} - F(x_k, u_k) = 0 (5N rows); increments |u_k - u_{k-1}| <=
// max_increment for k >= 1, on the axes where it is finite ((N-1) rows per such axis). The
// first input's increment against the last command is a variable bound.
#pragma once

#include <utility>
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
  static_assert(kNs == kNx, "the soft rows must be a change of the state's coordinates");
  static constexpr int kStride = kNu + 3 * kNs;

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
  int num_constraints() const {
    return kNx * N() + static_cast<int>(increment_axes_.size()) * (N() - 1);
  }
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
  // Writes state x_k, k >= 1, into the primal vector: w the soft values clamped into their
  // bounds, the slacks the violations.
  void SetState(double* x, int k, const StateVec& state) const;
  // The previous primal (or per-variable multiplier) vector moved `stages` (fractional) stages
  // earlier, blending neighbouring stages, the last stage held.
  void ShiftVariables(const double* previous, double* shifted, double stages) const;
  // Makes a shifted plan a start that satisfies every equality and every variable bound: each
  // input clamped into its box (the first one's moves with the last command), the states
  // re-simulated from the current x0 and written with SetState. Shifted unchanged, the plan
  // starts from the previous x0's prediction: a dynamics residual of a few px at stage 1, and a
  // first input up to 0.36 m/s outside its new box, which Ipopt's bound push turns into a
  // residual of its own.
  void Resimulate(double* x) const;
  void ShiftConstraintMultipliers(const double* previous, double* shifted, double stages) const;

  // Unpacks a primal vector into a plan.
  void Extract(const double* x, MpcSolution* solution) const;

  int N() const { return ocp_.N(); }
  static int U(int k) { return kStride * k; }
  // The blocks of x_k, k >= 1: soft values w and the slacks above and below their bounds.
  static int W(int k) { return kStride * (k - 1) + kNu; }
  static int SHi(int k) { return W(k) + kNs; }
  static int SLo(int k) { return W(k) + 2 * kNs; }
  // The first row of the increment block, and the axes that have one (finite max_increment).
  int first_increment_row() const { return kNx * N(); }
  const std::vector<int>& increment_axes() const { return increment_axes_; }

 private:
  StateVec StateAt(const double* x, int k) const;  // x_0 from the input
  StateVec SoftValuesAt(const double* x, int k) const;  // y_k = w + s_hi - s_lo, k >= 1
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
  Eigen::Matrix<double, kNx, kNx> soft_rows_;      // C
  Eigen::Matrix<double, kNx, kNx> soft_rows_inv_;  // C^-1: x = C^-1 y
  // d x_k / d(w, s_hi, s_lo) = C^-1 [I, I, -I], and its sparsity (fixed by C alone).
  Eigen::Matrix<double, kNx, 3 * kNs> state_map_;
  // T = diag(M, I): d(x_k, u_k) / d((w, s_hi, s_lo)_k, u_k), for the curvature blocks.
  Eigen::Matrix<double, kNx + kNu, 3 * kNs + kNu> stage_map_;
  // Lower triangle of the state cost's Hessian in (w, s_hi, s_lo): M' Q M is non-zero where two
  // columns of M share a state.
  std::vector<std::pair<int, int>> state_cost_pattern_;
  std::vector<int> increment_axes_;
  MpcInput input_;
  int jacobian_nonzeros_ = 0;
  int hessian_nonzeros_ = 0;
  // Cache of F and its Jacobian, keyed by the primal vector.
  std::vector<double> cached_x_;
  std::vector<StateVec> f_;
  std::vector<Eigen::Matrix<double, kNx, kNx + kNu>> jac_;
};

}  // namespace pantilt::control::mpc
