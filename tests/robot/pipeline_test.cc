// The real-time pipeline's parts on a clock the test moves: schedule, overruns, figures,
// mailboxes. Nothing here sleeps or reads the wall clock.
#include "pantilt/robot/pipeline.h"

#include <cmath>
#include <thread>

#include <gtest/gtest.h>

namespace pantilt::robot {
namespace {

// Time moves only when someone sleeps or works.
class FakeClock final : public Clock {
 public:
  double Now_s() const override { return now_s_; }
  void SleepUntil(double t_s) override { now_s_ = std::max(now_s_, t_s); }
  void Work(double s) { now_s_ += s; }

 private:
  double now_s_ = 10.0;
};

TEST(PeriodicLoop, KeepsItsRateWhenEveryStepFits) {
  FakeClock clock;
  PeriodicLoop loop(&clock, 0.025);
  int steps = 0;
  loop.Run([&](double) {
    clock.Work(0.005);
    return ++steps < 40;
  });
  const StageTiming& t = loop.timing();
  EXPECT_EQ(t.cycles(), 40u);
  EXPECT_EQ(t.overruns(), 0);
  ASSERT_TRUE(t.rate_hz().has_value());
  EXPECT_NEAR(*t.rate_hz(), 40.0, 1e-9);
  EXPECT_NEAR(*Quantile(t.jitter_ms(), 1.0), 0.0, 1e-9);
  EXPECT_NEAR(*Quantile(t.work_ms(), 0.5), 5.0, 1e-9);
}

TEST(PeriodicLoop, ALateStepIsAnOverrunAndTheScheduleRestartsFromNow) {
  FakeClock clock;
  PeriodicLoop loop(&clock, 0.025);
  std::vector<double> ticks;
  loop.Run([&](double tick) {
    ticks.push_back(tick);
    clock.Work(ticks.size() == 3 ? 0.060 : 0.001);  // the third step takes 60 ms
    return ticks.size() < 6;
  });
  EXPECT_EQ(loop.timing().overruns(), 1);
  ASSERT_EQ(ticks.size(), 6u);
  EXPECT_NEAR(ticks[3] - ticks[2], 0.060, 1e-12);  // no burst of make-up ticks
  EXPECT_NEAR(ticks[4] - ticks[3], 0.025, 1e-12);
  const std::vector<double> jitter = loop.timing().jitter_ms();
  EXPECT_NEAR(*std::max_element(jitter.begin(), jitter.end()), 35.0, 1e-6);
}

TEST(StageTiming, NoSamplesGiveNullNotZero) {
  const StageTiming t(0.025);
  const auto j = t.Json();
  EXPECT_TRUE(j["rate_hz"].is_null());
  EXPECT_TRUE(j["jitter_ms_p99"].is_null());
  EXPECT_TRUE(j["work_ms_p50"].is_null());
  EXPECT_EQ(j["overruns"], 0);
  EXPECT_FALSE(Quantile({}, 0.5).has_value());
}

TEST(Quantile, NearestRankBelow) {
  EXPECT_EQ(*Quantile({4, 1, 3, 2}, 0.0), 1);
  EXPECT_EQ(*Quantile({4, 1, 3, 2}, 0.5), 2);
  EXPECT_EQ(*Quantile({4, 1, 3, 2}, 1.0), 4);
}

TEST(Mailbox, AReaderSeesOnlyTheNewestValue) {
  Mailbox<int> box;
  EXPECT_FALSE(box.Latest().has_value());
  box.Put(1);
  box.Put(2);
  const auto latest = box.Latest();
  ASSERT_TRUE(latest.has_value());
  EXPECT_EQ(latest->first, 2);
  EXPECT_EQ(latest->second, 2u);
  const auto newer = box.WaitNewer(0);  // there already: no wait
  ASSERT_TRUE(newer.has_value());
  EXPECT_EQ(newer->first, 2);
}

TEST(Mailbox, AWaiterWakesOnPutAndOnClose) {
  Mailbox<int> box;
  std::optional<std::pair<int, std::uint64_t>> got;
  std::thread reader([&] { got = box.WaitNewer(0); });
  box.Put(7);
  reader.join();
  ASSERT_TRUE(got.has_value());
  EXPECT_EQ(got->first, 7);

  std::optional<std::pair<int, std::uint64_t>> after_close = std::make_pair(0, 0u);
  std::thread waiter([&] { after_close = box.WaitNewer(1); });
  box.Close();
  waiter.join();
  EXPECT_FALSE(after_close.has_value());
  EXPECT_TRUE(box.closed());
}

TEST(ObservationAt, CarriesTheBoxAgeFromItsCapture) {
  RobotConfig config;
  config.Derive();
  TrackedFrame f;
  f.capture_t_s = 1.0;
  f.box = BoxPx{300, 100, 40, 120};
  f.score = 0.9;
  const control::Observation obs = ObservationAt(config, 1.125, f, ActuatorReadings{});
  EXPECT_TRUE(obs.valid);
  EXPECT_NEAR(obs.age_s, 0.125, 1e-12);
  EXPECT_DOUBLE_EQ(obs.t_s, 1.125);
  const control::Observation none = ObservationAt(config, 1.125, std::nullopt, ActuatorReadings{});
  EXPECT_FALSE(none.valid);
  EXPECT_EQ(none.age_s, 0.0);
}

}  // namespace
}  // namespace pantilt::robot
