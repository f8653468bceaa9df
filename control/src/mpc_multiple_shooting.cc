#include <algorithm>
#include <cmath>
#include <cstring>
#include <stdexcept>

#include <Eigen/LU>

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
  for (int i = 0; i < kNs; ++i) soft_rows_.row(i) = ocp_.soft()[i].row;
  const Eigen::FullPivLU<Eigen::Matrix<double, kNx, kNx>> lu(soft_rows_);
  if (!lu.isInvertible()) {
    throw std::logic_error("multiple shooting: the soft rows are not a change of coordinates");
  }
  soft_rows_inv_ = lu.inverse();
  state_map_ << soft_rows_inv_, soft_rows_inv_, -soft_rows_inv_;
  stage_map_.setZero();
  stage_map_.topLeftCorner<kNx, 3 * kNs>() = state_map_;
  stage_map_.bottomRightCorner<kNu, kNu>().setIdentity();
  for (int a = 0; a < 3 * kNs; ++a) {
    for (int b = 0; b <= a; ++b) {
      if ((state_map_.col(a).array() != 0.0 && state_map_.col(b).array() != 0.0).any()) {
        state_cost_pattern_.emplace_back(a, b);
      }
    }
  }
  for (int j = 0; j < kNu; ++j) {
    if (ocp_.max_increment()(j) < kInf) increment_axes_.push_back(j);
  }
  f_.resize(N());
  jac_.assign(N(), Eigen::Matrix<double, kNx, kNx + kNu>::Zero());
  VisitJacobian([this](int, int, double) { ++jacobian_nonzeros_; });
  VisitHessianStructure([this](int, int) { ++hessian_nonzeros_; });
}

StateVec MultipleShootingNlp::SoftValuesAt(const double* x, int k) const {
  return Eigen::Map<const StateVec>(x + W(k)) + Eigen::Map<const StateVec>(x + SHi(k)) -
         Eigen::Map<const StateVec>(x + SLo(k));
}

StateVec MultipleShootingNlp::StateAt(const double* x, int k) const {
  if (k == 0) return input_.x0;
  return soft_rows_inv_ * SoftValuesAt(x, k);
}

InputVec MultipleShootingNlp::InputAt(const double* x, int k) const {
  if (k < 0) return input_.last_u;
  return Eigen::Map<const InputVec>(x + U(k));
}

void MultipleShootingNlp::SetState(double* x, int k, const StateVec& state) const {
  const StateVec y = soft_rows_ * state;
  for (int i = 0; i < kNs; ++i) {
    const SoftConstraint& c = ocp_.soft()[i];
    x[W(k) + i] = std::clamp(y(i), c.lower, c.upper);
    x[SHi(k) + i] = std::max(0.0, y(i) - c.upper);
    x[SLo(k) + i] = std::max(0.0, c.lower - y(i));
  }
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
    for (int i = 0; i < kNs; ++i) {
      const SoftConstraint& c = ocp_.soft()[i];
      x_l[W(k + 1) + i] = std::max(c.lower, -kInf);
      x_u[W(k + 1) + i] = std::min(c.upper, kInf);
      x_l[SHi(k + 1) + i] = x_l[SLo(k + 1) + i] = 0.0;
      x_u[SHi(k + 1) + i] = x_u[SLo(k + 1) + i] = kInf;
    }
  }
  int row = 0;
  for (; row < kNx * N(); ++row) g_l[row] = g_u[row] = 0.0;
  for (int k = 1; k < N(); ++k) {
    for (int j : increment_axes_) {
      g_l[row] = -ocp_.max_increment()(j);
      g_u[row++] = ocp_.max_increment()(j);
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
      const SoftConstraint& c = ocp_.soft()[i];
      f += Ocp::SoftWeight(i, input_) * (c.Price(x[SHi(k + 1) + i]) + c.Price(x[SLo(k + 1) + i]));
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
    const StateVec dq = 2.0 * ocp_.StateWeight(k + 1).cwiseProduct(StateAt(x, k + 1));
    Eigen::Map<Eigen::Matrix<double, 3 * kNs, 1>>(grad + W(k + 1)) = state_map_.transpose() * dq;
    for (int i = 0; i < kNs; ++i) {
      const SoftConstraint& c = ocp_.soft()[i];
      const double w = Ocp::SoftWeight(i, input_);
      grad[SHi(k + 1) + i] += w * (c.l1 + 2.0 * c.l2 * x[SHi(k + 1) + i]);
      grad[SLo(k + 1) + i] += w * (c.l1 + 2.0 * c.l2 * x[SLo(k + 1) + i]);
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
  for (int k = 1; k < N(); ++k) {
    const InputVec du = InputAt(x, k) - InputAt(x, k - 1);
    for (int j : increment_axes_) g[row++] = du(j);
  }
}

template <typename Visit>
void MultipleShootingNlp::VisitJacobian(Visit visit) const {
  // Dynamics rows x_{k+1} - F(x_k, u_k), with x_k = M (w, s_hi, s_lo)_k: M's non-zeros for the
  // new state, every entry of dF/dx M for the old one (the structure must not depend on values).
  for (int k = 0; k < N(); ++k) {
    const Eigen::Matrix<double, kNx, 3 * kNs> jx = jac_[k].leftCols<kNx>() * state_map_;
    for (int i = 0; i < kNx; ++i) {
      const int r = kNx * k + i;
      for (int c = 0; c < 3 * kNs; ++c) {
        if (state_map_(i, c) != 0.0) visit(r, W(k + 1) + c, state_map_(i, c));
      }
      for (int j = 0; j < kNu; ++j) visit(r, U(k) + j, -jac_[k](i, kNx + j));
      if (k >= 1) {
        for (int c = 0; c < 3 * kNs; ++c) visit(r, W(k) + c, -jx(i, c));
      }
    }
  }
  // Increment rows u_k - u_{k-1}, k >= 1, on the axes that have them.
  int row = first_increment_row();
  for (int k = 1; k < N(); ++k) {
    for (int j : increment_axes_) {
      visit(row, U(k) + j, 1.0);
      visit(row++, U(k - 1) + j, -1.0);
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
    for (const auto& [a, b] : state_cost_pattern_) visit(W(k + 1) + a, W(k + 1) + b);
    for (int i = 0; i < kNs; ++i) {
      visit(SHi(k + 1) + i, SHi(k + 1) + i);
      visit(SLo(k + 1) + i, SLo(k + 1) + i);
    }
  }
  if (hessian_ != HessianMode::kExact) return;
  for (int k = 0; k < N(); ++k) {
    // z = ((w, s_hi, s_lo)_k, u_k) in increasing variable index; x_0 is data, so stage 0 has
    // u_0 only.
    int z[3 * kNs + kNu];
    int nz = 0;
    if (k >= 1) {
      for (int c = 0; c < 3 * kNs; ++c) z[nz++] = W(k) + c;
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
  // Back to the variables: x_k = M (w, s_hi, s_lo)_k is linear, so the curvature there is
  // T' h T.
  const Eigen::Matrix<double, kNx + kNu, kNx + kNu> sym = 0.5 * (h + h.transpose());
  const Eigen::Matrix<double, 3 * kNs + kNu, 3 * kNs + kNu> hz =
      stage_map_.transpose() * sym * stage_map_;
  const int first_z = k >= 1 ? 0 : 3 * kNs;
  for (int a = first_z; a < 3 * kNs + kNu; ++a) {
    for (int b = first_z; b <= a; ++b) values[(*cursor)++] = hz(a, b);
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
    for (const auto& [a, b] : state_cost_pattern_) {
      values[e++] = obj_factor * 2.0 * (q.array() * state_map_.col(a).array() *
                                        state_map_.col(b).array()).sum();
    }
    for (int i = 0; i < kNs; ++i) {
      const double price = obj_factor * 2.0 * Ocp::SoftWeight(i, input_) * ocp_.soft()[i].l2;
      values[e++] = price;  // s_hi
      values[e++] = price;  // s_lo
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
    SetState(x, k + 1, xs);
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
    SetState(x, k + 1, xs);
  }
}

void MultipleShootingNlp::ShiftVariables(const double* previous, double* shifted,
                                         double stages) const {
  ShiftBlocks(previous, shifted, 0, kStride, N(), stages);
}

void MultipleShootingNlp::ShiftConstraintMultipliers(const double* previous, double* shifted,
                                                     double stages) const {
  ShiftBlocks(previous, shifted, 0, kNx, N(), stages);
  const int axes = static_cast<int>(increment_axes_.size());
  if (N() > 1 && axes > 0) {
    ShiftBlocks(previous, shifted, first_increment_row(), axes, N() - 1, stages);
  }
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
