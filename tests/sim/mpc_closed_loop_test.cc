// The MPC in the simulator's closed loop, against the reference law on the same scenarios.
#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <string>
#include <tuple>
#include <vector>

#include <gtest/gtest.h>

#include "pantilt/sim/closed_loop.h"
#include "pantilt/sim/controller_factory.h"
#include "pantilt/sim/scenario_generator.h"
#include "pantilt/sim/scenario_loader.h"

namespace pantilt::sim {
namespace {

// Wall-clock deadlines would make results machine-dependent; iteration limits bound the solves.
constexpr robot::Timing kUntimed = robot::Timing::kUntimed;

Metrics RunMetrics(const Scenario& s, const std::string& controller, std::uint64_t seed = 1) {
  auto c = MakeController(controller, s, kUntimed);
  RunOptions o;
  o.seed = seed;
  return RunClosedLoop(s, *c, o).metrics;
}

class MpcBackends : public ::testing::TestWithParam<const char*> {};

// One test per backend and scenario, so CTest spreads them over the cores.
class MpcOnEveryScenario
    : public ::testing::TestWithParam<std::tuple<const char*, std::string>> {};

TEST_P(MpcOnEveryScenario, NeverBreaksAHardLimit) {
  const auto& [controller, name] = GetParam();
  const Scenario s = LoadScenario(name, {"duration_s=2.5"});
  const Metrics m = RunMetrics(s, controller);
  EXPECT_EQ(m.limit_violations, 0);
  EXPECT_GT(m.visible_fraction, 0.5);
}

INSTANTIATE_TEST_SUITE_P(Sim, MpcOnEveryScenario,
                         ::testing::Combine(::testing::Values("mpc-ipopt", "mpc-ceres"),
                                            ::testing::ValuesIn(ListScenarios())),
                         [](const auto& info) {
                           std::string n = std::string(std::get<0>(info.param)) + "_" +
                                           std::get<1>(info.param);
                           for (char& ch : n) {
                             if (!std::isalnum(static_cast<unsigned char>(ch))) ch = '_';
                           }
                           return n;
                         });

TEST_P(MpcBackends, KeepsThePersonInViewWhereTheReferenceLawLosesThem) {
  const Scenario s = LoadScenario("pan-limit", {"duration_s=20"});
  const Metrics mpc = RunMetrics(s, GetParam());
  const Metrics servo = RunMetrics(s, "servo");
  EXPECT_EQ(mpc.visible_fraction, 1.0);
  EXPECT_EQ(mpc.limit_violations, 0);
  EXPECT_EQ(mpc.fallback_steps, 0);
  EXPECT_LT(servo.visible_fraction, 0.9);
  EXPECT_LT(mpc.rms_e_u_px, servo.rms_e_u_px);
}

TEST_P(MpcBackends, SameArgumentsGiveTheSameRun) {
  const Scenario s = LoadScenario("random-walk", {"duration_s=3"});
  auto a = MakeController(GetParam(), s, kUntimed);
  auto b = MakeController(GetParam(), s, kUntimed);
  std::ostringstream ta, tb;
  WriteTraceCsv(RunClosedLoop(s, *a, RunOptions{}).rows, ta);
  WriteTraceCsv(RunClosedLoop(s, *b, RunOptions{}).rows, tb);
  EXPECT_EQ(ta.str(), tb.str());
}

// Issue 15 item 7: Ipopt with the drift feed-forward on outdoor. The reported 30 % visible did
// not reproduce (untimed seeds 1-3, timed seed 5 with a 1.5 m person and height estimation: 100 %
// visible), but the feed-forward tracked worse than without it, and the mechanism was the
// tracker's 50 ms latency: the drift filter predicted each box with the rig's rates of now, so
// the camera's own motion of the last 50 ms landed in the drift (d_v swinging up to 200 px/s),
// and the drift fed forward moved the camera again. The filter now dates each box back by its
// age. Guards: the drift the MPC is given stays smooth, and tracking is no worse than without.
struct OutdoorDriftRun {
  Metrics metrics;
  double drift_v_std_pxps = 0.0;  // spread of the drift's v component after the first 2 s
};

OutdoorDriftRun RunOutdoor(const std::string& controller, const std::vector<std::string>& extra) {
  std::vector<std::string> overrides{"duration_s=10"};
  overrides.insert(overrides.end(), extra.begin(), extra.end());
  const Scenario s = LoadScenario("outdoor", overrides);
  auto c = MakeController(controller, s, kUntimed);
  const RunResult r = RunClosedLoop(s, *c, RunOptions{});
  double sum = 0.0, sum2 = 0.0;
  int n = 0;
  for (const auto& row : r.rows) {
    const double d = row.diagnostics.drift_pxps[1];
    if (row.t_s < 2.0 || !std::isfinite(d)) continue;
    sum += d;
    sum2 += d * d;
    ++n;
  }
  OutdoorDriftRun out{r.metrics, 0.0};
  if (n > 0) out.drift_v_std_pxps = std::sqrt(std::max(0.0, sum2 / n - (sum / n) * (sum / n)));
  return out;
}

TEST_P(MpcBackends, DriftFeedForwardOutdoorsIsSmoothAndTracksNoWorse) {
  const OutdoorDriftRun plain = RunOutdoor(GetParam(), {});
  const OutdoorDriftRun ff = RunOutdoor(GetParam(), {"controller.estimation.drift_feedforward=true"});
  std::printf("%s outdoor 10 s: rms e_u %.2f -> %.2f px, e_h %.2f -> %.2f px, drift_v std %.1f px/s\n",
              GetParam(), plain.metrics.rms_e_u_px, ff.metrics.rms_e_u_px,
              plain.metrics.rms_e_h_px, ff.metrics.rms_e_h_px, ff.drift_v_std_pxps);
  EXPECT_EQ(ff.metrics.visible_fraction, 1.0);
  EXPECT_EQ(ff.metrics.limit_violations, 0);
  EXPECT_LE(ff.metrics.rms_e_u_px, plain.metrics.rms_e_u_px);
  EXPECT_LE(ff.metrics.rms_e_h_px, plain.metrics.rms_e_h_px);
  EXPECT_LT(ff.drift_v_std_pxps, 15.0);
}

// The mechanism itself: the same Ipopt run with boxes not dated back has a drift that swings
// with the camera's own motion (std 37.7 px/s against 6.3 px/s, max 200 against 31 px/s). With
// the MPC's latency compensation (main's default since) the MPC's loop is calmer and the
// undated drift's std is 9.0 px/s: the mechanism is shown with the compensation off.
TEST(MpcDriftLatency, UndatedBoxesPutTheCamerasMotionIntoIpoptsDrift) {
  const std::vector<std::string> ff{"controller.estimation.drift_feedforward=true",
                                    "controller.latency_compensation=off"};
  std::vector<std::string> undated = ff;
  undated.push_back("controller.estimation.drift_date_boxes_by_age=false");
  const OutdoorDriftRun dated_run = RunOutdoor("mpc-ipopt", ff);
  const OutdoorDriftRun undated_run = RunOutdoor("mpc-ipopt", undated);
  EXPECT_GT(undated_run.drift_v_std_pxps, 3.0 * dated_run.drift_v_std_pxps);
}

INSTANTIATE_TEST_SUITE_P(Sim, MpcBackends, ::testing::Values("mpc-ipopt", "mpc-ceres"));

// The soak's seed 162: a 1.93 m walker comes straight at the robot, which drives to meet them,
// and ends 0.7 m away with the head 60 degrees up. Keeping the head in view takes the tilt up at
// 0.4 rad/s while the base reverses; four Levenberg-Marquardt steps per period left Ceres's
// plan short of that (head lost over the top at 2.3 s, visible 23 % of 10 s), eight keep it.
TEST(MpcCeres, KeepsATallWalkerComingStraightAtTheRobotInView) {
  Scenario s = GenerateScenario(162);
  s.duration_s = 6.0;
  ASSERT_GT(s.person.body.height_m, 1.9);
  const Metrics m = RunMetrics(s, "mpc-ceres", s.seed);
  EXPECT_EQ(m.out_of_image_steps, 0);
  EXPECT_GT(m.visible_fraction, 0.9);
  s.controller.mpc.solver.ceres_max_iterations = 4;
  // The old default loses them.
  EXPECT_LT(RunMetrics(s, "mpc-ceres", s.seed).visible_fraction, 0.6);
}

// Issue 15 item 3: on indoor's box noise the warm-started Ipopt hits its 5-iteration cap in most
// solves while the plan's speed increments are hard rows (bang-bang speed plans whose switching
// stage moves with every noisy x0); priced by s_V instead (apps/examples/
// mpc-ipopt-converging.yaml's settings) the solves converge. Both runs have the same latency
// compensation and exact Hessian, so only the increment rows differ.
TEST(MpcIpopt, PricedSpeedIncrementsConvergeUnderBoxNoise) {
  const std::vector<std::string> common = {"duration_s=10", "controller.latency_compensation=true",
                                           "mpc.hessian=exact", "mpc.weights.s_V_per_mps2=30"};
  std::vector<std::string> hard = common, priced = common;
  hard.push_back("mpc.speed_increments=hard");
  priced.push_back("mpc.speed_increments=priced");
  const Metrics h = RunMetrics(LoadScenario("indoor", hard), "mpc-ipopt");
  const Metrics p = RunMetrics(LoadScenario("indoor", priced), "mpc-ipopt");
  ASSERT_GT(p.solves, 300);
  // 10 s: 6.8 % (the acquisition's first second caps more often); over the 20 s the README's
  // table uses, 5.3 %; hard: 45-60 %.
  EXPECT_LT(p.capped_fraction, 0.10);
  EXPECT_GT(h.capped_fraction, 0.3);
  EXPECT_EQ(p.visible_fraction, 1.0);
  EXPECT_EQ(p.limit_violations, 0);
  EXPECT_LT(p.rms_e_v_px, h.rms_e_v_px + 1.0);
}

// The converging settings' warm start re-simulated from the new x0 (mpc.resimulate_warm_start):
// the shifted plan then satisfies the dynamics and its first input's new box, and fewer solves
// reach the cap. Everything else as in apps/examples/mpc-ipopt-converging.yaml.
TEST(MpcIpopt, ResimulatedWarmStartCapsLessOftenUnderBoxNoise) {
  const std::vector<std::string> common = {"duration_s=10", "controller.latency_compensation=true",
                                           "mpc.hessian=exact", "mpc.weights.s_V_per_mps2=30",
                                           "mpc.speed_increments=priced"};
  std::vector<std::string> shifted = common, resimulated = common;
  shifted.push_back("mpc.resimulate_warm_start=false");
  resimulated.push_back("mpc.resimulate_warm_start=true");
  const Metrics a = RunMetrics(LoadScenario("indoor", shifted), "mpc-ipopt");
  const Metrics b = RunMetrics(LoadScenario("indoor", resimulated), "mpc-ipopt");
  ASSERT_EQ(a.solves, b.solves);
  // 10 s (the acquisition's first second caps most): 6.78 -> 6.28 %; over 20 s, seeds 1-3,
  // 5.3 / 4.3 / 4.9 -> 4.9 / 3.6 / 4.6 % (MPC README).
  EXPECT_LT(b.capped_fraction, a.capped_fraction);
  EXPECT_EQ(b.visible_fraction, 1.0);
  EXPECT_EQ(b.limit_violations, 0);
  EXPECT_LT(b.rms_e_v_px, a.rms_e_v_px + 0.2);
}

TEST(MpcConfig, KeysReachTheControllerAndBadOnesNameTheirLine) {
  const Scenario s = LoadScenario("static", {"mpc.horizon=10", "mpc.weights.q_e_u_per_px2=0.5",
                                             "mpc.solver=ceres"});
  auto c = MakeController("mpc", s);
  EXPECT_EQ(c->name(), "mpc-ceres");
  bool found_horizon = false;
  for (const auto& [k, v] : c->Parameters()) {
    if (k == "horizon") {
      found_horizon = true;
      EXPECT_EQ(v, 10.0);
    }
  }
  EXPECT_TRUE(found_horizon);
  EXPECT_THROW(LoadScenario("static", {"mpc.weights.q_e_u=1"}), ConfigError);
  EXPECT_THROW(LoadScenario("static", {"mpc.horizon=0"}), ConfigError);
  EXPECT_THROW(LoadScenario("static", {"mpc.speed_increments=soft"}), ConfigError);
  auto priced = MakeController("mpc", LoadScenario("static", {"mpc.speed_increments=priced"}));
  int priced_found = 0;
  for (const auto& [k, v] : priced->Parameters()) {
    if (k == "speed_increments_priced") priced_found += v == 1.0 ? 1 : -1;
  }
  EXPECT_EQ(priced_found, 1);
  int resimulate_found = 0;
  auto resimulating =
      MakeController("mpc", LoadScenario("static", {"mpc.resimulate_warm_start=true"}));
  for (const auto& [k, v] : resimulating->Parameters()) {
    if (k == "resimulate_warm_start") resimulate_found += v == 1.0 ? 1 : -1;
  }
  EXPECT_EQ(resimulate_found, 1);
  EXPECT_THROW(LoadScenario("static", {"mpc.resimulate_warm_start=maybe"}), ConfigError);
}

// The MPC's timing against the control period (control's rules), named at their keys.
TEST(MpcConfig, DeadlineAndStageLengthAreCheckedAgainstTheControlPeriod) {
  auto message = [](const std::vector<std::string>& overrides) -> std::string {
    try {
      LoadScenario("static", overrides);
    } catch (const ConfigError& e) {
      return e.what();
    }
    return "";
  };
  EXPECT_EQ(message({"mpc.deadline_s=0.025"}), "");  // one period at 40 Hz
  EXPECT_NE(message({"mpc.deadline_s=0.03"}).find("mpc.deadline_s"), std::string::npos);
  EXPECT_EQ(message({"mpc.deadline_s=0.03", "mpc.untimed=true"}), "");
  EXPECT_NE(message({"mpc.dt_s=0.06"}).find("mpc.dt_s"), std::string::npos);
  EXPECT_NE(message({"mpc.dt_s=0.01"}).find("mpc.dt_s"), std::string::npos);
  EXPECT_EQ(message({"mpc.dt_s=0.075"}), "");
  // A faster control rate makes the default 0.05 s stage 2.5 periods.
  EXPECT_NE(message({"rates.control_hz=50"}).find("dt_s"), std::string::npos);
}

}  // namespace
}  // namespace pantilt::sim
