#include "pantilt/sim/lost_accounting.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "pantilt/models/frames.h"

namespace pantilt::sim {
namespace {

// True when no tilt inside its limits puts both the person's centre and head top in the image
// at this ground distance (elevation angles from the camera, the lens' vertical half-angles).
bool CannotFrame(const Scenario& s, double distance_m) {
  const double mount = s.rig.mount_height_m;
  const double head = std::atan2(s.person.body.head_height_m() - mount, distance_m);
  const double centre = std::atan2(s.person.body.centre_height_m() - mount, distance_m);
  const double up = std::atan(s.camera.cy_px / s.camera.fy_px);  // image top above the axis
  const double down = std::atan((s.camera.height_px - s.camera.cy_px) / s.camera.fy_px);
  const auto limits = CommandLimitsFor(s);
  const double lowest_axis = std::max(limits.tilt_min_rad, head - up);
  const double highest_axis = std::min(limits.tilt_max_rad, centre + down);
  return lowest_axis > highest_axis;
}

}  // namespace

StepView ViewAt(const Scenario& s, const robot::TraceRow& r, const robot::TraceRow* previous) {
  StepView v;
  // Visibility is the simulator's (one rule for walls, occluders and occlusion windows).
  v.in_image = r.in_image;
  v.hidden = r.in_image && !r.visible;
  models::RigPose<double> rig{r.robot_x_m, r.robot_y_m, r.robot_theta_rad, r.alpha_rad,
                              r.beta_rad};
  const Eigen::Vector3d camera_m = models::CameraCentreInWorld(rig, s.rig.mount_height_m);
  const double max_speed_mps = CommandLimitsFor(s).base_speed.max_rate;
  bool outruns = false;
  if (previous != nullptr && r.t_s > previous->t_s) {
    const double speed_mps = std::hypot(r.human_x_m - previous->human_x_m,
                                        r.human_y_m - previous->human_y_m) /
                             (r.t_s - previous->t_s);
    outruns = speed_mps > max_speed_mps + 1e-9;
  }
  const double distance_m = std::hypot(r.human_x_m - camera_m.x(), r.human_y_m - camera_m.y());
  v.out_of_reach = outruns || CannotFrame(s, distance_m);
  return v;
}

LostAccounting AccountLostTime(const Scenario& s, const std::vector<robot::TraceRow>& rows) {
  LostAccounting a;
  a.steps = static_cast<int>(rows.size());
  // The outage being resolved: its re-acquisition clock starts at `back_s` (NaN while the
  // person is still unavailable), `noticed` once the controller lost the target in it.
  bool in_outage = false, noticed = false;
  double back_s = std::numeric_limits<double>::quiet_NaN();
  for (std::size_t i = 0; i < rows.size(); ++i) {
    const robot::TraceRow& r = rows[i];
    const StepView v = ViewAt(s, r, i > 0 ? &rows[i - 1] : nullptr);
    const bool lost = r.diagnostics.target_lost;
    a.lost_steps += lost ? 1 : 0;
    a.refused_boxes += r.diagnostics.box_refused ? 1 : 0;
    if (v.in_image) {
      a.no_box_in_view_steps += lost ? 1 : 0;
    } else if (v.out_of_reach) {
      ++a.out_of_reach_steps;
    } else {
      ++a.out_of_image_steps;
    }
    const bool available = v.in_image && !v.hidden;
    if (!available) {
      if (in_outage && std::isfinite(back_s) && r.t_s - back_s >= kMinAvailableSpell_s) {
        ++a.reacquire_missed;  // a long spell back in view went by without a box
        noticed = false;
      }
      in_outage = true;
      noticed = noticed || lost;
      back_s = std::numeric_limits<double>::quiet_NaN();
      continue;
    }
    if (!in_outage) continue;
    if (!std::isfinite(back_s)) back_s = r.t_s;
    noticed = noticed || lost;
    if (!lost) {
      a.reacquire_s.push_back(noticed ? r.t_s - back_s : 0.0);
      in_outage = noticed = false;
      back_s = std::numeric_limits<double>::quiet_NaN();
    }
  }
  if (in_outage && std::isfinite(back_s)) ++a.reacquire_missed;  // back, never re-acquired
  return a;
}

double Median(std::vector<double> samples) {
  if (samples.empty()) return std::numeric_limits<double>::quiet_NaN();
  std::sort(samples.begin(), samples.end());
  const std::size_t n = samples.size();
  return n % 2 == 1 ? samples[n / 2] : 0.5 * (samples[n / 2 - 1] + samples[n / 2]);
}

}  // namespace pantilt::sim
