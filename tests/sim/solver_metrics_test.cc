// The solver metrics of summary.json: solves counted from the trace's solver status, the
// capped share from the status "capped" (not from the iteration count), null without solves.
#include <cmath>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "pantilt/sim/closed_loop.h"
#include "pantilt/sim/controller_factory.h"
#include "pantilt/sim/scenario_loader.h"

namespace pantilt::sim {
namespace {

TraceRow Row(const std::string& status, int iterations) {
  TraceRow r;
  r.diagnostics.solver_status = status;
  r.diagnostics.iterations = iterations;
  return r;
}

TEST(SolverMetrics, CountsSolvesIterationsAndCappedFromTheStatus) {
  const Scenario s = LoadScenario("static", {});
  // A capped solve and an acceptable one at the same count: only the status tells them apart.
  const std::vector<TraceRow> rows = {Row("capped", 5), Row("acceptable", 5), Row("", 0),
                                      Row("solved", 1), Row("capped", 5)};
  const Metrics m = ComputeMetrics(s, rows, /*timed=*/false);
  EXPECT_EQ(m.solves, 4);
  EXPECT_DOUBLE_EQ(m.capped_fraction, 0.5);
  EXPECT_DOUBLE_EQ(m.solver_iterations_p50, 5.0);
  EXPECT_DOUBLE_EQ(m.solver_iterations_p99, 5.0);
}

TEST(SolverMetrics, NoSolvesGiveNullNotZero) {
  const Scenario s = LoadScenario("static", {"duration_s=0.5"});
  auto servo = MakeController("servo", s);
  const RunResult r = RunClosedLoop(s, *servo, RunOptions{});
  EXPECT_EQ(r.metrics.solves, 0);
  EXPECT_TRUE(std::isnan(r.metrics.capped_fraction));
  const std::string json = SummaryJson(s, *servo, 1, r.metrics);
  EXPECT_NE(json.find("\"capped_fraction\": null"), std::string::npos);
  EXPECT_NE(json.find("\"solver_iterations_p99\": null"), std::string::npos);
}

}  // namespace
}  // namespace pantilt::sim
