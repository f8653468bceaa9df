// An emulated Dynamixel X-series bus on a pseudo-terminal: N servos with their control tables,
// EEPROM/RAM access rules, motion through models::MotorModel, Bus Watchdog semantics, and fault
// injection. The program dxl_bus_emulator wraps it; tests run it in-process on a real pty.
//
// Time: the emulator has its own time t_s. With Options::real_time false (tests) it moves only
// through AdvanceTime(), so physics and the Bus Watchdog are deterministic; with real_time true
// (the program) its I/O thread advances it with the steady clock.
#pragma once

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <map>
#include <memory>
#include <mutex>
#include <random>
#include <string>
#include <thread>
#include <vector>

#include "pantilt/drivers/control_table.h"
#include "pantilt/drivers/protocol.h"
#include "pantilt/drivers/status.h"
#include "pantilt/models/motor_model.h"

namespace pantilt::drivers {

class DxlEmulator final {
 public:
  struct ServoConfig {
    uint8_t id = 1;
    uint16_t model_number = xseries::kModelXM430W350;
    uint8_t operating_mode = xseries::kModePosition;  // factory default
    double initial_position_rad = 0.0;
    // Physics of the joint; max_rate is further capped by the Velocity Limit register.
    models::MotorModel::Options motor{6.0, 40.0, 0.01, 0.0};
    double position_gain_per_s = 30.0;  // position modes: rate = gain * position error
    // 0: answers a host at any baud rate (a pty carries none), Baud Rate register 1. Else one
    // of the X-series rates: the register holds its code, and the servo is deaf to a host whose
    // port is set to another rate (what a bring-up's baud probe has to find).
    int baud_bps = 0;
  };
  struct Faults {
    double corrupt_byte_rate = 0.0;  // probability that a reply byte is flipped
    double drop_reply_rate = 0.0;    // probability that a reply is not sent
    double reply_delay_s = 0.0;      // wall-clock delay before each reply
    // Probability that a byte the host sent is flipped before the servos parse it (noise on
    // the bus hits both directions); the CRC is all that stands between it and a servo.
    double request_corrupt_byte_rate = 0.0;
  };
  struct Options {
    std::vector<ServoConfig> servos;
    // If set, a symlink to the pty slave is kept here. An existing path is refused unless it is
    // a dangling symlink into /dev/pts/ (left by an emulator that died); on exit only the link
    // this emulator made is removed, and only while it still points at this pty.
    std::string link_path;
    bool real_time = false;
    double physics_step_s = 0.001;
    Faults faults;
    uint32_t seed = 1;
    // If > 0, replies are held back by the time the request and the reply would take on a
    // real half-duplex bus at this baud rate (a pty moves bytes instantly). For benchmarks.
    int wire_baud_bps = 0;
    // Goals recorded at most (then only counted), so a long run's memory stays bounded.
    size_t max_goal_records = size_t{1} << 20;

    bool IsValid(std::string* error) const;
  };
  struct GoalRecord {
    double t_s;
    uint8_t id;
    uint16_t address;  // goal velocity, profile velocity or goal position
    int32_t value;
  };
  struct Counters {
    size_t packets = 0, replies_sent = 0, replies_dropped = 0, parse_errors = 0;
    size_t bytes_received = 0, bytes_sent = 0;  // over the pty
    size_t goals_not_recorded = 0;
    // Received bytes whose packets have been handled and answered (or dropped): when it equals
    // what the host wrote, the emulator has nothing more to say about them.
    size_t bytes_handled = 0;
    size_t request_bytes_corrupted = 0, reply_bytes_corrupted = 0;  // by the faults
    // Incomplete packets discarded after the inter-byte gap (a LEN that claimed more bytes
    // than came), so that the next good packet is answered.
    size_t partial_packets_dropped = 0;
  };

  explicit DxlEmulator(const Options& options);  // throws std::invalid_argument
  ~DxlEmulator();
  DxlEmulator(const DxlEmulator&) = delete;
  DxlEmulator& operator=(const DxlEmulator&) = delete;

  // Opens a new pty and starts serving it. Start after Vanish() is a reappearance: a new pty,
  // the link (if any) moved to it, servo state kept.
  Status Start();
  // Closes the pty: the host sees the port vanish.
  void Vanish();
  bool running() const { return running_; }
  std::string port_path() const;  // the link if set, otherwise the pty slave path

  void AdvanceTime(double dt_s);
  double time_s() const;

  // Handles one instruction packet as the bus would and returns the reply bytes (without
  // faults). Public so protocol behaviour can be tested without a pty.
  dxl::Bytes Handle(const dxl::Packet& request);

  void SetFaults(const Faults& faults);
  void InjectHardwareError(uint8_t id, uint8_t bits);

  std::vector<GoalRecord> goals() const;
  int32_t RegisterValue(uint8_t id, uint16_t address) const;  // by field size and sign
  double position_rad(uint8_t id) const;
  double rate_radps(uint8_t id) const;
  // The joint's last physics step ended on its position limit (position modes only: velocity
  // mode has none, as on the servo).
  bool at_hard_stop(uint8_t id) const;
  Counters counters() const;
  // Blocks until the I/O thread has sent or dropped `n` replies in total (a handshake for
  // tests; the timeout only guards against a hang). False on timeout.
  bool WaitForReplies(size_t n, double guard_timeout_s = 5.0) const;

 private:
  struct Servo;
  Servo* Find(uint8_t id);
  const Servo* Find(uint8_t id) const;
  bool Hears(const Servo& servo) const;  // the host's baud rate is the servo's
  dxl::Bytes HandleLocked(const dxl::Packet& request);
  void StepLocked(double dt_s);
  void IoLoop();
  void SendReply(const dxl::Bytes& reply, std::chrono::steady_clock::time_point due);
  void CorruptRequestLocked(uint8_t* bytes, size_t n);
  void ClosePty();
  Status MakeLink();
  void RemoveOwnLink();

  Options options_;
  mutable std::mutex mutex_;
  mutable std::condition_variable replies_cv_;
  std::vector<std::unique_ptr<Servo>> servos_;
  std::vector<GoalRecord> goals_;
  Counters counters_;
  double t_s_ = 0.0;
  std::mt19937 rng_;
  std::mt19937 request_rng_;  // its own stream: request faults leave the reply faults' draws alone
  int master_fd_ = -1;
  int slave_fd_ = -1;
  int wake_pipe_[2] = {-1, -1};
  std::string slave_path_;
  bool time_moved_ = false;  // AdvanceTime ran since the I/O thread last received bytes
  int host_baud_bps_ = 0;  // what the host set the pty to; 0 before any byte (tests without one)
  bool own_link_ = false;  // link_path is the symlink this emulator made
  std::atomic<bool> running_{false};
  std::thread thread_;
};

}  // namespace pantilt::drivers
