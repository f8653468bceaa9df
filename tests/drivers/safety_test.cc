#include <gtest/gtest.h>

#include <cmath>

#include "pantilt/drivers/driver.h"
#include "pantilt/models/motor_model.h"

namespace pantilt::drivers {
namespace {

TEST(SafeRate, ClampsToMaxRate) {
  const JointLimits limits{-2.0, 2.0, 1.5, 10.0};
  EXPECT_DOUBLE_EQ(SafeRate(0.0, 5.0, limits), 1.5);
  EXPECT_DOUBLE_EQ(SafeRate(0.0, -5.0, limits), -1.5);
  EXPECT_DOUBLE_EQ(SafeRate(0.0, 0.7, limits), 0.7);
}

TEST(SafeRate, NeverFurtherIntoALimit) {
  const JointLimits limits{-1.0, 1.0, 2.0, 8.0, 0.0};
  EXPECT_EQ(SafeRate(1.0, 0.5, limits), 0.0);
  EXPECT_EQ(SafeRate(1.2, 0.5, limits), 0.0);
  EXPECT_EQ(SafeRate(-1.0, -0.5, limits), 0.0);
  // Away from the limit is always allowed.
  EXPECT_DOUBLE_EQ(SafeRate(1.0, -0.5, limits), -0.5);
  EXPECT_DOUBLE_EQ(SafeRate(-1.2, 0.5, limits), 0.5);
  // Close to a limit the rate is what still stops there: v^2 = 2 a d.
  EXPECT_NEAR(SafeRate(0.99, 2.0, limits), std::sqrt(2.0 * 8.0 * 0.01), 1e-12);
}

TEST(SafeRate, JointDrivenByItNeverPassesTheLimit) {
  const JointLimits limits{-1.0, 1.0, 2.0, 8.0, 0.0};
  double position = 0.0;
  const double dt = 0.001;
  for (int i = 0; i < 5000; ++i) position += SafeRate(position, 2.0, limits) * dt;
  // Discrete steps may cross by at most what sqrt(2 a d) * dt exceeds d by: 2 a dt^2.
  EXPECT_LE(position, 1.0 + 2.0 * 8.0 * dt * dt);
  EXPECT_GT(position, 0.99);
  EXPECT_EQ(SafeRate(position, 2.0, limits), position >= 1.0 ? 0.0 : SafeRate(position, 2.0, limits));
}

TEST(SafeRate, RateThatLastsTheLookaheadThenBrakesStopsAtTheLimit) {
  const JointLimits limits{-1.0, 1.0, 2.0, 8.0, 0.06};
  for (double room : {1e-4, 0.01, 0.1}) {
    const double r = SafeRate(1.0 - room, 2.0, limits);
    EXPECT_NEAR(r * 0.06 + r * r / (2.0 * 8.0), room, 1e-12) << room;
    EXPECT_NEAR(SafeRate(-1.0 + room, -2.0, limits), -r, 1e-12) << room;
  }
  // The present rate's own run through the lookahead comes off the room first.
  const double moving = SafeRate(0.9, 2.0, limits, 1.0);
  EXPECT_NEAR(moving, SafeRate(0.9 + 1.0 * 0.06, 2.0, limits), 1e-12);
  EXPECT_EQ(SafeRate(0.95, 2.0, limits, 1.0), 0.0);       // 0.06 rad still to come, 0.05 left
  EXPECT_DOUBLE_EQ(SafeRate(0.95, -0.5, limits, 1.0), -0.5);  // away is always allowed
  EXPECT_DOUBLE_EQ(SafeRate(0.5, 2.0, limits, std::nan("")), SafeRate(0.5, 2.0, limits));
}

// A servo in velocity mode (no stop of its own) with dead time and lag, commanded once per
// control period from its measured position and rate, always asked for full speed outwards.
double FurthestPosition(double period_s, double latency_s, double lag_s, double lookahead_s) {
  models::MotorModel::Options m;
  m.max_rate = 2.0;
  m.max_accel = 8.0;
  m.latency_s = latency_s;
  m.time_constant_s = lag_s;
  models::MotorModel motor(m, 0.0);
  const JointLimits limits{-1.0, 1.0, m.max_rate, m.max_accel, lookahead_s};
  const double dt_s = 0.001;
  const int steps_per_command = static_cast<int>(std::lround(period_s / dt_s));
  double furthest = 0.0;
  for (int i = 0; i < 4000; ++i) {
    const double t_s = i * dt_s;
    if (i % steps_per_command == 0) {
      motor.Command(t_s, SafeRate(motor.measured_position(), 2.0, limits, motor.rate()));
    }
    motor.Step(t_s, dt_s);
    furthest = std::max(furthest, motor.position());
  }
  return furthest;
}

TEST(SafeRate, ServoWithDeadTimeAndLagStopsShortOfTheLimitGivenTheLookahead) {
  bool overshoots_without = false;
  for (double period_s : {0.025, 0.05}) {
    for (double latency_s : {0.0, 0.01, 0.04}) {
      for (double lag_s : {0.0, 0.02, 0.08}) {
        const double furthest =
            FurthestPosition(period_s, latency_s, lag_s, period_s + latency_s + lag_s);
        EXPECT_LE(furthest, 1.0 + 1e-9) << period_s << " " << latency_s << " " << lag_s;
        EXPECT_GT(furthest, 0.95) << "needlessly far from the limit";
        overshoots_without = overshoots_without || FurthestPosition(period_s, latency_s, lag_s, 0.0) > 1.0;
      }
    }
  }
  EXPECT_TRUE(overshoots_without) << "the case the lookahead exists for";
}

TEST(CommandWatchdog, ExpiresOnlyAfterTimeoutSinceLastFeed) {
  CommandWatchdog watchdog(0.1);
  EXPECT_FALSE(watchdog.Expired(100.0));  // never fed: nothing to stop yet
  watchdog.Feed(1.0);
  EXPECT_FALSE(watchdog.Expired(1.09));
  EXPECT_TRUE(watchdog.Expired(1.11));
  watchdog.Feed(1.2);
  EXPECT_FALSE(watchdog.Expired(1.25));
  EXPECT_THROW(CommandWatchdog(0.0), std::invalid_argument);
}

TEST(BaseKinematics, WheelRatesInvertToBaseTwist) {
  BaseGeometry g;
  const WheelRates w = BaseToWheels(0.1, 0.5, g);
  const double v = 0.5 * g.wheel_radius_m * (w.left_radps + w.right_radps);
  const double omega = g.wheel_radius_m * (w.right_radps - w.left_radps) / g.track_width_m;
  EXPECT_NEAR(v, 0.1, 1e-12);
  EXPECT_NEAR(omega, 0.5, 1e-12);
}

TEST(BaseKinematics, LimitsScaleBothWheelsKeepingCurvature) {
  BaseGeometry g;
  g.max_wheel_radps = 5.0;
  const WheelRates w = BaseToWheels(0.5, 2.0, g);  // right wheel would need > 5 rad/s
  EXPECT_LE(std::max(std::fabs(w.left_radps), std::fabs(w.right_radps)), 5.0 + 1e-12);
  const double v = 0.5 * g.wheel_radius_m * (w.left_radps + w.right_radps);
  const double omega = g.wheel_radius_m * (w.right_radps - w.left_radps) / g.track_width_m;
  EXPECT_NEAR(omega / v, 2.0 / 0.5, 1e-9);
  const WheelRates fast = BaseToWheels(10.0, 0.0, g);
  EXPECT_LE(0.5 * g.wheel_radius_m * (fast.left_radps + fast.right_radps), g.max_speed_mps + 1e-12);
}

TEST(Odometry, ConstantWheelRatesTraceTheExactArc) {
  BaseGeometry g;
  const double v = 0.1, omega = 0.8, duration = 3.0;  // within the wheel limits
  const WheelRates w = BaseToWheels(v, omega, g);
  Odometry odom;
  const int steps = 3000;
  const double dt = duration / steps;
  for (int i = 0; i < steps; ++i) odom.Integrate(w.left_radps * dt, w.right_radps * dt, g);
  const double radius = v / omega;
  EXPECT_NEAR(odom.theta_rad, omega * duration, 1e-9);
  EXPECT_NEAR(odom.x_m, radius * std::sin(omega * duration), 1e-6);
  EXPECT_NEAR(odom.y_m, radius * (1.0 - std::cos(omega * duration)), 1e-6);
}

TEST(Options, InvalidLimitsAreRejectedWithAReason) {
  std::string why;
  EXPECT_FALSE((JointLimits{1.0, -1.0, 1.0, 1.0}).IsValid(&why));
  EXPECT_NE(why.find("min_rad"), std::string::npos);
  EXPECT_FALSE((JointLimits{-1.0, 1.0, std::nan(""), 1.0}).IsValid(&why));
  BaseGeometry g;
  g.track_width_m = 0.0;
  EXPECT_FALSE(g.IsValid(&why));
  EXPECT_NE(why.find("track_width_m"), std::string::npos);
}

}  // namespace
}  // namespace pantilt::drivers
