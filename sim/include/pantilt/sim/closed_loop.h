// One closed-loop run: simulator + controller, recorded step by step, with its metrics.
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <iosfwd>
#include <limits>
#include <string>
#include <vector>

#include "pantilt/control/controller.h"
#include "pantilt/robot/trace.h"
#include "pantilt/sim/actuation.h"
#include "pantilt/sim/vision_sensor.h"
#include "pantilt/sim/scenario.h"

namespace pantilt::sim {

using robot::ObservedTraceRow;
using robot::TraceRow;
using robot::WriteTraceCsv;

struct Metrics {
  double settle_s = 0.0;
  int steps = 0;
  // From the exact projections at in-image steps after settle_s (hidden or not: the error is
  // defined while the person is in the image): what the robot achieved, not
  // what a noisy sensor claimed. NaN (null in summary.json) when no such step exists: a run
  // shorter than settle_s, or one that never saw the person, has no tracking error to report.
  double rms_e_u_px = std::numeric_limits<double>::quiet_NaN();
  double rms_e_v_px = std::numeric_limits<double>::quiet_NaN();
  double rms_e_h_px = std::numeric_limits<double>::quiet_NaN();  // h - H
  // Steps with `visible` (in the image and not hidden), whole run; NaN: no step.
  double visible_fraction = std::numeric_limits<double>::quiet_NaN();
  double max_abs_alpha_rad = 0.0;
  // Steps whose command breaks a hard limit: a rate beyond its limit, a non-finite value, or a
  // joint-limit violation.
  int limit_violations = 0;
  // Steps whose pan or tilt rate, held one control period from the encoder reading the
  // controller had, ends more than one encoder tick past a joint limit (or moves a joint
  // whose reading is not finite).
  int joint_limit_violations = 0;
  // Steps after whose command a joint rested on its hard stop (motor model's position limit;
  // hardware in the loop: at or past the rig's limit). Physics, reported apart from the
  // commands: the limit layer is meant to stop short of the stop.
  int hard_stop_steps = 0;
  int fallback_steps = 0;
  int lost_steps = 0;
  // The lost-person time split three ways, and the re-acquisition times (lost_accounting.h).
  int no_box_in_view_steps = 0;
  int out_of_image_steps = 0;
  int out_of_reach_steps = 0;
  std::vector<double> reacquire_s;
  int reacquire_missed = 0;
  int refused_boxes = 0;  // boxes the re-acquisition gate refused (far from the prediction)
  double control_effort = 0.0;    // mean of V^2 + omega_r^2 + omega_alpha^2 + omega_beta^2
  // Height estimation (NaN when off). Applied: the height behind the controller's lambdas; raw:
  // the estimator's latest solve. within_5pct: from when on the applied height stays within 5 %
  // of the truth (NaN if it never settles there). confident: first step the estimator was
  // confident. covered: fraction of the steps from then on whose raw error is below 2 reported
  // standard deviations (NaN when never confident).
  double person_height_applied_m = std::numeric_limits<double>::quiet_NaN();
  double person_height_raw_m = std::numeric_limits<double>::quiet_NaN();
  double height_within_5pct_s = std::numeric_limits<double>::quiet_NaN();
  double height_confident_s = std::numeric_limits<double>::quiet_NaN();
  double height_covered_fraction = std::numeric_limits<double>::quiet_NaN();
  bool timed = false;             // solve times were measured (else the solve_ms_* are unset)
  double solve_ms_p50 = 0.0;
  double solve_ms_p99 = 0.0;
  double solve_ms_max = 0.0;
};

struct RunResult {
  std::vector<TraceRow> rows;
  Metrics metrics;
};

struct RunOptions {
  std::uint64_t seed = 1;
  // Where the commands go; null: the scenario's motor models (the pure simulation).
  std::function<std::unique_ptr<Actuation>(const Scenario&)> make_actuation;
  VisionOptions vision;  // for sensor.model == vision
  // Wall-clock timing of each controller call. Off by default: timings differ run to run, and
  // the outputs of an untimed run are byte-identical for the same arguments.
  bool measure_time = false;
  // Called after each control step with the simulated time, for a progress display.
  std::function<void(double t_s)> on_step;
};

RunResult RunClosedLoop(const Scenario& scenario, control::Controller& controller,
                        const RunOptions& options);

Metrics ComputeMetrics(const Scenario& scenario, const std::vector<TraceRow>& rows, bool timed);

// summary.json: scenario, controller, seed, controller_params, camera, heights and metrics.
std::string SummaryJson(const Scenario& scenario, const control::Controller& controller,
                        std::uint64_t seed, const Metrics& metrics);

}  // namespace pantilt::sim
