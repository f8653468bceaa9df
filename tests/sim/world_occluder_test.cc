// world.occluders: strict keys, the line-of-sight geometry, and the ideal sensor losing the
// person behind a pillar exactly when the geometry says so.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "pantilt/sim/closed_loop.h"
#include "pantilt/sim/controller_factory.h"
#include "pantilt/sim/scenario_loader.h"

namespace pantilt::sim {
namespace {

using ::testing::HasSubstr;

Scenario Parse(const std::string& yaml, const std::vector<std::string>& overrides = {}) {
  return ParseScenario(ConfigSection::LoadString(yaml, "test.yaml", overrides), "test.yaml");
}

std::string ErrorOf(const std::string& yaml) {
  try {
    Parse(yaml);
  } catch (const ConfigError& e) {
    return e.what();
  }
  return "";
}

WorldOccluder Box(double x, double y, double sx, double sy, double h, double yaw = 0.0) {
  WorldOccluder o;
  o.center_m = {x, y};
  o.size_m = {sx, sy};
  o.height_m = h;
  o.yaw_rad = yaw;
  return o;
}

TEST(WorldOccluders, ReadWithDefaults) {
  const Scenario s = Parse(
      "world:\n"
      "  occluders:\n"
      "    - {center_m: [2, 0.5]}\n"
      "    - {center_m: [4, -1], size_m: [1.2, 0.1], height_m: 1.5, yaw_rad: 0.3,\n"
      "       color_rgb: [10, 20, 30]}\n");
  ASSERT_EQ(s.occluders.size(), 2u);
  EXPECT_EQ(s.occluders[0].center_m, Eigen::Vector2d(2.0, 0.5));
  EXPECT_EQ(s.occluders[0].size_m, Eigen::Vector2d(0.4, 0.4));
  EXPECT_EQ(s.occluders[0].height_m, 2.0);
  EXPECT_EQ(s.occluders[0].yaw_rad, 0.0);
  EXPECT_EQ(s.occluders[1].size_m, Eigen::Vector2d(1.2, 0.1));
  EXPECT_EQ(s.occluders[1].height_m, 1.5);
  EXPECT_EQ(s.occluders[1].yaw_rad, 0.3);
  EXPECT_EQ(s.occluders[1].color_rgb, (std::array<int, 3>{10, 20, 30}));
  EXPECT_TRUE(Parse("name: x\n").occluders.empty());
  EXPECT_EQ(LoadScenario("pillar", {}).occluders.size(), 1u);
}

TEST(WorldOccluders, BadValuesNameFileLineAndKey) {
  std::string err = ErrorOf("world:\n  occluders:\n    - center_m: [2, 0]\n      colour: red\n");
  EXPECT_THAT(err, HasSubstr("test.yaml:4"));
  EXPECT_THAT(err, HasSubstr("world.occluders[0].colour"));
  EXPECT_THAT(err, HasSubstr("unknown key"));

  err = ErrorOf("world:\n  occluders:\n    - {center_m: [2, 0]}\n    - size_m: [0, 1]\n");
  EXPECT_THAT(err, HasSubstr("test.yaml:4"));
  EXPECT_THAT(err, HasSubstr("world.occluders[1].size_m"));
  EXPECT_THAT(err, HasSubstr("positive"));

  err = ErrorOf("world:\n  occluders:\n    - height_m: -1\n      center_m: [3, 0]\n");
  EXPECT_THAT(err, HasSubstr("test.yaml:3"));
  EXPECT_THAT(err, HasSubstr("world.occluders[0].height_m"));

  err = ErrorOf("world:\n  occluders:\n    - {center_m: [3, 0], color_rgb: [0, 300, 0]}\n");
  EXPECT_THAT(err, HasSubstr("world.occluders[0].color_rgb"));
  err = ErrorOf("world:\n  occluders:\n    - {center_m: [3, 0, 1]}\n");
  EXPECT_THAT(err, HasSubstr("world.occluders[0].center_m"));
  err = ErrorOf("world:\n  occluders: {center_m: [3, 0]}\n");
  EXPECT_THAT(err, HasSubstr("world.occluders"));
  EXPECT_THAT(err, HasSubstr("expected a list"));
  err = ErrorOf("world:\n  walls: []\n");
  EXPECT_THAT(err, HasSubstr("world.walls"));
  // No collisions in the simulator, so a robot starting inside a box is refused.
  err = ErrorOf("world:\n  occluders:\n    - {center_m: [0.1, 0], size_m: [1, 1]}\n");
  EXPECT_THAT(err, HasSubstr("test.yaml:3"));
  EXPECT_THAT(err, HasSubstr("robot starts inside"));
}

TEST(WorldOccluders, SightLinesThroughBoxes) {
  const std::vector<WorldOccluder> pillar = {Box(2.0, 0.0, 0.4, 0.4, 2.5)};
  const Eigen::Vector3d eye(0.0, 0.0, 0.7);
  EXPECT_TRUE(SightBlocked(pillar, eye, {4.0, 0.0, 1.0}));
  EXPECT_FALSE(SightBlocked(pillar, eye, {4.0, 1.0, 1.0}));   // beside it
  EXPECT_FALSE(SightBlocked(pillar, eye, {1.5, 0.0, 1.0}));   // in front of it
  EXPECT_FALSE(SightBlocked(pillar, eye, {4.0, 0.0, 6.0}));   // over the top
  // A thin panel along world Y blocks a line along X; turned by 90 degrees it lies along X, off
  // to the side of the line, and blocks nothing.
  EXPECT_TRUE(SightBlocked({Box(2.0, 0.5, 0.05, 2.0, 2.0)}, eye, {4.0, 0.5, 1.0}));
  EXPECT_FALSE(SightBlocked({Box(2.0, 1.2, 0.05, 2.0, 2.0, M_PI / 2)}, eye, {4.0, 0.5, 1.0}));
  EXPECT_TRUE(SightBlocked({Box(2.0, 0.5, 2.0, 0.05, 2.0, M_PI / 2)}, eye, {4.0, 0.5, 1.0}));
}

TEST(WorldOccluders, HiddenFractionOfTheSilhouette) {
  const Eigen::Vector3d eye(0.0, 0.0, 0.7);
  EXPECT_EQ(HiddenFraction({}, eye, {4.0, 0.0}, 1.8), 0.0);
  EXPECT_EQ(HiddenFraction({Box(2.0, 0.0, 1.0, 1.0, 2.5)}, eye, {4.0, 0.0}, 1.8), 1.0);
  EXPECT_EQ(HiddenFraction({Box(2.0, 0.0, 1.0, 1.0, 2.5)}, eye, {4.0, 3.0}, 1.8), 0.0);
  // A crate as high as the eye hides the legs only.
  const double legs = HiddenFraction({Box(3.0, 0.0, 0.5, 2.0, 0.7)}, eye, {4.0, 0.0}, 1.8);
  EXPECT_GT(legs, 0.3);
  EXPECT_LT(legs, kHiddenFractionNoBox);
  // A narrow pillar covers the middle columns only.
  const double middle = HiddenFraction({Box(2.0, 0.0, 0.1, 0.1, 2.5)}, eye, {4.0, 0.0}, 1.8);
  EXPECT_GT(middle, 0.1);
  EXPECT_LT(middle, 0.5);
}

// The ideal sensor along the pillar scenario: no box exactly while the geometry hides more than
// half of the person, and the box is back once they are out.
TEST(WorldOccluders, IdealSensorLosesThePersonBehindThePillar) {
  const Scenario s = LoadScenario("pillar", {"sensor.model=ideal"});
  auto c = MakeController("servo", s);
  const RunResult r = RunClosedLoop(s, *c, RunOptions{});
  int hidden = 0, seen_after = 0;
  bool was_hidden = false;
  for (const TraceRow& row : r.rows) {
    const Eigen::Vector3d eye(row.robot_x_m, row.robot_y_m, s.rig.mount_height_m);
    const double share = HiddenFraction(s.occluders, eye, {row.human_x_m, row.human_y_m},
                                        s.person.body.height_m);
    if (!row.in_image) continue;
    EXPECT_EQ(row.valid, share <= kHiddenFractionNoBox) << "t = " << row.t_s;
    if (!row.valid) {
      ++hidden;
      was_hidden = true;
    } else if (was_hidden) {
      ++seen_after;
    }
  }
  EXPECT_GT(hidden, 5) << "the pillar must hide the walker for a while";
  EXPECT_GT(seen_after, 40) << "the walker must be seen again after the pillar";
  EXPECT_EQ(r.metrics.limit_violations, 0);

  const Scenario open = LoadScenario("pillar", {"sensor.model=ideal", "world.occluders=[]"});
  auto c2 = MakeController("servo", open);
  for (const TraceRow& row : RunClosedLoop(open, *c2, RunOptions{}).rows) {
    EXPECT_TRUE(row.valid || !row.in_image) << "no pillar, t = " << row.t_s;
  }
}

}  // namespace
}  // namespace pantilt::sim
