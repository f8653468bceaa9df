// The in-process emulated Dynamixel bus behind a hardware-in-the-loop actuation, opened up for
// fault-injection runs (apps/faults, tests/faults): the emulator itself (faults, hardware errors,
// the port vanishing, its record of the goals it applied), what the drivers put on the wire, and
// the bus's error counters.
#pragma once

#include <cstddef>
#include <vector>

#include "pantilt/drivers/dxl_bus.h"
#include "pantilt/drivers/dxl_emulator.h"
#include "pantilt/drivers/status.h"

namespace pantilt::sim {

class EmulatedBus {
 public:
  virtual ~EmulatedBus() = default;
  virtual drivers::DxlEmulator& emulator() = 0;
  // Every register field the drivers wrote (WRITE and SYNC_WRITE), decoded as the emulator
  // decodes it and stamped with the emulator's time, taken from the bytes before any fault could
  // touch them: the reference the emulator's goals() must match.
  virtual const std::vector<drivers::DxlEmulator::GoalRecord>& written_fields() const = 0;
  virtual std::size_t packets_written() const = 0;  // instruction packets the drivers sent
  virtual const drivers::DxlBus::Counters& bus_counters() const = 0;
  virtual drivers::Status head_status() const = 0;  // latched fault of the pan-tilt driver
  virtual drivers::Status base_status() const = 0;
};

}  // namespace pantilt::sim
