// Closed-loop behaviour of the MPC controller on the deterministic harness, for both backends,
// and its fallback path under injected solver failure and deadline misses.
#include <cmath>
#include <limits>
#include <memory>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

#include "closed_loop_harness.h"
#include "pantilt/control/command_limiter.h"
#include "pantilt/control/mpc/mpc_controller.h"

namespace pantilt::control::mpc {
namespace {

using harness::ClosedLoopHarness;
using harness::TypicalStart;

MpcControllerOptions Options(MpcBackend backend, int horizon) {
  MpcControllerOptions o;
  o.problem.horizon = horizon;
  o.solver.backend = backend;
  // Tests assert behaviour, not speed: no deadline on this shared machine.
  o.solver.untimed = true;
  return o;
}

// Checks the hard limits of one command against the previous one.
void ExpectWithinHardLimits(const MpcProblem& p, const Command& prev, const Command& c) {
  const InputVec rate = MaxRates(p.limits);
  const InputVec step = MaxAccels(p.limits) * p.limits.control_period_s;
  const InputVec u(c.V_r_mps, c.omega_r_radps, c.omega_alpha_radps, c.omega_beta_radps);
  const InputVec up(prev.V_r_mps, prev.omega_r_radps, prev.omega_alpha_radps,
                    prev.omega_beta_radps);
  for (int j = 0; j < kNu; ++j) {
    ASSERT_TRUE(std::isfinite(u(j)));
    EXPECT_LE(std::abs(u(j)), rate(j) + 1e-12) << "axis " << j;
    EXPECT_LE(std::abs(u(j) - up(j)), step(j) + 1e-12) << "axis " << j;
  }
}

struct RunResult {
  StateVec final_state;
  long fallbacks = 0;
  double max_slack = 0.0;
};

RunResult RunClosedLoop(MpcController* c, ClosedLoopHarness* h, int steps) {
  RunResult r;
  Command prev;
  for (int i = 0; i < steps; ++i) {
    const Command cmd = c->Compute(h->Observe());
    ExpectWithinHardLimits(c->options().problem, prev, cmd);
    prev = cmd;
    h->Apply(cmd);
    r.max_slack = std::max(r.max_slack, c->stats().max_slack);
  }
  r.final_state = h->state();
  r.fallbacks = c->stats().fallbacks;
  return r;
}

class BackendTest : public ::testing::TestWithParam<MpcBackend> {};

// Static person, long horizon, small R: the errors go to zero as under the reference law,
// and the pan is brought back towards centre by the base (the c4 role).
TEST_P(BackendTest, StaticPersonConvergesLikeReferenceLaw) {
  MpcControllerOptions o = Options(GetParam(), 40);
  o.problem.weights.r_V_per_mps2 = 1e-3;
  o.problem.weights.r_omega_alpha_per_radps2 = 1e-3;
  o.problem.weights.r_omega_beta_per_radps2 = 1e-3;
  o.problem.weights.r_omega_r_per_radps2 = 1e-3;
  // Unconstrained in effect: limits far beyond what the transient needs.
  for (AxisLimits* a : {&o.problem.limits.base_speed, &o.problem.limits.base_yaw,
                        &o.problem.limits.pan, &o.problem.limits.tilt}) {
    a->max_rate = 20.0;
    a->max_accel = 400.0;
  }
  o.problem.fov_margin_u_px = 0.0;
  o.problem.fov_margin_v_px = 0.0;
  MpcController mpc(o);
  ClosedLoopHarness h(o.problem.model, TypicalStart(), o.problem.limits.control_period_s);
  const RunResult r = RunClosedLoop(&mpc, &h, 160);  // 4 s

  ServoLaw::Options ro;
  ro.model = o.problem.model;
  ServoLaw ref(ro);
  ClosedLoopHarness hr(o.problem.model, TypicalStart(), o.problem.limits.control_period_s);
  for (int i = 0; i < 160; ++i) hr.Apply(ref.Compute(hr.Observe()));

  for (int i = 0; i < 3; ++i) {
    EXPECT_LT(std::abs(r.final_state(i)), 3.0) << "error " << i;
    // At least as close to the goal as the reference law (K = 1/s) after the same time.
    EXPECT_LT(std::abs(r.final_state(i)), std::abs(hr.state()(i)) + 1.0) << "error " << i;
  }
  EXPECT_LT(std::abs(r.final_state(3)), 0.8 * std::abs(TypicalStart()(3)));
  EXPECT_EQ(r.fallbacks, 0);
  EXPECT_LT(r.max_slack, 1e-3);
}

// Pan-limit stress: the person drifts the image at 250 px/s and the pan may turn only
// +-0.5 rad. The MPC turns the base in time and keeps the person in view at every step, with
// the hard limits held and the slack bounded; the reference law under the same limit layer
// runs the pan into its stop and loses the person.
TEST_P(BackendTest, PanLimitStressKeepsPersonInViewWhereReferenceLosesThem) {
  const Eigen::Vector3d drift(250.0, 10.0, 5.0);
  for (int horizon : {10, 20}) {
    MpcControllerOptions o = Options(GetParam(), horizon);
    o.problem.limits.pan_min_rad = -0.5;
    o.problem.limits.pan_max_rad = 0.5;
    MpcController mpc(o);
    ClosedLoopHarness h(o.problem.model, TypicalStart(), o.problem.limits.control_period_s);
    h.set_drift(drift);
    mpc.SetImageDrift(drift);
    const double half_width = 0.5 * o.problem.model.camera.width_px;
    Command prev;
    double max_slack = 0.0, max_abs_e_u = 0.0, max_abs_alpha = 0.0;
    for (int i = 0; i < 80; ++i) {
      const Command cmd = mpc.Compute(h.Observe());
      ExpectWithinHardLimits(o.problem, prev, cmd);
      prev = cmd;
      h.Apply(cmd);
      max_slack = std::max(max_slack, mpc.stats().max_slack);
      max_abs_e_u = std::max(max_abs_e_u, std::abs(h.state()(0)));
      max_abs_alpha = std::max(max_abs_alpha, std::abs(h.state()(3)));
    }
    EXPECT_LT(max_slack, 1.0) << "N = " << horizon;
    EXPECT_LT(max_abs_e_u, half_width - o.problem.fov_margin_u_px) << "N = " << horizon;
    EXPECT_LT(max_abs_alpha, 0.5 + 0.01) << "N = " << horizon;
    EXPECT_EQ(mpc.stats().fallbacks, 0) << "N = " << horizon;

    ServoLaw::Options ro;
    ro.model = o.problem.model;
    SafeController reference(std::make_unique<ServoLaw>(ro), o.problem.limits,
                             o.problem.model.camera);
    ClosedLoopHarness hr(o.problem.model, TypicalStart(), o.problem.limits.control_period_s);
    hr.set_drift(drift);
    int out_of_view = 0;
    for (int i = 0; i < 80; ++i) {
      hr.Apply(reference.Compute(hr.Observe()));
      out_of_view += std::abs(hr.state()(0)) > half_width ? 1 : 0;
    }
    EXPECT_GT(out_of_view, 0);
  }
}

TEST_P(BackendTest, HostileObservationsGiveFiniteLimitedCommands) {
  MpcControllerOptions o = Options(GetParam(), 10);
  MpcController mpc(o);
  ClosedLoopHarness h(o.problem.model, TypicalStart(), o.problem.limits.control_period_s);
  Command prev;
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  for (int i = 0; i < 30; ++i) {
    Observation obs = h.Observe();
    switch (i % 6) {
      case 1: obs.u_px = nan; break;
      case 2: obs.v2_px = obs.v_px + 10.0; break;  // inverted box
      case 3: obs.valid = false; obs.u_px = nan; break;
      case 4: obs.beta_rad = inf; break;
      case 5: obs.v_px = 1e9; obs.v2_px = -1e9; break;  // absurd but "valid"
      default: break;
    }
    const Command cmd = mpc.Compute(obs);
    ExpectWithinHardLimits(o.problem, prev, cmd);
    prev = cmd;
    h.Apply(cmd);
  }
  EXPECT_GT(mpc.stats().fallbacks, 0);
}

INSTANTIATE_TEST_SUITE_P(Backends, BackendTest,
                         ::testing::Values(MpcBackend::kIpopt, MpcBackend::kCeres),
                         [](const auto& info) {
                           return info.param == MpcBackend::kIpopt ? "Ipopt" : "Ceres";
                         });

// Wraps a real solver; fails or reports a missed deadline on chosen calls.
class FaultySolver final : public MpcSolver {
 public:
  FaultySolver(std::unique_ptr<MpcSolver> inner, SolveStatus fault, int first_fault)
      : inner_(std::move(inner)), fault_(fault), first_fault_(first_fault) {}
  MpcSolution Solve(const MpcInput& in) override {
    MpcSolution s = inner_->Solve(in);
    if (calls_++ >= first_fault_) s.status = fault_;
    return s;
  }
  void Reset() override { inner_->Reset(); }
  std::string name() const override { return "faulty"; }
  const MpcProblem& problem() const override { return inner_->problem(); }

 private:
  std::unique_ptr<MpcSolver> inner_;
  SolveStatus fault_;
  int first_fault_;
  int calls_ = 0;
};

// A stage (50 ms) is two control periods: the warm start must move the previous plan by the
// time that passed, not by a whole stage. In steady tracking each solve then starts at the
// optimum of the last one and converges in one Ipopt iteration.
TEST(MpcWarmStart, SteadyTrackingNeedsOneIpoptIteration) {
  MpcControllerOptions o = Options(MpcBackend::kIpopt, 20);
  MpcController mpc(o);
  ClosedLoopHarness h(o.problem.model, TypicalStart(), o.problem.limits.control_period_s);
  const Eigen::Vector3d drift(20.0, 4.0, 1.0);
  h.set_drift(drift);
  mpc.SetImageDrift(drift);
  int worst_steady_iterations = 0;
  for (int i = 0; i < 160; ++i) {
    h.Apply(mpc.Compute(h.Observe()));
    ASSERT_EQ(mpc.stats().fallback, FallbackKind::kNone) << "step " << i;
    if (i >= 80) worst_steady_iterations = std::max(worst_steady_iterations, mpc.stats().iterations);
  }
  EXPECT_LE(worst_steady_iterations, 1);  // 2 with a whole-stage shift
}

TEST(MpcFallback, FailureUsesShiftedPlanThenReferenceLaw) {
  for (SolveStatus fault : {SolveStatus::kFailed, SolveStatus::kDeadline}) {
    MpcControllerOptions o = Options(MpcBackend::kIpopt, 10);
    MpcController mpc(o, std::make_unique<FaultySolver>(
                             MakeMpcSolver(o.problem, o.solver), fault, /*first_fault=*/5));
    ClosedLoopHarness h(o.problem.model, TypicalStart(), o.problem.limits.control_period_s);
    Command prev;
    bool saw_plan = false, saw_reference = false;
    for (int i = 0; i < 30; ++i) {
      const Command cmd = mpc.Compute(h.Observe());
      ExpectWithinHardLimits(o.problem, prev, cmd);
      prev = cmd;
      h.Apply(cmd);
      if (i < 5) {
        EXPECT_EQ(mpc.stats().fallback, FallbackKind::kNone);
        EXPECT_FALSE(mpc.diagnostics().fallback);
      } else {
        EXPECT_TRUE(mpc.diagnostics().fallback);
        EXPECT_EQ(mpc.stats().status, fault);
        saw_plan |= mpc.stats().fallback == FallbackKind::kShiftedPlan;
        saw_reference |= mpc.stats().fallback == FallbackKind::kReferenceLaw;
      }
    }
    // The 10-stage plan covers 0.5 s = 20 periods, then the reference law takes over.
    EXPECT_TRUE(saw_plan);
    EXPECT_TRUE(saw_reference);
    EXPECT_EQ(mpc.stats().fallbacks, 25);
  }
}

// A real deadline: Ipopt's callback stops at the first iteration when the budget is spent.
TEST(MpcFallback, IpoptDeadlineTakesFallback) {
  MpcControllerOptions o = Options(MpcBackend::kIpopt, 20);
  o.solver.untimed = false;
  o.solver.deadline_s = 1e-9;
  o.solver.cold_start_deadline_s = 1e-9;
  MpcController mpc(o);
  ClosedLoopHarness h(o.problem.model, TypicalStart(), o.problem.limits.control_period_s);
  const Command cmd = mpc.Compute(h.Observe());
  EXPECT_EQ(mpc.stats().status, SolveStatus::kDeadline);
  EXPECT_EQ(mpc.stats().fallback, FallbackKind::kReferenceLaw);
  ExpectWithinHardLimits(o.problem, Command{}, cmd);
}

TEST(MpcFallback, CeresDeadlineTakesFallback) {
  MpcControllerOptions o = Options(MpcBackend::kCeres, 20);
  o.solver.untimed = false;
  o.solver.deadline_s = 1e-9;
  o.solver.cold_start_deadline_s = 1e-9;
  MpcController mpc(o);
  ClosedLoopHarness h(o.problem.model, TypicalStart(), o.problem.limits.control_period_s);
  mpc.Compute(h.Observe());
  EXPECT_EQ(mpc.stats().status, SolveStatus::kDeadline);
  EXPECT_TRUE(mpc.diagnostics().fallback);
}

// The first solve after construction or Reset() runs under its own (cold-start) budget, every
// later one under deadline_s: with a deadline no solve can meet and a generous cold budget the
// first solve finishes and the second misses, for both backends.
TEST(MpcFallback, TheColdStartHasItsOwnBudget) {
  for (const MpcBackend backend : {MpcBackend::kIpopt, MpcBackend::kCeres}) {
    MpcControllerOptions o = Options(backend, 20);
    o.solver.untimed = false;
    o.solver.deadline_s = 1e-9;
    o.solver.cold_start_deadline_s = 10.0;
    MpcController mpc(o);
    ClosedLoopHarness h(o.problem.model, TypicalStart(), o.problem.limits.control_period_s);
    for (int round = 0; round < 2; ++round) {
      Command cmd = mpc.Compute(h.Observe());
      EXPECT_NE(mpc.stats().status, SolveStatus::kDeadline) << "round " << round;
      EXPECT_FALSE(mpc.diagnostics().fallback) << "round " << round;
      h.Apply(cmd);
      cmd = mpc.Compute(h.Observe());
      EXPECT_EQ(mpc.stats().status, SolveStatus::kDeadline) << "round " << round;
      EXPECT_TRUE(mpc.diagnostics().fallback) << "round " << round;
      mpc.Reset();
    }
  }
  MpcSolverOptions defaults;
  EXPECT_DOUBLE_EQ(EffectiveDeadline_s(defaults, 0.025, /*cold_start=*/true),
                   kColdStartDeadlinePeriods * 0.025);
  defaults.untimed = true;
  EXPECT_DOUBLE_EQ(EffectiveDeadline_s(defaults, 0.025, /*cold_start=*/true), 1e6);
  defaults = MpcSolverOptions{};
  defaults.cold_start_deadline_s = -1.0;
  EXPECT_FALSE(defaults.IsValid(nullptr));
}

TEST(MpcOptions, InvalidOptionsThrow) {
  MpcControllerOptions o;
  o.problem.horizon = 0;
  EXPECT_THROW(MpcController{o}, std::invalid_argument);
  o = MpcControllerOptions{};
  o.problem.weights.q_e_u_per_px2 = -1.0;
  std::string why;
  EXPECT_FALSE(o.IsValid(&why));
  EXPECT_FALSE(why.empty());
  o = MpcControllerOptions{};
  o.solver.deadline_s = -1.0;
  EXPECT_THROW(MpcController{o}, std::invalid_argument);
  EXPECT_TRUE(MpcControllerOptions{}.IsValid(nullptr));
}

// The deadline fits the control period: derived from it by default, a given one no longer
// than it (unless untimed); a stage is a whole number of periods.
TEST(MpcOptions, TimingIsCheckedAgainstTheControlPeriod) {
  MpcControllerOptions o;
  const double period = o.problem.limits.control_period_s;
  EXPECT_DOUBLE_EQ(EffectiveDeadline_s(o.solver, period), kDeadlineShareOfPeriod * period);
  o.solver.deadline_s = period;
  EXPECT_TRUE(o.IsValid(nullptr));
  o.solver.deadline_s = 1.2 * period;
  std::string why;
  EXPECT_FALSE(o.IsValid(&why));
  EXPECT_NE(why.find("deadline_s"), std::string::npos) << why;
  EXPECT_THROW(MakeIpoptSolver(o.problem, o.solver), std::invalid_argument);
  EXPECT_THROW(MakeCeresSolver(o.problem, o.solver), std::invalid_argument);
  o.solver.untimed = true;
  EXPECT_TRUE(o.IsValid(nullptr));
  EXPECT_GE(EffectiveDeadline_s(o.solver, period), 1e3);

  o = MpcControllerOptions{};
  o.problem.limits.control_period_s = 0.02;  // 50 Hz: 0.05 s is 2.5 periods
  EXPECT_FALSE(o.IsValid(&why));
  EXPECT_NE(why.find("dt_s"), std::string::npos) << why;
  o.problem.dt_s = 0.04;
  EXPECT_TRUE(o.IsValid(&why)) << why;
  o.problem.dt_s = 0.01;  // shorter than a period
  EXPECT_FALSE(o.IsValid(nullptr));
}

// N = 10, 20, 40 all give a usable plan from a cold start with both backends. The cold start
// does not converge within the iteration caps (Ipopt 5, Ceres 4 LM steps): its status is
// "capped" (it read "acceptable" before capped had its own status), and its iterate is used.
TEST(MpcHorizons, AllHorizonsSolve) {
  for (MpcBackend b : {MpcBackend::kIpopt, MpcBackend::kCeres}) {
    for (int n : {10, 20, 40}) {
      MpcControllerOptions o = Options(b, n);
      MpcController mpc(o);
      ClosedLoopHarness h(o.problem.model, TypicalStart(), o.problem.limits.control_period_s);
      mpc.Compute(h.Observe());
      EXPECT_TRUE(mpc.stats().status == SolveStatus::kSolved ||
                  mpc.stats().status == SolveStatus::kAcceptable ||
                  mpc.stats().status == SolveStatus::kCapped)
          << ToString(mpc.stats().status) << " N = " << n;
      EXPECT_EQ(mpc.stats().fallback, FallbackKind::kNone) << " N = " << n;
      EXPECT_EQ(static_cast<int>(mpc.last_plan().inputs.size()), n);
    }
  }
}

}  // namespace
}  // namespace pantilt::control::mpc

namespace pantilt::control::mpc {
namespace {

// Starts 10 px beyond the field-of-view margin: the soft constraint is violated at first, the
// slack never grows beyond the initial violation, and it is gone once the image is re-centred.
TEST(MpcSlack, SlackBoundedByInitialViolationAndVanishes) {
  for (MpcBackend b : {MpcBackend::kIpopt, MpcBackend::kCeres}) {
    MpcControllerOptions o = Options(b, 20);
    StateVec x0 = harness::TypicalStart();
    const double bound = 0.5 * o.problem.model.camera.width_px - o.problem.fov_margin_u_px;
    x0(0) = bound + 10.0;
    MpcController mpc(o);
    harness::ClosedLoopHarness h(o.problem.model, x0, o.problem.limits.control_period_s);
    double first_slack = 0.0, max_slack = 0.0;
    for (int i = 0; i < 60; ++i) {
      h.Apply(mpc.Compute(h.Observe()));
      if (i == 0) first_slack = mpc.stats().max_slack;
      max_slack = std::max(max_slack, mpc.stats().max_slack);
    }
    EXPECT_GT(first_slack, 0.0);  // the plan starts at x_1, already partly back inside
    EXPECT_LE(max_slack, 10.0 + 1e-6);
    EXPECT_LT(mpc.stats().max_slack, 1e-6);
  }
}

// Two controllers solving with Ipopt concurrently give exactly what each gives alone: the
// process-wide lock keeps sequential MUMPS from being entered twice.
TEST(MpcThreads, ConcurrentIpoptSolvesMatchSequentialOnes) {
  const MpcControllerOptions o = Options(MpcBackend::kIpopt, 10);
  auto run = [&o](std::vector<Command>* out) {
    MpcController mpc(o);
    harness::ClosedLoopHarness h(o.problem.model, harness::TypicalStart(),
                                 o.problem.limits.control_period_s);
    for (int i = 0; i < 8; ++i) {
      out->push_back(mpc.Compute(h.Observe()));
      h.Apply(out->back());
    }
  };
  std::vector<Command> alone, a, b;
  run(&alone);
  std::thread ta(run, &a), tb(run, &b);
  ta.join();
  tb.join();
  ASSERT_EQ(a.size(), alone.size());
  ASSERT_EQ(b.size(), alone.size());
  for (size_t i = 0; i < alone.size(); ++i) {
    EXPECT_EQ(a[i].omega_alpha_radps, alone[i].omega_alpha_radps);
    EXPECT_EQ(b[i].omega_alpha_radps, alone[i].omega_alpha_radps);
    EXPECT_EQ(b[i].V_r_mps, alone[i].V_r_mps);
  }
}

}  // namespace
}  // namespace pantilt::control::mpc
