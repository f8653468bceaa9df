#include "pantilt/drivers/bring_up.h"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "pantilt/drivers/control_table.h"
#include "pantilt/drivers/protocol.h"
#include "pantilt/drivers/transport.h"

namespace pantilt::drivers {
namespace {

std::string ServoName(const ExpectedServo& servo) {
  return "servo " + std::to_string(servo.id) + (servo.name.empty() ? "" : " (" + servo.name + ")");
}

std::string IdList(const std::vector<uint8_t>& ids) {
  std::string text;
  for (uint8_t id : ids) text += (text.empty() ? "" : ", ") + std::to_string(id);
  return text;
}

std::string Deg(double rad) {
  char text[32];
  std::snprintf(text, sizeof(text), "%.1f deg", rad * 57.29577951308232);
  return text;
}

// The first packet after a port opens at a new baud is the one most often lost (a servo still
// settling its UART, a USB adapter's first frame): one lost reply must not make a servo that is
// there look absent, or the probe would name the wrong set of ids.
constexpr int kProbePingAttempts = 2;

bool AnswersPing(DxlBus* bus, uint8_t id) {
  for (int attempt = 0; attempt < kProbePingAttempts; ++attempt) {
    DxlBus::PingInfo info;
    const Status ping = bus->Ping(id, &info);
    if (ping.ok() || ping.kind() == ErrorKind::kServoError) return true;
  }
  return false;
}

}  // namespace

std::string ServoCheck::Describe() const {
  std::string text = ServoName(expected) + ": ";
  if (answered) {
    text += xseries::ModelName(model_number) + ", firmware " + std::to_string(firmware);
  }
  return text + (problem.empty() ? ", ok" : (answered ? ", " : "") + problem);
}

Status CheckServos(DxlBus& bus, const std::vector<ExpectedServo>& servos,
                   std::vector<ServoCheck>* checks) {
  checks->clear();
  std::string failed;
  for (const ExpectedServo& servo : servos) {
    ServoCheck check;
    check.expected = servo;
    DxlBus::PingInfo info;
    const Status ping = bus.Ping(servo.id, &info);
    if (ping.kind() == ErrorKind::kPortLost) return ping;
    check.answered = ping.ok() || ping.kind() == ErrorKind::kServoError;
    check.model_number = info.model_number;
    check.firmware = info.firmware;
    check.error = info.error;
    const auto& models = servo.model_numbers;
    if (!check.answered) {
      check.problem = "no answer (" + ping.message() + ")";
    } else if (!ping.ok()) {
      check.problem = "ping refused: " + dxl::DescribeErrorByte(info.error);
    } else if (!models.empty() && std::find(models.begin(), models.end(), info.model_number) == models.end()) {
      std::string wanted;
      for (uint16_t m : models) wanted += (wanted.empty() ? "" : " or ") + xseries::ModelName(m);
      check.problem = "is a " + xseries::ModelName(info.model_number) + ", expected " + wanted;
    } else if (dxl::HasAlert(info.error)) {
      check.problem = "hardware error latched (alert): reboot it (dxl_tool reboot " +
                      std::to_string(servo.id) + ")";
    }
    if (!check.problem.empty()) failed += (failed.empty() ? "" : "; ") + check.Describe();
    checks->push_back(check);
  }
  if (failed.empty()) return Status::Ok();
  const bool none = std::none_of(checks->begin(), checks->end(),
                                 [](const ServoCheck& c) { return c.answered; });
  return {none ? ErrorKind::kTimeout : ErrorKind::kNotReady, "bring-up: " + failed};
}

std::vector<BaudProbe> ProbeBauds(const std::string& path, const std::vector<uint8_t>& ids,
                                  const std::vector<int>& bauds_bps, double timeout_margin_s) {
  std::vector<BaudProbe> probes;
  for (int baud : bauds_bps) {
    if (!SerialPort::IsSupportedBaud(baud)) continue;
    BaudProbe probe;
    probe.tried_bps = baud;
    SerialPort port({path, baud});
    if (!port.Open().ok()) break;
    DxlBus::Options options;
    options.timeout_margin_s = timeout_margin_s;
    DxlBus bus(&port, options);
    for (uint8_t id : ids) {
      if (AnswersPing(&bus, id)) probe.ids.push_back(id);
    }
    probes.push_back(probe);
    if (!probe.ids.empty()) break;
  }
  return probes;
}

std::string DescribeSilentBus(const std::string& path, int configured_bps,
                              const std::vector<BaudProbe>& probe) {
  std::string text = "no servo answers at " + std::to_string(configured_bps) + " bd on " + path;
  if (!probe.empty() && !probe.back().ids.empty()) {
    const BaudProbe& found = probe.back();
    return text + "; at " + std::to_string(found.tried_bps) + " bd ids " + IdList(found.ids) +
           " answer" + (found.tried_bps == 57600 ? " (the factory default)" : "") +
           ": give that baud (--baud " + std::to_string(found.tried_bps) +
           "), or set the servos' Baud Rate (register 8)";
  }
  std::string tried;
  for (const BaudProbe& p : probe) tried += (tried.empty() ? "" : ", ") + std::to_string(p.tried_bps);
  return text + "; none answers at " + (tried.empty() ? "any other rate either" : tried + " bd either") +
         ": check power, wiring, ids and the port";
}

bool StartPoseOptions::IsValid(std::string* error) const {
  auto fail = [error](const char* why) {
    if (error != nullptr) *error = why;
    return false;
  };
  if (!(max_rate_radps > 0.0 && std::isfinite(max_rate_radps))) return fail("max_rate_radps must be positive");
  if (!(gain_per_s > 0.0 && std::isfinite(gain_per_s))) return fail("gain_per_s must be positive");
  if (!(tolerance_rad > 0.0)) return fail("tolerance_rad must be positive");
  if (!(timeout_s > 0.0 && std::isfinite(timeout_s))) return fail("timeout_s must be positive");
  if (!(period_s > 0.0 && period_s < timeout_s)) return fail("period_s must be in (0, timeout_s)");
  return true;
}

std::string StartPoseResult::Describe() const {
  return std::string(reached ? "at the start pose" : "did not reach the start pose") + ": pan " +
         Deg(pan_rad) + ", tilt " + Deg(tilt_rad) + " after " + std::to_string(took_s).substr(0, 4) + " s";
}

Status MoveHeadToPose(PanTiltDriver& head, double pan_rad, double tilt_rad,
                      const StartPoseOptions& options, const BringUpClock& clock,
                      StartPoseResult* result) {
  std::string why;
  if (!options.IsValid(&why)) return {ErrorKind::kInvalidArgument, "start pose: " + why};
  const PanTiltLimits& limits = head.limits();
  if (!std::isfinite(pan_rad) || !std::isfinite(tilt_rad) || pan_rad < limits.pan.min_rad ||
      pan_rad > limits.pan.max_rad || tilt_rad < limits.tilt.min_rad || tilt_rad > limits.tilt.max_rad) {
    return {ErrorKind::kInvalidArgument, "start pose pan " + Deg(pan_rad) + ", tilt " + Deg(tilt_rad) +
                                             " is outside the limits pan [" + Deg(limits.pan.min_rad) + ", " +
                                             Deg(limits.pan.max_rad) + "], tilt [" + Deg(limits.tilt.min_rad) +
                                             ", " + Deg(limits.tilt.max_rad) + "]; nothing moved"};
  }
  const double t0_s = clock.now_s();
  auto rate_to = [&options](double error_rad) {
    return std::clamp(options.gain_per_s * error_rad, -options.max_rate_radps, options.max_rate_radps);
  };
  // A timeout or a corrupt reply is not latched (the next cycle may succeed, and the driver
  // itself stops the joints when its readings go stale): the move goes on until the deadline.
  // A latched fault (hardware error, lost port) ends it at once.
  Status last_failure = Status::Ok();
  bool have_reading = false;
  for (double due_s = t0_s;; due_s += options.period_s) {
    clock.wait_until(due_s);
    // The time it is, not the time it was due: a host that overslept must look late to the
    // driver, which then re-arms the servos' Bus Watchdog (tripped meanwhile) before the next goal.
    const double t_s = std::max(clock.now_s(), due_s);
    PanTiltState state;
    const Status read = head.Read(t_s, &state);
    result->took_s = t_s - t0_s;
    if (read.ok()) {
      have_reading = true;
      result->pan_rad = state.pan_rad;
      result->tilt_rad = state.tilt_rad;
    } else {
      last_failure = read;
    }
    const double pan_error = pan_rad - result->pan_rad, tilt_error = tilt_rad - result->tilt_rad;
    result->reached = read.ok() && std::fabs(pan_error) <= options.tolerance_rad &&
                      std::fabs(tilt_error) <= options.tolerance_rad;
    const bool latched = !head.status().ok();
    const bool out_of_time = t_s - t0_s >= options.timeout_s;
    if (latched || result->reached || out_of_time) {
      // Whatever ended the move, the head must not keep going.
      const Status stop = head.CommandRates(t_s, 0.0, 0.0);
      if (latched) return head.status();
      if (result->reached) return stop;
      std::string why = result->Describe();
      if (!have_reading) why += " (no reading at all)";
      if (!last_failure.ok()) why += "; last bus failure: " + last_failure.message();
      return {ErrorKind::kTimeout, why};
    }
    if (!read.ok()) {
      // No fresh pose to steer by: stop rather than go on blind at the last rate.
      const Status stop = head.CommandRates(t_s, 0.0, 0.0);
      if (!stop.ok()) last_failure = stop;
      continue;
    }
    const Status command = head.CommandRates(t_s, rate_to(pan_error), rate_to(tilt_error));
    if (!command.ok()) last_failure = command;
  }
}

}  // namespace pantilt::drivers
