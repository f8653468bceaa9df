// The two backends against each other and against closed forms, each run to convergence on
// one problem instance (tolerances far tighter than the real-time caps):
// - Ipopt and Ceres reach the same Ocp cost where no constraint binds and where a rate bound
//   binds; where a backend transcribes a constraint differently (BackendDifferences()), the
//   difference is measured and bounded;
// - without active constraints the first input of both is the finite-horizon Riccati (LQR)
//   input of the model linearised at rest;
// - with one pan bound active, the Ipopt solution satisfies the KKT conditions of the
//   multiple-shooting NLP (multipliers recovered by least squares, signs checked).
#include <array>
#include <cmath>
#include <cstdio>
#include <utility>
#include <vector>

#include <Eigen/Dense>
#include <gtest/gtest.h>

#include "pantilt/control/mpc/ceres_costs.h"
#include "pantilt/control/mpc/mpc_solver.h"
#include "pantilt/control/mpc/multiple_shooting.h"
#include "pantilt/control/mpc/ocp.h"

namespace pantilt::control::mpc {
namespace {

constexpr double kRestTilt_rad = 0.25;  // looking up at the person: a finite depth at e_v = 0

MpcSolution SolveConverged(MpcBackend backend, const MpcProblem& p, const MpcInput& in) {
  MpcSolverOptions o;
  o.backend = backend;
  o.untimed = true;
  o.warm_start = false;
  o.max_iterations = 500;
  o.ceres_max_iterations = 3000;
  o.tolerance = backend == MpcBackend::kIpopt ? 1e-10 : 1e-14;
  auto solver = MakeMpcSolver(p, o);
  MpcSolution s = solver->Solve(in);
  EXPECT_NE(s.status, SolveStatus::kFailed) << solver->name();
  return s;
}

struct Compared {
  double ipopt_cost, ceres_cost;
  double ipopt_violation, ceres_violation;  // soft
  double ipopt_hard, ceres_hard;            // hard-limit excess
  MpcSolution ipopt, ceres;
};

Compared Compare(const MpcProblem& p, const MpcInput& in) {
  const Ocp ocp(p);
  Compared c;
  c.ipopt = SolveConverged(MpcBackend::kIpopt, p, in);
  c.ceres = SolveConverged(MpcBackend::kCeres, p, in);
  c.ipopt_cost = ocp.Cost(in, c.ipopt.inputs, nullptr, &c.ipopt_violation, &c.ipopt_hard);
  c.ceres_cost = ocp.Cost(in, c.ceres.inputs, nullptr, &c.ceres_violation, &c.ceres_hard);
  std::printf("  ocp cost ipopt %.10g ceres %.10g (rel diff %.2e); soft violation %.3g / %.3g; "
              "hard excess %.3g / %.3g; iterations %d / %d, status %s / %s\n",
              c.ipopt_cost, c.ceres_cost, (c.ceres_cost - c.ipopt_cost) / c.ipopt_cost,
              c.ipopt_violation, c.ceres_violation, c.ipopt_hard, c.ceres_hard,
              c.ipopt.iterations, c.ceres.iterations, ToString(c.ipopt.status),
              ToString(c.ceres.status));
  return c;
}

// Accelerations high enough that no increment limit binds (the defaults bind at a few px of
// error: the first-input box is one control period's acceleration).
MpcProblem Problem(int horizon) {
  MpcProblem p;
  p.horizon = horizon;
  p.limits.base_speed.max_accel = 100.0;
  p.limits.base_yaw.max_accel = 100.0;
  p.limits.pan.max_accel = 200.0;
  p.limits.tilt.max_accel = 200.0;
  return p;
}

// Largest |u| / max_rate and |du| / max_increment over the plan, and whether u_0 is inside
// its box with room.
double Utilisation(const Ocp& ocp, const MpcInput& in, const std::vector<InputVec>& u) {
  InputVec lo0, hi0;
  ocp.FirstInputBounds(in.last_u, &lo0, &hi0);
  double worst = 0.0;
  InputVec prev = in.last_u;
  for (size_t k = 0; k < u.size(); ++k) {
    for (int j = 0; j < kNu; ++j) {
      double use = std::abs(u[k](j)) / ocp.max_rate()(j);
      if (k == 0) {
        const double half = 0.5 * (hi0(j) - lo0(j));
        use = std::max(use, std::abs(u[k](j) - 0.5 * (hi0(j) + lo0(j))) / half);
      } else {
        use = std::max(use, std::abs(u[k](j) - prev(j)) / ocp.max_increment()(j));
      }
      worst = std::max(worst, use);
    }
    prev = u[k];
  }
  return worst;
}

MpcInput SmallOffset(double scale) {
  MpcInput in;
  in.x0 << 6.0 * scale, -3.0 * scale, 4.0 * scale, 0.01 * scale, kRestTilt_rad + 0.004 * scale;
  return in;
}

TEST(BackendAgreement, SameOptimumWithNoConstraintActive) {
  const MpcProblem p = Problem(15);
  const MpcInput in = SmallOffset(1.0);
  const Compared c = Compare(p, in);
  const Ocp ocp(p);
  // Nothing binds: the two transcriptions are the same problem.
  EXPECT_LT(Utilisation(ocp, in, c.ipopt.inputs), 0.9);
  EXPECT_EQ(c.ipopt_violation, 0.0);
  EXPECT_EQ(c.ceres_violation, 0.0);
  EXPECT_NEAR(c.ceres_cost, c.ipopt_cost, 1e-7 * c.ipopt_cost);
  for (int k = 0; k < p.horizon; ++k) {
    EXPECT_LT((c.ceres.inputs[k] - c.ipopt.inputs[k]).lpNorm<Eigen::Infinity>(), 1e-5) << k;
  }
}

TEST(BackendAgreement, SameOptimumAtAnActiveRateBound) {
  MpcProblem p = Problem(15);
  p.limits.pan.max_rate = 0.3;  // a large offset saturates the pan
  p.limits.base_yaw.max_rate = 0.1;
  MpcInput in;
  in.x0 << 150.0, 10.0, 10.0, 0.0, kRestTilt_rad;
  in.last_u << 0.0, 0.1, -0.3, 0.0;
  const Compared c = Compare(p, in);
  double pan_at_bound = 0.0;
  for (const InputVec& u : c.ipopt.inputs) {
    pan_at_bound = std::max(pan_at_bound, std::abs(u(2)) / p.limits.pan.max_rate);
  }
  EXPECT_GT(pan_at_bound, 1.0 - 1e-6) << "the pan rate bound must be active";
  EXPECT_EQ(c.ipopt_violation, 0.0);
  EXPECT_LE(c.ceres_hard, 1e-12);  // the box manifold never leaves the box
  // The applied input is the same; the plan's tail is not: Ceres's tanh chart lets an input
  // that an early step pushed onto a bound stay there (its derivative vanishes at the bound;
  // measured: V_r at +0.8 instead of -0.8 on the last two stages, cost +1.9 %). Ipopt's
  // optimum is the better one, never the other way round.
  EXPECT_LT((c.ceres.inputs[0] - c.ipopt.inputs[0]).lpNorm<Eigen::Infinity>(), 1e-4);
  EXPECT_GE(c.ceres_cost, c.ipopt_cost * (1.0 - 1e-9));
  EXPECT_LT(c.ceres_cost, 1.03 * c.ipopt_cost);
}

// A person moving out of the image on the side the pan cannot follow (limit close, base slow):
// the field-of-view row is violated on the optimal plan.
MpcInput LeavingAtThePanLimit(MpcProblem* p) {
  p->limits.pan_max_rad = 0.3;
  p->limits.base_yaw.max_rate = 0.05;
  MpcInput in;
  in.x0 << -240.0, 0.0, 0.0, 0.27, kRestTilt_rad;
  in.image_drift_pxps << -150.0, 0.0, 0.0;
  return in;
}

// Without the L1 term both backends price a violation l2 v^2: the same problem.
TEST(BackendAgreement, SameOptimumAtAViolatedSoftConstraintWithoutL1) {
  MpcProblem p = Problem(15);
  MpcInput in = LeavingAtThePanLimit(&p);
  p.weights.fov_slack_l1_per_px = 0.0;
  p.weights.joint_slack_l1_per_rad = 0.0;
  const Compared c = Compare(p, in);
  EXPECT_GT(c.ipopt_violation, 0.05) << "a soft constraint must be violated";
  // Same problem; the gap is the tanh chart's stuck bound of the active-rate case (+0.7 %,
  // first inputs 0.0023 apart).
  EXPECT_LT((c.ceres.inputs[0] - c.ipopt.inputs[0]).lpNorm<Eigen::Infinity>(), 5e-3);
  EXPECT_GE(c.ceres_cost, c.ipopt_cost * (1.0 - 1e-9));
  EXPECT_LT(c.ceres_cost, 1.02 * c.ipopt_cost);
}

// A predicted person (limit layer, target lost): the image terms weigh fov_weight < 1. The Ocp,
// the multiple-shooting NLP and the Ceres residuals weigh them alike: at the same plan, the
// change of the weight changes each objective by the same amount (input costs do not depend
// on it; L1 off, which Ceres cannot hold).
TEST(BackendAgreement, ImageTermsOfAPredictedPersonAreWeightedAlike) {
  MpcProblem p = Problem(8);
  p.weights.fov_slack_l1_per_px = 0.0;
  p.weights.joint_slack_l1_per_rad = 0.0;
  MpcInput in;
  in.x0 << 420.0, 0.0, 0.0, 0.0, kRestTilt_rad;  // predicted beyond the right border
  in.image_drift_pxps << 100.0, 0.0, 0.0;
  const Ocp ocp(p);
  MultipleShootingNlp nlp(p, HessianMode::kGaussNewton);
  std::vector<double> x(nlp.num_variables());
  auto objectives = [&](double weight) {
    in.fov_weight = weight;
    nlp.SetInput(in);
    nlp.ColdStart(x.data());
    MpcSolution plan;
    nlp.Extract(x.data(), &plan);
    const auto trajectory = MakeTrajectoryCost(p, &in);
    std::vector<std::vector<double>> blocks;
    std::vector<const double*> ptrs;
    for (const InputVec& u : plan.inputs) blocks.push_back({u(0), u(1), u(2), u(3)});
    for (const auto& b : blocks) ptrs.push_back(b.data());
    std::vector<double> r(trajectory->num_residuals());
    EXPECT_TRUE(trajectory->Evaluate(ptrs.data(), r.data(), nullptr));
    double ceres = 0.0;
    for (double v : r) ceres += v * v;
    return std::array<double, 3>{ocp.Cost(in, plan.inputs), nlp.Objective(x.data()), ceres};
  };
  const auto full = objectives(1.0);
  const auto weighted = objectives(0.2);
  const double change = full[0] - weighted[0];
  EXPECT_GT(change, 1.0) << "an image constraint must be violated";
  EXPECT_NEAR(full[1] - weighted[1], change, 1e-9 * full[0]);
  EXPECT_NEAR(full[2] - weighted[2], change, 1e-9 * full[0]);
}

// BackendDifferences(), soft constraints: Ceres has no L1 term, so with it Ceres's plan is
// not the Ocp's optimum. Measured: how much worse, and how much more it violates.
TEST(BackendAgreement, ActiveSoftConstraintWithL1IsWhereCeresDiffers) {
  MpcProblem p = Problem(15);
  const MpcInput in = LeavingAtThePanLimit(&p);
  const Compared c = Compare(p, in);
  EXPECT_GT(c.ipopt_violation, 0.05);
  // Ipopt solves the Ocp as declared: Ceres cannot do better on its cost, and without the L1
  // price it violates more (measured: cost +5.3 %, violation 0.175 vs 0.134).
  EXPECT_GE(c.ceres_cost, c.ipopt_cost * (1.0 - 1e-9));
  EXPECT_GT(c.ceres_violation, 1.1 * c.ipopt_violation);
  EXPECT_LT(c.ceres_cost, 1.1 * c.ipopt_cost);
}

// BackendDifferences(), increments: hard in Ipopt, a steep penalty in Ceres. A large jump
// wanted at once: the increment limit binds; Ceres exceeds it a little, Ipopt not at all.
TEST(BackendAgreement, ActiveIncrementLimitIsWhereCeresDiffers) {
  MpcProblem p;  // the default accelerations
  p.horizon = 15;
  MpcInput in;
  in.x0 << 120.0, 10.0, 10.0, 0.0, kRestTilt_rad;
  const Compared c = Compare(p, in);
  const Ocp ocp(p);
  EXPECT_GT(Utilisation(ocp, in, c.ipopt.inputs), 1.0 - 1e-6) << "an increment must bind";
  EXPECT_LE(c.ipopt_hard, 1e-7);
  // Measured: Ceres exceeds an increment limit by 0.0078 and so reaches a lower cost than the
  // declared problem allows (-0.36 %).
  EXPECT_GT(c.ceres_hard, 1e-4);
  EXPECT_LT(c.ceres_hard, 0.02);
  EXPECT_NEAR(c.ceres_cost, c.ipopt_cost, 1e-2 * c.ipopt_cost);
}

// Finite-horizon Riccati recursion for the linearised OCP with the increment cost: the
// augmented state z_k = (dx_k, u_{k-1}), u_k = K_0 z_0 at k = 0.
InputVec RiccatiFirstInput(const Ocp& ocp, const StateVec& rest, const StateVec& dx0,
                           const InputVec& last_u) {
  Eigen::Matrix<double, kNx, kNx + kNu> j;
  ocp.StepWithJacobian(rest, InputVec::Zero(), Eigen::Vector3d::Zero(), &j);
  constexpr int kNz = kNx + kNu;
  using Mz = Eigen::Matrix<double, kNz, kNz>;
  Mz az = Mz::Zero();
  az.topLeftCorner<kNx, kNx>() = j.leftCols<kNx>();
  Eigen::Matrix<double, kNz, kNu> bz;
  bz << j.rightCols<kNu>(), Eigen::Matrix<double, kNu, kNu>::Identity();
  Eigen::Matrix<double, kNu, kNz> e = Eigen::Matrix<double, kNu, kNz>::Zero();
  e.rightCols<kNu>().setIdentity();
  const Eigen::Matrix<double, kNu, kNu> r = ocp.input_weight().asDiagonal();
  const Eigen::Matrix<double, kNu, kNu> s = ocp.increment_weight().asDiagonal();
  Mz p = Mz::Zero();  // V_N = 0: x_N's weight enters in the last stage
  Eigen::Matrix<double, kNu, kNz> k0 = Eigen::Matrix<double, kNu, kNz>::Zero();
  for (int k = ocp.N() - 1; k >= 0; --k) {
    Mz m = p;
    m.topLeftCorner<kNx, kNx>() += ocp.StateWeight(k + 1).asDiagonal().toDenseMatrix();
    const Eigen::Matrix<double, kNu, kNu> huu = r + s + bz.transpose() * m * bz;
    const Eigen::Matrix<double, kNu, kNz> huz = -s * e + bz.transpose() * m * az;
    const Mz hzz = e.transpose() * s * e + az.transpose() * m * az;
    const Eigen::Matrix<double, kNu, kNz> gain = -huu.ldlt().solve(huz);
    p = hzz + huz.transpose() * gain;
    p = (0.5 * (p + p.transpose())).eval();
    k0 = gain;
  }
  Eigen::Matrix<double, kNz, 1> z0;
  z0 << dx0, last_u;
  return k0 * z0;
}

TEST(BackendAgreement, UnconstrainedFirstInputIsTheRiccatiInput) {
  const MpcProblem p = Problem(20);
  const Ocp ocp(p);
  StateVec rest = StateVec::Zero();
  rest(4) = kRestTilt_rad;  // an equilibrium at zero cost (q_beta = 0 by default)
  ASSERT_EQ(p.weights.q_beta_per_rad2, 0.0);
  double previous_error = 0.0;
  for (double scale : {1.0, 0.25}) {
    MpcInput in = SmallOffset(scale);
    in.last_u << 0.002 * scale, -0.003 * scale, 0.004 * scale, 0.001 * scale;
    const InputVec lqr = RiccatiFirstInput(ocp, rest, in.x0 - rest, in.last_u);
    double error = 0.0;
    for (MpcBackend b : {MpcBackend::kIpopt, MpcBackend::kCeres}) {
      const MpcSolution s = SolveConverged(b, p, in);
      EXPECT_LT(Utilisation(ocp, in, s.inputs), 0.9);
      EXPECT_EQ(s.max_slack, 0.0);
      const double e = (s.inputs[0] - lqr).norm() / lqr.norm();
      std::printf("  scale %.2f %s: |u0 - u0_lqr| / |u0_lqr| = %.3e (|u0_lqr| = %.3e)\n", scale,
                  b == MpcBackend::kIpopt ? "ipopt" : "ceres", e, lqr.norm());
      EXPECT_LT(e, 0.03);
      error = std::max(error, e);
    }
    // The gap is the model's nonlinearity: it shrinks with the offset (linearly in the
    // relative error), which a wrong gain would not.
    if (previous_error > 0.0) {
      EXPECT_LT(error, 0.5 * previous_error);
    }
    previous_error = error;
  }
}

// KKT at an active pan bound, on the multiple-shooting NLP the Ipopt backend solves: the
// primal point is rebuilt from the Ipopt plan (SetState: slacks = violations), the active set read off
// it, and the multipliers found by least squares on the stationarity condition.
TEST(BackendAgreement, KktHoldsWithOneActivePanBound) {
  MpcProblem p = Problem(10);
  p.limits.pan_max_rad = 0.3;
  p.limits.base_yaw.max_rate = 0.05;
  MpcInput in;
  in.x0 << -120.0, 0.0, 0.0, 0.25, kRestTilt_rad;
  in.image_drift_pxps << -40.0, 0.0, 0.0;
  const MpcSolution sol = SolveConverged(MpcBackend::kIpopt, p, in);

  MultipleShootingNlp nlp(p, HessianMode::kGaussNewton);
  nlp.SetInput(in);
  const int n = nlp.num_variables();
  const int m = nlp.num_constraints();
  std::vector<double> x(n);
  int pan_active_stages = 0;
  for (int k = 0; k < p.horizon; ++k) {
    Eigen::Map<InputVec>(x.data() + MultipleShootingNlp::U(k)) = sol.inputs[k];
    nlp.SetState(x.data(), k + 1, sol.states[k + 1]);
    if (sol.states[k + 1](3) > p.limits.pan_max_rad - 1e-6) ++pan_active_stages;
  }
  ASSERT_GT(pan_active_stages, 0) << "the pan bound must be reached";

  std::vector<double> xl(n), xu(n), gl(m), gu(m), g(m), grad(n);
  nlp.Bounds(xl.data(), xu.data(), gl.data(), gu.data());
  nlp.Constraints(x.data(), g.data());
  nlp.Gradient(x.data(), grad.data());
  const int nnz = nlp.jacobian_nonzeros();
  std::vector<int> rows(nnz), cols(nnz);
  std::vector<double> vals(nnz);
  nlp.JacobianStructure(rows.data(), cols.data());
  nlp.JacobianValues(x.data(), vals.data());
  Eigen::MatrixXd jac = Eigen::MatrixXd::Zero(m, n);
  for (int e = 0; e < nnz; ++e) jac(rows[e], cols[e]) += vals[e];

  // Primal feasibility, and the active set with the sign each multiplier must have:
  // d/dx [f + sum sign * mu (g - bound)] = 0, mu >= 0 (equalities: any sign).
  constexpr double kActive = 1e-6;
  std::vector<Eigen::VectorXd> columns;
  std::vector<bool> signed_multiplier;
  std::vector<std::pair<int, int>> pan_rows;  // (multiplier index, stage) of the pan bound
  for (int r = 0; r < m; ++r) {
    // Ipopt's acceptable level: constraint violation to 1e-6.
    EXPECT_GE(g[r], gl[r] - 1e-6) << r;
    EXPECT_LE(g[r], gu[r] + 1e-6) << r;
    if (gl[r] == gu[r]) {
      columns.push_back(jac.row(r).transpose());
      signed_multiplier.push_back(false);
    } else if (g[r] > gu[r] - kActive) {
      columns.push_back(jac.row(r).transpose());
      signed_multiplier.push_back(true);
    } else if (g[r] < gl[r] + kActive) {
      columns.push_back(-jac.row(r).transpose());
      signed_multiplier.push_back(true);
    }
  }
  constexpr int kPan = 3;  // Ocp::soft()'s pan range, a bound on the soft value w
  for (int v = 0; v < n; ++v) {
    if (x[v] > xu[v] - kActive) {
      columns.push_back(Eigen::VectorXd::Unit(n, v));
      signed_multiplier.push_back(true);
      for (int k = 1; k <= p.horizon; ++k) {
        if (v == MultipleShootingNlp::W(k) + kPan) {
          pan_rows.emplace_back(static_cast<int>(columns.size()) - 1, k);
        }
      }
    } else if (x[v] < xl[v] + kActive) {
      columns.push_back(-Eigen::VectorXd::Unit(n, v));
      signed_multiplier.push_back(true);
    }
  }
  ASSERT_EQ(pan_rows.size(), static_cast<size_t>(pan_active_stages));
  Eigen::MatrixXd a(n, static_cast<int>(columns.size()));
  for (size_t c = 0; c < columns.size(); ++c) a.col(static_cast<int>(c)) = columns[c];
  const Eigen::VectorXd gf = Eigen::Map<Eigen::VectorXd>(grad.data(), n);
  const Eigen::VectorXd mu = a.colPivHouseholderQr().solve(-gf);
  const double stationarity = (gf + a * mu).lpNorm<Eigen::Infinity>();
  std::printf("  KKT: %d active pan stages, %ld active rows/bounds, stationarity residual %.2e "
              "(|grad f| %.2e)\n",
              pan_active_stages, static_cast<long>(columns.size()), stationarity,
              gf.lpNorm<Eigen::Infinity>());
  EXPECT_LT(stationarity, 1e-6 * std::max(1.0, gf.lpNorm<Eigen::Infinity>()));
  for (int c = 0; c < mu.size(); ++c) {
    if (signed_multiplier[c]) {
      EXPECT_GE(mu(c), -1e-6) << "multiplier " << c;
    }
  }
  // The pan bounds' multipliers: where the bound holds (no violation), positive (it really
  // holds the plan back) and below the L1 price (the exact penalty keeps the slack at zero);
  // where the marginal value exceeds the price (the terminal stage, weighted 5x), the slack
  // is positive and the multiplier is its marginal price l1 + 2 l2 v.
  const SoftConstraint& pan = nlp.ocp().soft()[kPan];
  int held = 0;
  for (auto [c, k] : pan_rows) {
    const double v = pan.Violation(sol.states[k]);
    std::printf("  stage %d: pan multiplier %.6g, violation %.3g rad (L1 price %.4g)\n", k, mu(c),
                v, pan.l1);
    if (v < 1e-7) {
      ++held;
      EXPECT_GT(mu(c), 1e-6);
      EXPECT_LT(mu(c), pan.l1);
    } else {
      EXPECT_NEAR(mu(c), pan.l1 + 2.0 * pan.l2 * v, 1e-4 * pan.l1);
    }
  }
  EXPECT_GT(held, 0);
}

TEST(BackendDifferences, ListsEachDifferenceOnce) {
  const auto& d = BackendDifferences();
  EXPECT_EQ(d.size(), 3u);
  for (const auto& e : d) {
    EXPECT_NE(std::string(e.element), "");
    EXPECT_NE(std::string(e.measured), "");
  }
}

}  // namespace
}  // namespace pantilt::control::mpc
