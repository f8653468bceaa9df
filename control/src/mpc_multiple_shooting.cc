#include <algorithm>
#include <cmath>
#include <cstring>
#include <stdexcept>

#include "pantilt/control/mpc/multiple_shooting.h"

namespace pantilt::control::mpc {
namespace {

constexpr double kInf = 1e19;  // Ipopt's default nlp_upper_bound_inf

double SlackL1(const MpcWeights& w, int i) {
  return IsJointRow(i) ? w.joint_slack_l1_per_rad : w.fov_slack_l1_per_px;
}
double SlackL2(const MpcWeights& w, int i) {
  return IsJointRow(i) ? w.joint_slack_l2_per_rad2 : w.fov_slack_l2_per_px2;
}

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
    : problem_(problem), hessian_(hessian) {
  std::string error;
  if (!problem_.IsValid(&error)) throw std::invalid_argument("mpc problem: " + error);
  q_ = StateWeights(problem_.weights);
  r_ = InputWeights(problem_.weights);
  s_ = IncrementWeights(problem_.weights);
  max_rate_ = MaxRates(problem_.limits);
  max_step_ = MaxAccels(problem_.limits) * problem_.dt_s;
  SoftConstraintBounds(problem_, &soft_lo_, &soft_hi_);
  f_.resize(N());
  jac_.resize(N());
}

int MultipleShootingNlp::jacobian_nonzeros() const {
  const int n = N();
  return n * kNx * (1 + kNu) + (n - 1) * kNx * kNx + 22 * n + 2 * kNu * (n - 1);
}

int MultipleShootingNlp::hessian_nonzeros() const {
  const int n = N();
  int nnz = kNu * n + kNu * (n - 1) + kNx * n + kNs * n;
  if (hessian_ == HessianMode::kExact) {
    const int z = kNx + kNu;
    nnz += kNu * (kNu + 1) / 2 + (n - 1) * z * (z + 1) / 2;
  }
  return nnz;
}

StateVec MultipleShootingNlp::StateAt(const double* x, int k) const {
  if (k == 0) return input_.x0;
  return Eigen::Map<const StateVec>(x + X(k));
}

InputVec MultipleShootingNlp::InputAt(const double* x, int k) const {
  if (k < 0) return input_.last_u;
  return Eigen::Map<const InputVec>(x + U(k));
}

void MultipleShootingNlp::Bounds(double* x_l, double* x_u, double* g_l, double* g_u) const {
  InputVec lo0, hi0;
  FirstInputBounds(problem_, input_.last_u, &lo0, &hi0);
  for (int k = 0; k < N(); ++k) {
    for (int j = 0; j < kNu; ++j) {
      x_l[U(k) + j] = k == 0 ? lo0(j) : -max_rate_(j);
      x_u[U(k) + j] = k == 0 ? hi0(j) : max_rate_(j);
    }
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
    for (int i = 0; i < kNs; ++i) {
      g_l[row] = -kInf;
      g_u[row++] = soft_hi_(i);
      g_l[row] = soft_lo_(i);
      g_u[row++] = kInf;
    }
  }
  for (int k = 1; k < N(); ++k) {
    for (int j = 0; j < kNu; ++j) {
      g_l[row] = -max_step_(j);
      g_u[row++] = max_step_(j);
    }
  }
}

double MultipleShootingNlp::Objective(const double* x) const {
  const MpcWeights& w = problem_.weights;
  double f = 0.0;
  for (int k = 0; k < N(); ++k) {
    const InputVec u = InputAt(x, k);
    const InputVec du = u - InputAt(x, k - 1);
    f += (r_.array() * u.array().square()).sum() + (s_.array() * du.array().square()).sum();
    const StateVec xs = StateAt(x, k + 1);
    f += StageScale(k + 1) * (q_.array() * xs.array().square()).sum();
    for (int i = 0; i < kNs; ++i) {
      const double sl = x[S(k + 1) + i];
      f += SlackL1(w, i) * sl + SlackL2(w, i) * sl * sl;
    }
  }
  return f;
}

void MultipleShootingNlp::Gradient(const double* x, double* grad) const {
  const MpcWeights& w = problem_.weights;
  for (int k = 0; k < N(); ++k) {
    const InputVec u = InputAt(x, k);
    InputVec g = 2.0 * r_.cwiseProduct(u) + 2.0 * s_.cwiseProduct(u - InputAt(x, k - 1));
    if (k + 1 < N()) g -= 2.0 * s_.cwiseProduct(InputAt(x, k + 1) - u);
    Eigen::Map<InputVec>(grad + U(k)) = g;
    Eigen::Map<StateVec>(grad + X(k + 1)) =
        2.0 * StageScale(k + 1) * q_.cwiseProduct(StateAt(x, k + 1));
    for (int i = 0; i < kNs; ++i) {
      grad[S(k + 1) + i] = SlackL1(w, i) + 2.0 * SlackL2(w, i) * x[S(k + 1) + i];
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
    f_[k] = StageWithJacobian(problem_.model, StateAt(x, k), InputAt(x, k),
                              input_.image_drift_pxps, problem_.dt_s, &jac_[k]);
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
      const double c = SoftConstraintRow(i).dot(xs);
      g[row++] = c - x[S(k + 1) + i];
      g[row++] = c + x[S(k + 1) + i];
    }
  }
  for (int k = 1; k < N(); ++k) {
    const InputVec du = InputAt(x, k) - InputAt(x, k - 1);
    for (int j = 0; j < kNu; ++j) g[row++] = du(j);
  }
}

void MultipleShootingNlp::JacobianStructure(int* rows, int* cols) const {
  int e = 0;
  auto put = [&](int r, int c) {
    rows[e] = r;
    cols[e++] = c;
  };
  for (int k = 0; k < N(); ++k) {
    for (int i = 0; i < kNx; ++i) {
      const int r = kNx * k + i;
      put(r, X(k + 1) + i);
      for (int j = 0; j < kNu; ++j) put(r, U(k) + j);
      if (k >= 1) {
        for (int j = 0; j < kNx; ++j) put(r, X(k) + j);
      }
    }
  }
  int row = kNx * N();
  for (int k = 0; k < N(); ++k) {
    for (int i = 0; i < kNs; ++i) {
      const Eigen::Matrix<double, 1, kNx> c = SoftConstraintRow(i);
      for (int side = 0; side < 2; ++side, ++row) {
        for (int j = 0; j < kNx; ++j) {
          if (c(j) != 0.0) put(row, X(k + 1) + j);
        }
        put(row, S(k + 1) + i);
      }
    }
  }
  for (int k = 1; k < N(); ++k) {
    for (int j = 0; j < kNu; ++j, ++row) {
      put(row, U(k) + j);
      put(row, U(k - 1) + j);
    }
  }
}

void MultipleShootingNlp::JacobianValues(const double* x, double* values) {
  UpdateStages(x);
  int e = 0;
  for (int k = 0; k < N(); ++k) {
    for (int i = 0; i < kNx; ++i) {
      values[e++] = 1.0;
      for (int j = 0; j < kNu; ++j) values[e++] = -jac_[k](i, kNx + j);
      if (k >= 1) {
        for (int j = 0; j < kNx; ++j) values[e++] = -jac_[k](i, j);
      }
    }
  }
  for (int k = 0; k < N(); ++k) {
    for (int i = 0; i < kNs; ++i) {
      const Eigen::Matrix<double, 1, kNx> c = SoftConstraintRow(i);
      for (int side = 0; side < 2; ++side) {
        for (int j = 0; j < kNx; ++j) {
          if (c(j) != 0.0) values[e++] = c(j);
        }
        values[e++] = side == 0 ? -1.0 : 1.0;
      }
    }
  }
  for (int k = 1; k < N(); ++k) {
    for (int j = 0; j < kNu; ++j) {
      values[e++] = 1.0;
      values[e++] = -1.0;
    }
  }
}

void MultipleShootingNlp::HessianStructure(int* rows, int* cols) const {
  int e = 0;
  auto put = [&](int r, int c) {
    rows[e] = r;
    cols[e++] = c;
  };
  for (int k = 0; k < N(); ++k) {
    for (int j = 0; j < kNu; ++j) put(U(k) + j, U(k) + j);
    if (k >= 1) {
      for (int j = 0; j < kNu; ++j) put(U(k) + j, U(k - 1) + j);
    }
    for (int j = 0; j < kNx; ++j) put(X(k + 1) + j, X(k + 1) + j);
    for (int i = 0; i < kNs; ++i) put(S(k + 1) + i, S(k + 1) + i);
  }
  if (hessian_ != HessianMode::kExact) return;
  for (int k = 0; k < N(); ++k) {
    // z = (x_k, u_k) in increasing variable index; x_0 is data, so stage 0 has u_0 only.
    std::vector<int> z;
    if (k >= 1) {
      for (int j = 0; j < kNx; ++j) z.push_back(X(k) + j);
    }
    for (int j = 0; j < kNu; ++j) z.push_back(U(k) + j);
    for (size_t a = 0; a < z.size(); ++a) {
      for (size_t b = 0; b <= a; ++b) put(z[a], z[b]);
    }
  }
}

void MultipleShootingNlp::AddCurvature(int k, const double* lambda, double* values,
                                       int* cursor) {
  // Hessian of -lambda^T F(z) by central differences of the exact (Jet) gradient.
  using Z = Eigen::Matrix<double, kNx + kNu, 1>;
  const Eigen::Map<const StateVec> lam(lambda + kNx * k);
  Z z;
  z << StateAt(cached_x_.data(), k), InputAt(cached_x_.data(), k);
  Eigen::Matrix<double, kNx + kNu, kNx + kNu> h;
  Eigen::Matrix<double, kNx, kNx + kNu> jp, jm;
  for (int j = 0; j < kNx + kNu; ++j) {
    const double step = 1e-6 * std::max(1.0, std::abs(z(j)));
    Z zp = z, zm = z;
    zp(j) += step;
    zm(j) -= step;
    StageWithJacobian(problem_.model, zp.head<kNx>(), zp.tail<kNu>(), input_.image_drift_pxps,
                      problem_.dt_s, &jp);
    StageWithJacobian(problem_.model, zm.head<kNx>(), zm.tail<kNu>(), input_.image_drift_pxps,
                      problem_.dt_s, &jm);
    h.col(j) = -(jp - jm).transpose() * lam / (2.0 * step);
  }
  h = 0.5 * (h + h.transpose()).eval();
  const int first = k >= 1 ? 0 : kNx;
  for (int a = first; a < kNx + kNu; ++a) {
    for (int b = first; b <= a; ++b) values[(*cursor)++] = h(a, b);
  }
}

void MultipleShootingNlp::HessianValues(const double* x, double obj_factor,
                                        const double* lambda, double* values) {
  const MpcWeights& w = problem_.weights;
  int e = 0;
  for (int k = 0; k < N(); ++k) {
    for (int j = 0; j < kNu; ++j) {
      const double next = k + 1 < N() ? s_(j) : 0.0;
      values[e++] = obj_factor * 2.0 * (r_(j) + s_(j) + next);
    }
    if (k >= 1) {
      for (int j = 0; j < kNu; ++j) values[e++] = -obj_factor * 2.0 * s_(j);
    }
    for (int j = 0; j < kNx; ++j) values[e++] = obj_factor * 2.0 * StageScale(k + 1) * q_(j);
    for (int i = 0; i < kNs; ++i) values[e++] = obj_factor * 2.0 * SlackL2(w, i);
  }
  if (hessian_ != HessianMode::kExact) return;
  UpdateStages(x);
  for (int k = 0; k < N(); ++k) AddCurvature(k, lambda, values, &e);
}

void MultipleShootingNlp::ColdStart(double* x) const {
  InputVec lo0, hi0;
  FirstInputBounds(problem_, input_.last_u, &lo0, &hi0);
  const InputVec u = input_.last_u.cwiseMax(lo0).cwiseMin(hi0);
  StateVec xs = input_.x0;
  for (int k = 0; k < N(); ++k) {
    Eigen::Map<InputVec>(x + U(k)) = u;
    xs = Rk4Step<double>(problem_.model, xs, u, input_.image_drift_pxps, problem_.dt_s);
    Eigen::Map<StateVec>(x + X(k + 1)) = xs;
    for (int i = 0; i < kNs; ++i) {
      const double c = SoftConstraintRow(i).dot(xs);
      x[S(k + 1) + i] = std::max({0.0, c - soft_hi_(i), soft_lo_(i) - c});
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
    for (int i = 0; i < kNs; ++i) {
      const double c = SoftConstraintRow(i).dot(xs);
      worst = std::max({worst, c - soft_hi_(i), soft_lo_(i) - c});
    }
  }
  solution->max_slack = worst;
  solution->cost = Objective(x);
}

}  // namespace pantilt::control::mpc
