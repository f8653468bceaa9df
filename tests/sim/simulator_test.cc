#include "pantilt/sim/simulator.h"

#include <cmath>
#include <sstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "pantilt/sim/closed_loop.h"
#include "pantilt/sim/controller_factory.h"
#include "pantilt/sim/scenario_loader.h"

namespace pantilt::sim {
namespace {

std::string TraceText(const RunResult& r) {
  std::ostringstream out;
  WriteTraceCsv(r.rows, out);
  return out.str();
}

RunResult RunScenario(const Scenario& s, const std::string& controller, std::uint64_t seed) {
  auto c = MakeController(controller, s);
  RunOptions o;
  o.seed = seed;
  return RunClosedLoop(s, *c, o);
}

// Motors that do exactly what they are told, at a fast control rate: the closed loop is then
// the continuous-time law, and the errors must follow exp(-K t).
Scenario UnsaturatedStaticScene() {
  Scenario s;
  s.duration_s = 3.0;
  s.physics_hz = 2000.0;
  s.control_hz = 400.0;
  s.H_px = 100.0;
  s.rig.initial.beta_rad = 0.15;
  for (auto* m : s.rig.Motors()) {
    m->max_rate = 50.0;
    m->max_accel = 1e6;
    m->time_constant_s = 0.0;
    m->latency_s = 0.0;
    m->encoder_resolution = 0.0;
    m->command_resolution = 0.0;
  }
  s.person.trajectory.type = TrajectoryType::kStatic;
  s.person.trajectory.start_m = {2.5, 0.5};  // off-centre, closer than the H = 100 px distance
  s.controller.servo.gains = {1.0, 2.0, 1.5};
  s.controller.servo.pan_deadband_rad = 1.0;  // keep c4 quiet: omega_r = 0 throughout
  return s;
}

TEST(ClosedLoop, StaticPersonErrorsDecayAsExpMinusKt) {
  const Scenario s = UnsaturatedStaticScene();
  auto controller = MakeController("servo", s);
  const RunResult r = RunClosedLoop(s, *controller, RunOptions{});
  const TraceRow& first = r.rows.front();
  const double e0[3] = {first.e_u_px, first.e_v_px, first.e_v2_px};
  const double gains[3] = {s.controller.servo.gains.K1, s.controller.servo.gains.K2,
                           s.controller.servo.gains.K3};
  for (double e : e0) ASSERT_GT(std::abs(e), 5.0) << "the test needs non-trivial errors";
  int checked = 0;
  for (const TraceRow& row : r.rows) {
    if (std::fmod(row.t_s + 1e-9, 0.25) > 1e-6) continue;
    const double e[3] = {row.e_u_px, row.e_v_px, row.e_v2_px};
    for (int i = 0; i < 3; ++i) {
      const double expected = e0[i] * std::exp(-gains[i] * row.t_s);
      EXPECT_NEAR(e[i], expected, 0.02 * std::abs(e0[i])) << "error " << i << " t " << row.t_s;
    }
    ++checked;
  }
  EXPECT_GE(checked, 10);
  EXPECT_EQ(r.metrics.limit_violations, 0);
}

TEST(ClosedLoop, SameSeedGivesByteIdenticalTraceAndSummary) {
  const Scenario s = LoadScenario("random-walk", {"duration_s=8"});
  const RunResult a = RunScenario(s, "servo", 42);
  const RunResult b = RunScenario(s, "servo", 42);
  EXPECT_EQ(TraceText(a), TraceText(b));
  auto c = MakeController("servo", s);
  EXPECT_EQ(SummaryJson(s, *c, 42, a.metrics), SummaryJson(s, *c, 42, b.metrics));
  const RunResult other = RunScenario(s, "servo", 43);
  EXPECT_NE(TraceText(a), TraceText(other));
}

// A run that ends before settle_s has no tracking error to report: null, never a perfect 0.
TEST(ClosedLoop, NoSampleAfterSettlingGivesNullNotZero) {
  const Scenario s = LoadScenario("static", {"duration_s=1", "metrics.settle_s=2"});
  const RunResult r = RunScenario(s, "servo", 1);
  EXPECT_TRUE(std::isnan(r.metrics.rms_e_u_px));
  EXPECT_TRUE(std::isnan(r.metrics.rms_e_h_px));
  auto c = MakeController("servo", s);
  const std::string json = SummaryJson(s, *c, 1, r.metrics);
  EXPECT_NE(json.find("\"rms_e_u_px\": null"), std::string::npos) << json;
  EXPECT_EQ(json.find("\"visible_fraction\": null"), std::string::npos) << json;
}

TEST(ClosedLoop, PanLimitScenarioBindsTheLimitAndLosesThePersonWithTheReferenceLaw) {
  const Scenario s = LoadScenario("pan-limit", {});
  const RunResult r = RunScenario(s, "servo", 1);
  EXPECT_EQ(r.metrics.limit_violations, 0);
  EXPECT_NEAR(r.metrics.max_abs_alpha_rad, s.rig.pan.max_position, 1e-6);
  EXPECT_LT(r.metrics.visible_fraction, 0.9);
}

TEST(ClosedLoop, OcclusionsInvalidateTheBoxAndTriggerTheLostTargetBehaviour) {
  const Scenario s = LoadScenario("occlusion", {});
  const RunResult r = RunScenario(s, "servo", 1);
  int occluded_steps = 0;
  for (const TraceRow& row : r.rows) {
    const bool inside = (row.t_s >= 6.1 && row.t_s <= 7.5) || (row.t_s >= 14.1 && row.t_s <= 16.0);
    if (!inside) continue;
    ++occluded_steps;
    EXPECT_FALSE(row.valid) << row.t_s;
    EXPECT_TRUE(std::isnan(row.u_px));
    EXPECT_TRUE(row.diagnostics.target_lost);
  }
  EXPECT_GT(occluded_steps, 100);
  EXPECT_GT(r.metrics.lost_steps, occluded_steps);
}

TEST(Simulator, CircleTrajectoryIsEqSim2) {
  const Scenario s = LoadScenario("paper-circle", {});
  Simulator sim(s, 1);
  for (int k = 0; k < 200; ++k) {
    const double t = sim.state().t_s;
    const Eigen::Vector2d p = sim.state().people_m.front();
    EXPECT_NEAR(p.x(), 0.5 - 0.4 * std::cos(t), 1e-12);
    EXPECT_NEAR(p.y(), 0.5 - 0.4 * std::sin(t), 1e-12);
    sim.StepControlPeriod();
  }
}

TEST(Simulator, NoisySensorWithoutNoiseReportsTheImageOneLatencyAgo) {
  Scenario s = LoadScenario("line", {"sensor.model=noisy", "sensor.noise_px=0",
                                     "sensor.latency_s=0.1", "sensor.dropout_prob=0"});
  Simulator sim(s, 1);
  std::vector<TrueFeatures> truth;
  for (int k = 0; k < 40; ++k) {
    truth.push_back(sim.state().target);
    const control::Observation obs = sim.Observe();
    if (k >= 4) {  // 0.1 s = 4 control periods at 40 Hz
      ASSERT_TRUE(obs.valid);
      EXPECT_NEAR(obs.u_px, truth[k - 4].image.u_px, 1e-9);
      EXPECT_NEAR(obs.v2_px, truth[k - 4].image.v2_px, 1e-9);
    }
    sim.Apply(control::Command{0.2, 0.1, 0.0, 0.0});
    sim.StepControlPeriod();
  }
}

TEST(Simulator, EncodersAreQuantizedAndJointsStopAtTheirLimits) {
  Scenario s = LoadScenario("static", {"robot.pan.max_rad=0.3"});
  Simulator sim(s, 1);
  for (int k = 0; k < 80; ++k) {
    sim.Apply(control::Command{0.0, 0.0, 1.0, 0.0});
    sim.StepControlPeriod();
  }
  EXPECT_DOUBLE_EQ(sim.state().rig.alpha_rad, 0.3);
  const double tick = 2.0 * M_PI / 4096.0;
  const double measured = sim.Observe().alpha_rad;
  EXPECT_NEAR(std::remainder(measured, tick), 0.0, 1e-12);
  EXPECT_NEAR(measured, 0.3, tick);
}

TEST(Simulator, RejectsAnInvalidScenario) {
  Scenario s;
  s.control_hz = 30.0;  // 1000 / 30 is not whole
  EXPECT_THROW(Simulator(s, 1), std::invalid_argument);
}

}  // namespace
}  // namespace pantilt::sim

namespace pantilt::sim {
namespace {

// world.tilt_zero_error_rad pitches the camera as built, not the encoder: the box is the
// projection at beta + error, the reported tilt is beta (both sensor models see the same).
TEST(Simulator, ATiltZeroErrorPitchesTheCameraNotTheEncoder) {
  const double error_rad = 0.02;
  Scenario s = LoadScenario("static", {"world.tilt_zero_error_rad=0.02"});
  Simulator sim(s, 1);
  Simulator calibrated(LoadScenario("static", {}), 1);
  for (int k = 0; k < 20; ++k) {
    const control::Command c{0.3, 0.1, 0.2, 0.1};
    sim.Apply(c);
    calibrated.Apply(c);
    sim.StepControlPeriod();
    calibrated.StepControlPeriod();
  }
  models::RigPose<double> as_built = sim.state().rig;
  as_built.beta_rad += error_rad;
  const Person walker(s.person, Rng(0));
  models::PersonImage<double> expected;
  ASSERT_TRUE(models::ProjectPerson(s.camera, s.rig.mount(), as_built, walker.position_m().x(),
                                    walker.position_m().y(), walker.body(), &expected));
  const control::Observation obs = sim.Observe();
  ASSERT_TRUE(obs.valid);
  EXPECT_NEAR(obs.v_px, expected.v_px, 1e-9);
  EXPECT_NEAR(obs.v2_px, expected.v2_px, 1e-9);
  const control::Observation ref = calibrated.Observe();
  EXPECT_DOUBLE_EQ(obs.beta_rad, ref.beta_rad);
  // Looking further up moves the person down the image by about fy * error.
  EXPECT_NEAR(obs.v_px - ref.v_px, s.camera.fy_px * error_rad, 0.1 * s.camera.fy_px * error_rad);
  // A run's summary says how the rig was built, so that it can be rerun.
  auto controller = MakeController("servo", s);
  EXPECT_NE(SummaryJson(s, *controller, 1, Metrics{}).find("\"tilt_zero_error_rad\": 0.02"),
            std::string::npos);
  const Scenario calibrated_s = LoadScenario("static", {});
  EXPECT_EQ(SummaryJson(calibrated_s, *controller, 1, Metrics{}).find("tilt_zero_error_rad"),
            std::string::npos);

  for (const auto& bad : std::vector<std::vector<std::string>>{
           {"world.tilt_zero_error_rad=0.3"},
           {"world.tilt_zero_error_rad=0.01", "sensor.model=vision"}}) {
    try {
      LoadScenario("static", bad);
      ADD_FAILURE() << "accepted " << bad.front();
    } catch (const ConfigError& e) {
      EXPECT_NE(std::string(e.what()).find("world.tilt_zero_error_rad"), std::string::npos)
          << e.what();
    }
  }
}

TEST(Simulator, OdometryIsThePoseInTheStartFrame) {
  Scenario s = LoadScenario("static", {"robot.initial.x_m=1", "robot.initial.y_m=2",
                                       "robot.initial.theta_rad=1.5708"});
  Simulator sim(s, 1);
  for (int k = 0; k < 80; ++k) {
    sim.Apply(control::Command{0.5, 0.0, 0.0, 0.0});
    sim.StepControlPeriod();
  }
  const control::Observation obs = sim.Observe();
  const double travelled = sim.state().rig.y_m - 2.0;  // heading +Y in the world
  EXPECT_GT(travelled, 0.5);
  EXPECT_NEAR(obs.odom_x_m, travelled, 1e-4);  // straight ahead in the start frame
  EXPECT_NEAR(obs.odom_y_m, 0.0, 1e-4);
  EXPECT_NEAR(obs.base_speed_mps, 0.5, 1e-6);
}

}  // namespace
}  // namespace pantilt::sim
