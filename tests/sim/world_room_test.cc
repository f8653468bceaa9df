// world.room and the honest `visible` flag: the room's walls hide whoever is on the other side
// from every sensor model, `visible` is 0 while the person is out of the image, behind a wall or
// an occluder, or in an occlusion window, and every shipped scenario's walk fits its room.
#include <cmath>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "pantilt/sim/closed_loop.h"
#include "pantilt/sim/controller_factory.h"
#include "pantilt/sim/scenario_loader.h"

namespace pantilt::sim {
namespace {

using ::testing::HasSubstr;

std::string ErrorOf(const std::string& yaml) {
  try {
    ParseScenario(ConfigSection::LoadString(yaml, "test.yaml", {}), "test.yaml");
  } catch (const ConfigError& e) {
    return e.what();
  }
  return "";
}

RunResult RunServo(const std::string& scenario, const std::vector<std::string>& overrides) {
  const Scenario s = LoadScenario(scenario, overrides);
  auto c = MakeController("servo", s);
  return RunClosedLoop(s, *c, RunOptions{});
}

TEST(WorldRoom, DefaultIsTheRenderedTwentyMetreRoom) {
  const Scenario s = LoadScenario("static", {});
  EXPECT_EQ(s.room.center_m, Eigen::Vector2d(0.0, 0.0));
  EXPECT_EQ(s.room.size_m, Eigen::Vector2d(20.0, 20.0));
  EXPECT_DOUBLE_EQ(s.room.wall_height_m, 2.5);
  EXPECT_TRUE(s.room.Contains({9.9, -9.9}));
  EXPECT_FALSE(s.room.Contains({10.1, 0.0}));
  EXPECT_FALSE(s.room.Contains({9.9, 0.0}, 0.5));
}

TEST(WorldRoom, BadRoomsFailAtTheirKey) {
  EXPECT_THAT(ErrorOf("world:\n  room: {size_m: [0, 4]}\n"),
              HasSubstr("test.yaml:2: key 'world.room.size_m'"));
  EXPECT_THAT(ErrorOf("world:\n  room: {wall_height_m: -1}\n"), HasSubstr("world.room.wall_height_m"));
  EXPECT_THAT(ErrorOf("world:\n  room: {center_m: [30, 0]}\n"),
              HasSubstr("the robot starts outside the room"));
  EXPECT_THAT(ErrorOf("person: {trajectory: {start_m: [12, 0]}}\n"),
              HasSubstr("the person starts outside the room"));
  EXPECT_THAT(ErrorOf("others: [{height_m: 1.7, trajectory: {start_m: [0, -11]}}]\n"),
              HasSubstr("'others' starts outside the room"));
  EXPECT_THAT(ErrorOf("world:\n  room: {size_m: [8, 8], height_m: 3}\n"), HasSubstr("height_m"));
}

// The line walker leaves a 10 m room through its wall: from then on the sensor gives no box and
// `visible` is 0, though the person is still in the image; with the shipped room they never are.
TEST(WorldRoom, AWallHidesThePersonFromTheIdealSensorAndFromVisible) {
  const RunResult r = RunServo("line", {"world.room={center_m: [0, 0], size_m: [10, 10]}"});
  int outside_in_image = 0;
  for (const TraceRow& row : r.rows) {
    const bool outside = std::abs(row.human_x_m) > 5.0 + 0.2 || std::abs(row.human_y_m) > 5.0 + 0.2;
    const bool inside = std::abs(row.human_x_m) < 5.0 - 0.2 && std::abs(row.human_y_m) < 5.0 - 0.2;
    if (outside) {
      EXPECT_FALSE(row.visible) << "t = " << row.t_s;
      EXPECT_FALSE(row.valid) << "t = " << row.t_s;
      outside_in_image += row.in_image ? 1 : 0;
    }
    if (inside) {
      EXPECT_EQ(row.visible, row.in_image) << "t = " << row.t_s;
    }
  }
  EXPECT_GT(outside_in_image, 100) << "the walker must leave the room while in the image";
  EXPECT_LT(r.metrics.visible_fraction, 0.8);

  const RunResult shipped = RunServo("line", {});
  EXPECT_EQ(shipped.metrics.visible_fraction, 1.0);
}

// Behind the pillar: in the image, hidden, so not visible; the occlusion windows too.
TEST(WorldRoom, VisibleIsZeroBehindAnOccluderAndInAnOcclusionWindow) {
  const Scenario s = LoadScenario("pillar", {"sensor.model=ideal"});
  const RunResult pillar = RunServo("pillar", {"sensor.model=ideal"});
  int hidden_in_image = 0;
  for (const TraceRow& row : pillar.rows) {
    const Eigen::Vector3d eye(row.robot_x_m, row.robot_y_m, s.rig.mount_height_m);
    const double share = HiddenFraction(s.occluders, eye, {row.human_x_m, row.human_y_m},
                                        s.person.body.height_m);
    EXPECT_EQ(row.visible, row.in_image && share <= kHiddenFractionNoBox) << "t = " << row.t_s;
    hidden_in_image += row.in_image && !row.visible ? 1 : 0;
  }
  EXPECT_GT(hidden_in_image, 5);

  const RunResult windows = RunServo("static", {"sensor.occlusions_s=[[1.0, 2.0]]"});
  int hidden = 0;
  for (const TraceRow& row : windows.rows) {
    const bool in_window = row.t_s >= 1.0 && row.t_s <= 2.0;
    EXPECT_TRUE(row.in_image) << "t = " << row.t_s;
    EXPECT_EQ(row.visible, !in_window) << "t = " << row.t_s;
    hidden += row.visible ? 0 : 1;
  }
  EXPECT_EQ(hidden, 41);  // 1.0 s to 2.0 s at 40 Hz, both ends
  EXPECT_NEAR(windows.metrics.visible_fraction, 1.0 - 41.0 / windows.rows.size(), 1e-12);
}

// No shipped scenario walks anyone (or drives the robot) through a wall: with its default seed
// and the reference law, everyone stays half a metre inside the room for the whole run.
TEST(WorldRoom, EveryShippedWalkFitsItsRoom) {
  for (const std::string& name : ListScenarios()) {
    const Scenario s = LoadScenario(name, {"sensor.model=ideal", "sensor.latency_s=0"});
    auto c = MakeController("servo", s);
    const RunResult r = RunClosedLoop(s, *c, RunOptions{});
    for (const TraceRow& row : r.rows) {
      ASSERT_TRUE(s.room.Contains({row.human_x_m, row.human_y_m}, 0.5))
          << name << ": the person leaves the room at t = " << row.t_s;
      ASSERT_TRUE(s.room.Contains({row.robot_x_m, row.robot_y_m}, 0.5))
          << name << ": the robot leaves the room at t = " << row.t_s;
      for (const Eigen::Vector2d& p : row.others_m) {
        ASSERT_TRUE(s.room.Contains(p, 0.5)) << name << ": a bystander leaves at t = " << row.t_s;
      }
    }
  }
}

}  // namespace
}  // namespace pantilt::sim
