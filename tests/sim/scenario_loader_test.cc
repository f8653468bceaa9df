#include "pantilt/sim/scenario_loader.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "pantilt/control/mpc/mpc_solver.h"
#include "pantilt/sim/closed_loop.h"
#include "pantilt/sim/controller_factory.h"

namespace pantilt::sim {
namespace {

using ::testing::HasSubstr;

std::string ErrorOf(const std::string& yaml, const std::vector<std::string>& overrides = {}) {
  try {
    ParseScenario(ConfigSection::LoadString(yaml, "test.yaml", overrides), "test.yaml");
  } catch (const ConfigError& e) {
    return e.what();
  }
  return "";
}

TEST(ScenarioLoader, EveryShippedScenarioLoadsAndRunsWithinTheLimits) {
  const auto names = ListScenarios();
  for (const char* required :
       {"paper-circle", "indoor", "outdoor", "static", "pan-limit", "occlusion"}) {
    EXPECT_THAT(names, ::testing::Contains(std::string(required)));
  }
  for (const auto& name : names) {
    const Scenario s = LoadScenario(name, {"duration_s=3"});
    auto c = MakeController("servo", s);
    const RunResult r = RunClosedLoop(s, *c, RunOptions{});
    EXPECT_EQ(r.metrics.limit_violations, 0) << name;
    EXPECT_EQ(r.rows.size(), static_cast<std::size_t>(3 * s.control_hz)) << name;
  }
}

TEST(ScenarioLoader, PaperCircleMatchesSectionIIIA) {
  const Scenario s = LoadScenario("paper-circle", {});
  EXPECT_EQ(s.H_px, 100.0);
  EXPECT_EQ(s.rig.initial.x_m, 0.0);
  EXPECT_EQ(s.rig.initial.y_m, 0.0);
  EXPECT_EQ(s.person.trajectory.type, TrajectoryType::kCircle);
  EXPECT_EQ(s.person.trajectory.center_m, Eigen::Vector2d(0.5, 0.5));
  EXPECT_EQ(s.person.trajectory.radius_m, 0.4);
  EXPECT_EQ(LoadScenario("indoor", {}).H_px, 500.0);
  EXPECT_EQ(LoadScenario("outdoor", {}).H_px, 300.0);
}

// The noisy sensor's box noise is known as its latency is, and is the height estimator's floor
// (a file's own controller.estimation.pixel_std_px wins); below the default floor it stays.
TEST(ScenarioLoader, TheNoisySensorsNoiseIsTheHeightEstimatorsFloor) {
  EXPECT_DOUBLE_EQ(LoadScenario("indoor", {}).controller.height.pixel_std_px, 3.0);
  EXPECT_DOUBLE_EQ(
      LoadScenario("indoor", {"controller.estimation.pixel_std_px=2.5"}).controller.height.pixel_std_px,
      2.5);
  EXPECT_DOUBLE_EQ(LoadScenario("random-walk", {}).controller.height.pixel_std_px, 2.0);  // 1 px noise
  EXPECT_DOUBLE_EQ(LoadScenario("line", {}).controller.height.pixel_std_px, 2.0);         // ideal
  EXPECT_DOUBLE_EQ(LoadScenario("indoor", {"sensor.noise_px=40"}).controller.height.pixel_std_px,
                   LoadScenario("indoor", {}).controller.height.max_pixel_std_px);
}

TEST(ScenarioLoader, UnknownKeyNamesFileLineAndDottedKey) {
  const std::string err = ErrorOf("name: x\ncamera:\n  fx_px: 300\n  fxx_px: 3\n");
  EXPECT_THAT(err, HasSubstr("test.yaml:4"));
  EXPECT_THAT(err, HasSubstr("camera.fxx_px"));
  EXPECT_THAT(err, HasSubstr("unknown key"));
}

TEST(ScenarioLoader, WrongTypeNamesFileLineAndKey) {
  const std::string err = ErrorOf("duration_s: 10\nperson:\n  height_m: tall\n");
  EXPECT_THAT(err, HasSubstr("test.yaml:3"));
  EXPECT_THAT(err, HasSubstr("person.height_m"));
  EXPECT_THAT(err, HasSubstr("'tall'"));
}

TEST(ScenarioLoader, BadChoiceListsTheAllowedValues) {
  const std::string err = ErrorOf("sensor:\n  model: perfect\n");
  EXPECT_THAT(err, HasSubstr("test.yaml:2"));
  EXPECT_THAT(err, HasSubstr("sensor.model"));
  EXPECT_THAT(err, HasSubstr("ideal, noisy"));
}

TEST(ScenarioLoader, OutOfRangeValueNamesItsKey) {
  EXPECT_THAT(ErrorOf("controller:\n  servo:\n    K2: -1\n"), HasSubstr("controller.servo.K2"));
  EXPECT_THAT(ErrorOf("camera:\n  fx_px: 0\n"), HasSubstr("camera"));
  EXPECT_THAT(ErrorOf("sensor:\n  occlusions_s: [[3, 1]]\n"), HasSubstr("test.yaml:2"));
}

TEST(ScenarioLoader, SyntaxErrorGivesTheLine) {
  EXPECT_THAT(ErrorOf("name: x\ncamera: {fx_px: 3\n"), HasSubstr("YAML syntax error"));
}

TEST(ScenarioLoader, SetOverridesAValueAndReportsUnknownKeysAsSet) {
  const Scenario s = ParseScenario(
      ConfigSection::LoadString("person:\n  height_m: 1.8\n", "t.yaml",
                                {"person.height_m=1.5", "camera.fx_px=321"}),
      "t.yaml");
  EXPECT_EQ(s.person.body.height_m, 1.5);
  EXPECT_EQ(s.camera.fx_px, 321.0);
  const std::string err = ErrorOf("name: x\n", {"camera.fq=3"});
  EXPECT_THAT(err, HasSubstr("--set"));
  EXPECT_THAT(err, HasSubstr("camera.fq"));
  EXPECT_THAT(ErrorOf("name: x\n", {"novalue"}), HasSubstr("key=value"));
}

TEST(ScenarioLoader, MissingScenarioListsTheShippedOnes) {
  try {
    LoadScenario("no-such-scenario", {});
    FAIL() << "expected an error";
  } catch (const ConfigError& e) {
    EXPECT_THAT(e.what(), HasSubstr("no-such-scenario"));
    EXPECT_THAT(e.what(), HasSubstr("paper-circle"));
  }
}

TEST(ScenarioLoader, AssumedHeightDrivesTheControllerLambdas) {
  const Scenario s = LoadScenario("static", {"controller.assumed_person_height_m=1.8"});
  const auto model = ControllerModelFor(s);
  EXPECT_NEAR(model.height.lambda1_per_m, 5.0, 1e-12);
  EXPECT_NEAR(model.height.lambda2_per_m, 1.0 / 1.1, 1e-12);
}

// Found by tests/fuzz/scenario_loader_fuzz: rules spanning sections were reported as
// "test.yaml: why", without a line or a key.
TEST(ScenarioLoader, CrossSectionRulesNameLineAndKey) {
  const std::string duration = ErrorOf("name: x\nduration_s: -1\n");
  EXPECT_THAT(duration, HasSubstr("test.yaml:2: key 'duration_s'"));
  EXPECT_THAT(ErrorOf("rates:\n  physics_hz: 1010\n  control_hz: 40\n"),
              HasSubstr("test.yaml:2: key 'rates.physics_hz'"));
  EXPECT_THAT(ErrorOf("person:\n  height_m: 1.2\n"),
              HasSubstr("test.yaml:2: key 'person.height_m'"));
  EXPECT_THAT(ErrorOf("robot:\n  initial: {pan_rad: 3}\n"),
              HasSubstr("test.yaml:2: key 'robot.initial.pan_rad'"));
  EXPECT_THAT(ErrorOf("metrics: {settle_s: -1}\n"), HasSubstr("key 'metrics.settle_s'"));
}

// Found by tests/fuzz/scenario_loader_fuzz: these loaded, then building a controller threw
// std::invalid_argument without naming the file.
TEST(ScenarioLoader, ValuesTheControllersRejectFailAtTheirKey) {
  EXPECT_THAT(ErrorOf("controller:\n  lost_target: {sweep_rate_radps: -1}\n"),
              HasSubstr("test.yaml:2: key 'controller.lost_target.sweep_rate_radps'"));
  EXPECT_THAT(ErrorOf("controller:\n  lost_target: {image_margin_px: -1}\n"),
              HasSubstr("key 'controller.lost_target.image_margin_px'"));
  EXPECT_THAT(ErrorOf("controller:\n  servo: {pan_deadband_rad: -0.1}\n"),
              HasSubstr("key 'controller.servo.pan_deadband_rad'"));
  EXPECT_THAT(ErrorOf("controller:\n  estimation: {height_prior_m: 3}\n"),
              HasSubstr("key 'controller.estimation.height_prior_m'"));
  EXPECT_THAT(ErrorOf("controller:\n  estimation: {tilt_zero_std_rad: 0}\n"),
              HasSubstr("test.yaml:2: key 'controller.estimation.tilt_zero_std_rad'"));
  EXPECT_THAT(ErrorOf("world:\n  tilt_zero_error_rad: .nan\n"),
              HasSubstr("test.yaml:2: key 'world.tilt_zero_error_rad'"));
  EXPECT_THAT(ErrorOf("mpc: {fov_margin_u_px: -1}\n"), HasSubstr("key 'mpc.fov_margin_u_px'"));
  EXPECT_THAT(ErrorOf("mpc: {fov_margin_v_px: 240}\n"),
              HasSubstr("test.yaml:1: key 'mpc.fov_margin_v_px'"));
  EXPECT_THAT(ErrorOf("mpc: {fov_margin_v_px: 240}\n"), HasSubstr("leave no image"));
}

// Found by tests/fuzz/scenario_loader_fuzz: a list as a key escaped as yaml-cpp's own
// BadConversion, and a top level that is not a mapping had no line.
TEST(ScenarioLoader, MalformedStructureNamesTheLine) {
  EXPECT_THAT(ErrorOf("name: x\n? [a, b]\n: 1\n"), HasSubstr("test.yaml:2: key '(top level)'"));
  EXPECT_THAT(ErrorOf("camera:\n  ~: 3\n"), HasSubstr("key 'camera': keys must be plain names"));
  EXPECT_THAT(ErrorOf("- a\n- b\n"), HasSubstr("test.yaml:1: the top level must be a mapping"));
}

TEST(ScenarioLoader, DeepNestingIsASyntaxErrorNotACrash) {
  const std::string deep = "a: " + std::string(100000, '[') + std::string(100000, ']') + "\n";
  const std::string err = ErrorOf(deep);
  EXPECT_THAT(err, HasSubstr("test.yaml:1: YAML syntax error: nested too deep"));
  EXPECT_THAT(ErrorOf("name: x\n", {"camera.fx_px=" + std::string(1000, '[')}),
              HasSubstr("nested too deep"));
}

}  // namespace
}  // namespace pantilt::sim

namespace pantilt::sim {
namespace {

// Issue 14: one rule per Options struct (its IsValid), and the loader still names the key. The
// horizon range is the problem's own [1, 400]; a zero slack L2 weight, which the MPC rejects,
// fails at its key instead of when the controller is built.
TEST(ScenarioLoader, TheOptionsStructsRulesAreTheLoadersRules) {
  EXPECT_EQ(ErrorOf("mpc: {horizon: 300}\n"), "");
  EXPECT_THAT(ErrorOf("mpc: {horizon: 401}\n"), HasSubstr("test.yaml:1: key 'mpc.horizon'"));
  EXPECT_THAT(ErrorOf("mpc:\n  weights: {fov_slack_l2_per_px2: 0}\n"),
              HasSubstr("test.yaml:2: key 'mpc.weights.fov_slack_l2_per_px2'"));
  EXPECT_THAT(ErrorOf("robot:\n  pan: {min_rad: 1, max_rad: 0.5}\n"),
              HasSubstr("test.yaml:2: key 'robot.pan."));
}

TEST(ScenarioLoader, PeriodsAreCheckedAgainstTheControlRate) {
  // The deadline follows the rate unless given; a given one must fit the period (control's
  // rule, MpcSolverOptions::IsValid(period)).
  EXPECT_EQ(ErrorOf("rates: {control_hz: 100}\n"), "");
  const std::string err = ErrorOf("mpc: {deadline_s: 0.02}\n", {"rates.control_hz=100"});
  EXPECT_THAT(err, HasSubstr("test.yaml:1: key 'mpc.deadline_s'"));
  EXPECT_THAT(err, HasSubstr("must not exceed the control period (0.010000 s)"));
  EXPECT_THAT(ErrorOf("bus: {command_timeout_s: 0.03}\n"),
              HasSubstr("test.yaml:1: key 'bus.command_timeout_s'"));
  EXPECT_THAT(ErrorOf("bus: {watchdog_s: 0.04}\n"), HasSubstr("key 'bus.watchdog_s'"));
  const Scenario s = ParseScenario(
      ConfigSection::LoadString("rates: {control_hz: 10}\nmpc: {dt_s: 0.1}\n", "t.yaml", {}), "t.yaml");
  EXPECT_DOUBLE_EQ(control::mpc::EffectiveDeadline_s(s.controller.mpc.solver, 0.1), 0.08);
  EXPECT_DOUBLE_EQ(s.bus.safety.command_timeout_s, 0.4);
  EXPECT_DOUBLE_EQ(s.bus.safety.bus_watchdog_s, 0.3);
}

TEST(ScenarioLoader, AnOverrideFromAVariantNamesTheVariantFile) {
  ConfigSection root = ConfigSection::LoadString("name: x\n", "t.yaml", {"controller.servo.K1=-1"},
                                                 {{"controller.servo.K1", "best.yaml:4 (set)"}});
  try {
    ParseScenario(root, "t.yaml");
    FAIL() << "expected an error";
  } catch (const ConfigError& e) {
    EXPECT_THAT(e.what(), HasSubstr("best.yaml:4 (set): key 'controller.servo.K1'"));
  }
}

TEST(ScenarioLoader, ARobotFileGivesTheRobotAndTheScenarioKeysGoOnTop) {
  const Scenario s = LoadScenario("static", {"robot_file=turtlebot3-xl430"});
  EXPECT_EQ(s.rig.wheels.wheel_radius_m, 0.033);
  EXPECT_EQ(s.rig.pan.id, 11);
  EXPECT_EQ(s.rig.base_speed.max_rate, 0.22);
  EXPECT_EQ(s.camera.fx_px, LoadScenario("static", {}).camera.fx_px);  // static sets its camera
  EXPECT_THAT(ErrorOf("robot_file: no-such-robot\n"), HasSubstr("test.yaml:1: key 'robot_file'"));
}

}  // namespace
}  // namespace pantilt::sim
