// Where the simulator's commands go and where the robot's motion comes from: directly into the
// motor models (the pure simulation), or through the Dynamixel drivers over an emulated bus
// (hardware in the loop). The simulator steps either one the same way.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "pantilt/control/controller.h"
#include "pantilt/robot/readings.h"
#include "pantilt/sim/scenario.h"

namespace pantilt::sim {

class EmulatedBus;

using robot::ActuatorReadings;
using robot::FillObservation;

// The physical motion after a physics step.
struct TrueMotion {
  double V_mps = 0.0, omega_r_radps = 0.0;
  double alpha_rad = 0.0, beta_rad = 0.0;
  // Pan or tilt ended the step on a hard stop: the motor model's position limit, or (hardware
  // in the loop, where a servo in velocity mode has none) at or past the rig's joint limit,
  // where the real head's stop would be.
  bool at_hard_stop = false;
};

using robot::ActuationFailures;

class Actuation {
 public:
  virtual ~Actuation() = default;
  virtual void Command(double t_s, const control::Command& command) = 0;
  virtual ActuatorReadings Read(double t_s) = 0;
  virtual TrueMotion Advance(double t_s, double dt_s) = 0;
  // Switches the motors' torque off (the robot's exit policy); a no-op for pure models.
  virtual void Release(double /*t_s*/) {}
  virtual std::string name() const = 0;
  virtual ActuationFailures failures() const { return {}; }
  // What the start-up did before the first step (a real bus's bring-up), one line each.
  virtual std::vector<std::string> start_log() const { return {}; }
  // The in-process emulated bus of a hardware-in-the-loop actuation (fault injection); else null.
  virtual EmulatedBus* emulated_bus() { return nullptr; }
};

// Base speed, base yaw, pan and tilt each through a models::MotorModel.
std::unique_ptr<Actuation> MakeMotorModelActuation(const Scenario& scenario);

struct DynamixelActuationOptions {
  // Empty: an emulated X-series bus runs in-process on a real pty, in the simulator's virtual
  // time, so runs stay deterministic. Otherwise the serial port of an external bus.
  std::string port;
  int baud_bps = 0;  // 0: the robot's bus.baud_bps
  std::uint32_t emulator_seed = 1;  // the emulated bus's fault draws
};
// The scenario's robot (ids, modes, limits, wheels, timeouts: RobotConfig) through
// robot::DynamixelRobot, the same motor stack follow_robot drives. On an external port the
// robot's bring-up runs first (robot::BringUpOptions: servos checked, a silent bus probed at the
// common bauds, the head brought slowly to the scenario's start pose, so that the world and the
// joints agree at t = 0); the in-process emulator starts at that pose by construction and skips
// it. Throws std::runtime_error when the bus cannot be started or the bring-up fails.
std::unique_ptr<Actuation> MakeDynamixelActuation(const Scenario& scenario,
                                                  const DynamixelActuationOptions& options);

}  // namespace pantilt::sim
