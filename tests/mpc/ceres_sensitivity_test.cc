// The Ceres backend's chained per-stage sensitivities against central finite differences.
#include <cmath>
#include <random>
#include <vector>

#include <gtest/gtest.h>

#include "pantilt/control/mpc/ceres_costs.h"

namespace pantilt::control::mpc {
namespace {

// Checks every Jacobian block of `cost` at `params` against central differences.
void ExpectJacobianMatches(const ceres::CostFunction& cost, std::vector<std::vector<double>> params,
                           double tol) {
  const int nb = static_cast<int>(params.size());
  const int nr = cost.num_residuals();
  std::vector<const double*> ptrs(nb);
  std::vector<std::vector<double>> jac(nb);
  std::vector<double*> jptrs(nb);
  for (int b = 0; b < nb; ++b) {
    ptrs[b] = params[b].data();
    jac[b].resize(nr * params[b].size());
    jptrs[b] = jac[b].data();
  }
  std::vector<double> r(nr), rp(nr), rm(nr);
  ASSERT_TRUE(cost.Evaluate(ptrs.data(), r.data(), jptrs.data()));
  for (int b = 0; b < nb; ++b) {
    const int size = static_cast<int>(params[b].size());
    for (int j = 0; j < size; ++j) {
      const double h = 1e-6 * std::max(1.0, std::abs(params[b][j]));
      const double keep = params[b][j];
      // Evaluate reads params through ptrs, which cppcheck does not follow.
      params[b][j] = keep + h;
      ASSERT_TRUE(cost.Evaluate(ptrs.data(), rp.data(), nullptr));
      // cppcheck-suppress redundantAssignment
      params[b][j] = keep - h;
      ASSERT_TRUE(cost.Evaluate(ptrs.data(), rm.data(), nullptr));
      // cppcheck-suppress redundantAssignment
      params[b][j] = keep;
      for (int i = 0; i < nr; ++i) {
        const double fd = (rp[i] - rm[i]) / (2 * h);
        EXPECT_NEAR(jac[b][i * size + j], fd, tol * (1.0 + std::abs(fd)))
            << "block " << b << " param " << j << " residual " << i;
      }
    }
  }
}

TEST(CeresCosts, TrajectorySensitivitiesMatchFiniteDifferences) {
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  MpcProblem p;
  p.horizon = 6;
  // Tight image limits so that the soft-constraint penalties are active on some stages.
  p.fov_margin_u_px = 250.0;
  MpcInput in;
  in.x0 << 60.0, 15.0, 20.0, 0.4, 0.3;
  in.image_drift_pxps << 8.0, -3.0, 1.0;
  in.fov_weight = 0.4;  // a predicted person's weight on the image terms
  std::vector<std::vector<double>> params(p.horizon);
  for (auto& b : params) b = {0.3 * u(rng), 0.3 * u(rng), 0.6 * u(rng), 0.3 * u(rng)};
  const auto cost = MakeTrajectoryCost(p, &in);
  ExpectJacobianMatches(*cost, params, 1e-5);
}

TEST(CeresCosts, InputStageJacobianMatchesFiniteDifferences) {
  MpcProblem p;
  const auto cost = MakeInputStageCost(p);
  // Increments beyond the limit on some axes so the penalty rows are exercised.
  ExpectJacobianMatches(*cost, {{0.1, 0.2, -0.3, 0.0}, {0.3, -0.2, 0.4, 0.05}}, 1e-6);
}

}  // namespace
}  // namespace pantilt::control::mpc
