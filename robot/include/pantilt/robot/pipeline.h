// The pieces of follow_robot's real-time pipeline: camera capture, perception, control and bus
// I/O each run in their own thread and hand each other only the latest value (a Mailbox), so a
// slow stage delays nothing but itself. Time comes from a Clock, so that the schedule and its
// figures can be tested without sleeping.
#pragma once

#include <condition_variable>
#include <cstdint>
#include <functional>
#include <mutex>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

#include "pantilt/control/controller.h"
#include "pantilt/robot/readings.h"

namespace pantilt::robot {

// Seconds on one monotonic time line shared by all stages.
class Clock {
 public:
  virtual ~Clock() = default;
  virtual double Now_s() const = 0;
  virtual void SleepUntil(double t_s) = 0;
};

// std::chrono::steady_clock, zero at construction.
class SteadyClock final : public Clock {
 public:
  SteadyClock();
  double Now_s() const override;
  void SleepUntil(double t_s) override;

 private:
  std::int64_t origin_ns_;
};

// The latest value and its sequence number (1 for the first Put, 0: none yet). Put replaces the
// value; a reader that was slower than the writer sees only the newest. Close wakes every waiter
// for good (end of stream, or stop).
template <class T>
class Mailbox {
 public:
  void Put(T value) {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      value_ = std::move(value);
      ++sequence_;
    }
    changed_.notify_all();
  }
  // The latest value, if any, and its sequence number.
  std::optional<std::pair<T, std::uint64_t>> Latest() const {
    std::lock_guard<std::mutex> lock(mutex_);
    if (!value_) return std::nullopt;
    return std::make_pair(*value_, sequence_);
  }
  // Blocks until a value newer than `seen` is there (returns it) or the mailbox is closed
  // (returns nullopt once no newer value is left).
  std::optional<std::pair<T, std::uint64_t>> WaitNewer(std::uint64_t seen) {
    std::unique_lock<std::mutex> lock(mutex_);
    changed_.wait(lock, [&] { return sequence_ > seen || closed_; });
    if (sequence_ <= seen) return std::nullopt;
    return std::make_pair(*value_, sequence_);
  }
  void Close() {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      closed_ = true;
    }
    changed_.notify_all();
  }
  bool closed() const {
    std::lock_guard<std::mutex> lock(mutex_);
    return closed_;
  }

 private:
  mutable std::mutex mutex_;
  std::condition_variable changed_;
  std::optional<T> value_;
  std::uint64_t sequence_ = 0;
  bool closed_ = false;
};

// The p-quantile (nearest rank below) of the samples; nullopt when there are none.
std::optional<double> Quantile(std::vector<double> samples, double p);
// A quantile as JSON: null when there are no samples, never 0.
nlohmann::json QuantileJson(const std::vector<double>& samples, double p);

// One stage's timing figures: when each cycle started and how long its work took.
class StageTiming {
 public:
  // nominal_period_s: the fixed rate's period (0: a stage that runs as fast as it can).
  explicit StageTiming(double nominal_period_s = 0.0) : nominal_period_s_(nominal_period_s) {}
  void Add(double start_s, double work_s, bool overrun = false);

  std::size_t cycles() const { return starts_.size(); }
  int overruns() const { return overruns_; }
  // Cycles per second between the first and the last start; nullopt below two cycles.
  std::optional<double> rate_hz() const;
  std::vector<double> periods_ms() const;
  // |period - nominal|, ms (fixed-rate stages only).
  std::vector<double> jitter_ms() const;
  const std::vector<double>& work_ms() const { return work_ms_; }
  // rate, cycles, overruns, period / jitter / work p50, p99, max.
  nlohmann::ordered_json Json() const;

 private:
  double nominal_period_s_;
  std::vector<double> starts_;
  std::vector<double> work_ms_;
  int overruns_ = 0;
};

// Runs `step(tick_s)` at a fixed period on `clock` until it returns false. A step that ends after
// the next tick is an overrun; the schedule then restarts from now rather than making up the
// missed ticks in a burst. The timing records each step's start (its wake-up) and work.
class PeriodicLoop {
 public:
  PeriodicLoop(Clock* clock, double period_s) : clock_(clock), period_s_(period_s), timing_(period_s) {}
  void Run(const std::function<bool(double tick_s)>& step);
  const StageTiming& timing() const { return timing_; }
  // Wake-up lateness after each tick, ms.
  const std::vector<double>& wake_late_ms() const { return wake_late_ms_; }

 private:
  Clock* clock_;
  double period_s_;
  StageTiming timing_;
  std::vector<double> wake_late_ms_;
};

// What perception hands to control: the tracker's box for one frame and when the frame was
// captured.
struct TrackedFrame {
  std::uint64_t frame = 0;
  double capture_t_s = 0.0;
  std::optional<BoxPx> box;
  double score = 0.0;
};

// The observation of a control step at `t_s`: the latest tracked frame (none yet: an invalid
// observation) with its age, and the latest readings.
control::Observation ObservationAt(const RobotConfig& config, double t_s,
                                   const std::optional<TrackedFrame>& tracked,
                                   const ActuatorReadings& readings);

// Asks the kernel for a real-time (SCHED_FIFO) priority for the calling thread; false, with the
// reason, where it is not allowed (no CAP_SYS_NICE / rtprio limit).
bool RequestRealTimePriority(int priority, std::string* why);

}  // namespace pantilt::robot
