// Simulator throughput, the reference law's cost per call, the height estimator's cost per
// solve, and the Ipopt MPC's solve CPU time per scenario.
#include <time.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include <benchmark/benchmark.h>

#include "pantilt/control/estimation/person_height_estimator.h"
#include "pantilt/control/servo_law.h"
#include "pantilt/robot/trace.h"
#include "pantilt/sim/closed_loop.h"
#include "pantilt/sim/controller_factory.h"
#include "pantilt/sim/scenario_loader.h"
#include "pantilt/sim/simulator.h"

namespace {

using namespace pantilt;

// One physics step = one item; the reported items_per_second is simulator steps per second.
void BM_SimulatorPhysicsSteps(benchmark::State& state) {
  const sim::Scenario s = sim::LoadScenario("paper-circle", {"duration_s=1e6"});
  sim::Simulator simulator(s, 1);
  const int steps_per_period = static_cast<int>(s.physics_hz / s.control_hz);
  for (auto _ : state) {
    simulator.Apply(control::Command{0.1, 0.05, 0.1, 0.0});
    simulator.StepControlPeriod();
    benchmark::DoNotOptimize(simulator.state().rig.x_m);
  }
  state.SetItemsProcessed(state.iterations() * steps_per_period);
}
BENCHMARK(BM_SimulatorPhysicsSteps);

void BM_ServoLawCompute(benchmark::State& state) {
  const sim::Scenario s = sim::LoadScenario("paper-circle", {});
  control::ServoLaw::Options o;
  o.model = sim::ControllerModelFor(s);
  control::ServoLaw law(o);
  control::Observation obs;
  obs.valid = true;
  obs.u_px = 350.0;
  obs.v_px = 230.0;
  obs.v2_px = 120.0;
  obs.beta_rad = 0.3;
  obs.alpha_rad = 0.7;
  for (auto _ : state) {
    obs.u_px += 1e-9;  // defeat any caching by the compiler
    benchmark::DoNotOptimize(law.Compute(obs));
  }
}
BENCHMARK(BM_ServoLawCompute);

// A whole paper-circle run (30 s simulated, 1200 control steps, 30000 physics steps).
void BM_PaperCircleClosedLoop(benchmark::State& state) {
  const sim::Scenario s = sim::LoadScenario("paper-circle", {});
  auto controller = sim::MakeController("servo", s);
  for (auto _ : state) {
    const sim::RunResult r = sim::RunClosedLoop(s, *controller, sim::RunOptions{});
    benchmark::DoNotOptimize(r.metrics.rms_e_u_px);
  }
}
BENCHMARK(BM_PaperCircleClosedLoop)->Unit(benchmark::kMillisecond);

double ThreadCpuMs() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return 1e3 * static_cast<double>(ts.tv_sec) + 1e-6 * static_cast<double>(ts.tv_nsec);
}

double Percentile(std::vector<double> v, double p) {
  if (v.empty()) return std::nan("");
  std::sort(v.begin(), v.end());
  return v[static_cast<std::size_t>(p * static_cast<double>(v.size() - 1) + 0.5)];
}

// Passes everything through to the controller it wraps and records the CPU time of each
// Compute call that ran a solve (the solve dominates it; the simulator runs in this thread
// too, but outside Compute).
class CpuTimedController final : public control::Controller {
 public:
  explicit CpuTimedController(std::unique_ptr<control::Controller> inner)
      : inner_(std::move(inner)) {}
  control::Command Compute(const control::Observation& o) override {
    const double t0 = ThreadCpuMs();
    const control::Command c = inner_->Compute(o);
    const double dt = ThreadCpuMs() - t0;
    if (!inner_->diagnostics().solver_status.empty()) cpu_ms.push_back(dt);
    return c;
  }
  void Reset() override { inner_->Reset(); }
  std::string name() const override { return inner_->name(); }
  control::ParameterList Parameters() const override { return inner_->Parameters(); }
  control::Diagnostics diagnostics() const override { return inner_->diagnostics(); }
  void NotifyApplied(const control::Command& a) override { inner_->NotifyApplied(a); }
  bool FollowsPredictions() const override { return inner_->FollowsPredictions(); }
  bool SetImageDrift(const std::array<double, 3>& d) override { return inner_->SetImageDrift(d); }
  bool SetHeightConstraint(const models::HeightConstraint& h) override {
    return inner_->SetHeightConstraint(h);
  }

  std::vector<double> cpu_ms;

 private:
  std::unique_ptr<control::Controller> inner_;
};

// The Ipopt MPC in closed loop on a shipped scenario (20 s, seed 1, untimed, so the solves are
// those of `follow_sim --duration 20 --set mpc.horizon=N`): the CPU time of the controller
// calls that solved, and the iteration and capped figures of the run.
// `converging`: apps/examples/mpc-ipopt-converging.yaml's settings (priced speed increments,
// s_V 30, the warm start re-simulated, latency compensation; the hessian argument is exact there).
// The height estimator's cost per solve (the window's Ceres solve, its covariance and the
// leverage-corrected noise), on the boxes and poses of one indoor run (3 px noise, a walker), fed
// through the estimator as the loop feeds it. Items = solves.
void BM_PersonHeightEstimatorIndoor(benchmark::State& state) {
  const sim::Scenario s = sim::LoadScenario("indoor", {"duration_s=20", "person.height_m=1.7"});
  auto servo = sim::MakeController("servo", s);
  std::stringstream csv;
  robot::WriteTraceCsv(sim::RunClosedLoop(s, *servo, sim::RunOptions{}).rows, csv);
  const std::vector<control::Observation> observations =
      robot::ReadTraceObservations(csv, "trace.csv");
  int solves = 0;
  for (auto _ : state) {
    control::estimation::PersonHeightEstimator estimator(s.controller.height);
    for (const control::Observation& o : observations) estimator.Update(o);
    solves += estimator.estimate().solves;
    benchmark::DoNotOptimize(estimator.estimate().height_m);
  }
  state.SetItemsProcessed(solves);
}
BENCHMARK(BM_PersonHeightEstimatorIndoor)->Unit(benchmark::kMillisecond);

void BM_IpoptScenario(benchmark::State& state, const char* scenario, const char* hessian,
                      bool converging = false) {
  const int horizon = static_cast<int>(state.range(0));
  std::vector<std::string> overrides = {"duration_s=20", "mpc.horizon=" + std::to_string(horizon),
                                        std::string("mpc.hessian=") + hessian};
  if (converging) {
    overrides.insert(overrides.end(),
                     {"controller.latency_compensation=true", "mpc.speed_increments=priced",
                      "mpc.weights.s_V_per_mps2=30", "mpc.resimulate_warm_start=true"});
  }
  const sim::Scenario s = sim::LoadScenario(scenario, overrides);
  std::vector<double> cpu_ms;
  sim::Metrics m;
  for (auto _ : state) {
    CpuTimedController c(sim::MakeController("mpc-ipopt", s, robot::Timing::kUntimed));
    const sim::RunResult r = sim::RunClosedLoop(s, c, sim::RunOptions{});
    cpu_ms.insert(cpu_ms.end(), c.cpu_ms.begin(), c.cpu_ms.end());
    m = r.metrics;
  }
  state.counters["cpu_p50_ms"] = Percentile(cpu_ms, 0.50);
  state.counters["cpu_p99_ms"] = Percentile(cpu_ms, 0.99);
  state.counters["iter_p50"] = m.solver_iterations_p50;
  state.counters["iter_p99"] = m.solver_iterations_p99;
  state.counters["capped_pct"] = 100.0 * m.capped_fraction;
  state.counters["solves"] = m.solves;
}
#define PANTILT_IPOPT_SCENARIO(name, scenario, hessian)                               \
  BENCHMARK_CAPTURE(BM_IpoptScenario, name, scenario, hessian)                        \
      ->Arg(10)->Arg(20)->Arg(40)->Iterations(1)->Unit(benchmark::kMillisecond)
PANTILT_IPOPT_SCENARIO(paper_circle_gn, "paper-circle", "gauss_newton");
PANTILT_IPOPT_SCENARIO(pan_limit_gn, "pan-limit", "gauss_newton");
PANTILT_IPOPT_SCENARIO(indoor_gn, "indoor", "gauss_newton");
PANTILT_IPOPT_SCENARIO(outdoor_gn, "outdoor", "gauss_newton");
PANTILT_IPOPT_SCENARIO(paper_circle_exact, "paper-circle", "exact");
PANTILT_IPOPT_SCENARIO(pan_limit_exact, "pan-limit", "exact");
PANTILT_IPOPT_SCENARIO(indoor_exact, "indoor", "exact");
PANTILT_IPOPT_SCENARIO(outdoor_exact, "outdoor", "exact");
#define PANTILT_IPOPT_CONVERGING(name, scenario)                                      \
  BENCHMARK_CAPTURE(BM_IpoptScenario, name, scenario, "exact", true)                  \
      ->Arg(10)->Arg(20)->Arg(40)->Iterations(1)->Unit(benchmark::kMillisecond)
PANTILT_IPOPT_CONVERGING(paper_circle_converging, "paper-circle");
PANTILT_IPOPT_CONVERGING(pan_limit_converging, "pan-limit");
PANTILT_IPOPT_CONVERGING(indoor_converging, "indoor");
PANTILT_IPOPT_CONVERGING(outdoor_converging, "outdoor");

}  // namespace

BENCHMARK_MAIN();
