// What an Ipopt solve's status says: "capped" (the iteration cap ended it before the acceptable
// level) is told apart from "acceptable" and "solved", so that a capped share counted from the
// traces is not a guess from the iteration count.
#include <gtest/gtest.h>

#include "pantilt/control/mpc/mpc_solver.h"

namespace pantilt::control::mpc {
namespace {

MpcProblem Problem() {
  MpcProblem p;
  p.horizon = 10;
  return p;
}

// A person far off the image centre, the camera at rest: the cold start is far from the optimum.
MpcInput FarOffCentre() {
  MpcInput in;
  in.x0 << 300.0, -80.0, 60.0, 0.0, 0.1;
  in.last_u.setZero();
  return in;
}

MpcSolution SolveWithCap(int max_iterations) {
  MpcSolverOptions o;
  o.untimed = true;  // the iteration cap alone ends the solve
  o.max_iterations = max_iterations;
  return MakeIpoptSolver(Problem(), o)->Solve(FarOffCentre());
}

TEST(IpoptStatus, AnIterationCapBeforeTheAcceptableLevelIsCapped) {
  const MpcSolution s = SolveWithCap(2);
  EXPECT_EQ(s.status, SolveStatus::kCapped) << ToString(s.status);
  EXPECT_STREQ(ToString(s.status), "capped");
  EXPECT_EQ(s.iterations, 2);
  EXPECT_EQ(static_cast<int>(s.inputs.size()), 10);  // the iterate is still returned
}

TEST(IpoptStatus, AConvergedSolveIsNotCapped) {
  const MpcSolution s = SolveWithCap(100);
  EXPECT_TRUE(s.status == SolveStatus::kSolved || s.status == SolveStatus::kAcceptable)
      << ToString(s.status);
  EXPECT_LT(s.iterations, 100);
  EXPECT_GT(s.iterations, 2);  // so that the capped case above really cut it short
}

}  // namespace
}  // namespace pantilt::control::mpc
