#include <cmath>

#include <gtest/gtest.h>

#include "pantilt/sim/person.h"
#include "pantilt/sim/rng.h"
#include "pantilt/sim/sensor.h"

namespace pantilt::sim {
namespace {

TEST(Rng, SameSeedSameStreamAndForksDiffer) {
  Rng a(5), b(5);
  for (int i = 0; i < 100; ++i) EXPECT_EQ(a.Normal(), b.Normal());
  Rng f1 = Rng(5).Fork(1), f2 = Rng(5).Fork(2);
  EXPECT_NE(f1.Uniform(), f2.Uniform());
}

TEST(Rng, NormalHasUnitVariance) {
  Rng r(9);
  double sum = 0, sq = 0;
  const int n = 200000;
  for (int i = 0; i < n; ++i) {
    const double x = r.Normal();
    sum += x;
    sq += x * x;
  }
  EXPECT_NEAR(sum / n, 0.0, 0.01);
  EXPECT_NEAR(sq / n, 1.0, 0.01);
}

TEST(Person, StopAndGoWalksAndStandsInTurn) {
  PersonSpec spec;
  spec.trajectory.type = TrajectoryType::kStopAndGo;
  spec.trajectory.start_m = {0, 0};
  spec.trajectory.speed_mps = 1.0;
  spec.trajectory.walk_s = 2.0;
  spec.trajectory.stop_s = 1.0;
  Person p(spec, Rng(1));
  const double dt = 0.01;
  double x_at[7] = {};
  for (int k = 0; k < 600; ++k) {
    p.Advance(k * dt, dt);
    const int t = static_cast<int>(std::lround((k + 1) * dt * 100));
    if (t % 100 == 0) x_at[t / 100] = p.position_m().x();
  }
  EXPECT_NEAR(x_at[2], 2.0, 1e-9);  // walked 2 s
  EXPECT_NEAR(x_at[3], 2.0, 1e-9);  // stood 1 s
  EXPECT_NEAR(x_at[5], 4.0, 1e-9);
  EXPECT_NEAR(x_at[6], 4.0, 1e-9);
}

TEST(Person, RandomWalkIsSeededAndMovesAtItsSpeed) {
  PersonSpec spec;
  spec.trajectory.type = TrajectoryType::kRandomWalk;
  spec.trajectory.speed_mps = 0.5;
  Person a(spec, Rng(3)), b(spec, Rng(3)), c(spec, Rng(4));
  double path = 0.0;
  for (int k = 0; k < 1000; ++k) {
    const Eigen::Vector2d before = a.position_m();
    a.Advance(k * 0.01, 0.01);
    b.Advance(k * 0.01, 0.01);
    c.Advance(k * 0.01, 0.01);
    path += (a.position_m() - before).norm();
  }
  EXPECT_EQ(a.position_m(), b.position_m());
  EXPECT_NE(a.position_m(), c.position_m());
  EXPECT_NEAR(path, 5.0, 1e-9);
}

TEST(Sensor, NoisyModelAddsNoiseOfTheConfiguredSize) {
  SensorOptions o;
  o.model = SensorModel::kNoisy;
  o.noise_px = 2.0;
  Sensor s(o, models::PinholeCamera{}, Rng(1));
  TrueFeatures f;
  f.in_front = f.visible = true;
  f.image = {320.0, 240.0, 320.0, 140.0};
  double sq = 0;
  const int n = 20000;
  for (int i = 0; i < n; ++i) {
    f.t_s = i * 0.025;
    s.Record(f);
    const Measurement m = s.Measure(f.t_s);
    ASSERT_TRUE(m.valid);
    sq += (m.u_px - 320.0) * (m.u_px - 320.0);
  }
  EXPECT_NEAR(std::sqrt(sq / n), 2.0, 0.05);
}

TEST(Sensor, DropoutsHappenAtTheConfiguredRateAndInvisiblePeopleAreNeverReported) {
  SensorOptions o;
  o.model = SensorModel::kNoisy;
  o.dropout_prob = 0.2;
  Sensor s(o, models::PinholeCamera{}, Rng(2));
  TrueFeatures f;
  f.in_front = true;
  f.image = {320.0, 240.0, 320.0, 140.0};
  int dropped = 0;
  for (int i = 0; i < 10000; ++i) {
    f.t_s = i * 0.025;
    f.visible = i % 10 != 0;
    s.Record(f);
    const Measurement m = s.Measure(f.t_s);
    if (!f.visible) {
      EXPECT_FALSE(m.valid);
    }
    if (f.visible && !m.valid) ++dropped;
  }
  EXPECT_NEAR(dropped / 9000.0, 0.2, 0.02);
}

TEST(Sensor, RejectsInvalidOptions) {
  SensorOptions o;
  o.dropout_prob = 1.5;
  EXPECT_THROW(Sensor(o, models::PinholeCamera{}, Rng(1)), std::invalid_argument);
}

}  // namespace
}  // namespace pantilt::sim
