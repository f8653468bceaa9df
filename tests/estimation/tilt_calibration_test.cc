// The tilt zero from a person of known height standing in front of the robot, on simulated runs
// whose camera is pitched against its encoder (world.tilt_zero_error_rad).
#include "pantilt/control/estimation/tilt_calibration.h"

#include <cmath>
#include <stdexcept>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "sim_data.h"

namespace pantilt::control::estimation {
namespace {

using testing::RecordRun;
using testing::SimRun;

// The outdoor rig (1920x1080, f = 1000 px, 3 px box noise, 50 ms latency) watching a standing
// 1.7 m person about 3 m away.
SimRun OutdoorRigWatching(const std::string& error_rad, bool drive, std::uint64_t seed,
                          const std::string& trajectory = "static") {
  return RecordRun("static",
                   {"duration_s=10", "camera.width_px=1920", "camera.height_px=1080",
                    "camera.fx_px=1000", "target.H_px=300", "person.height_m=1.7",
                    "person.trajectory.type=" + trajectory, "sensor.model=noisy",
                    "sensor.noise_px=3", "sensor.latency_s=0.05",
                    "world.tilt_zero_error_rad=" + error_rad},
                   seed, drive);
}

std::vector<Observation> Observations(const SimRun& run) {
  std::vector<Observation> out;
  for (const auto& step : run.steps) out.push_back(step.observation);
  return out;
}

TiltCalibrationOptions KnownHeight(double height_m) {
  TiltCalibrationOptions o;
  o.person_height_m = height_m;
  o.person_height_std_m = 0.01;
  return o;
}

TEST(TiltCalibration, FindsTheCamerasPitchAsBuilt) {
  for (const char* error : {"0.012", "-0.02", "0"}) {
    for (bool drive : {false, true}) {
      const SimRun run = OutdoorRigWatching(error, drive, 7);
      const TiltCalibration c =
          CalibrateTiltZero(run.scenario.controller.height, KnownHeight(1.7), Observations(run));
      ASSERT_TRUE(c.ok) << c.why_not;
      const double truth = std::stod(error);
      EXPECT_NEAR(c.tilt_zero_rad, truth, 2.0 * c.tilt_zero_std_rad)
          << "error " << error << (drive ? " driving" : " standing");
      // Good enough for the outdoor height estimate (its 5 % needs about 0.003 rad).
      EXPECT_LT(c.tilt_zero_std_rad, 0.003);
      EXPECT_GT(c.tilt_zero_std_rad, 0.0);
      EXPECT_NEAR(c.distance_m, 3.0, 0.6);
    }
  }
}

// The height's tolerance is the floor: a height measured 5 cm wrong moves the result by about
// 5 cm / (6 m/rad) at 3 m, and a looser tolerance must say so in the std.
TEST(TiltCalibration, TheHeightsToleranceSetsTheStd) {
  const SimRun run = OutdoorRigWatching("0.01", false, 3);
  TiltCalibrationOptions tight = KnownHeight(1.7);
  TiltCalibrationOptions loose = KnownHeight(1.7);
  loose.person_height_std_m = 0.05;
  const TiltCalibration a = CalibrateTiltZero(run.scenario.controller.height, tight, Observations(run));
  const TiltCalibration b = CalibrateTiltZero(run.scenario.controller.height, loose, Observations(run));
  ASSERT_TRUE(a.ok && b.ok);
  EXPECT_GT(b.tilt_zero_std_rad, 2.0 * a.tilt_zero_std_rad);
  const TiltCalibration taller =
      CalibrateTiltZero(run.scenario.controller.height, KnownHeight(1.75), Observations(run));
  ASSERT_TRUE(taller.ok);
  EXPECT_GT(std::abs(taller.tilt_zero_rad - a.tilt_zero_rad), 0.004);
}

TEST(TiltCalibration, RefusesAWalker) {
  const SimRun run = RecordRun("line", {"duration_s=10"}, 1);
  const TiltCalibration c = CalibrateTiltZero(run.scenario.controller.height,
                                              KnownHeight(run.scenario.person.body.height_m),
                                              Observations(run));
  EXPECT_FALSE(c.ok);
  EXPECT_NE(c.why_not.find("did they move"), std::string::npos) << c.why_not;
}

TEST(TiltCalibration, SaysWhatIsMissing) {
  const SimRun run = OutdoorRigWatching("0", false, 1);
  std::vector<Observation> few(run.steps.size() > 40 ? 40 : run.steps.size());
  for (std::size_t k = 0; k < few.size(); ++k) few[k] = run.steps[k].observation;
  const TiltCalibration c = CalibrateTiltZero(run.scenario.controller.height, KnownHeight(1.7), few);
  EXPECT_FALSE(c.ok);
  EXPECT_NE(c.why_not.find("too few boxes"), std::string::npos) << c.why_not;
  EXPECT_FALSE(CalibrateTiltZero(run.scenario.controller.height, KnownHeight(1.7), {}).ok);
  EXPECT_THROW(CalibrateTiltZero(run.scenario.controller.height, KnownHeight(0.0), few),
               std::invalid_argument);
}

}  // namespace
}  // namespace pantilt::control::estimation
