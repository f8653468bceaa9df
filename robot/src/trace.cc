#include "pantilt/robot/trace.h"

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <istream>
#include <limits>
#include <ostream>
#include <sstream>
#include <stdexcept>

namespace pantilt::robot {
namespace {

void Put(std::ostream& out, double x) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.6f", x);
  out << (std::isfinite(x) ? buf : "nan");
}

std::vector<std::string> SplitCsvLine(const std::string& line) {
  std::vector<std::string> fields;
  std::stringstream in(line);
  std::string field;
  while (std::getline(in, field, ',')) fields.push_back(field);
  if (!line.empty() && line.back() == ',') fields.emplace_back();
  return fields;
}

}  // namespace

TraceRow ObservedTraceRow(const RobotConfig& s, const control::Observation& obs,
                          const control::Command& cmd, const control::Diagnostics& d,
                          double solve_ms) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  TraceRow r{};
  r.t_s = obs.t_s;
  r.u_px = obs.u_px;
  r.v_px = obs.v_px;
  r.v2_px = obs.v2_px;
  r.h_px = obs.v_px - obs.v2_px;
  r.e_u_px = obs.u_px - s.camera.cx_px;
  r.e_v_px = obs.v_px - s.camera.cy_px;
  r.e_v2_px = r.h_px - s.H_px;
  r.true_u_px = r.true_v_px = r.true_v2_px = nan;
  r.valid = obs.valid;
  r.in_image = obs.valid;
  r.visible = obs.valid;
  r.command = cmd;
  r.alpha_rad = obs.alpha_rad;
  r.beta_rad = obs.beta_rad;
  r.alpha_read_rad = obs.alpha_rad;
  r.beta_read_rad = obs.beta_rad;
  r.robot_x_m = obs.odom_x_m;
  r.robot_y_m = obs.odom_y_m;
  r.robot_theta_rad = obs.odom_theta_rad;
  r.human_x_m = r.human_y_m = nan;
  r.solve_ms = solve_ms;
  r.diagnostics = d;
  return r;
}

void WriteTraceCsv(const std::vector<TraceRow>& rows, std::ostream& out) {
  out << "t,u_px,v_px,v2_px,h_px,e_u_px,e_v_px,e_v2_px,true_u_px,true_v_px,true_v2_px,valid,"
         "visible,V_r_mps,omega_r_radps,omega_alpha_radps,omega_beta_radps,alpha_rad,beta_rad,"
         "robot_x_m,robot_y_m,robot_theta_rad,human_x_m,human_y_m,solve_ms,fallback,"
         "target_lost,limited,solver_status,iterations,drift_u_pxps,drift_v_pxps,drift_v2_pxps,"
         "height_est_m,height_std_m,height_confident,height_applied_m,in_image,box_refused,"
         "drift_weight";
  const std::size_t others = rows.empty() ? 0 : rows.front().others_m.size();
  for (std::size_t i = 0; i < others; ++i) {
    out << ",other" << i << "_x_m,other" << i << "_y_m";
  }
  out << '\n';
  for (const TraceRow& r : rows) {
    const double fields[] = {r.t_s,        r.u_px,       r.v_px,        r.v2_px,
                             r.h_px,       r.e_u_px,     r.e_v_px,      r.e_v2_px,
                             r.true_u_px,  r.true_v_px,  r.true_v2_px};
    for (double f : fields) {
      Put(out, f);
      out << ',';
    }
    out << r.valid << ',' << r.visible << ',';
    const double rest[] = {r.command.V_r_mps,         r.command.omega_r_radps,
                           r.command.omega_alpha_radps, r.command.omega_beta_radps,
                           r.alpha_rad,               r.beta_rad,
                           r.robot_x_m,               r.robot_y_m,
                           r.robot_theta_rad,         r.human_x_m,
                           r.human_y_m,               r.solve_ms};
    for (double f : rest) {
      Put(out, f);
      out << ',';
    }
    out << r.diagnostics.fallback << ',' << r.diagnostics.target_lost << ','
        << r.diagnostics.limited << ',' << r.diagnostics.solver_status << ','
        << r.diagnostics.iterations;
    const auto& d = r.diagnostics;
    for (double f : {d.drift_pxps[0], d.drift_pxps[1], d.drift_pxps[2], d.height_estimate_m,
                     d.height_std_m}) {
      out << ',';
      Put(out, f);
    }
    out << ',' << d.height_confident << ',';
    Put(out, d.height_applied_m);
    out << ',' << r.in_image << ',' << d.box_refused << ',';
    Put(out, d.drift_weight);
    for (std::size_t i = 0; i < others; ++i) {
      const bool known = i < r.others_m.size();
      out << ',';
      Put(out, known ? r.others_m[i].x() : std::numeric_limits<double>::quiet_NaN());
      out << ',';
      Put(out, known ? r.others_m[i].y() : std::numeric_limits<double>::quiet_NaN());
    }
    out << '\n';
  }
}

std::vector<control::Observation> ReadTraceObservations(std::istream& in,
                                                        const std::string& source) {
  std::string line;
  if (!std::getline(in, line)) throw std::runtime_error(source + ": empty, no header line");
  const std::vector<std::string> header = SplitCsvLine(line);
  auto column = [&](const std::string& name) {
    for (std::size_t i = 0; i < header.size(); ++i) {
      if (header[i] == name) return i;
    }
    throw std::runtime_error(source + ": no column '" + name + "' (not a trace.csv?)");
  };
  const std::size_t t = column("t"), u = column("u_px"), v = column("v_px"),
                    v2 = column("v2_px"), valid = column("valid"), alpha = column("alpha_rad"),
                    beta = column("beta_rad"), x = column("robot_x_m"), y = column("robot_y_m"),
                    theta = column("robot_theta_rad"), lost = column("target_lost");
  std::vector<control::Observation> out;
  for (int line_no = 2; std::getline(in, line); ++line_no) {
    if (line.empty()) continue;
    const std::vector<std::string> f = SplitCsvLine(line);
    if (f.size() != header.size()) {
      throw std::runtime_error(source + ":" + std::to_string(line_no) + ": " +
                               std::to_string(f.size()) + " fields, the header has " +
                               std::to_string(header.size()));
    }
    auto number = [&](std::size_t i) {
      char* end = nullptr;
      const double value = std::strtod(f[i].c_str(), &end);
      if (f[i].empty() || end == nullptr || *end != '\0') {
        throw std::runtime_error(source + ":" + std::to_string(line_no) + ": column '" +
                                 header[i] + "': '" + f[i] + "' is not a number");
      }
      return value;
    };
    control::Observation o;
    o.t_s = number(t);
    o.u_px = number(u);
    o.v_px = number(v);
    o.v2_px = number(v2);
    o.valid = number(valid) != 0.0 && number(lost) == 0.0;
    o.alpha_rad = number(alpha);
    o.beta_rad = number(beta);
    o.odom_x_m = number(x);
    o.odom_y_m = number(y);
    o.odom_theta_rad = number(theta);
    out.push_back(o);
  }
  return out;
}

}  // namespace pantilt::robot
