// Hardware in the loop: the simulator's commands and readings go through the Dynamixel drivers
// over a serial port, to an emulated X-series bus in-process (virtual time, deterministic) or to
// an external bus.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <thread>
#include <stdexcept>

#include "pantilt/drivers/control_table.h"
#include "pantilt/drivers/dxl_bus.h"
#include "pantilt/drivers/dxl_emulator.h"
#include "pantilt/drivers/dynamixel.h"
#include "pantilt/drivers/transport.h"
#include "pantilt/sim/actuation.h"
#include "pantilt/sim/emulated_bus.h"
#include "pantilt/robot/dynamixel_robot.h"

namespace pantilt::sim {
namespace {

// The emulated servos move with the scenario's motor models: pan and tilt as they are, each
// wheel with the base speed drive's dynamics scaled to wheel rad/s.
drivers::DxlEmulator::Options EmulatorOptions(const Scenario& s, double physics_dt_s) {
  drivers::DxlEmulator::Options o;
  o.physics_step_s = physics_dt_s;
  auto servo = [](std::uint8_t id, const models::MotorModel::Options& motor, double initial) {
    drivers::DxlEmulator::ServoConfig c;
    c.id = id;
    c.motor = motor;
    c.motor.encoder_resolution = 0.0;  // the registers quantize
    c.initial_position_rad = initial;
    return c;
  };
  const std::uint8_t head_mode = s.rig.pan.mode == robot::JointMode::kVelocity
                                     ? drivers::xseries::kModeVelocity
                                     : drivers::xseries::kModePosition;
  for (const robot::JointSpec* joint : {&s.rig.pan, &s.rig.tilt}) {
    auto c = servo(joint->id, *joint,
                   joint == &s.rig.pan ? s.rig.initial.alpha_rad : s.rig.initial.beta_rad);
    c.operating_mode = head_mode;
    o.servos.push_back(c);
  }
  const drivers::BaseGeometry g = robot::GeometryFor(s);
  models::MotorModel::Options wheel = s.rig.base_speed;
  wheel.max_rate = g.max_wheel_radps;
  wheel.max_accel = s.rig.base_speed.max_accel / g.wheel_radius_m;
  for (std::uint8_t id : {s.rig.wheels.left_id, s.rig.wheels.right_id}) {
    auto c = servo(id, wheel, 0.0);
    c.operating_mode = drivers::xseries::kModeVelocity;
    o.servos.push_back(c);
  }
  return o;
}

// The drivers' end of the in-process bus: the pty, made exact for virtual time. The emulator
// counts the bytes it has handled and sent, so once it has answered everything the drivers wrote
// and they have read everything it sent, the link is Quiet(): a dropped or corrupted reply then
// costs no wall time, and whether a reply counts as lost does not depend on the host's load.
// It also decodes every register write the drivers send, before any fault can touch it.
class EmulatorLink final : public drivers::Transport {
 public:
  EmulatorLink(drivers::DxlEmulator* emulator, int baud_bps)
      : emulator_(emulator), port_({emulator->port_path(), baud_bps}) {}

  drivers::Status Open() override { return port_.Open(); }
  void Close() override { port_.Close(); }
  bool is_open() const override { return port_.is_open(); }
  int baud_bps() const override { return port_.baud_bps(); }

  drivers::Status Write(const drivers::dxl::Bytes& bytes) override {
    drivers::Status status = port_.Write(bytes);
    if (!status.ok()) return status;
    written_ += bytes.size();
    Decode(bytes);
    return status;
  }
  // Waits until the emulator has answered everything (or dropped it) and returns it all at once,
  // whatever the wall clock says: in virtual time the bus takes no time, so a reply that was sent
  // is a reply received, and whether one counts as lost never depends on the host's load. (A
  // reply later than the bus timeout is the drivers' pty tests' business, not modelled here.)
  // The guard only bounds a hang.
  drivers::Status Read(double timeout_s, drivers::dxl::Bytes* out) override {
    const size_t before = out->size();
    drivers::Status status = Drain(out);
    if (status.ok() && out->size() == before && !emulator_->running()) {
      return port_.Read(timeout_s, out);  // the port itself reports the loss
    }
    return status;
  }
  // Discards everything the emulator still had to say about earlier requests, bytes still in
  // flight included (on a real bus they would be in before the next request): otherwise whether
  // a stale reply is flushed or taken as the next answer would depend on the host's load.
  // Reading them, rather than tcflush, keeps the byte count exact. Also the sync point before
  // virtual time moves: a request the emulator had not handled yet (the drivers took an earlier,
  // stale reply as their answer) is handled now, not at a time that depends on the threads' race.
  void FlushInput() override {
    drivers::dxl::Bytes stale;
    // A port lost here is reported by the next Write or Read, which the bus makes anyway.
    const drivers::Status drained = Drain(&stale);
    static_cast<void>(drained);
  }
  bool Quiet() const override {
    if (!emulator_->running()) return false;  // let the port itself report the loss
    const drivers::DxlEmulator::Counters c = emulator_->counters();
    return c.bytes_handled == written_ && c.bytes_sent == read_;
  }

  const std::vector<drivers::DxlEmulator::GoalRecord>& written_fields() const { return fields_; }
  std::size_t packets_written() const { return packets_; }

 private:
  using Clock = std::chrono::steady_clock;

  drivers::Status Drain(drivers::dxl::Bytes* out) {
    constexpr double kSlice_s = 0.001, kGuard_s = 5.0;
    const auto guard = Clock::now() + std::chrono::duration<double>(kGuard_s);
    while (emulator_->running() && !Quiet() && Clock::now() < guard) {
      const size_t before = out->size();
      drivers::Status status = port_.Read(kSlice_s, out);
      read_ += out->size() - before;
      if (!status.ok()) return status;
    }
    return drivers::Status::Ok();
  }

  void Decode(const drivers::dxl::Bytes& bytes) {
    namespace dxl = drivers::dxl;
    parser_.Feed(bytes.data(), bytes.size());
    dxl::Packet packet;
    dxl::PacketParser::Event event;
    while ((event = parser_.Next(&packet)) != dxl::PacketParser::Event::kNeedMore) {
      if (event != dxl::PacketParser::Event::kPacket) continue;
      ++packets_;
      const dxl::Bytes& p = packet.params;
      if (packet.instruction == dxl::Instruction::kWrite && p.size() > 2) {
        Record(packet.id, static_cast<std::uint16_t>(dxl::ReadLe(&p[0], 2)), &p[2], p.size() - 2);
      } else if (packet.instruction == dxl::Instruction::kSyncWrite && p.size() >= 4) {
        const auto address = static_cast<std::uint16_t>(dxl::ReadLe(&p[0], 2));
        const size_t size = dxl::ReadLe(&p[2], 2);
        for (size_t at = 4; at + 1 + size <= p.size(); at += 1 + size) {
          Record(p[at], address, &p[at + 1], size);
        }
      }
    }
  }
  void Record(std::uint8_t id, std::uint16_t address, const std::uint8_t* data, size_t size) {
    namespace xs = drivers::xseries;
    const double t_s = emulator_->time_s();
    for (size_t offset = 0; offset < size;) {
      const auto field = xs::FieldAt(static_cast<std::uint16_t>(address + offset));
      if (!field || offset + field->size > size) return;
      const std::uint32_t raw = drivers::dxl::ReadLe(data + offset, field->size);
      const std::int32_t value = xs::IsSigned(*field) ? drivers::dxl::SignExtend(raw, field->size)
                                                      : static_cast<std::int32_t>(raw);
      fields_.push_back({t_s, id, field->address, value});
      offset += field->size;
    }
  }

  drivers::DxlEmulator* emulator_;
  drivers::SerialPort port_;
  size_t written_ = 0, read_ = 0, packets_ = 0;
  drivers::dxl::PacketParser parser_;
  std::vector<drivers::DxlEmulator::GoalRecord> fields_;
};

void Check(const drivers::Status& status) {
  if (!status.ok()) throw std::runtime_error("dynamixel " + status.message());
}

class DynamixelActuation final : public Actuation, public EmulatedBus {
 public:
  DynamixelActuation(const Scenario& s, const DynamixelActuationOptions& options)
      : external_(!options.port.empty()),
        wheels_(s.rig.wheels),
        pan_id_(s.rig.pan.id),
        tilt_id_(s.rig.tilt.id),
        pan_(s.rig.pan),
        tilt_(s.rig.tilt) {
    const double physics_dt_s = 1.0 / s.physics_hz;
    const int baud_bps = options.baud_bps > 0 ? options.baud_bps : s.bus.baud_bps;
    drivers::DxlBus::Options bus_options = s.bus.bus;
    if (external_) {
      port_ = std::make_unique<drivers::SerialPort>(
          drivers::SerialPort::Options{options.port, baud_bps});
    } else {
      drivers::DxlEmulator::Options emulator_options = EmulatorOptions(s, physics_dt_s);
      emulator_options.seed = options.emulator_seed;
      emulator_ = std::make_unique<drivers::DxlEmulator>(emulator_options);
      if (const drivers::Status started = emulator_->Start(); !started.ok()) {
        throw std::runtime_error("dynamixel emulator start: " + started.message());
      }
      auto link = std::make_unique<EmulatorLink>(emulator_.get(), baud_bps);
      link_ = link.get();
      port_ = std::move(link);
      bus_options.timeout_margin_s = 0.2;  // the emulator thread may be descheduled on a busy host
    }
    robot_ = std::make_unique<robot::DynamixelRobot>(s, port_.get(), bus_options);
    if (external_) {
      Check(robot_->Start(0.0, robot::BringUpOptions{options.port, baud_bps,
                                                     robot::RealTimeClock(), {}}));
      started_ = Clock::now();  // the world's t = 0 is when the bring-up ended
    } else {
      // The in-process emulator starts at the scenario's pose by construction: no bring-up.
      Check(robot_->Start(0.0));
    }
    // Start-up ends on writes without replies. Whoever changes the emulator next (fault
    // injection sets its rates right after this) must find it idle: otherwise whether the last
    // start-up packet is handled before or after the change depends on the threads' race, and
    // with it the fault RNG's stream (regression: same-seed fault runs differed under load).
    if (link_ != nullptr) link_->FlushInput();
  }

  void Command(double t_s, const control::Command& c) override {
    // A refused command (a latched fault) leaves the motors stopped; the run goes on so the
    // trace shows what happened (failures() counts it).
    (void)robot_->Command(DriverTime(t_s), c);
  }

  ActuatorReadings Read(double t_s) override {
    last_ = robot_->Read(DriverTime(t_s));
    return last_;
  }

  TrueMotion Advance(double t_s, double dt_s) override {
    if (!emulator_) {
      // An external bus moves in real time: keep pace with it, and take what it reports as the
      // truth (there is no other).
      std::this_thread::sleep_until(started_ + std::chrono::duration_cast<Clock::duration>(
                                                   std::chrono::duration<double>(t_s + dt_s)));
      return {last_.base_speed_mps, last_.base_yaw_rate_radps, last_.alpha_rad, last_.beta_rad};
    }
    link_->FlushInput();
    emulator_->AdvanceTime(dt_s);
    const drivers::BaseGeometry& g = robot_->geometry();
    // Each wheel's direction says which way its servo turns it forward (mirrored mounting: -1).
    const double left = wheels_.left_direction * emulator_->rate_radps(wheels_.left_id);
    const double right = wheels_.right_direction * emulator_->rate_radps(wheels_.right_id);
    TrueMotion m{0.5 * g.wheel_radius_m * (left + right),
                 g.wheel_radius_m * (right - left) / g.track_width_m,
                 emulator_->position_rad(pan_id_), emulator_->position_rad(tilt_id_)};
    m.at_hard_stop = emulator_->at_hard_stop(pan_id_) || emulator_->at_hard_stop(tilt_id_) ||
                     !(m.alpha_rad > pan_.min_position && m.alpha_rad < pan_.max_position) ||
                     !(m.beta_rad > tilt_.min_position && m.beta_rad < tilt_.max_position);
    return m;
  }

  void Release(double t_s) override { (void)robot_->Release(DriverTime(t_s)); }

  ActuationFailures failures() const override { return robot_->failures(); }
  std::vector<std::string> start_log() const override { return robot_->start_log(); }

  std::string name() const override { return external_ ? "dynamixel-port" : "dynamixel-emulated"; }

  EmulatedBus* emulated_bus() override { return emulator_ ? this : nullptr; }
  drivers::DxlEmulator& emulator() override { return *emulator_; }
  const std::vector<drivers::DxlEmulator::GoalRecord>& written_fields() const override {
    return link_->written_fields();
  }
  std::size_t packets_written() const override { return link_->packets_written(); }
  const drivers::DxlBus::Counters& bus_counters() const override { return robot_->bus_counters(); }
  drivers::Status head_status() const override { return robot_->head_status(); }
  drivers::Status base_status() const override { return robot_->base_status(); }

 private:
  // In-process the drivers run on the world's virtual time. On an external bus they run on the
  // wall clock since the bring-up ended (the world's t = 0): a step that came late must look
  // late to them, so that they re-arm a Bus Watchdog that tripped meanwhile (with the world's
  // nominal t, a host descheduled past the period left the servos refusing every goal, unseen).
  double DriverTime(double t_s) const {
    if (!external_) return t_s;
    return std::max(t_s, std::chrono::duration<double>(Clock::now() - started_).count());
  }

  using Clock = std::chrono::steady_clock;
  bool external_;
  robot::BaseWheels wheels_;
  std::uint8_t pan_id_, tilt_id_;
  robot::JointSpec pan_, tilt_;  // the rig's joint limits, where the head's stops are
  Clock::time_point started_ = Clock::now();
  std::unique_ptr<drivers::DxlEmulator> emulator_;
  EmulatorLink* link_ = nullptr;  // port_ when the bus is emulated
  std::unique_ptr<drivers::Transport> port_;
  std::unique_ptr<robot::DynamixelRobot> robot_;
  ActuatorReadings last_;
};

}  // namespace

std::unique_ptr<Actuation> MakeDynamixelActuation(const Scenario& scenario,
                                                  const DynamixelActuationOptions& options) {
  return std::make_unique<DynamixelActuation>(scenario, options);
}

}  // namespace pantilt::sim
