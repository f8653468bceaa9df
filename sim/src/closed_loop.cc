#include "pantilt/sim/closed_loop.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <limits>
#include <ostream>

#include <nlohmann/json.hpp>

#include "pantilt/sim/lost_accounting.h"
#include "pantilt/sim/simulator.h"

namespace pantilt::sim {
namespace {

TraceRow MakeRow(const Simulator& sim, const Scenario& s, const control::Observation& obs,
                 const control::Command& cmd, double solve_ms, const control::Diagnostics& d) {
  const WorldState& w = sim.state();
  TraceRow r = ObservedTraceRow(s, obs, cmd, d, solve_ms);
  r.true_u_px = w.target.image.u_px;
  r.true_v_px = w.target.image.v_px;
  r.true_v2_px = w.target.image.v2_px;
  r.in_image = w.target.in_image;
  r.visible = w.target.visible;
  r.alpha_rad = w.rig.alpha_rad;
  r.beta_rad = w.rig.beta_rad;
  r.robot_x_m = w.rig.x_m;
  r.robot_y_m = w.rig.y_m;
  r.robot_theta_rad = w.rig.theta_rad;
  r.human_x_m = w.people_m.front().x();
  r.human_y_m = w.people_m.front().y();
  r.others_m.assign(w.people_m.begin() + 1, w.people_m.end());
  return r;
}

double Percentile(std::vector<double> v, double p) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  const double rank = p * static_cast<double>(v.size() - 1);
  const auto lo = static_cast<std::size_t>(std::floor(rank));
  const std::size_t hi = std::min(lo + 1, v.size() - 1);
  return v[lo] + (rank - static_cast<double>(lo)) * (v[hi] - v[lo]);
}

constexpr double kRoundingTol = 1e-9;

bool RateBeyondLimits(const control::Command& c, const control::CommandLimits& l) {
  return std::abs(c.V_r_mps) > l.base_speed.max_rate + kRoundingTol ||
         std::abs(c.omega_r_radps) > l.base_yaw.max_rate + kRoundingTol ||
         std::abs(c.omega_alpha_radps) > l.pan.max_rate + kRoundingTol ||
         std::abs(c.omega_beta_radps) > l.tilt.max_rate + kRoundingTol ||
         !std::isfinite(c.V_r_mps) || !std::isfinite(c.omega_r_radps) ||
         !std::isfinite(c.omega_alpha_radps) || !std::isfinite(c.omega_beta_radps);
}

// What the controller and the limit layer asked of the joint, not where the motor's hard stop
// left it: a rate that, held for one control period from the reading the controller had, moves
// the joint past a limit. One encoder tick of slack, since the reading is rounded to a tick.
// With no reading the joint must stand still (the limit layer's promise).
bool JointCommandBeyond(double read_rad, double rate_radps, double min_rad, double max_rad,
                        double period_s, double tick_rad) {
  if (!std::isfinite(read_rad)) return rate_radps != 0.0;
  const double reached_rad = read_rad + rate_radps * period_s;
  const double slack_rad = std::max(tick_rad, kRoundingTol);
  return (rate_radps > 0.0 && reached_rad > max_rad + slack_rad) ||
         (rate_radps < 0.0 && reached_rad < min_rad - slack_rad);
}

bool JointLimitBreached(const Scenario& s, const TraceRow& r, const control::CommandLimits& l) {
  const double dt = l.control_period_s;
  return JointCommandBeyond(r.alpha_read_rad, r.command.omega_alpha_radps, l.pan_min_rad,
                            l.pan_max_rad, dt, s.rig.pan.encoder_resolution) ||
         JointCommandBeyond(r.beta_read_rad, r.command.omega_beta_radps, l.tilt_min_rad,
                            l.tilt_max_rad, dt, s.rig.tilt.encoder_resolution);
}

}  // namespace

RunResult RunClosedLoop(const Scenario& scenario, control::Controller& controller,
                        const RunOptions& options) {
  Simulator sim(scenario, options.seed,
                options.make_actuation ? options.make_actuation(scenario) : nullptr,
                options.vision);
  controller.Reset();
  RunResult result;
  result.rows.reserve(static_cast<std::size_t>(scenario.duration_s * scenario.control_hz) + 2);
  while (!sim.Done()) {
    const control::Observation obs = sim.Observe();
    double solve_ms = 0.0;
    control::Command cmd;
    if (options.measure_time) {
      const auto t0 = std::chrono::steady_clock::now();
      cmd = controller.Compute(obs);
      const auto t1 = std::chrono::steady_clock::now();
      solve_ms = std::chrono::duration<double, std::milli>(t1 - t0).count();
    } else {
      cmd = controller.Compute(obs);
    }
    sim.Apply(cmd);
    result.rows.push_back(MakeRow(sim, scenario, obs, cmd, solve_ms, controller.diagnostics()));
    sim.StepControlPeriod();
    result.rows.back().at_hard_stop = sim.hit_hard_stop();
    if (options.on_step) options.on_step(result.rows.back().t_s);
  }
  result.metrics = ComputeMetrics(scenario, result.rows, options.measure_time);
  return result;
}

namespace {

void HeightEstimationMetrics(double truth_m, const std::vector<TraceRow>& rows, Metrics* m) {
  if (rows.empty() || !std::isfinite(rows.back().diagnostics.height_estimate_m)) return;
  m->person_height_raw_m = rows.back().diagnostics.height_estimate_m;
  m->person_height_applied_m = rows.back().diagnostics.height_applied_m;
  for (auto it = rows.rbegin(); it != rows.rend(); ++it) {
    const double h = it->diagnostics.height_applied_m;
    if (!(std::abs(h - truth_m) <= 0.05 * truth_m)) break;
    m->height_within_5pct_s = it->t_s;
  }
  int after = 0, covered = 0;
  for (const TraceRow& r : rows) {
    const control::Diagnostics& d = r.diagnostics;
    if (after == 0 && !d.height_confident) continue;
    if (after == 0) m->height_confident_s = r.t_s;
    ++after;
    covered += std::abs(d.height_estimate_m - truth_m) < 2.0 * d.height_std_m ? 1 : 0;
  }
  if (after > 0) m->height_covered_fraction = static_cast<double>(covered) / after;
}

// The three-way split as step counts and shares of the run, and the re-acquisition summary;
// shares and times are null when there is nothing to divide by or no sample.
void LostMetricsJson(const Metrics& m, nlohmann::ordered_json* metrics) {
  const double steps = static_cast<double>(m.steps);
  auto share = [&](int n) {
    return steps > 0 ? nlohmann::ordered_json(n / steps) : nlohmann::ordered_json(nullptr);
  };
  auto time = [](double x) {
    return std::isfinite(x) ? nlohmann::ordered_json(x) : nlohmann::ordered_json(nullptr);
  };
  auto& j = *metrics;
  j["lost_fraction"] = share(m.lost_steps);
  j["no_box_in_view_steps"] = m.no_box_in_view_steps;
  j["out_of_image_steps"] = m.out_of_image_steps;
  j["out_of_reach_steps"] = m.out_of_reach_steps;
  j["no_box_in_view_fraction"] = share(m.no_box_in_view_steps);
  j["out_of_image_fraction"] = share(m.out_of_image_steps);
  j["out_of_reach_fraction"] = share(m.out_of_reach_steps);
  j["reacquisitions"] = m.reacquire_s.size();
  j["reacquire_missed"] = m.reacquire_missed;
  j["refused_boxes"] = m.refused_boxes;
  j["reacquire_s_median"] = time(Median(m.reacquire_s));
  j["reacquire_s_max"] =
      time(m.reacquire_s.empty() ? std::nan("")
                                 : *std::max_element(m.reacquire_s.begin(), m.reacquire_s.end()));
}

}  // namespace

Metrics ComputeMetrics(const Scenario& s, const std::vector<TraceRow>& rows, bool timed) {
  Metrics m;
  m.settle_s = s.settle_s;
  m.steps = static_cast<int>(rows.size());
  m.timed = timed;
  const control::CommandLimits limits = CommandLimitsFor(s);
  double se_u = 0, se_v = 0, se_h = 0, effort = 0;
  int settled_in_image = 0, visible = 0;
  std::vector<double> solve;
  std::vector<double> iterations;
  int capped = 0;
  for (const TraceRow& r : rows) {
    if (!r.diagnostics.solver_status.empty()) {
      iterations.push_back(r.diagnostics.iterations);
      capped += r.diagnostics.solver_status == "capped" ? 1 : 0;
    }
    const auto& c = r.command;
    effort += c.V_r_mps * c.V_r_mps + c.omega_r_radps * c.omega_r_radps +
              c.omega_alpha_radps * c.omega_alpha_radps + c.omega_beta_radps * c.omega_beta_radps;
    m.max_abs_alpha_rad = std::max(m.max_abs_alpha_rad, std::abs(r.alpha_rad));
    const bool joint_breach = JointLimitBreached(s, r, limits);
    m.joint_limit_violations += joint_breach ? 1 : 0;
    m.limit_violations += joint_breach || RateBeyondLimits(c, limits) ? 1 : 0;
    m.hard_stop_steps += r.at_hard_stop ? 1 : 0;
    m.fallback_steps += r.diagnostics.fallback ? 1 : 0;
    m.lost_steps += r.diagnostics.target_lost ? 1 : 0;
    solve.push_back(r.solve_ms);
    visible += r.visible ? 1 : 0;
    // The image error is defined while the person is in the image, hidden or not.
    if (!r.in_image || r.t_s < s.settle_s) continue;
    ++settled_in_image;
    const double e_u = r.true_u_px - s.camera.cx_px;
    const double e_v = r.true_v_px - s.camera.cy_px;
    const double e_h = r.true_v_px - r.true_v2_px - s.H_px;
    se_u += e_u * e_u;
    se_v += e_v * e_v;
    se_h += e_h * e_h;
  }
  HeightEstimationMetrics(s.person.body.height_m, rows, &m);
  const LostAccounting lost = AccountLostTime(s, rows);
  m.no_box_in_view_steps = lost.no_box_in_view_steps;
  m.out_of_image_steps = lost.out_of_image_steps;
  m.out_of_reach_steps = lost.out_of_reach_steps;
  m.reacquire_s = lost.reacquire_s;
  m.reacquire_missed = lost.reacquire_missed;
  m.refused_boxes = lost.refused_boxes;
  if (!rows.empty()) {
    m.visible_fraction = static_cast<double>(visible) / static_cast<double>(rows.size());
    m.control_effort = effort / static_cast<double>(rows.size());
  }
  if (settled_in_image > 0) {
    m.rms_e_u_px = std::sqrt(se_u / settled_in_image);
    m.rms_e_v_px = std::sqrt(se_v / settled_in_image);
    m.rms_e_h_px = std::sqrt(se_h / settled_in_image);
  }
  m.solves = static_cast<int>(iterations.size());
  if (!iterations.empty()) {
    m.solver_iterations_p50 = Percentile(iterations, 0.50);
    m.solver_iterations_p99 = Percentile(iterations, 0.99);
    m.capped_fraction = static_cast<double>(capped) / static_cast<double>(iterations.size());
  }
  if (timed) {
    m.solve_ms_p50 = Percentile(solve, 0.50);
    m.solve_ms_p99 = Percentile(solve, 0.99);
    m.solve_ms_max = solve.empty() ? 0.0 : *std::max_element(solve.begin(), solve.end());
  }
  return m;
}

std::string SummaryJson(const Scenario& s, const control::Controller& controller,
                        std::uint64_t seed, const Metrics& m) {
  nlohmann::ordered_json j;
  j["scenario"] = s.name;
  j["scenario_file"] = s.source;
  j["controller"] = controller.name();
  j["seed"] = seed;
  j["duration_s"] = s.duration_s;
  j["control_hz"] = s.control_hz;
  j["sensor"] = s.sensor.model == SensorModel::kIdeal   ? "ideal"
                : s.sensor.model == SensorModel::kNoisy ? "noisy"
                                                        : "vision";
  nlohmann::ordered_json params;
  for (const auto& [key, value] : controller.Parameters()) params[key] = value;
  j["controller_params"] = params;
  j["camera"] = {{"fx_px", s.camera.fx_px},       {"fy_px", s.camera.fy_px},
                 {"cx_px", s.camera.cx_px},       {"cy_px", s.camera.cy_px},
                 {"width_px", s.camera.width_px}, {"height_px", s.camera.height_px},
                 {"mount_height_m", s.rig.mount_height_m}};
  // Only a mount with offsets says so: a run on the paper's rig writes what it always wrote.
  const models::MountOffsets& offsets = s.rig.mount_offsets;
  if (!offsets.IsZero()) {
    j["camera"]["mount_offsets"] = {{"pan_axis_forward_m", offsets.pan_axis_forward_m},
                                    {"pan_axis_left_m", offsets.pan_axis_left_m},
                                    {"optical_forward_m", offsets.optical_forward_m},
                                    {"optical_up_m", offsets.optical_up_m}};
  }
  // What a plot of the run needs to draw besides the trace: the hard limits and the world.
  const control::CommandLimits limits = CommandLimitsFor(s);
  j["limits"] = {{"pan_min_rad", limits.pan_min_rad},
                 {"pan_max_rad", limits.pan_max_rad},
                 {"tilt_min_rad", limits.tilt_min_rad},
                 {"tilt_max_rad", limits.tilt_max_rad},
                 {"max_speed_mps", limits.base_speed.max_rate},
                 {"max_yaw_rate_radps", limits.base_yaw.max_rate},
                 {"max_pan_rate_radps", limits.pan.max_rate},
                 {"max_tilt_rate_radps", limits.tilt.max_rate}};
  nlohmann::ordered_json occluders = nlohmann::ordered_json::array();
  for (const WorldOccluder& o : s.occluders) {
    occluders.push_back({{"center_m", {o.center_m.x(), o.center_m.y()}},
                         {"size_m", {o.size_m.x(), o.size_m.y()}},
                         {"height_m", o.height_m},
                         {"yaw_rad", o.yaw_rad},
                         {"color_rgb", o.color_rgb}});
  }
  nlohmann::ordered_json others = nlohmann::ordered_json::array();
  for (const PersonSpec& p : s.others) others.push_back({{"height_m", p.body.height_m}});
  j["world"] = {{"room",
                 {{"center_m", {s.room.center_m.x(), s.room.center_m.y()}},
                  {"size_m", {s.room.size_m.x(), s.room.size_m.y()}},
                  {"wall_height_m", s.room.wall_height_m}}},
                {"occluders", occluders},
                {"others", others},
                {"occlusions_s", s.sensor.occlusions_s}};
  // Only when set, as mount_offsets: a run on a calibrated rig writes what it always wrote.
  if (s.tilt_zero_error_rad != 0.0) j["world"]["tilt_zero_error_rad"] = s.tilt_zero_error_rad;
  j["human_height_m"] = s.person.body.height_m;
  j["assumed_human_height_m"] = s.controller.assumed_person_height_m;
  j["H_px"] = s.H_px;
  auto number_or_null = [](double x) {
    return std::isfinite(x) ? nlohmann::ordered_json(x) : nlohmann::ordered_json(nullptr);
  };
  j["person_height_true_m"] = s.person.body.height_m;
  j["person_height_applied_m"] = number_or_null(m.person_height_applied_m);
  j["person_height_raw_estimate_m"] = number_or_null(m.person_height_raw_m);
  j["person_height_within_5pct_s"] = number_or_null(m.height_within_5pct_s);
  j["person_height_confident_s"] = number_or_null(m.height_confident_s);
  j["person_height_covered_fraction"] = number_or_null(m.height_covered_fraction);
  nlohmann::ordered_json metrics = {{"settle_s", m.settle_s},
                                    {"rms_e_u_px", number_or_null(m.rms_e_u_px)},
                                    {"rms_e_v_px", number_or_null(m.rms_e_v_px)},
                                    {"rms_e_h_px", number_or_null(m.rms_e_h_px)},
                                    {"visible_fraction", number_or_null(m.visible_fraction)},
                                    {"max_abs_alpha_rad", m.max_abs_alpha_rad},
                                    {"limit_violations", m.limit_violations},
                                    {"joint_limit_violations", m.joint_limit_violations},
                                    {"hard_stop_steps", m.hard_stop_steps},
                                    {"fallback_steps", m.fallback_steps},
                                    {"lost_steps", m.lost_steps},
                                    {"control_effort", m.control_effort}};
  LostMetricsJson(m, &metrics);
  metrics["solves"] = m.solves;
  metrics["solver_iterations_p50"] = number_or_null(m.solver_iterations_p50);
  metrics["solver_iterations_p99"] = number_or_null(m.solver_iterations_p99);
  metrics["capped_fraction"] = number_or_null(m.capped_fraction);
  // Untimed runs write null rather than a made-up zero.
  for (const auto& [key, value] : {std::pair{"solve_ms_p50", m.solve_ms_p50},
                                   std::pair{"solve_ms_p99", m.solve_ms_p99},
                                   std::pair{"solve_ms_max", m.solve_ms_max}}) {
    metrics[key] = m.timed ? nlohmann::ordered_json(value) : nlohmann::ordered_json(nullptr);
  }
  j["metrics"] = metrics;
  j["reacquire_times_s"] = m.reacquire_s;
  return j.dump(2) + "\n";
}

}  // namespace pantilt::sim
