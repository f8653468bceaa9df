#include "pantilt/sim/simulator.h"

#include <cmath>
#include <limits>
#include <stdexcept>

#include "pantilt/models/person_projection.h"

namespace pantilt::sim {
namespace {

// Stream ids for Rng::Fork: each component draws from its own stream.
constexpr std::uint64_t kSensorStream = 1;
constexpr std::uint64_t kPeopleStream = 100;

const Scenario& Validated(const Scenario& s) {
  std::string error;
  if (!s.IsValid(&error)) throw std::invalid_argument("scenario '" + s.name + "': " + error);
  return s;
}

}  // namespace

Simulator::Simulator(const Scenario& scenario, std::uint64_t seed,
                     std::unique_ptr<Actuation> actuation, const VisionOptions& vision)
    : scenario_(Validated(scenario)),
      physics_dt_s_(1.0 / scenario.physics_hz),
      steps_per_control_(static_cast<int>(std::lround(scenario.physics_hz / scenario.control_hz))),
      actuation_(actuation ? std::move(actuation) : MakeMotorModelActuation(scenario)),
      sensor_(scenario.sensor, scenario.camera, Rng(seed).Fork(kSensorStream)) {
  const Rng root(seed);
  people_.emplace_back(scenario.person, root.Fork(kPeopleStream));
  for (std::size_t i = 0; i < scenario.others.size(); ++i) {
    people_.emplace_back(scenario.others[i], root.Fork(kPeopleStream + 1 + i));
  }
  state_.rig = scenario.rig.initial;
  blockers_ = scenario.occluders;
  for (const WorldOccluder& wall : scenario.room.WallBoxes()) blockers_.push_back(wall);
  if (scenario.sensor.model == SensorModel::kVision) {
    vision_ = std::make_unique<VisionSensor>(scenario, seed, vision);
  }
  UpdateTruth();
}

Simulator::~Simulator() = default;

const WorldState& Simulator::WorldAt(double t_s) const {
  for (auto it = past_.rbegin(); it != past_.rend(); ++it) {
    if (it->t_s <= t_s + 1e-9) return *it;
  }
  return past_.empty() ? state_ : past_.front();
}

Measurement Simulator::Perceive() {
  const SensorOptions& o = scenario_.sensor;
  const bool ideal = o.model == SensorModel::kIdeal;  // no pipeline: exact, every step
  const double rate_hz = ideal ? 0.0 : o.rate_hz;
  const double t = state_.t_s;
  // Deliveries are due at k / rate_hz (counted, so the schedule never drifts).
  const bool due = !(rate_hz > 0.0) || deliveries_ == 0 ||
                   t >= static_cast<double>(deliveries_) / rate_hz - 1e-9;
  if (!due) return latest_;
  ++deliveries_;
  if (rate_hz > 0.0) {
    // A rate at or above the control rate delivers every step, not a backlog.
    deliveries_ = std::max(deliveries_, static_cast<std::int64_t>(std::floor(t * rate_hz + 1e-9)) + 1);
  }
  latest_capture_t_s_ = t - (ideal ? 0.0 : o.latency_s);
  latest_ = vision_ ? vision_->Measure(WorldAt(latest_capture_t_s_), frame_index_++)
                    : sensor_.Measure(t);
  return latest_;
}

control::Observation Simulator::Observe() {
  const Measurement m = Perceive();
  control::Observation obs;
  obs.t_s = state_.t_s;
  obs.age_s = m.valid ? std::max(0.0, state_.t_s - latest_capture_t_s_) : 0.0;
  obs.valid = m.valid;
  obs.score = m.score;
  const double nan = std::numeric_limits<double>::quiet_NaN();
  obs.u_px = m.valid ? m.u_px : nan;
  obs.v_px = m.valid ? m.v_px : nan;
  obs.v2_px = m.valid ? m.v2_px : nan;
  const ActuatorReadings r = actuation_->Read(state_.t_s);
  FillObservation(r, &obs);
  if (!r.has_odometry) {
    // Exact odometry: the true pose relative to where the robot started.
    const auto& start = scenario_.rig.initial;
    const double c = std::cos(start.theta_rad), s = std::sin(start.theta_rad);
    const double dx = state_.rig.x_m - start.x_m, dy = state_.rig.y_m - start.y_m;
    obs.odom_x_m = c * dx + s * dy;
    obs.odom_y_m = -s * dx + c * dy;
    obs.odom_theta_rad = state_.rig.theta_rad - start.theta_rad;
  }
  return obs;
}

void Simulator::Apply(const control::Command& c) { actuation_->Command(state_.t_s, c); }

void Simulator::StepControlPeriod() {
  hit_hard_stop_ = false;
  for (int i = 0; i < steps_per_control_; ++i) StepPhysics();
}

void Simulator::StepPhysics() {
  const double t = state_.t_s;
  const double dt = physics_dt_s_;
  const double theta_before = state_.rig.theta_rad;
  const TrueMotion m = actuation_->Advance(t, dt);
  // Midpoint heading: exact to second order for the arc the base drives within the step.
  const double theta_mid = theta_before + 0.5 * m.omega_r_radps * dt;
  state_.rig.x_m += m.V_mps * std::cos(theta_mid) * dt;
  state_.rig.y_m += m.V_mps * std::sin(theta_mid) * dt;
  state_.rig.theta_rad = theta_before + m.omega_r_radps * dt;
  state_.rig.alpha_rad = m.alpha_rad;
  state_.rig.beta_rad = m.beta_rad;
  hit_hard_stop_ = hit_hard_stop_ || m.at_hard_stop;
  for (auto& p : people_) p.Advance(t, dt);
  ++physics_step_;
  // Time from the step count, not by accumulation, so it never drifts.
  state_.t_s = static_cast<double>(physics_step_) * dt;
  UpdateTruth();
}

void Simulator::UpdateTruth() {
  state_.people_m.clear();
  for (const auto& p : people_) state_.people_m.push_back(p.position_m());
  TrueFeatures& f = state_.target;
  f.t_s = state_.t_s;
  const Person& target = people_.front();
  // The camera as built: pitched by the tilt zero error against what the encoder reports.
  models::RigPose<double> as_built = state_.rig;
  as_built.beta_rad += scenario_.tilt_zero_error_rad;
  f.in_front = models::ProjectPerson(scenario_.camera, scenario_.rig.mount(), as_built,
                                     target.position_m().x(), target.position_m().y(),
                                     target.body(), &f.image);
  if (!f.in_front) {
    const double nan = std::numeric_limits<double>::quiet_NaN();
    f.image = {nan, nan, nan, nan};
  }
  f.in_image = f.in_front && scenario_.camera.Contains(f.image.u_px, f.image.v_px) &&
               scenario_.camera.Contains(f.image.head_u_px, f.image.v2_px);
  // The walls and occluders hide the person from every sensor model (the rendered camera draws
  // them itself), by the one rule the ideal and noisy sensors use for their box.
  const Eigen::Vector3d camera_m = models::CameraCentreInWorld(as_built, scenario_.rig.mount());
  const bool hidden = f.in_image && HiddenFraction(blockers_, camera_m, target.position_m(),
                                                   target.body().height_m) > kHiddenFractionNoBox;
  f.visible = f.in_image && !hidden && !sensor_.Occluded(f.t_s);
  // The sensor applies its occlusion windows itself, after its latency.
  TrueFeatures seen = f;
  seen.visible = f.in_image && !hidden;
  sensor_.Record(seen);
  if (vision_ && scenario_.sensor.latency_s > 0.0) {
    past_.push_back(state_);
    while (past_.size() > 2 && past_[1].t_s < state_.t_s - scenario_.sensor.latency_s - 0.01) {
      past_.pop_front();
    }
  }
}

}  // namespace pantilt::sim
