#include "pantilt/robot/pipeline.h"

#include <pthread.h>
#include <sched.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>
#include <thread>

namespace pantilt::robot {
namespace {

std::int64_t SteadyNs() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(
             std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

}  // namespace

SteadyClock::SteadyClock() : origin_ns_(SteadyNs()) {}

double SteadyClock::Now_s() const { return 1e-9 * static_cast<double>(SteadyNs() - origin_ns_); }

void SteadyClock::SleepUntil(double t_s) {
  const auto when = std::chrono::steady_clock::time_point(std::chrono::nanoseconds(
      origin_ns_ + static_cast<std::int64_t>(std::llround(t_s * 1e9))));
  std::this_thread::sleep_until(when);
}

std::optional<double> Quantile(std::vector<double> samples, double p) {
  if (samples.empty()) return std::nullopt;
  std::sort(samples.begin(), samples.end());
  const double rank = std::clamp(p, 0.0, 1.0) * static_cast<double>(samples.size() - 1);
  return samples[static_cast<std::size_t>(std::floor(rank + 1e-9))];
}

nlohmann::json QuantileJson(const std::vector<double>& samples, double p) {
  const std::optional<double> q = Quantile(samples, p);
  return q ? nlohmann::json(*q) : nlohmann::json(nullptr);
}

void StageTiming::Add(double start_s, double work_s, bool overrun) {
  starts_.push_back(start_s);
  work_ms_.push_back(1e3 * work_s);
  overruns_ += overrun ? 1 : 0;
}

std::optional<double> StageTiming::rate_hz() const {
  if (starts_.size() < 2 || !(starts_.back() > starts_.front())) return std::nullopt;
  return static_cast<double>(starts_.size() - 1) / (starts_.back() - starts_.front());
}

std::vector<double> StageTiming::periods_ms() const {
  std::vector<double> out;
  for (std::size_t i = 1; i < starts_.size(); ++i) out.push_back(1e3 * (starts_[i] - starts_[i - 1]));
  return out;
}

std::vector<double> StageTiming::jitter_ms() const {
  std::vector<double> out;
  if (!(nominal_period_s_ > 0.0)) return out;
  for (double p : periods_ms()) out.push_back(std::abs(p - 1e3 * nominal_period_s_));
  return out;
}

nlohmann::ordered_json StageTiming::Json() const {
  const auto rate = rate_hz();
  const std::vector<double> periods = periods_ms();
  nlohmann::ordered_json j;
  j["cycles"] = cycles();
  j["rate_hz"] = rate ? nlohmann::json(*rate) : nlohmann::json(nullptr);
  j["period_ms_p50"] = QuantileJson(periods, 0.5);
  j["period_ms_p99"] = QuantileJson(periods, 0.99);
  j["period_ms_max"] = QuantileJson(periods, 1.0);
  if (nominal_period_s_ > 0.0) {
    const std::vector<double> jitter = jitter_ms();
    j["nominal_period_ms"] = 1e3 * nominal_period_s_;
    j["overruns"] = overruns_;
    j["jitter_ms_p50"] = QuantileJson(jitter, 0.5);
    j["jitter_ms_p99"] = QuantileJson(jitter, 0.99);
    j["jitter_ms_max"] = QuantileJson(jitter, 1.0);
  }
  j["work_ms_p50"] = QuantileJson(work_ms_, 0.5);
  j["work_ms_p99"] = QuantileJson(work_ms_, 0.99);
  j["work_ms_max"] = QuantileJson(work_ms_, 1.0);
  return j;
}

void PeriodicLoop::Run(const std::function<bool(double tick_s)>& step) {
  double tick = clock_->Now_s();
  for (;;) {
    const double woke = clock_->Now_s();
    wake_late_ms_.push_back(1e3 * (woke - tick));
    const bool go_on = step(tick);
    const double done = clock_->Now_s();
    const double next = tick + period_s_;
    timing_.Add(woke, done - woke, done > next);
    if (!go_on) return;
    // A late step is not made up for: the schedule restarts from now.
    tick = std::max(next, done);
    clock_->SleepUntil(tick);
  }
}

control::Observation ObservationAt(const RobotConfig& config, double t_s,
                                   const std::optional<TrackedFrame>& tracked,
                                   const ActuatorReadings& readings) {
  const std::optional<BoxPx> box = tracked ? tracked->box : std::nullopt;
  control::Observation obs =
      MakeObservation(config, t_s, box, tracked ? tracked->score : 0.0, readings);
  if (tracked && obs.valid) obs.age_s = std::max(0.0, t_s - tracked->capture_t_s);
  return obs;
}

bool RequestRealTimePriority(int priority, std::string* why) {
  sched_param param{};
  param.sched_priority = priority;
  const int rc = pthread_setschedparam(pthread_self(), SCHED_FIFO, &param);
  if (rc != 0 && why != nullptr) *why = std::strerror(rc);
  return rc == 0;
}

}  // namespace pantilt::robot
