// The multiple-shooting NLP's derivatives against central finite differences of its own values.
#include <cmath>
#include <random>
#include <vector>

#include <gtest/gtest.h>

#include "closed_loop_harness.h"
#include "pantilt/control/mpc/multiple_shooting.h"

namespace pantilt::control::mpc {
namespace {

MpcInput RandomInput(std::mt19937* rng) {
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  MpcInput in;
  in.x0 << 100 * u(*rng), 20 * u(*rng), 40 * u(*rng), 0.5 * u(*rng), 0.3 + 0.1 * u(*rng);
  in.last_u << 0.3 * u(*rng), 0.3 * u(*rng), 0.5 * u(*rng), 0.2 * u(*rng);
  in.image_drift_pxps << 10 * u(*rng), 5 * u(*rng), 2 * u(*rng);
  in.fov_weight = 0.65 + 0.35 * u(*rng);  // a predicted person's weight on the image terms
  return in;
}

// A point near the input's cold start, perturbed so slacks and increments are non-trivial.
std::vector<double> RandomPoint(const MultipleShootingNlp& nlp, std::mt19937* rng) {
  std::vector<double> x(nlp.num_variables());
  nlp.ColdStart(x.data());
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (int k = 0; k < nlp.N(); ++k) {
    for (int j = 0; j < kNu; ++j) x[MultipleShootingNlp::U(k) + j] += 0.1 * u(*rng);
    for (int j = 0; j < 3; ++j) x[MultipleShootingNlp::W(k + 1) + j] += 5.0 * u(*rng);
    for (int j = 3; j < kNx; ++j) x[MultipleShootingNlp::W(k + 1) + j] += 0.05 * u(*rng);
    for (int i = 0; i < kNs; ++i) {  // both slacks raised alike: the state stays put
      const double raise = 0.5 + 0.5 * u(*rng);
      x[MultipleShootingNlp::SHi(k + 1) + i] += raise;
      x[MultipleShootingNlp::SLo(k + 1) + i] += raise;
    }
  }
  return x;
}

double Step(double x) { return 1e-6 * std::max(1.0, std::abs(x)); }

MpcProblem SmallProblem(int horizon) {
  MpcProblem p;
  p.horizon = horizon;
  return p;
}

TEST(MultipleShootingNlp, GradientMatchesFiniteDifferences) {
  std::mt19937 rng(7);
  MultipleShootingNlp nlp(SmallProblem(6), HessianMode::kGaussNewton);
  for (int trial = 0; trial < 3; ++trial) {
    nlp.SetInput(RandomInput(&rng));
    std::vector<double> x = RandomPoint(nlp, &rng);
    std::vector<double> grad(x.size());
    nlp.Gradient(x.data(), grad.data());
    for (size_t i = 0; i < x.size(); ++i) {
      const double h = Step(x[i]);
      std::vector<double> xp = x, xm = x;
      xp[i] += h;
      xm[i] -= h;
      const double fd = (nlp.Objective(xp.data()) - nlp.Objective(xm.data())) / (2 * h);
      EXPECT_NEAR(grad[i], fd, 1e-5 * (1.0 + std::abs(fd))) << "variable " << i;
    }
  }
}

TEST(MultipleShootingNlp, ConstraintJacobianMatchesFiniteDifferences) {
  std::mt19937 rng(11);
  MultipleShootingNlp nlp(SmallProblem(5), HessianMode::kGaussNewton);
  nlp.SetInput(RandomInput(&rng));
  const std::vector<double> x = RandomPoint(nlp, &rng);
  const int n = nlp.num_variables();
  const int m = nlp.num_constraints();
  const int nnz = nlp.jacobian_nonzeros();
  std::vector<int> rows(nnz), cols(nnz);
  std::vector<double> vals(nnz);
  nlp.JacobianStructure(rows.data(), cols.data());
  nlp.JacobianValues(x.data(), vals.data());
  Eigen::MatrixXd dense = Eigen::MatrixXd::Zero(m, n);
  for (int e = 0; e < nnz; ++e) {
    ASSERT_GE(rows[e], 0);
    ASSERT_LT(rows[e], m);
    ASSERT_GE(cols[e], 0);
    ASSERT_LT(cols[e], n);
    dense(rows[e], cols[e]) += vals[e];
  }
  std::vector<double> gp(m), gm(m);
  for (int i = 0; i < n; ++i) {
    const double h = Step(x[i]);
    std::vector<double> xp = x, xm = x;
    xp[i] += h;
    xm[i] -= h;
    nlp.Constraints(xp.data(), gp.data());
    nlp.Constraints(xm.data(), gm.data());
    for (int r = 0; r < m; ++r) {
      const double fd = (gp[r] - gm[r]) / (2 * h);
      // The structure must also cover every entry the finite differences see.
      EXPECT_NEAR(dense(r, i), fd, 1e-5 * (1.0 + std::abs(fd))) << "row " << r << " col " << i;
    }
  }
}

// The Lagrangian Hessian: obj_factor * d2f + sum lambda d2g, against differences of the exact
// Lagrangian gradient (gradient plus J^T lambda).
TEST(MultipleShootingNlp, ExactHessianMatchesFiniteDifferences) {
  std::mt19937 rng(13);
  for (HessianMode mode : {HessianMode::kExact, HessianMode::kGaussNewton}) {
    MultipleShootingNlp nlp(SmallProblem(4), mode);
    nlp.SetInput(RandomInput(&rng));
    const std::vector<double> x = RandomPoint(nlp, &rng);
    const int n = nlp.num_variables();
    const int m = nlp.num_constraints();
    std::vector<double> lambda(m);
    std::uniform_real_distribution<double> u(-1.0, 1.0);
    for (double& l : lambda) l = u(rng);
    const double obj_factor = 0.7;
    const int nnz = nlp.hessian_nonzeros();
    std::vector<int> rows(nnz), cols(nnz);
    std::vector<double> vals(nnz);
    nlp.HessianStructure(rows.data(), cols.data());
    nlp.HessianValues(x.data(), obj_factor, lambda.data(), vals.data());
    Eigen::MatrixXd h = Eigen::MatrixXd::Zero(n, n);
    for (int e = 0; e < nnz; ++e) {
      ASSERT_GE(rows[e], cols[e]) << "lower triangle only";
      h(rows[e], cols[e]) += vals[e];
      if (rows[e] != cols[e]) h(cols[e], rows[e]) += vals[e];
    }
    const int jnnz = nlp.jacobian_nonzeros();
    std::vector<int> jr(jnnz), jc(jnnz);
    nlp.JacobianStructure(jr.data(), jc.data());
    auto lagrangian_gradient = [&](const std::vector<double>& xx) {
      std::vector<double> g(n), jv(jnnz);
      nlp.Gradient(xx.data(), g.data());
      nlp.JacobianValues(xx.data(), jv.data());
      Eigen::VectorXd out = obj_factor * Eigen::Map<Eigen::VectorXd>(g.data(), n);
      for (int e = 0; e < jnnz; ++e) out(jc[e]) += lambda[jr[e]] * jv[e];
      return out;
    };
    double max_curvature_gap = 0.0;
    for (int i = 0; i < n; ++i) {
      const double step = 1e-5 * std::max(1.0, std::abs(x[i]));
      std::vector<double> xp = x, xm = x;
      xp[i] += step;
      xm[i] -= step;
      const Eigen::VectorXd fd = (lagrangian_gradient(xp) - lagrangian_gradient(xm)) / (2 * step);
      for (int r = 0; r < n; ++r) {
        const double gap = std::abs(h(r, i) - fd(r));
        if (mode == HessianMode::kExact) {
          EXPECT_NEAR(h(r, i), fd(r), 2e-4 * (1.0 + std::abs(fd(r)))) << r << "," << i;
        }
        max_curvature_gap = std::max(max_curvature_gap, gap);
      }
    }
    // Gauss-Newton leaves out exactly the dynamics' curvature, which is not zero here.
    if (mode == HessianMode::kGaussNewton) {
      EXPECT_GT(max_curvature_gap, 1e-4);
    }
  }
}

TEST(MultipleShootingNlp, ColdStartIsDynamicallyConsistent) {
  std::mt19937 rng(17);
  MultipleShootingNlp nlp(SmallProblem(8), HessianMode::kGaussNewton);
  nlp.SetInput(RandomInput(&rng));
  std::vector<double> x(nlp.num_variables()), g(nlp.num_constraints());
  nlp.ColdStart(x.data());
  nlp.Constraints(x.data(), g.data());
  for (int r = 0; r < kNx * nlp.N(); ++r) EXPECT_NEAR(g[r], 0.0, 1e-9);
}

// The warm start: a plan shifted from the previous x0 violates the dynamics at the new x0 and its
// first input may lie outside the box that moved with the last command; Resimulate makes it a
// start that satisfies every equality and every variable bound, keeping the inputs that were
// already feasible.
TEST(MultipleShootingNlp, ResimulatedShiftSatisfiesDynamicsAndBounds) {
  std::mt19937 rng(29);
  MultipleShootingNlp nlp(SmallProblem(8), HessianMode::kGaussNewton);
  MpcInput before = RandomInput(&rng);
  nlp.SetInput(before);
  std::vector<double> previous = RandomPoint(nlp, &rng);
  MpcInput now = before;
  now.x0(0) += 8.0;  // the next box, a few px away from the prediction
  now.x0(1) -= 5.0;
  now.last_u(0) = previous[MultipleShootingNlp::U(1)] - 0.3;  // the old u_1 outside the new box
  nlp.SetInput(now);
  std::vector<double> x(previous.size());
  nlp.ShiftVariables(previous.data(), x.data(), 1.0);
  const int n = nlp.num_variables(), m = nlp.num_constraints();
  std::vector<double> xl(n), xu(n), gl(m), gu(m), g(m);
  nlp.Bounds(xl.data(), xu.data(), gl.data(), gu.data());
  nlp.Constraints(x.data(), g.data());
  double residual_before = 0.0;
  for (int r = 0; r < kNx * nlp.N(); ++r) {
    residual_before = std::max(residual_before, std::abs(g[r]));
  }
  ASSERT_GT(residual_before, 1.0);  // the case is worth testing
  ASSERT_GT(x[MultipleShootingNlp::U(0)], xu[MultipleShootingNlp::U(0)]);
  const std::vector<double> shifted = x;

  nlp.Resimulate(x.data());
  nlp.Constraints(x.data(), g.data());
  for (int r = 0; r < kNx * nlp.N(); ++r) EXPECT_NEAR(g[r], 0.0, 1e-9) << "row " << r;
  for (int i = 0; i < n; ++i) {
    EXPECT_GE(x[i], xl[i]) << "variable " << i;
    EXPECT_LE(x[i], xu[i]) << "variable " << i;
  }
  // The soft values hold the re-simulated states, the slacks their violations.
  for (int k = 1; k <= nlp.N(); ++k) {
    for (int i = 0; i < kNs; ++i) {
      const SoftConstraint& c = nlp.ocp().soft()[i];
      const double y = x[MultipleShootingNlp::W(k) + i] + x[MultipleShootingNlp::SHi(k) + i] -
                       x[MultipleShootingNlp::SLo(k) + i];
      EXPECT_NEAR(x[MultipleShootingNlp::SHi(k) + i], std::max(0.0, y - c.upper), 1e-12);
      EXPECT_NEAR(x[MultipleShootingNlp::SLo(k) + i], std::max(0.0, c.lower - y), 1e-12);
    }
  }
  for (int k = 1; k < nlp.N(); ++k) {  // feasible inputs are kept as they were
    for (int j = 0; j < kNu; ++j) {
      const int i = MultipleShootingNlp::U(k) + j;
      if (shifted[i] >= xl[i] && shifted[i] <= xu[i]) {
        EXPECT_EQ(x[i], shifted[i]) << i;
      }
    }
  }
}

// SpeedIncrements::kPriced removes exactly the in-horizon speed increment rows (an unbounded
// row would still cost Ipopt two KKT dimensions): the first input's box (variable bounds), the
// other axes' increments, the dynamics and the soft bounds are those of kHard.
TEST(MultipleShootingNlp, PricedSpeedIncrementsDropOnlyTheSpeedRows) {
  std::mt19937 rng(23);
  const MpcInput in = RandomInput(&rng);
  MpcProblem hard_p = SmallProblem(6), priced_p = SmallProblem(6);
  priced_p.speed_increments = SpeedIncrements::kPriced;
  MultipleShootingNlp hard(hard_p, HessianMode::kGaussNewton);
  MultipleShootingNlp priced(priced_p, HessianMode::kGaussNewton);
  hard.SetInput(in);
  priced.SetInput(in);
  EXPECT_EQ(hard.increment_axes(), (std::vector<int>{0, 1, 2, 3}));
  EXPECT_EQ(priced.increment_axes(), (std::vector<int>{1, 2, 3}));
  const int n = hard.num_variables(), m = hard.num_constraints();
  ASSERT_EQ(priced.num_variables(), n);
  ASSERT_EQ(priced.num_constraints(), m - (hard.N() - 1));
  const int mp = priced.num_constraints();
  std::vector<double> hxl(n), hxu(n), hgl(m), hgu(m), pxl(n), pxu(n), pgl(mp), pgu(mp);
  hard.Bounds(hxl.data(), hxu.data(), hgl.data(), hgu.data());
  priced.Bounds(pxl.data(), pxu.data(), pgl.data(), pgu.data());
  EXPECT_EQ(hxl, pxl);
  EXPECT_EQ(hxu, pxu);
  // Row by row: the priced problem's rows are the hard one's without the speed rows.
  int rp = 0;
  for (int r = 0; r < m; ++r) {
    const int first = hard.first_increment_row();
    if (r >= first && (r - first) % kNu == 0) {
      EXPECT_LT(hgu[r], 1.0) << "row " << r;  // a finite limit in kHard (accel * dt)
      continue;
    }
    EXPECT_EQ(hgl[r], pgl[rp]) << "row " << r;
    EXPECT_EQ(hgu[r], pgu[rp]) << "row " << r;
    ++rp;
  }
  EXPECT_EQ(rp, mp);
}

TEST(ShiftBlocks, MovesBlendsAndHoldsTheLastBlock) {
  // Three blocks of two values: block k holds (10k, 10k + 1).
  const std::vector<double> previous = {0, 1, 10, 11, 20, 21};
  std::vector<double> shifted(previous.size());
  ShiftBlocks(previous.data(), shifted.data(), 0, 2, 3, 1.0);
  EXPECT_EQ(shifted, (std::vector<double>{10, 11, 20, 21, 20, 21}));
  ShiftBlocks(previous.data(), shifted.data(), 0, 2, 3, 0.5);
  EXPECT_EQ(shifted, (std::vector<double>{5, 6, 15, 16, 20, 21}));
  ShiftBlocks(previous.data(), shifted.data(), 0, 2, 3, 0.0);
  EXPECT_EQ(shifted, previous);
  ShiftBlocks(previous.data(), shifted.data(), 0, 2, 3, 7.0);
  EXPECT_EQ(shifted, (std::vector<double>{20, 21, 20, 21, 20, 21}));
}

TEST(ShiftBlocks, InPlaceGivesTheSameAsACopy) {
  std::vector<double> values = {0, 1, 10, 11, 20, 21, 30, 31};
  std::vector<double> copy(values.size());
  ShiftBlocks(values.data(), copy.data(), 2, 2, 3, 1.25);
  ShiftBlocks(values.data(), values.data(), 2, 2, 3, 1.25);
  EXPECT_EQ(values[0], 0);  // before `base`: untouched
  EXPECT_EQ(values[1], 1);
  for (size_t i = 2; i < values.size(); ++i) EXPECT_DOUBLE_EQ(values[i], copy[i]) << i;
}

TEST(ShiftBlocks, NegativeOrNonFiniteShiftsAreSafe) {
  const std::vector<double> previous = {0, 10, 20};
  std::vector<double> shifted(3);
  ShiftBlocks(previous.data(), shifted.data(), 0, 1, 3, -2.0);
  EXPECT_EQ(shifted, previous);
  ShiftBlocks(previous.data(), shifted.data(), 0, 1, 3, std::nan(""));
  EXPECT_EQ(shifted, (std::vector<double>{10, 20, 20}));
}

}  // namespace
}  // namespace pantilt::control::mpc
