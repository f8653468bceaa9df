// The camera mount's offsets in the simulator (the projection and the rendered camera place the
// camera at the optical centre) and in the closed loop (a controller that knows the offsets
// against one given zeros); and the rendered camera's latency (sensor.latency_s).
#include <cmath>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "pantilt/models/person_projection.h"
#include "pantilt/sim/closed_loop.h"
#include "pantilt/sim/controller_factory.h"
#include "pantilt/sim/scenario_loader.h"
#include "pantilt/sim/simulator.h"

namespace pantilt::sim {
namespace {

// A pan-tilt bracket well off the wheel midpoint, the lens ahead of and above the tilt axis.
const std::vector<std::string> kOffsets = {
    "robot.mount_offsets.pan_axis_forward_m=0.2", "robot.mount_offsets.pan_axis_left_m=-0.15",
    "robot.mount_offsets.optical_forward_m=0.08", "robot.mount_offsets.optical_up_m=0.05"};

// A small rendered camera (fast), the lens of the default rig at half the size.
const std::vector<std::string> kSmallCamera = {"camera.width_px=320", "camera.height_px=240",
                                               "camera.fx_px=100"};

std::vector<std::string> Joined(std::vector<std::string> a, const std::vector<std::string>& b) {
  a.insert(a.end(), b.begin(), b.end());
  return a;
}

double BoxCentreU(const PixelBox& b) { return b.x_px + 0.5 * b.width_px; }

// Runs the simulator without commands (the robot stands still) and returns each step's exact
// projection (before the step's observation) with the rendered frame of that observation.
struct Recorded {
  std::vector<WorldState> truth;
  std::vector<VisionFrame> frames;
  std::vector<control::Observation> observations;
};

Recorded StandStill(const Scenario& s) {
  Recorded r;
  VisionOptions vision;
  vision.on_frame = [&r](const VisionFrame& f) { r.frames.push_back(f); };
  Simulator sim(s, 1, nullptr, vision);
  while (!sim.Done()) {
    r.truth.push_back(sim.state());
    r.observations.push_back(sim.Observe());
    sim.StepControlPeriod();
  }
  return r;
}

TEST(MountOffsets, TheRenderedCameraStandsAtTheOpticalCentre) {
  const Scenario s = LoadScenario(
      "static", Joined(Joined(kOffsets, kSmallCamera),
                       {"sensor.model=vision", "duration_s=0.1", "robot.initial.pan_rad=0.26"}));
  const Recorded r = StandStill(s);
  ASSERT_EQ(r.frames.size(), r.truth.size());
  ASSERT_FALSE(r.frames.empty());
  for (std::size_t k = 0; k < r.frames.size(); ++k) {
    const models::PersonImage<double>& exact = r.truth[k].target.image;
    ASSERT_TRUE(r.frames[k].target_in_front);
    // The simulator's exact projection (with the mount) is where the renderer drew the person.
    EXPECT_NEAR(BoxCentreU(r.frames[k].target_truth), exact.u_px, 0.5) << k;
    EXPECT_NEAR(r.frames[k].target_truth.y_px, exact.v2_px, 0.5) << k;
    // And it is not where a camera straight above the robot origin would see them.
    models::PersonImage<double> plain;
    ASSERT_TRUE(models::ProjectPerson(s.camera, s.rig.mount_height_m, r.truth[k].rig,
                                      r.truth[k].people_m[0].x(), r.truth[k].people_m[0].y(),
                                      s.person.body, &plain));
    EXPECT_GT(std::abs(plain.u_px - exact.u_px), 4.0) << k;
  }
}

// sensor.latency_s with the rendered camera: each frame shows the world as it was at capture,
// latency_s before the box reaches the controller. The robot stands still, so the frame a 0.2 s
// pipeline hands over at step k is the one an instant pipeline rendered at step k - 8.
TEST(VisionSensor, RendersTheWorldAsItWasLatencyAgo) {
  // The walker crosses the view fast (1.5 m/s, about 14 px in 0.2 s).
  const std::vector<std::string> world =
      Joined(kSmallCamera, {"sensor.model=vision", "duration_s=0.35",
                            "person.trajectory.speed_mps=1.5", "person.trajectory.heading_rad=1.2"});
  const Recorded instant = StandStill(LoadScenario("line", world));
  const Recorded delayed = StandStill(LoadScenario("line", Joined(world, {"sensor.latency_s=0.2"})));
  ASSERT_EQ(instant.frames.size(), instant.truth.size());
  ASSERT_EQ(delayed.frames.size(), instant.frames.size());
  constexpr std::size_t kLag = 8;  // 0.2 s at 40 Hz
  ASSERT_GT(delayed.frames.size(), kLag + 5);
  for (std::size_t k = 0; k < instant.frames.size(); ++k) {
    // The instant pipeline draws the person where the exact projection has them now (up to the
    // billboard's box: its corners lie off the person's axis, 2 px at most here).
    EXPECT_NEAR(BoxCentreU(instant.frames[k].target_truth), instant.truth[k].target.image.u_px, 2.5)
        << k;
    if (k < kLag) continue;
    const PixelBox& drawn = delayed.frames[k].target_truth;
    const PixelBox& then = instant.frames[k - kLag].target_truth;
    EXPECT_NEAR(drawn.x_px, then.x_px, 1e-9) << k;
    EXPECT_NEAR(drawn.y_px, then.y_px, 1e-9) << k;
    EXPECT_NEAR(drawn.width_px, then.width_px, 1e-9) << k;
    EXPECT_NEAR(drawn.height_px, then.height_px, 1e-9) << k;
    EXPECT_GT(std::abs(BoxCentreU(drawn) - BoxCentreU(instant.frames[k].target_truth)), 5.0) << k;
    EXPECT_NEAR(delayed.observations[k].age_s, 0.2, 1e-9) << k;
  }
}

// Drives without dead time, lag, rate quanta or encoder ticks, and with ample acceleration: the
// servo law's closed loop is then de/dt = -K e up to the 40 Hz hold, when its model is right.
std::vector<std::string> IdealDrives() {
  std::vector<std::string> o;
  for (const std::string d : {"pan", "tilt", "base_speed", "base_yaw"}) {
    o.push_back("robot." + d + ".time_constant_s=0");
    o.push_back("robot." + d + ".latency_s=0");
    o.push_back("robot." + d + ".command_resolution=0");
    o.push_back("robot." + d + ".max_accel=100");
  }
  o.push_back("robot.base_speed.max_rate=5");  // no saturation: the law's own response
  o.push_back("robot.pan.encoder_ticks_per_rev=0");
  o.push_back("robot.tilt.encoder_ticks_per_rev=0");
  return o;
}

// RMS over the run of each true error's distance from the response the law is designed for,
// e(0) exp(-K t) (K = 1/s).
Eigen::Vector3d DistanceFromDesignedResponse(const Scenario& s, const RunResult& r) {
  auto errors = [&s](const TraceRow& row) {
    return Eigen::Vector3d(row.true_u_px - s.camera.cx_px, row.true_v_px - s.camera.cy_px,
                           row.true_v_px - row.true_v2_px - s.H_px);
  };
  const Eigen::Vector3d e0 = errors(r.rows.front());
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  for (const TraceRow& row : r.rows) {
    const Eigen::Vector3d d = errors(row) - e0 * std::exp(-(row.t_s - r.rows.front().t_s));
    sum += d.cwiseProduct(d);
  }
  return (sum / static_cast<double>(r.rows.size())).cwiseSqrt();
}

RunResult RunServo(const Scenario& world, const models::MountOffsets& assumed) {
  Scenario believed = world;
  believed.rig.mount_offsets = assumed;
  believed.Derive();
  auto c = MakeController("servo", believed);
  return RunClosedLoop(world, *c, RunOptions{});
}

// A bracket a few centimetres off: the pan axis 10 cm ahead of the wheel midpoint, the lens 5 cm
// ahead of and 3 cm above the tilt axis; the person stands close, off to the side, so the head
// tilts up (0.3 rad) and turns while the base drives. The servo law that knows the mount moves the
// image as it is designed to (de/dt = -K e); the one given zeros misjudges the depth (the lens
// sits 1.3 cm higher than at tilt 0: 7 % on lambda1) and the lens' swing, and its errors leave
// the designed response. (On a walker the tracking error is the walker's own motion, which the
// offsets' few centimetres do not change measurably: robot/README.md.)
TEST(MountOffsets, TheServoLawThatKnowsTheMountFollowsItsDesignedResponse) {
  std::vector<std::string> rig = IdealDrives();
  for (const std::string o :
       {"robot.mount_offsets.pan_axis_forward_m=0.1", "robot.mount_offsets.optical_forward_m=0.05",
        "robot.mount_offsets.optical_up_m=0.03", "duration_s=8",
        "person.trajectory.start_m=[1.6, -0.5]", "robot.initial.tilt_rad=0.3", "target.H_px=130"}) {
    rig.push_back(o);
  }
  const Scenario world = LoadScenario("static", rig);
  const RunResult knows = RunServo(world, world.rig.mount_offsets);
  const RunResult zeros = RunServo(world, models::MountOffsets{});
  const Eigen::Vector3d d_knows = DistanceFromDesignedResponse(world, knows);
  const Eigen::Vector3d d_zeros = DistanceFromDesignedResponse(world, zeros);
  for (int i = 0; i < 3; ++i) {
    EXPECT_LT(d_knows(i), 0.6 * d_zeros(i)) << "error " << i << ": knows " << d_knows.transpose()
                                            << " px, zeros " << d_zeros.transpose() << " px";
  }
  EXPECT_LT(d_knows.norm(), 0.4 * d_zeros.norm());
  // What is left is the 40 Hz hold: a tenth of a pixel.
  EXPECT_LT(d_knows.maxCoeff(), 0.15);
}

}  // namespace
}  // namespace pantilt::sim
