// Deterministic fixed-step kinematic simulator: unicycle base, pan and tilt joints through the
// motor model, people walking their trajectories, and the sensor. It owns time and state; the
// controller only sees Observations and returns Commands.
#pragma once

#include <cstdint>
#include <deque>
#include <vector>

#include <Eigen/Core>

#include "pantilt/control/controller.h"
#include "pantilt/models/frames.h"
#include "pantilt/sim/actuation.h"
#include "pantilt/sim/person.h"
#include "pantilt/sim/scenario.h"
#include "pantilt/sim/sensor.h"
#include "pantilt/sim/vision_sensor.h"

namespace pantilt::sim {

struct WorldState {
  double t_s = 0.0;
  models::RigPose<double> rig;
  std::vector<Eigen::Vector2d> people_m;  // [0] is the followed person
  TrueFeatures target;                    // exact image of the followed person now
};

class Simulator final {
 public:
  // Throws std::invalid_argument for an invalid scenario. Without an actuation the motors are
  // the scenario's motor models.
  Simulator(const Scenario& scenario, std::uint64_t seed,
            std::unique_ptr<Actuation> actuation = nullptr,
            const VisionOptions& vision = VisionOptions{});
  ~Simulator();

  // The tracker's box (through the sensor model) and the encoder readings, now.
  control::Observation Observe();
  // The command issued now; each motor applies it after its own latency.
  void Apply(const control::Command& command);
  // Runs the physics substeps of one control period.
  void StepControlPeriod();
  // A joint was on its hard stop at the end of a physics substep of the last control period.
  bool hit_hard_stop() const { return hit_hard_stop_; }

  const WorldState& state() const { return state_; }
  double control_period_s() const { return steps_per_control_ * physics_dt_s_; }
  bool Done() const { return state_.t_s >= scenario_.duration_s - 1e-9; }

 private:
  void StepPhysics();
  void UpdateTruth();
  // The perception pipeline: a new box when one is due (sensor.rate_hz), describing the world
  // sensor.latency_s ago; else the latest again.
  Measurement Perceive();
  const WorldState& WorldAt(double t_s) const;

  Scenario scenario_;
  double physics_dt_s_;
  int steps_per_control_;
  std::int64_t physics_step_ = 0;
  std::unique_ptr<Actuation> actuation_;
  std::vector<Person> people_;
  std::vector<WorldOccluder> blockers_;  // the occluders and the room's walls
  Sensor sensor_;
  std::unique_ptr<VisionSensor> vision_;  // sensor.model == vision
  std::uint64_t frame_index_ = 0;
  WorldState state_;
  std::deque<WorldState> past_;  // the rendered camera's latency: recent world states
  std::int64_t deliveries_ = 0;  // boxes delivered so far (sensor.rate_hz)
  Measurement latest_;
  double latest_capture_t_s_ = 0.0;
  bool hit_hard_stop_ = false;
};

}  // namespace pantilt::sim
