#include "pantilt/models/motor_model.h"

#include <cmath>
#include <limits>

#include <gtest/gtest.h>

namespace pantilt::models {
namespace {

MotorModel::Options Ideal() {
  MotorModel::Options o;
  o.max_rate = 10.0;
  o.max_accel = 1e6;
  o.time_constant_s = 0.0;
  return o;
}

// t1 - t0 is a whole number of steps; an integer count cannot drift the way a float one can.
void Advance(MotorModel& m, double t0, double t1, double dt) {
  const long steps = std::lround((t1 - t0) / dt);
  for (long i = 0; i < steps; ++i) m.Step(t0 + static_cast<double>(i) * dt, dt);
}

TEST(MotorModel, ClampsRateToTheLimit) {
  auto o = Ideal();
  o.max_rate = 0.5;
  MotorModel m(o);
  m.Command(0.0, 3.0);
  Advance(m, 0.0, 1.0, 0.001);
  EXPECT_NEAR(m.rate(), 0.5, 1e-12);
  EXPECT_NEAR(m.position(), 0.5, 1e-9);
}

TEST(MotorModel, RampsAtTheAccelerationLimit) {
  auto o = Ideal();
  o.max_accel = 2.0;
  MotorModel m(o);
  m.Command(0.0, 1.0);
  Advance(m, 0.0, 0.25, 0.001);
  EXPECT_NEAR(m.rate(), 0.5, 1e-9);
  Advance(m, 0.25, 1.0, 0.001);
  EXPECT_NEAR(m.rate(), 1.0, 1e-9);
}

TEST(MotorModel, FirstOrderLagReaches63PercentAfterOneTimeConstant) {
  auto o = Ideal();
  o.time_constant_s = 0.1;
  MotorModel m(o);
  m.Command(0.0, 1.0);
  Advance(m, 0.0, 0.1, 0.0001);
  EXPECT_NEAR(m.rate(), 1.0 - std::exp(-1.0), 1e-6);
}

TEST(MotorModel, LatencyDelaysTheCommand) {
  auto o = Ideal();
  o.latency_s = 0.05;
  MotorModel m(o);
  m.Command(0.0, 1.0);
  Advance(m, 0.0, 0.049, 0.001);
  EXPECT_EQ(m.rate(), 0.0);
  Advance(m, 0.049, 0.1, 0.001);
  EXPECT_NEAR(m.rate(), 1.0, 1e-12);
  EXPECT_NEAR(m.position(), 0.05, 2e-3);
}

TEST(MotorModel, StopsAtThePositionLimitAndCanLeaveIt) {
  auto o = Ideal();
  o.max_position = 0.3;
  MotorModel m(o);
  m.Command(0.0, 1.0);
  Advance(m, 0.0, 0.2, 0.001);
  EXPECT_FALSE(m.at_hard_stop());
  Advance(m, 0.2, 1.0, 0.001);
  EXPECT_DOUBLE_EQ(m.position(), 0.3);
  EXPECT_EQ(m.rate(), 0.0);
  EXPECT_TRUE(m.at_hard_stop());
  m.Command(1.0, -1.0);
  Advance(m, 1.0, 1.1, 0.001);
  EXPECT_LT(m.position(), 0.3);
  EXPECT_FALSE(m.at_hard_stop());
}

TEST(MotorModel, EncoderQuantizesThePosition) {
  auto o = Ideal();
  o.encoder_resolution = 2.0 * M_PI / 4096.0;
  MotorModel m(o, 0.1234);
  const double q = m.measured_position();
  EXPECT_NEAR(q, 0.1234, o.encoder_resolution / 2 + 1e-15);
  EXPECT_NEAR(std::remainder(q, o.encoder_resolution), 0.0, 1e-12);
}

TEST(MotorModel, NonFiniteCommandsBecomeZero) {
  MotorModel m(Ideal());
  m.Command(0.0, 1.0);
  m.Step(0.0, 0.01);
  m.Command(0.01, std::numeric_limits<double>::quiet_NaN());
  Advance(m, 0.01, 0.1, 0.001);
  EXPECT_EQ(m.rate(), 0.0);
  EXPECT_TRUE(std::isfinite(m.position()));
}

TEST(MotorModel, RejectsInvalidOptions) {
  auto o = Ideal();
  o.max_rate = -1.0;
  EXPECT_THROW(MotorModel{o}, std::invalid_argument);
  o = Ideal();
  o.min_position = 1.0;
  o.max_position = 0.0;
  EXPECT_THROW(MotorModel{o}, std::invalid_argument);
  o = Ideal();
  o.max_position = 0.5;
  EXPECT_THROW(MotorModel(o, 1.0), std::invalid_argument);
}

}  // namespace
}  // namespace pantilt::models

namespace pantilt::models {
namespace {

TEST(MotorModel, QuantizesCommandsTowardsZero) {
  MotorModel::Options o;
  o.max_accel = 1e6;
  o.time_constant_s = 0.0;
  o.command_resolution = 0.1;
  MotorModel m(o);
  m.Command(0.0, 0.37);
  m.Step(0.0, 0.01);
  EXPECT_NEAR(m.rate(), 0.3, 1e-12);
  m.Command(0.01, -0.37);
  m.Step(0.01, 0.01);
  EXPECT_NEAR(m.rate(), -0.3, 1e-12);
}

// Whole quanta stay whole: for the 0.229 rpm unit, k * q / q is just below k for k = 57, 59, ...
TEST(MotorModel, AWholeNumberOfQuantaIsNotCutByOne) {
  MotorModel::Options o;
  o.max_rate = 100.0;
  o.max_accel = 1e9;
  o.time_constant_s = 0.0;
  o.command_resolution = 0.229 * 2.0 * M_PI / 60.0;
  for (int k = -100; k <= 100; ++k) {
    MotorModel m(o);
    m.Command(0.0, k * o.command_resolution);
    m.Step(0.0, 0.01);
    ASSERT_NEAR(m.rate(), k * o.command_resolution, 1e-12) << k;
  }
}

}  // namespace
}  // namespace pantilt::models
