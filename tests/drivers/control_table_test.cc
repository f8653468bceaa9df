#include "pantilt/drivers/control_table.h"

#include <gtest/gtest.h>

#include <cmath>

namespace pantilt::drivers::xseries {
namespace {

constexpr double kPi = 3.14159265358979323846;

TEST(XSeriesTable, AddressesMatchTheEmanual) {
  EXPECT_EQ(FieldByName("operating_mode")->address, 11);
  EXPECT_EQ(FieldByName("velocity_limit")->address, 44);
  EXPECT_EQ(FieldByName("max_position_limit")->address, 48);
  EXPECT_EQ(FieldByName("min_position_limit")->address, 52);
  EXPECT_EQ(FieldByName("torque_enable")->address, 64);
  EXPECT_EQ(FieldByName("hardware_error_status")->address, 70);
  EXPECT_EQ(FieldByName("bus_watchdog")->address, 98);
  EXPECT_EQ(FieldByName("goal_velocity")->address, 104);
  EXPECT_EQ(FieldByName("profile_acceleration")->address, 108);
  EXPECT_EQ(FieldByName("profile_velocity")->address, 112);
  EXPECT_EQ(FieldByName("goal_position")->address, 116);
  EXPECT_EQ(FieldByName("present_velocity")->address, 128);
  EXPECT_EQ(FieldByName("present_position")->address, 132);
  EXPECT_FALSE(FieldByName("no_such_register").has_value());
  EXPECT_EQ(FieldAt(kVelocityLimit)->area, Area::kEeprom);
  EXPECT_EQ(FieldAt(kTorqueEnable)->area, Area::kRam);
  EXPECT_EQ(FieldAt(kPresentPosition)->access, Access::kRead);
}

TEST(XSeriesTable, FieldsAreSortedAndDoNotOverlap) {
  const auto& fields = Fields();
  for (size_t i = 1; i < fields.size(); ++i) {
    EXPECT_GE(fields[i].address, fields[i - 1].address + fields[i - 1].size) << fields[i].name;
  }
  EXPECT_LE(fields.back().address + fields.back().size, kTableSize);
}

TEST(XSeriesUnits, VelocityUnitIs0229Rpm) {
  EXPECT_NEAR(VelocityUnitsToRadps(1), 0.229 * 2.0 * kPi / 60.0, 1e-12);
  EXPECT_NEAR(VelocityUnitsToRadps(-200), -200 * 0.229 * 2.0 * kPi / 60.0, 1e-12);
  // Truncation towards zero: a converted command is never faster than asked.
  for (double radps : {0.5, -0.5, 1.2345, -3.3, 4.0}) {
    EXPECT_LE(std::fabs(VelocityUnitsToRadps(RadpsToVelocityUnits(radps))), std::fabs(radps));
    EXPECT_NEAR(VelocityUnitsToRadps(RadpsToVelocityUnits(radps)), radps, VelocityUnitsToRadps(1));
  }
  // A whole number of units (what the limit layer sends) converts back to itself, including
  // the counts whose k * unit / unit falls just below k in floating point (57, 59, 61, ...).
  for (int32_t units = -1023; units <= 1023; ++units) {
    ASSERT_EQ(RadpsToVelocityUnits(VelocityUnitsToRadps(units)), units);
  }
}

TEST(XSeriesUnits, PositionIs4096TicksPerRevAroundCentre) {
  EXPECT_EQ(RadToTicks(0.0), 2048);
  EXPECT_EQ(RadToTicks(kPi / 2.0), 3072);
  EXPECT_EQ(RadToTicks(-kPi / 2.0), 1024);
  EXPECT_NEAR(TicksToRad(4096 + 2048), 2.0 * kPi, 1e-12);
  EXPECT_NEAR(TickDeltaToRad(4096), 2.0 * kPi, 1e-12);
  for (double rad : {-2.6, -0.3, 0.0, 0.77, 2.6}) {
    EXPECT_NEAR(TicksToRad(RadToTicks(rad)), rad, kPi / 4096.0 + 1e-12);
  }
}

TEST(XSeriesUnits, AccelerationUnitsRoundUpAndNeverZero) {
  const double unit = 214.577 * 2.0 * kPi / 3600.0;
  EXPECT_NEAR(AccelUnitsToRadps2(1), unit, 1e-12);
  EXPECT_EQ(Radps2ToAccelUnits(1e-9), 1);  // 0 would mean infinite acceleration
  EXPECT_GE(AccelUnitsToRadps2(Radps2ToAccelUnits(30.0)), 30.0);
}

TEST(XSeriesTable, HardwareErrorBitsAreNamed) {
  EXPECT_EQ(DescribeHardwareError(0), "none");
  EXPECT_EQ(DescribeHardwareError(kHwOverload | kHwOverheating), "overheating, overload");
  EXPECT_EQ(DescribeHardwareError(kHwInputVoltage), "input voltage");
  EXPECT_EQ(ModelName(kModelXM430W350), "XM430-W350");
}

}  // namespace
}  // namespace pantilt::drivers::xseries
