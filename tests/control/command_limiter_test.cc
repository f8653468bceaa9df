#include "pantilt/control/command_limiter.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <random>
#include <vector>

#include <gtest/gtest.h>

namespace pantilt::control {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kInf = std::numeric_limits<double>::infinity();

// An inner controller that returns whatever the test sets.
class Scripted final : public Controller {
 public:
  Command next;
  Command Compute(const Observation&) override { return next; }
  void Reset() override {}
  std::string name() const override { return "scripted"; }
  ParameterList Parameters() const override { return {}; }
  Diagnostics diagnostics() const override { return {}; }
};

struct Rig {
  Scripted* inner;
  std::unique_ptr<SafeController> safe;
};

Rig Make(const CommandLimits& limits = CommandLimits{}) {
  auto inner = std::make_unique<Scripted>();
  Scripted* raw = inner.get();
  return {raw, std::make_unique<SafeController>(std::move(inner), limits, models::PinholeCamera{})};
}

Observation GoodObservation() {
  Observation o;
  o.valid = true;
  o.score = 1.0;
  o.u_px = 400;
  o.v_px = 240;
  o.v2_px = 140;
  return o;
}

void ExpectWithinLimits(const Command& c, const CommandLimits& l) {
  ASSERT_TRUE(std::isfinite(c.V_r_mps) && std::isfinite(c.omega_r_radps) &&
              std::isfinite(c.omega_alpha_radps) && std::isfinite(c.omega_beta_radps));
  EXPECT_LE(std::abs(c.V_r_mps), l.base_speed.max_rate);
  EXPECT_LE(std::abs(c.omega_r_radps), l.base_yaw.max_rate);
  EXPECT_LE(std::abs(c.omega_alpha_radps), l.pan.max_rate);
  EXPECT_LE(std::abs(c.omega_beta_radps), l.tilt.max_rate);
}

TEST(CommandLimiter, HostileObservationsAndCommandsNeverEscapeTheLimits) {
  const CommandLimits limits;
  Rig rig = Make(limits);
  std::mt19937_64 rng(99);
  const double specials[] = {kNaN, kInf, -kInf, 1e300, -1e300, 0.0, 1.0, -3.0, 1e-300};
  auto pick = [&]() {
    if (rng() % 3 == 0) return specials[rng() % std::size(specials)];
    return std::uniform_real_distribution<double>(-1000, 1000)(rng);
  };
  Command previous;
  double pan_angle = 0.0;
  for (int i = 0; i < 20000; ++i) {
    Observation o;
    o.valid = rng() % 2;
    o.u_px = pick();
    o.v_px = pick();
    o.v2_px = pick();
    // Mostly a smooth pan angle, sometimes garbage.
    pan_angle = std::clamp(pan_angle + std::uniform_real_distribution<double>(-0.05, 0.05)(rng),
                           -3.0, 3.0);
    o.alpha_rad = rng() % 50 == 0 ? pick() : pan_angle;
    o.beta_rad = rng() % 4 == 0 ? pick() : std::uniform_real_distribution<double>(-1, 1.5)(rng);
    rig.inner->next = {pick(), pick(), pick(), pick()};
    const Command c = rig.safe->Compute(o);
    ExpectWithinLimits(c, limits);
    const double dt = limits.control_period_s;
    EXPECT_LE(std::abs(c.V_r_mps - previous.V_r_mps), limits.base_speed.max_accel * dt + 1e-12);
    EXPECT_LE(std::abs(c.omega_r_radps - previous.omega_r_radps),
              limits.base_yaw.max_accel * dt + 1e-12);
    // Position limits override the acceleration limit (safety first), so the pan's
    // acceleration is only bounded well away from its limits.
    const bool pan_free = std::isfinite(o.alpha_rad) && o.alpha_rad > limits.pan_min_rad + 0.3 &&
                          o.alpha_rad < limits.pan_max_rad - 0.3;
    if (pan_free) {
      EXPECT_LE(std::abs(c.omega_alpha_radps - previous.omega_alpha_radps),
                limits.pan.max_accel * dt + 1e-12);
    }
    if (std::isfinite(o.alpha_rad) && o.alpha_rad >= limits.pan_max_rad) {
      EXPECT_LE(c.omega_alpha_radps, 0.0);
    }
    if (std::isfinite(o.alpha_rad) && o.alpha_rad <= limits.pan_min_rad) {
      EXPECT_GE(c.omega_alpha_radps, 0.0);
    }
    previous = c;
  }
}

TEST(CommandLimiter, ClassifiesEveryObservationFault) {
  const models::PinholeCamera cam;
  Observation o = GoodObservation();
  EXPECT_EQ(CheckObservation(o, cam, 0), ObservationFault::kUsable);
  o.valid = false;
  EXPECT_EQ(CheckObservation(o, cam, 0), ObservationFault::kNotValid);
  o = GoodObservation();
  o.v2_px = kNaN;
  EXPECT_EQ(CheckObservation(o, cam, 0), ObservationFault::kNonFinite);
  o = GoodObservation();
  o.v2_px = o.v_px;  // zero-height box
  EXPECT_EQ(CheckObservation(o, cam, 0), ObservationFault::kEmptyBox);
  o = GoodObservation();
  o.u_px = cam.width_px + 5.0;
  EXPECT_EQ(CheckObservation(o, cam, 0), ObservationFault::kOutOfImage);
  o = GoodObservation();
  o.v2_px = -1.0;  // head above the top border
  EXPECT_EQ(CheckObservation(o, cam, 0), ObservationFault::kOutOfImage);
}

TEST(CommandLimiter, LostTargetStopsTheBaseAtTheAccelLimitAndSweepsTowardsLastSighting) {
  CommandLimits limits;
  Rig rig = Make(limits);
  rig.inner->next = {0.5, 0.2, 0.0, 0.1};
  Observation seen = GoodObservation();  // u = 400 > cx: the person is to the right
  Command c;
  for (int i = 0; i < 40; ++i) c = rig.safe->Compute(seen);
  ASSERT_NEAR(c.V_r_mps, 0.5, 1e-12);

  Observation lost = seen;
  lost.valid = false;
  c = rig.safe->Compute(lost);
  EXPECT_TRUE(rig.safe->diagnostics().target_lost);
  EXPECT_NEAR(c.V_r_mps, 0.5 - limits.base_speed.max_accel * limits.control_period_s, 1e-12);
  for (int i = 0; i < 80; ++i) c = rig.safe->Compute(lost);
  EXPECT_EQ(c.V_r_mps, 0.0);
  EXPECT_EQ(c.omega_r_radps, 0.0);
  EXPECT_EQ(c.omega_beta_radps, 0.0);
  EXPECT_DOUBLE_EQ(c.omega_alpha_radps, -limits.lost_sweep_rate_radps);  // clockwise
}

TEST(CommandLimiter, HoldPolicyKeepsThePanStill) {
  CommandLimits limits;
  limits.lost_policy = LostTargetPolicy::kHold;
  Rig rig = Make(limits);
  Observation lost = GoodObservation();
  rig.safe->Compute(lost);
  lost.valid = false;
  Command c;
  for (int i = 0; i < 80; ++i) c = rig.safe->Compute(lost);
  EXPECT_EQ(c.omega_alpha_radps, 0.0);
}

TEST(CommandLimiter, NeverDrivesFurtherIntoAPositionLimit) {
  CommandLimits limits;
  Rig rig = Make(limits);
  rig.inner->next = {0, 0, 1.5, 0};
  Observation o = GoodObservation();
  o.alpha_rad = limits.pan_max_rad - 0.01;
  Command c;
  for (int i = 0; i < 100; ++i) c = rig.safe->Compute(o);
  EXPECT_LE(c.omega_alpha_radps * limits.control_period_s, 0.01 + 1e-12);
  EXPECT_LE(c.omega_alpha_radps, std::sqrt(2 * limits.pan.max_accel * 0.01) + 1e-12);
  o.alpha_rad = limits.pan_max_rad;
  c = rig.safe->Compute(o);
  EXPECT_LE(c.omega_alpha_radps, 0.0);
  // Moving away from the limit stays allowed.
  rig.inner->next = {0, 0, -1.0, 0};
  for (int i = 0; i < 100; ++i) c = rig.safe->Compute(o);
  EXPECT_NEAR(c.omega_alpha_radps, -1.0, 1e-12);
}

TEST(CommandLimiter, NonFiniteInnerCommandIsReplacedAndFlagged) {
  Rig rig = Make();
  rig.inner->next = {kNaN, kInf, 0.2, -kInf};
  const Command c = rig.safe->Compute(GoodObservation());
  EXPECT_EQ(c.V_r_mps, 0.0);
  EXPECT_EQ(c.omega_r_radps, 0.0);
  EXPECT_EQ(c.omega_beta_radps, 0.0);
  EXPECT_GT(c.omega_alpha_radps, 0.0);
  EXPECT_TRUE(rig.safe->diagnostics().fallback);
}

TEST(CommandLimiter, RejectsInvalidLimits) {
  CommandLimits bad;
  bad.pan_min_rad = 1.0;
  bad.pan_max_rad = -1.0;
  EXPECT_THROW(Make(bad), std::invalid_argument);
  bad = CommandLimits{};
  bad.tilt.max_accel = kNaN;
  EXPECT_THROW(Make(bad), std::invalid_argument);
  bad = CommandLimits{};
  bad.pan_rate_quantum_radps = -0.01;
  EXPECT_THROW(Make(bad), std::invalid_argument);
}

constexpr double kQuantum = 0.023980823922402087;  // 0.229 rpm

bool WholeQuanta(double rate) {
  const double q = rate / kQuantum;
  return std::abs(q - std::round(q)) < 1e-9;
}

// Rates below one quantum reach the motor as a mean: with rounding towards zero alone,
// 0.3 quantum was 0 for ever.
TEST(RateQuantizer, MeanRateMatchesTheRequestWithWholeQuantaOut) {
  for (const double request : {0.3 * kQuantum, -0.3 * kQuantum, 0.023, 1.7 * kQuantum, 0.5}) {
    RateQuantizer q(kQuantum);
    double sum = 0.0;
    constexpr int kSteps = 400;
    for (int i = 0; i < kSteps; ++i) {
      const double out = q.Quantize(request, 2.0, 2.0);
      ASSERT_TRUE(WholeQuanta(out)) << out;
      EXPECT_GE(out * request, 0.0) << "never against the request";
      sum += out;
    }
    EXPECT_NEAR(sum / kSteps, request, kQuantum / kSteps + 1e-12) << request;
    EXPECT_LE(std::abs(q.residual()), 0.5 + 1e-12);
  }
}

TEST(RateQuantizer, StopIsExactAndTheAllowedRangeHolds) {
  RateQuantizer q(kQuantum);
  for (int i = 0; i < 7; ++i) q.Quantize(0.4 * kQuantum, 2.0, 2.0);
  EXPECT_EQ(q.Quantize(0.0, 2.0, 2.0), 0.0);
  EXPECT_EQ(q.residual(), 0.0);
  // A joint allowed less than one quantum towards its limit gets none; away, it may move.
  for (int i = 0; i < 20; ++i) EXPECT_EQ(q.Quantize(0.6 * kQuantum, 0.9 * kQuantum, 2.0), 0.0);
  EXPECT_LE(q.Quantize(1.9, 1.9, 2.0), 1.9);
  EXPECT_NEAR(q.Quantize(-0.6 * kQuantum, 0.0, 2.0) + q.Quantize(-0.6 * kQuantum, 0.0, 2.0),
              -kQuantum, 1e-12);
  RateQuantizer exact(0.0);
  EXPECT_EQ(exact.Quantize(0.0123, 2.0, 2.0), 0.0123);
}

TEST(CommandLimiter, QuantizedPanAndTiltKeepTheMeanAndRestartOnReset) {
  CommandLimits limits;
  limits.pan_rate_quantum_radps = limits.tilt_rate_quantum_radps = kQuantum;
  Rig rig = Make(limits);
  rig.inner->next = {0, 0, 0.01, -0.005};
  std::vector<double> first;
  double pan = 0.0, tilt = 0.0;
  for (int i = 0; i < 200; ++i) {
    const Command c = rig.safe->Compute(GoodObservation());
    ASSERT_TRUE(WholeQuanta(c.omega_alpha_radps) && WholeQuanta(c.omega_beta_radps));
    pan += c.omega_alpha_radps;
    tilt += c.omega_beta_radps;
    first.push_back(c.omega_alpha_radps);
  }
  EXPECT_NEAR(pan / 200, 0.01, kQuantum / 200 + 1e-12);
  EXPECT_NEAR(tilt / 200, -0.005, kQuantum / 200 + 1e-12);
  rig.safe->Reset();
  for (int i = 0; i < 200; ++i) {
    EXPECT_EQ(rig.safe->Compute(GoodObservation()).omega_alpha_radps, first[i]) << i;
  }
}

}  // namespace
}  // namespace pantilt::control
