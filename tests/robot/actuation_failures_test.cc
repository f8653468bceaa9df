// The actuation boundary (DynamixelRobot) counts every failed command and torque change and
// keeps the first and the latest, so that follow_robot can report them.
#include <gtest/gtest.h>

#include "pantilt/drivers/transport.h"
#include "pantilt/robot/dynamixel_robot.h"

namespace pantilt::robot {
namespace {

// A bus that is gone: nothing opens, nothing is written.
class DeadPort final : public drivers::Transport {
 public:
  drivers::Status Open() override { return {drivers::ErrorKind::kPortLost, "unplugged"}; }
  void Close() override {}
  bool is_open() const override { return false; }
  drivers::Status Write(const drivers::dxl::Bytes&) override {
    return {drivers::ErrorKind::kPortLost, "unplugged"};
  }
  drivers::Status Read(double, drivers::dxl::Bytes*) override {
    return {drivers::ErrorKind::kPortLost, "unplugged"};
  }
  void FlushInput() override {}
  int baud_bps() const override { return 1000000; }
};

TEST(ActuationFailures, EveryFailedCommandAndTorqueChangeIsCounted) {
  RobotConfig config;
  config.Derive();
  DeadPort port;
  DynamixelRobot robot(config, &port, config.bus.bus);
  EXPECT_FALSE(robot.Start(0.0).ok());
  control::Command go;
  go.V_r_mps = 0.3;
  EXPECT_FALSE(robot.Command(0.1, go).ok());
  EXPECT_FALSE(robot.Command(0.2, control::Command{}).ok());
  const ActuationFailures& f = robot.failures();
  EXPECT_EQ(f.commands, 4u);  // head and base, twice
  EXPECT_TRUE(f.last_command_failed);
  EXPECT_NE(f.first.find("t=0.1"), std::string::npos) << f.first;
  EXPECT_NE(f.last.find("t=0.2"), std::string::npos) << f.last;
  EXPECT_FALSE(robot.Release(0.3).ok());
  EXPECT_EQ(robot.failures().torque_changes, 2u);
}

}  // namespace
}  // namespace pantilt::robot
