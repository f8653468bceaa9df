// Bring-up against the emulator over a real pty, in virtual time: the servo check, the baud
// probe of a silent bus, and the slow move to the start pose.
#include "pantilt/drivers/bring_up.h"

#include <gtest/gtest.h>

#include <cmath>
#include <memory>

#include "pantilt/drivers/control_table.h"
#include "pantilt/drivers/dxl_emulator.h"
#include "pantilt/drivers/dynamixel.h"
#include "pantilt/drivers/protocol.h"
#include "pantilt/drivers/transport.h"

namespace pantilt::drivers {
namespace {

namespace xs = xseries;

class BringUpTest : public ::testing::Test {
 protected:
  void Build(int servo_baud_bps, int host_baud_bps, double timeout_margin_s = 0.2) {
    DxlEmulator::Options o;
    DxlEmulator::ServoConfig pan, tilt;
    pan.id = 1;
    tilt.id = 2;
    tilt.model_number = xs::kModelXL430W250;
    pan.baud_bps = tilt.baud_bps = servo_baud_bps;
    o.servos = {pan, tilt};
    emulator_ = std::make_unique<DxlEmulator>(o);
    ASSERT_TRUE(emulator_->Start().ok());
    port_ = std::make_unique<SerialPort>(SerialPort::Options{emulator_->port_path(), host_baud_bps});
    ASSERT_TRUE(port_->Open().ok());
    DxlBus::Options bus_options;
    bus_options.timeout_margin_s = timeout_margin_s;
    bus_ = std::make_unique<DxlBus>(port_.get(), bus_options);
  }
  // Virtual time: a ping is the handshake (the emulator handles packets in order, so the goals
  // sent before it are applied), then the emulator moves to t_s.
  BringUpClock Clock() {
    return {[this] { return t_s_; },
            [this](double t_s) {
              DxlBus::PingInfo info;
              bool answered = false;
              for (int i = 0; i < 50 && !answered; ++i) answered = bus_->Ping(1, &info).ok();
              EXPECT_TRUE(answered);
              emulator_->AdvanceTime(t_s - t_s_);
              t_s_ = t_s;
            }};
  }
  std::unique_ptr<DynamixelPanTilt> Head() {
    DynamixelPanTilt::Options o;
    o.mode = DynamixelPanTilt::JointMode::kVelocity;
    o.limits.pan = {-1.0, 1.0, 2.0, 8.0};
    o.limits.tilt = {-0.5, 0.8, 2.0, 8.0};
    auto head = std::make_unique<DynamixelPanTilt>(bus_.get(), o);
    EXPECT_TRUE(head->Start(t_s_).ok());
    EXPECT_TRUE(head->SetTorque(t_s_, true).ok());
    return head;
  }

  double t_s_ = 0.0;
  std::unique_ptr<DxlEmulator> emulator_;
  std::unique_ptr<SerialPort> port_;
  std::unique_ptr<DxlBus> bus_;
};

TEST_F(BringUpTest, ChecksEveryServosModelAndFirmware) {
  Build(0, 1000000);
  std::vector<ServoCheck> checks;
  const std::vector<ExpectedServo> rig = {{1, "pan", {xs::kModelXM430W350}},
                                          {2, "tilt", {xs::kModelXL430W250, xs::kModelXM430W350}}};
  const Status ok = CheckServos(*bus_, rig, &checks);
  ASSERT_TRUE(ok.ok()) << ok.ToString();
  ASSERT_EQ(checks.size(), 2u);
  EXPECT_EQ(checks[0].Describe(), "servo 1 (pan): XM430-W350, firmware 45, ok");
  EXPECT_EQ(checks[1].model_number, xs::kModelXL430W250);

  const Status bad = CheckServos(
      *bus_, {{1, "pan", {xs::kModelXL430W250}}, {2, "tilt", {}}, {5, "left wheel", {}}}, &checks);
  EXPECT_EQ(bad.kind(), ErrorKind::kNotReady);
  EXPECT_NE(bad.message().find("servo 1 (pan): XM430-W350, firmware 45, is a XM430-W350, expected XL430-W250"),
            std::string::npos) << bad.message();
  EXPECT_NE(bad.message().find("servo 5 (left wheel): no answer"), std::string::npos) << bad.message();
  EXPECT_EQ(bad.message().find("servo 2"), std::string::npos) << "servo 2 is fine: " << bad.message();
}

TEST_F(BringUpTest, ReportsALatchedHardwareError) {
  Build(0, 1000000);
  emulator_->InjectHardwareError(2, xs::kHwOverload);
  std::vector<ServoCheck> checks;
  const Status status = CheckServos(*bus_, {{1, "pan", {}}, {2, "tilt", {}}}, &checks);
  EXPECT_FALSE(status.ok());
  EXPECT_NE(status.message().find("servo 2 (tilt)"), std::string::npos) << status.message();
  EXPECT_NE(status.message().find("dxl_tool reboot 2"), std::string::npos) << status.message();
}

TEST_F(BringUpTest, FactoryFreshServosAreFoundAt57600) {
  Build(57600, 1000000);
  std::vector<ServoCheck> checks;
  const Status silent = CheckServos(*bus_, {{1, "pan", {}}, {2, "tilt", {}}}, &checks);
  EXPECT_EQ(silent.kind(), ErrorKind::kTimeout) << silent.ToString();
  const auto probe = ProbeBauds(emulator_->port_path(), {1, 2}, SerialPort::CommonBauds(), 0.05);
  ASSERT_FALSE(probe.empty());
  EXPECT_EQ(probe.front().tried_bps, 57600);  // the factory default first
  EXPECT_EQ(probe.back().tried_bps, 57600);
  EXPECT_EQ(probe.back().ids, (std::vector<uint8_t>{1, 2}));
  const std::string text = DescribeSilentBus("/dev/ttyUSB0", 1000000, probe);
  EXPECT_EQ(text,
            "no servo answers at 1000000 bd on /dev/ttyUSB0; at 57600 bd ids 1, 2 answer (the "
            "factory default): give that baud (--baud 57600), or set the servos' Baud Rate "
            "(register 8)");
}

TEST_F(BringUpTest, ProbeWalksTheCommonBaudsInOrder) {
  Build(2000000, 57600);
  const auto probe = ProbeBauds(emulator_->port_path(), {1, 2}, SerialPort::CommonBauds(), 0.05);
  ASSERT_EQ(probe.size(), 3u);
  EXPECT_EQ(probe[0].tried_bps, 57600);
  EXPECT_TRUE(probe[0].ids.empty());
  EXPECT_EQ(probe[1].tried_bps, 1000000);
  EXPECT_EQ(probe[2].tried_bps, 2000000);
  EXPECT_EQ(probe[2].ids.size(), 2u);
  EXPECT_NE(DescribeSilentBus("p", 57600, {{57600, {}}, {1000000, {}}}).find("none answers at 57600, 1000000 bd"),
            std::string::npos);
}

TEST_F(BringUpTest, BringsTheHeadToItsStartPoseSlowlyAndStops) {
  Build(0, 1000000);
  auto head = Head();
  StartPoseOptions options;
  StartPoseResult result;
  const size_t goals_before = emulator_->goals().size();
  double max_rate = 0.0;
  BringUpClock clock = Clock();
  auto advance = clock.wait_until;
  clock.wait_until = [&](double t_s) {
    advance(t_s);
    max_rate = std::max({max_rate, std::fabs(emulator_->rate_radps(1)), std::fabs(emulator_->rate_radps(2))});
  };
  const Status status = MoveHeadToPose(*head, 0.4, -0.3, options, clock, &result);
  ASSERT_TRUE(status.ok()) << status.ToString();
  EXPECT_TRUE(result.reached);
  EXPECT_NEAR(result.pan_rad, 0.4, options.tolerance_rad);
  EXPECT_NEAR(result.tilt_rad, -0.3, options.tolerance_rad);
  EXPECT_LE(max_rate, options.max_rate_radps + 1e-9);
  EXPECT_GT(max_rate, 0.5 * options.max_rate_radps);
  EXPECT_GT(result.took_s, 0.4 / options.max_rate_radps);
  EXPECT_GT(emulator_->goals().size(), goals_before);
  // The last command was zero: the head stays there.
  advance(t_s_ + 0.5);
  EXPECT_NEAR(emulator_->position_rad(1), 0.4, options.tolerance_rad);
  EXPECT_EQ(emulator_->RegisterValue(1, xs::kGoalVelocity), 0);
  EXPECT_EQ(emulator_->RegisterValue(2, xs::kGoalVelocity), 0);
}

TEST_F(BringUpTest, LostRepliesDoNotAbortTheMove) {
  Build(0, 1000000, 0.02);  // each lost reply costs the margin in wall time
  auto head = Head();
  emulator_->SetFaults({0.0, 0.1, 0.0});  // a tenth of the replies lost: timeouts, not latched
  StartPoseResult result;
  const Status status = MoveHeadToPose(*head, 0.3, 0.2, {}, Clock(), &result);
  ASSERT_TRUE(status.ok()) << status.ToString();
  EXPECT_NEAR(result.pan_rad, 0.3, 0.01);
  EXPECT_GT(bus_->counters().timeouts, 0u);
}

TEST_F(BringUpTest, RefusesAPoseOutsideTheLimitsBeforeMoving) {
  Build(0, 1000000);
  auto head = Head();
  StartPoseResult result;
  const size_t goals_before = emulator_->goals().size();
  const Status status = MoveHeadToPose(*head, 0.0, 1.2, {}, Clock(), &result);
  EXPECT_EQ(status.kind(), ErrorKind::kInvalidArgument);
  EXPECT_NE(status.message().find("tilt [-28.6 deg, 45.8 deg]"), std::string::npos) << status.message();
  EXPECT_EQ(emulator_->goals().size(), goals_before);
}

TEST_F(BringUpTest, ATimeoutReportsThePoseActuallyHeld) {
  Build(0, 1000000);
  auto head = Head();
  StartPoseOptions options;
  options.timeout_s = 0.5;
  StartPoseResult result;
  const Status status = MoveHeadToPose(*head, 0.9, 0.0, options, Clock(), &result);
  EXPECT_EQ(status.kind(), ErrorKind::kTimeout);
  EXPECT_FALSE(result.reached);
  EXPECT_GT(result.pan_rad, 0.05);
  EXPECT_LT(result.pan_rad, 0.2);
  EXPECT_NE(status.message().find("did not reach the start pose: pan"), std::string::npos) << status.message();
  DxlBus::PingInfo info;
  ASSERT_TRUE(bus_->Ping(1, &info).ok());  // the handshake: the zero command was applied
  EXPECT_EQ(emulator_->RegisterValue(1, xs::kGoalVelocity), 0);
}

// Between the host and the bus: a servo that acknowledges a write to one register but keeps
// at most `max_value` there (as a firmware that clamps a limit does). The rewritten packet is a
// valid one, so the servo answers Ok and only the read-back can tell.
class ClampingTransport final : public Transport {
 public:
  ClampingTransport(Transport* inner, uint8_t id, uint16_t address, int32_t max_value)
      : inner_(inner), id_(id), address_(address), max_value_(max_value) {}

  Status Open() override { return inner_->Open(); }
  void Close() override { inner_->Close(); }
  bool is_open() const override { return inner_->is_open(); }
  Status Write(const dxl::Bytes& bytes) override {
    // FF FF FD 00, id, length (2), instruction, parameters (stuffed), CRC (2).
    constexpr size_t kInstruction = 7;
    if (bytes.size() < kInstruction + 3 || bytes[4] != id_ ||
        bytes[kInstruction] != static_cast<uint8_t>(dxl::Instruction::kWrite)) {
      return inner_->Write(bytes);
    }
    const dxl::Bytes params =
        dxl::Unstuff(dxl::Bytes(bytes.begin() + kInstruction + 1, bytes.end() - 2));
    if (params.size() < 3 || dxl::ReadLe(params.data(), 2) != address_) return inner_->Write(bytes);
    const size_t size = params.size() - 2;
    const int32_t value = dxl::SignExtend(dxl::ReadLe(params.data() + 2, size), size);
    if (value <= max_value_) return inner_->Write(bytes);
    ++clamped_;
    dxl::Bytes data;
    dxl::AppendLe(&data, static_cast<uint32_t>(max_value_), size);
    return inner_->Write(dxl::EncodeWrite(id_, address_, data));
  }
  Status Read(double timeout_s, dxl::Bytes* out) override { return inner_->Read(timeout_s, out); }
  void FlushInput() override { inner_->FlushInput(); }
  int baud_bps() const override { return inner_->baud_bps(); }

  int clamped() const { return clamped_; }

 private:
  Transport* inner_;
  uint8_t id_;
  uint16_t address_;
  int32_t max_value_;
  int clamped_ = 0;
};

// Modes and limits are written with torque off and read back; a register that reads back
// another value than written stops the bring-up, naming the servo and the field, and torque
// never goes on.
TEST_F(BringUpTest, AVelocityLimitTheServoDoesNotTakeFailsTheStartBeforeTorque) {
  Build(0, 1000000);
  // The tilt servo keeps at most 100 units (22.9 rpm) of Velocity Limit; the head asks for more.
  ClampingTransport clamping(port_.get(), 2, xs::kVelocityLimit, 100);
  DxlBus bus(&clamping, DxlBus::Options{0.2});
  DynamixelPanTilt::Options o;
  o.mode = DynamixelPanTilt::JointMode::kVelocity;
  o.limits.pan = {-1.0, 1.0, 2.0, 8.0};
  o.limits.tilt = {-0.5, 0.8, 6.0, 8.0};  // 6 rad/s: 57 rpm, 250 units
  DynamixelPanTilt head(&bus, o);
  const Status start = head.Start(t_s_);
  ASSERT_FALSE(start.ok());
  EXPECT_EQ(clamping.clamped(), 1);
  EXPECT_EQ(start.kind(), ErrorKind::kServoError) << start.ToString();
  EXPECT_EQ(start.message(),
            "servo 2 (tilt) start-up: servo 2: velocity_limit reads back 100, wrote 251");
  EXPECT_EQ(emulator_->RegisterValue(2, xs::kVelocityLimit), 100);
  // Nothing after the failed register was configured, and torque stays off on both servos.
  const Status torque = head.SetTorque(t_s_, true);
  EXPECT_EQ(torque.kind(), ErrorKind::kNotReady) << torque.ToString();
  EXPECT_EQ(emulator_->RegisterValue(1, xs::kTorqueEnable), 0);
  EXPECT_EQ(emulator_->RegisterValue(2, xs::kTorqueEnable), 0);

  // The same servo without the clamp: the same start succeeds (the test's rig is sound).
  DxlBus direct(port_.get(), DxlBus::Options{0.2});
  DynamixelPanTilt healthy(&direct, o);
  const Status again = healthy.Start(t_s_);
  EXPECT_TRUE(again.ok()) << again.ToString();
}

}  // namespace
}  // namespace pantilt::drivers
