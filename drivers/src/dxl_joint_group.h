// Internal: the servos of one driver on one bus, with configuration, latched faults and the
// per-cycle SYNC transactions shared by the pan-tilt and base drivers.
#pragma once

#include <string>
#include <vector>

#include "pantilt/drivers/dxl_bus.h"

namespace pantilt::drivers::internal {

struct DxlJoint {
  uint8_t id = 1;
  std::string name;
  uint8_t operating_mode = 3;
  int32_t min_ticks = 0, max_ticks = 4095;  // EEPROM limits (position mode only)
  int32_t velocity_limit_units = 200;
};

struct DxlReading {
  int32_t position_ticks = 0;
  int32_t velocity_units = 0;
};

class DxlJointGroup final {
 public:
  DxlJointGroup(DxlBus* bus, std::vector<DxlJoint> joints, double bus_watchdog_s,
                int32_t profile_accel_units);

  // Torque off, EEPROM writes with read-back, RAM settings, Bus Watchdog armed.
  Status Configure(double t_s);
  Status SetTorque(bool on);
  // One SYNC_WRITE; refused while a fault is latched. `stop` (same layout as `data`) goes out
  // instead while the Bus Watchdog is not known to be armed on every joint.
  Status WriteGoals(double t_s, uint16_t address, uint16_t size, const std::vector<dxl::Bytes>& data,
                    const std::vector<dxl::Bytes>& stop);
  // One SYNC_READ of Present Velocity + Present Position; an Alert latches a hardware fault.
  Status ReadStates(double t_s, std::vector<DxlReading>* readings);
  Status Recover(double t_s);
  const Status& latched() const { return latched_; }
  bool torque_on() const { return torque_on_; }
  const std::vector<DxlJoint>& joints() const { return joints_; }
  std::string Name(size_t i) const;

 private:
  Status Check(Status status);  // latches port loss
  Status LatchHardwareError(size_t index);
  Status WriteChecked(const DxlJoint& joint, uint16_t address, uint8_t size, int32_t value);
  Status ArmBusWatchdog(double t_s);

  DxlBus* bus_;
  std::vector<DxlJoint> joints_;
  int32_t bus_watchdog_units_;
  int32_t profile_accel_units_;
  Status latched_;
  std::vector<bool> hw_fault_;
  bool torque_on_ = false;
  bool configured_ = false;
  double last_bus_t_s_ = 0.0;  // last contact a reply confirmed
  bool rearm_ = false;         // the servos may have gone a watchdog period unheard
};

}  // namespace pantilt::drivers::internal
