#include "pantilt/models/motor_model.h"
#include "pantilt/sim/actuation.h"

namespace pantilt::sim {
namespace {

class MotorModelActuation final : public Actuation {
 public:
  explicit MotorModelActuation(const Scenario& s)
      : base_speed_(s.rig.base_speed),
        base_yaw_(s.rig.base_yaw),
        pan_(s.rig.pan, s.rig.initial.alpha_rad),
        tilt_(s.rig.tilt, s.rig.initial.beta_rad) {}

  void Command(double t_s, const control::Command& c) override {
    base_speed_.Command(t_s, c.V_r_mps);
    base_yaw_.Command(t_s, c.omega_r_radps);
    pan_.Command(t_s, c.omega_alpha_radps);
    tilt_.Command(t_s, c.omega_beta_radps);
  }

  ActuatorReadings Read(double) override {
    ActuatorReadings r;
    r.alpha_rad = pan_.measured_position();
    r.beta_rad = tilt_.measured_position();
    r.alpha_rate_radps = pan_.rate();
    r.beta_rate_radps = tilt_.rate();
    r.base_speed_mps = base_speed_.rate();
    r.base_yaw_rate_radps = base_yaw_.rate();
    return r;
  }

  TrueMotion Advance(double t_s, double dt_s) override {
    for (auto* m : {&base_speed_, &base_yaw_, &pan_, &tilt_}) m->Step(t_s, dt_s);
    return {base_speed_.rate(), base_yaw_.rate(), pan_.position(), tilt_.position(),
            pan_.at_hard_stop() || tilt_.at_hard_stop()};
  }

  std::string name() const override { return "motor-model"; }

 private:
  models::MotorModel base_speed_, base_yaw_, pan_, tilt_;
};

}  // namespace

std::unique_ptr<Actuation> MakeMotorModelActuation(const Scenario& scenario) {
  return std::make_unique<MotorModelActuation>(scenario);
}

}  // namespace pantilt::sim
