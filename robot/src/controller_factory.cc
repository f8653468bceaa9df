#include "pantilt/robot/controller_factory.h"

#include <stdexcept>

#include "pantilt/control/command_limiter.h"
#include "pantilt/control/estimation/estimating_controller.h"
#include "pantilt/control/latency_compensation.h"
#include "pantilt/control/mpc/mpc_controller.h"
#include "pantilt/control/servo_law.h"

namespace pantilt::robot {
namespace {

// The Options structs are the config's own; only the derived parts are refreshed, so a config
// changed by hand without Derive() still builds consistent controllers.
RobotConfig Derived(const RobotConfig& config) {
  RobotConfig c = config;
  c.Derive();
  return c;
}

std::unique_ptr<control::Controller> MakeMpc(const RobotConfig& c,
                                             control::mpc::MpcBackend backend, Timing timing) {
  control::mpc::MpcControllerOptions o = c.controller.mpc;
  o.solver.backend = backend;
  if (timing == Timing::kUntimed) o.solver.untimed = true;
  return std::make_unique<control::mpc::MpcController>(o);
}

// The estimators wrap the limit layer, so they see every observation, lost ones included.
std::unique_ptr<control::Controller> WithEstimators(std::unique_ptr<control::Controller> inner,
                                                    const RobotConfig& c) {
  const ControllerSpec& cc = c.controller;
  if (!cc.drift_feedforward && !cc.estimate_height) return inner;
  namespace est = control::estimation;
  est::EstimatingController::Options o;
  o.drift_feedforward = cc.drift_feedforward;
  o.initial_height_m = cc.assumed_person_height_m;
  if (cc.drift_feedforward) o.drift = cc.drift;
  if (cc.estimate_height) o.height = cc.height;
  return std::make_unique<est::EstimatingController>(std::move(inner), o);
}

std::unique_ptr<control::Controller> WithLatencyCompensation(
    std::unique_ptr<control::Controller> inner, const RobotConfig& c, const std::string& name) {
  if (!CompensatesLatency(c.controller, name)) return inner;
  return std::make_unique<control::LatencyCompensatingController>(
      std::move(inner), control::LatencyCompensatingController::Options{ControllerModelFor(c)});
}

}  // namespace

std::vector<std::string> ControllerNames() { return {"servo", "mpc", "mpc-ipopt", "mpc-ceres"}; }

std::unique_ptr<control::Controller> MakeController(const std::string& name,
                                                    const RobotConfig& config, Timing timing) {
  const RobotConfig c = Derived(config);
  std::unique_ptr<control::Controller> inner;
  if (name == "servo") {
    inner = std::make_unique<control::ServoLaw>(c.controller.servo);
  } else if (name == "mpc") {
    inner = MakeMpc(c, c.controller.mpc.solver.backend, timing);
  } else if (name == "mpc-ipopt") {
    inner = MakeMpc(c, control::mpc::MpcBackend::kIpopt, timing);
  } else if (name == "mpc-ceres") {
    inner = MakeMpc(c, control::mpc::MpcBackend::kCeres, timing);
  } else {
    std::string known;
    for (const auto& n : ControllerNames()) known += " " + n;
    throw std::invalid_argument("unknown controller '" + name + "' (known:" + known + ")");
  }
  const control::estimation::PersonPredictorOptions predictor = PersonPredictorOptionsFor(c);
  auto safe = std::make_unique<control::SafeController>(std::move(inner), c.controller.limits,
                                                        c.camera, &predictor);
  // Inside the estimators (they date a box back by its latency themselves and see it as
  // captured), around the limit layer (its lost-target and margin rules see the box predicted).
  return WithEstimators(WithLatencyCompensation(std::move(safe), c, name), c);
}

}  // namespace pantilt::robot
