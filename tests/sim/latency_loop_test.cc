// The perception pipeline's rate and latency in the simulator (sensor.rate_hz, sensor.latency_s)
// and what latency compensation (controller.latency_compensation) does about them.
#include <cmath>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "pantilt/sim/closed_loop.h"
#include "pantilt/sim/controller_factory.h"
#include "pantilt/sim/scenario_generator.h"
#include "pantilt/sim/scenario_loader.h"
#include "pantilt/sim/simulator.h"

namespace pantilt::sim {
namespace {

// A fixed, known latency: 0.2 s from capture to box, boxes at 10 Hz, no pixel noise or dropouts.
std::vector<std::string> Delayed(bool compensate, const std::string& duration = "8") {
  return {"duration_s=" + duration, "sensor.model=noisy", "sensor.noise_px=0",
          "sensor.dropout_prob=0", "sensor.latency_s=0.2", "sensor.rate_hz=10",
          std::string("controller.latency_compensation=") + (compensate ? "true" : "false")};
}

TEST(PerceptionPipeline, DeliversAtItsRateAndEachBoxAgesUntilTheNext) {
  const Scenario s = LoadScenario("paper-circle", Delayed(false, "1"));
  Simulator sim(s, 1);
  std::vector<control::Observation> seen;
  while (!sim.Done()) {
    seen.push_back(sim.Observe());
    sim.StepControlPeriod();
  }
  ASSERT_EQ(seen.size(), 40u);
  int valid = 0;
  for (std::size_t k = 8; k < seen.size(); ++k) {  // no box before the first 0.2 s
    // The robot stands still here, and the person walks out of view for a while.
    if (!seen[k].valid || !seen[k - 1].valid) continue;
    ++valid;
    // 40 Hz control, 10 Hz boxes: a new box every fourth step, each 0.2 s old when it arrives.
    EXPECT_NEAR(seen[k].age_s, 0.2 + 0.025 * (k % 4), 1e-9) << k;
    if (k % 4 != 0) {
      EXPECT_EQ(seen[k].u_px, seen[k - 1].u_px) << k;
    } else {
      EXPECT_NE(seen[k].u_px, seen[k - 1].u_px) << k;
    }
  }
  EXPECT_GE(valid, 12);
}

Metrics RunMpc(bool compensate) {
  const Scenario s = LoadScenario("paper-circle", Delayed(compensate));
  auto c = MakeController("mpc-ceres", s, robot::Timing::kUntimed);
  return RunClosedLoop(s, *c, RunOptions{}).metrics;
}

// The MPC plans from its initial state: without compensation that state is 0.2 s stale and the
// plan overshoots. The error is the exact projection's, not what the delayed sensor claimed.
TEST(LatencyCompensation, ReducesTheMpcTrackingErrorUnderAFixedLatency) {
  const Metrics off = RunMpc(false);
  const Metrics on = RunMpc(true);
  ASSERT_TRUE(std::isfinite(off.rms_e_u_px) && std::isfinite(on.rms_e_u_px));
  EXPECT_LT(on.rms_e_u_px, 0.7 * off.rms_e_u_px);
  EXPECT_LT(on.rms_e_v_px, 0.5 * off.rms_e_v_px);
  EXPECT_LT(on.rms_e_h_px, off.rms_e_h_px);
}

// The soak's seed 220: boxes 0.094 s old, a walker circling the robot. Planning from the stale
// state, Ipopt's tilt oscillates and the head top leaves the image about once a second; the
// default (latency_compensation: mpc) plans from the box predicted to now.
TEST(LatencyCompensation, TheDefaultKeepsIpoptsTiltCalmUnderTheSoaksLatency) {
  Scenario s = GenerateScenario(220);
  s.duration_s = 6.0;
  ASSERT_GT(s.sensor.latency_s, 0.09);
  ASSERT_TRUE(robot::CompensatesLatency(s.controller, "mpc-ipopt"));
  RunOptions o;
  o.seed = s.seed;  // as the soak runs it
  const Metrics on =
      RunClosedLoop(s, *MakeController("mpc-ipopt", s, robot::Timing::kUntimed), o).metrics;
  s.controller.latency_compensation = robot::LatencyCompensation::kOff;
  const Metrics off =
      RunClosedLoop(s, *MakeController("mpc-ipopt", s, robot::Timing::kUntimed), o).metrics;
  EXPECT_EQ(on.out_of_image_steps, 0);
  EXPECT_LT(on.rms_e_v_px, 5.0);
  EXPECT_GT(off.out_of_image_steps, 10);  // what the default is there for
  EXPECT_GT(off.rms_e_v_px, 20.0);
}

TEST(LatencyCompensation, ByDefaultTheMpcIsCompensatedAndTheReferenceLawIsNot) {
  const auto mode = [](const std::string& value) {
    return LoadScenario("static", {"controller.latency_compensation=" + value}).controller;
  };
  const robot::ControllerSpec by_default = LoadScenario("static", {}).controller;
  EXPECT_FALSE(robot::CompensatesLatency(by_default, "servo"));
  for (const char* mpc : {"mpc", "mpc-ipopt", "mpc-ceres"}) {
    EXPECT_TRUE(robot::CompensatesLatency(by_default, mpc)) << mpc;
    EXPECT_FALSE(robot::CompensatesLatency(mode("off"), mpc)) << mpc;
    EXPECT_FALSE(robot::CompensatesLatency(mode("false"), mpc)) << mpc;
  }
  EXPECT_TRUE(robot::CompensatesLatency(mode("on"), "servo"));
  EXPECT_TRUE(robot::CompensatesLatency(mode("true"), "servo"));
  EXPECT_FALSE(robot::CompensatesLatency(mode("mpc"), "servo"));
  try {
    mode("sometimes");
    FAIL() << "accepted";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("controller.latency_compensation"), std::string::npos)
        << e.what();
  }
}

TEST(PerceptionPipeline, ANegativeRateFailsAtItsKey) {
  try {
    LoadScenario("paper-circle", {"sensor.model=noisy", "sensor.rate_hz=-1"});
    FAIL() << "accepted";
  } catch (const std::exception& e) {
    EXPECT_NE(std::string(e.what()).find("(--set): key 'sensor.rate_hz'"), std::string::npos)
        << e.what();
  }
}

// The ideal sensor ignores the pipeline's keys: --sensor ideal runs any scenario exactly.
TEST(PerceptionPipeline, TheIdealSensorIgnoresLatencyAndRate) {
  const Scenario s = LoadScenario("paper-circle", {"sensor.model=ideal", "sensor.latency_s=0.2",
                                                   "sensor.rate_hz=10", "duration_s=0.2"});
  Simulator sim(s, 1);
  for (int k = 0; k < 8; ++k) {
    const control::Observation o = sim.Observe();
    EXPECT_TRUE(o.valid) << k;
    EXPECT_EQ(o.age_s, 0.0) << k;
    sim.StepControlPeriod();
  }
}

}  // namespace
}  // namespace pantilt::sim
