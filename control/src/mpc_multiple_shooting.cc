#include <algorithm>
#include <cmath>
#include <cstring>
#include <stdexcept>

#include "pantilt/control/mpc/multiple_shooting.h"

namespace pantilt::control::mpc {
namespace {

constexpr double kInf = 1e19;  // Ipopt's default nlp_upper_bound_inf

}  // namespace

void ShiftBlocks(const double* previous, double* shifted, int base, int width, int count,
                 double stages) {
  // Block k of the new plan starts `stages` later on the old plan's time axis; between two old
  // blocks it is their linear blend (which keeps multipliers and slacks non-negative), past the
  // end the last block is held.
  const double shift = std::isfinite(stages) ? std::max(0.0, stages) : 1.0;
  for (int k = 0; k < count; ++k) {
    const double at = std::min(static_cast<double>(count - 1), k + shift);
    const int lo = static_cast<int>(std::floor(at));
    const int hi = std::min(lo + 1, count - 1);
    const double w = at - lo;
    for (int j = 0; j < width; ++j) {
      shifted[base + width * k + j] =
          (1.0 - w) * previous[base + width * lo + j] + w * previous[base + width * hi + j];
    }
  }
}

MultipleShootingNlp::MultipleShootingNlp(const MpcProblem& problem, HessianMode hessian)
    : ocp_(problem), hessian_(hessian) {
  f_.resize(N());
  jac_.assign(N(), Eigen::Matrix<double, kNx, kNx + kNu>::Zero());
  VisitJacobian([this](int, int, double) { ++jacobian_nonzeros_; });
  VisitHessianStructure([this](int, int) { ++hessian_nonzeros_; });
}

StateVec MultipleShootingNlp::StateAt(const double* x, int k) const {
  if (k == 0) return input_.x0;
  return Eigen::Map<const StateVec>(x + X(k));
}

InputVec MultipleShootingNlp::InputAt(const double* x, int k) const {
  if (k < 0) return input_.last_u;
  return Eigen::Map<const InputVec>(x + U(k));
}

void MultipleShootingNlp::InputBox(int k, InputVec* lower, InputVec* upper) const {
  if (k == 0) {
    ocp_.FirstInputBounds(input_.last_u, lower, upper);
    return;
  }
  *lower = -ocp_.max_rate();
  *upper = ocp_.max_rate();
}

void MultipleShootingNlp::Bounds(double* x_l, double* x_u, double* g_l, double* g_u) const {
  for (int k = 0; k < N(); ++k) {
    InputVec lo, hi;
    InputBox(k, &lo, &hi);
    Eigen::Map<InputVec>(x_l + U(k)) = lo;
    Eigen::Map<InputVec>(x_u + U(k)) = hi;
    for (int j = 0; j < kNx; ++j) {
      x_l[X(k + 1) + j] = -kInf;
      x_u[X(k + 1) + j] = kInf;
    }
    for (int i = 0; i < kNs; ++i) {
      x_l[S(k + 1) + i] = 0.0;
      x_u[S(k + 1) + i] = kInf;
    }
  }
  int row = 0;
  for (; row < kNx * N(); ++row) g_l[row] = g_u[row] = 0.0;
  for (int k = 0; k < N(); ++k) {
    for (const SoftConstraint& c : ocp_.soft()) {
      g_l[row] = -kInf;
      g_u[row++] = c.upper;
      g_l[row] = c.lower;
      g_u[row++] = kInf;
    }
  }
  for (int k = 1; k < N(); ++k) {
    for (int j = 0; j < kNu; ++j) {
      const double limit = std::min(ocp_.max_increment()(j), kInf);  // inf: no row bound
      g_l[row] = -limit;
      g_u[row++] = limit;
    }
  }
}

double MultipleShootingNlp::Objective(const double* x) const {
  const InputVec& r = ocp_.input_weight();
  const InputVec& s = ocp_.increment_weight();
  double f = 0.0;
  for (int k = 0; k < N(); ++k) {
    const InputVec u = InputAt(x, k);
    const InputVec du = u - InputAt(x, k - 1);
    f += (r.array() * u.array().square()).sum() + (s.array() * du.array().square()).sum();
    const StateVec xs = StateAt(x, k + 1);
    f += (ocp_.StateWeight(k + 1).array() * xs.array().square()).sum();
    for (int i = 0; i < kNs; ++i) {
      f += Ocp::SoftWeight(i, input_) * ocp_.soft()[i].Price(x[S(k + 1) + i]);
    }
  }
  return f;
}

void MultipleShootingNlp::Gradient(const double* x, double* grad) const {
  const InputVec& r = ocp_.input_weight();
  const InputVec& s = ocp_.increment_weight();
  for (int k = 0; k < N(); ++k) {
    const InputVec u = InputAt(x, k);
    InputVec g = 2.0 * r.cwiseProduct(u) + 2.0 * s.cwiseProduct(u - InputAt(x, k - 1));
    if (k + 1 < N()) g -= 2.0 * s.cwiseProduct(InputAt(x, k + 1) - u);
    Eigen::Map<InputVec>(grad + U(k)) = g;
    Eigen::Map<StateVec>(grad + X(k + 1)) =
        2.0 * ocp_.StateWeight(k + 1).cwiseProduct(StateAt(x, k + 1));
    for (int i = 0; i < kNs; ++i) {
      const SoftConstraint& c = ocp_.soft()[i];
      grad[S(k + 1) + i] = Ocp::SoftWeight(i, input_) * (c.l1 + 2.0 * c.l2 * x[S(k + 1) + i]);
    }
  }
}

void MultipleShootingNlp::UpdateStages(const double* x) {
  const int n = num_variables();
  if (static_cast<int>(cached_x_.size()) == n &&
      std::memcmp(cached_x_.data(), x, sizeof(double) * n) == 0) {
    return;
  }
  for (int k = 0; k < N(); ++k) {
    f_[k] = ocp_.StepWithJacobian(StateAt(x, k), InputAt(x, k), input_.image_drift_pxps,
                                  &jac_[k]);
  }
  cached_x_.assign(x, x + n);
}

void MultipleShootingNlp::Constraints(const double* x, double* g) {
  UpdateStages(x);
  int row = 0;
  for (int k = 0; k < N(); ++k) {
    const StateVec d = StateAt(x, k + 1) - f_[k];
    for (int i = 0; i < kNx; ++i) g[row++] = d(i);
  }
  for (int k = 0; k < N(); ++k) {
    const StateVec xs = StateAt(x, k + 1);
    for (int i = 0; i < kNs; ++i) {
      const double c = ocp_.soft()[i].Value(xs);
      g[row++] = c - x[S(k + 1) + i];
      g[row++] = c + x[S(k + 1) + i];
    }
  }
  for (int k = 1; k < N(); ++k) {
    const InputVec du = InputAt(x, k) - InputAt(x, k - 1);
    for (int j = 0; j < kNu; ++j) g[row++] = du(j);
  }
}

template <typename Visit>
void MultipleShootingNlp::VisitJacobian(Visit visit) const {
  // Dynamics rows x_{k+1} - F(x_k, u_k).
  for (int k = 0; k < N(); ++k) {
    for (int i = 0; i < kNx; ++i) {
      const int r = kNx * k + i;
      visit(r, X(k + 1) + i, 1.0);
      for (int j = 0; j < kNu; ++j) visit(r, U(k) + j, -jac_[k](i, kNx + j));
      if (k >= 1) {
        for (int j = 0; j < kNx; ++j) visit(r, X(k) + j, -jac_[k](i, j));
      }
    }
  }
  // Soft rows c x - s (upper side), c x + s (lower side): the non-zeros of c only.
  int row = kNx * N();
  for (int k = 0; k < N(); ++k) {
    for (int i = 0; i < kNs; ++i) {
      const Eigen::Matrix<double, 1, kNx>& c = ocp_.soft()[i].row;
      for (int side = 0; side < 2; ++side, ++row) {
        for (int j = 0; j < kNx; ++j) {
          if (c(j) != 0.0) visit(row, X(k + 1) + j, c(j));
        }
        visit(row, S(k + 1) + i, side == 0 ? -1.0 : 1.0);
      }
    }
  }
  // Increment rows u_k - u_{k-1}, k >= 1.
  for (int k = 1; k < N(); ++k) {
    for (int j = 0; j < kNu; ++j, ++row) {
      visit(row, U(k) + j, 1.0);
      visit(row, U(k - 1) + j, -1.0);
    }
  }
}

void MultipleShootingNlp::JacobianStructure(int* rows, int* cols) const {
  int e = 0;
  VisitJacobian([&](int r, int c, double) {
    rows[e] = r;
    cols[e++] = c;
  });
}

void MultipleShootingNlp::JacobianValues(const double* x, double* values) {
  UpdateStages(x);
  int e = 0;
  VisitJacobian([&](int, int, double v) { values[e++] = v; });
}

template <typename Visit>
void MultipleShootingNlp::VisitHessianStructure(Visit visit) const {
  for (int k = 0; k < N(); ++k) {
    for (int j = 0; j < kNu; ++j) visit(U(k) + j, U(k) + j);
    if (k >= 1) {
      for (int j = 0; j < kNu; ++j) visit(U(k) + j, U(k - 1) + j);
    }
    for (int j = 0; j < kNx; ++j) visit(X(k + 1) + j, X(k + 1) + j);
    for (int i = 0; i < kNs; ++i) visit(S(k + 1) + i, S(k + 1) + i);
  }
  if (hessian_ != HessianMode::kExact) return;
  for (int k = 0; k < N(); ++k) {
    // z = (x_k, u_k) in increasing variable index; x_0 is data, so stage 0 has u_0 only.
    int z[kNx + kNu];
    int nz = 0;
    if (k >= 1) {
      for (int j = 0; j < kNx; ++j) z[nz++] = X(k) + j;
    }
    for (int j = 0; j < kNu; ++j) z[nz++] = U(k) + j;
    for (int a = 0; a < nz; ++a) {
      for (int b = 0; b <= a; ++b) visit(z[a], z[b]);
    }
  }
}

void MultipleShootingNlp::HessianStructure(int* rows, int* cols) const {
  int e = 0;
  VisitHessianStructure([&](int r, int c) {
    rows[e] = r;
    cols[e++] = c;
  });
}

void MultipleShootingNlp::AddCurvature(int k, const double* lambda, double* values,
                                       int* cursor) {
  // Hessian of -lambda' F(z) by forward differences of the exact Jet Jacobian, the unperturbed
  // one taken from the cache: one stage evaluation per free direction (x_0 is data, so stage 0
  // has only the 4 input directions). The step balances the O(h) truncation against the
  // Jacobian's round-off (exact to machine precision): relative error about 1e-7.
  using Z = Eigen::Matrix<double, kNx + kNu, 1>;
  const Eigen::Map<const StateVec> lam(lambda + kNx * k);
  Z z;
  z << StateAt(cached_x_.data(), k), InputAt(cached_x_.data(), k);
  const int first = k >= 1 ? 0 : kNx;
  Eigen::Matrix<double, kNx + kNu, kNx + kNu> h = Eigen::Matrix<double, kNx + kNu, kNx + kNu>::Zero();
  Eigen::Matrix<double, kNx, kNx + kNu> jp;
  const Eigen::Matrix<double, 1, kNx + kNu> lam_j = lam.transpose() * jac_[k];
  for (int j = first; j < kNx + kNu; ++j) {
    const double step = 1e-7 * std::max(1.0, std::abs(z(j)));
    Z zp = z;
    zp(j) += step;
    ocp_.StepWithJacobian(zp.head<kNx>(), zp.tail<kNu>(), input_.image_drift_pxps, &jp);
    h.col(j) = -(lam.transpose() * jp - lam_j).transpose() / step;
  }
  for (int a = first; a < kNx + kNu; ++a) {
    for (int b = first; b <= a; ++b) values[(*cursor)++] = 0.5 * (h(a, b) + h(b, a));
  }
}

void MultipleShootingNlp::HessianValues(const double* x, double obj_factor,
                                        const double* lambda, double* values) {
  const InputVec& r = ocp_.input_weight();
  const InputVec& s = ocp_.increment_weight();
  int e = 0;
  for (int k = 0; k < N(); ++k) {
    for (int j = 0; j < kNu; ++j) {
      const double next = k + 1 < N() ? s(j) : 0.0;
      values[e++] = obj_factor * 2.0 * (r(j) + s(j) + next);
    }
    if (k >= 1) {
      for (int j = 0; j < kNu; ++j) values[e++] = -obj_factor * 2.0 * s(j);
    }
    const StateVec& q = ocp_.StateWeight(k + 1);
    for (int j = 0; j < kNx; ++j) values[e++] = obj_factor * 2.0 * q(j);
    for (int i = 0; i < kNs; ++i) {
      values[e++] = obj_factor * 2.0 * Ocp::SoftWeight(i, input_) * ocp_.soft()[i].l2;
    }
  }
  if (hessian_ != HessianMode::kExact) return;
  UpdateStages(x);
  for (int k = 0; k < N(); ++k) AddCurvature(k, lambda, values, &e);
}

void MultipleShootingNlp::ColdStart(double* x) const {
  InputVec lo0, hi0;
  ocp_.FirstInputBounds(input_.last_u, &lo0, &hi0);
  const InputVec u = input_.last_u.cwiseMax(lo0).cwiseMin(hi0);
  StateVec xs = input_.x0;
  for (int k = 0; k < N(); ++k) {
    Eigen::Map<InputVec>(x + U(k)) = u;
    xs = ocp_.Step(xs, u, input_.image_drift_pxps);
    Eigen::Map<StateVec>(x + X(k + 1)) = xs;
    for (int i = 0; i < kNs; ++i) x[S(k + 1) + i] = ocp_.soft()[i].Violation(xs);
  }
}

void MultipleShootingNlp::Resimulate(double* x) const {
  StateVec xs = input_.x0;
  for (int k = 0; k < N(); ++k) {
    Eigen::Map<InputVec> u(x + U(k));
    InputVec lo, hi;
    InputBox(k, &lo, &hi);
    u = u.cwiseMax(lo).cwiseMin(hi);
    xs = ocp_.Step(xs, u, input_.image_drift_pxps);
    Eigen::Map<StateVec>(x + X(k + 1)) = xs;
    for (int i = 0; i < kNs; ++i) {
      x[S(k + 1) + i] = std::max(x[S(k + 1) + i], ocp_.soft()[i].Violation(xs));
    }
  }
}

void MultipleShootingNlp::ShiftVariables(const double* previous, double* shifted,
                                         double stages) const {
  ShiftBlocks(previous, shifted, 0, kStride, N(), stages);
}

void MultipleShootingNlp::ShiftConstraintMultipliers(const double* previous, double* shifted,
                                                     double stages) const {
  ShiftBlocks(previous, shifted, 0, kNx, N(), stages);
  ShiftBlocks(previous, shifted, kNx * N(), 2 * kNs, N(), stages);
  if (N() > 1) ShiftBlocks(previous, shifted, kNx * N() + 2 * kNs * N(), kNu, N() - 1, stages);
}

void MultipleShootingNlp::Extract(const double* x, MpcSolution* solution) const {
  solution->inputs.resize(N());
  solution->states.resize(N() + 1);
  solution->states[0] = input_.x0;
  double worst = 0.0;
  for (int k = 0; k < N(); ++k) {
    solution->inputs[k] = InputAt(x, k);
    const StateVec xs = StateAt(x, k + 1);
    solution->states[k + 1] = xs;
    for (const SoftConstraint& c : ocp_.soft()) worst = std::max(worst, c.Violation(xs));
  }
  solution->max_slack = worst;
  solution->cost = Objective(x);
}

}  // namespace pantilt::control::mpc
