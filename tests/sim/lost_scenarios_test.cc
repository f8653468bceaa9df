// The shipped scenarios of issue 19's hard cases: every controller finds the person again, in
// bounded time, inside every limit; through the Dynamixel drivers too.
#include <algorithm>
#include <cmath>
#include <string>

#include <gtest/gtest.h>

#include "pantilt/sim/closed_loop.h"
#include "pantilt/sim/controller_factory.h"
#include "pantilt/sim/scenario_loader.h"

namespace pantilt::sim {
namespace {

struct Case {
  const char* scenario;
  const char* controller;
  bool loses_the_person;  // measured: the MPCs turn the base in time and never lose them here
};

class LostScenario : public ::testing::TestWithParam<Case> {};

TEST_P(LostScenario, ReacquiresWithinHalfASecondInsideTheLimits) {
  const Case c = GetParam();
  const Scenario s = LoadScenario(c.scenario, {});
  auto controller = MakeController(c.controller, s);
  const RunResult r = RunClosedLoop(s, *controller, RunOptions{});
  EXPECT_EQ(r.metrics.limit_violations, 0);
  EXPECT_EQ(r.metrics.reacquire_missed, 0);
  if (c.loses_the_person) {
    EXPECT_GE(r.metrics.reacquire_s.size(), 1u);
  }
  // Back in view for 0.5 s without a box, or at the end of the run, counts as missed (above).
  for (double t : r.metrics.reacquire_s) EXPECT_LE(t, 0.5);
}

INSTANTIATE_TEST_SUITE_P(
    HardCases, LostScenario,
    ::testing::Values(Case{"sideways-exit", "servo", true}, Case{"sideways-exit", "mpc-ceres", false},
                      Case{"crossing-behind", "servo", true},
                      Case{"crossing-behind", "mpc-ceres", false},
                      Case{"pillar-turnback", "servo", true},
                      Case{"pillar-turnback", "mpc-ceres", true}),
    [](const auto& info) {
      std::string n = std::string(info.param.scenario) + "_" + info.param.controller;
      std::replace(n.begin(), n.end(), '-', '_');
      return n;
    });

// The predicted search presses the pan against its limit and hands the turn to the base:
// through the drivers (emulated Dynamixel bus) the joints stay inside their ranges.
TEST(LostScenario, PredictedSearchStaysInsideTheLimitsThroughTheDrivers) {
  const Scenario s = LoadScenario("crossing-behind", {"duration_s=8"});
  auto law = MakeController("servo", s);
  RunOptions o;
  o.make_actuation = [](const Scenario& sc) {
    return MakeDynamixelActuation(sc, DynamixelActuationOptions{});
  };
  const RunResult r = RunClosedLoop(s, *law, o);
  int searching = 0;
  for (const TraceRow& row : r.rows) {
    searching += row.diagnostics.searching ? 1 : 0;
    EXPECT_LE(std::abs(row.alpha_rad), s.rig.pan.max_position) << row.t_s;
    EXPECT_LE(row.beta_rad, s.rig.tilt.max_position) << row.t_s;
    EXPECT_GE(row.beta_rad, s.rig.tilt.min_position) << row.t_s;
  }
  EXPECT_GT(searching, 0) << "the search never ran";
  EXPECT_EQ(r.metrics.limit_violations, 0);
  EXPECT_EQ(r.metrics.reacquire_missed, 0);
}

}  // namespace
}  // namespace pantilt::sim
