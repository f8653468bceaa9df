// The rendered camera in the loop: detector start rule, FlowTrack++ feeding the servo law.
#include <algorithm>
#include <cmath>
#include <sstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "pantilt/sim/closed_loop.h"
#include "pantilt/sim/controller_factory.h"
#include "pantilt/sim/scenario_loader.h"

namespace pantilt::sim {
namespace {

RunResult RunVision(double duration_s) {
  const Scenario s = LoadScenario("line", {"sensor.model=vision",
                                           "duration_s=" + std::to_string(duration_s)});
  auto c = MakeController("servo", s);
  return RunClosedLoop(s, *c, RunOptions{});
}

TEST(VisionInTheLoop, DetectorStartsTheTrackAndTheTrackerFollowsTheWalker) {
  const RunResult r = RunVision(4.0);
  // Start rule: three stable detections, so the first box comes after frame 3.
  const auto first = std::find_if(r.rows.begin(), r.rows.end(), [](const TraceRow& row) { return row.valid; });
  ASSERT_NE(first, r.rows.end());
  EXPECT_GE(first - r.rows.begin(), 2);
  EXPECT_LE(first->t_s, 0.5);
  std::vector<double> du;
  int valid = 0;
  for (const TraceRow& row : r.rows) {
    if (!row.valid) continue;
    ++valid;
    du.push_back(std::abs(row.u_px - row.true_u_px));
  }
  EXPECT_GT(valid, static_cast<int>(0.85 * r.rows.size()));
  std::nth_element(du.begin(), du.begin() + du.size() / 2, du.end());
  EXPECT_LT(du[du.size() / 2], 8.0) << "median column error of the tracked box";
  EXPECT_EQ(r.metrics.visible_fraction, 1.0);
  EXPECT_EQ(r.metrics.limit_violations, 0);
}

double IoU(const PixelBox& a, const PixelBox& b) {
  const double w = std::min(a.x_px + a.width_px, b.x_px + b.width_px) - std::max(a.x_px, b.x_px);
  const double h =
      std::min(a.y_px + a.height_px, b.y_px + b.height_px) - std::max(a.y_px, b.y_px);
  if (w <= 0.0 || h <= 0.0) return 0.0;
  const double overlap = w * h;
  return overlap / (a.width_px * a.height_px + b.width_px * b.height_px - overlap);
}

// One character per frame for failure messages: d detecting, s started, t tracking (T while the
// target is less than half visible), F failed, R recovered.
std::string Timeline(const std::vector<VisionFrame>& frames) {
  std::string out;
  for (const VisionFrame& f : frames) {
    const char c = f.tracker_state == "failed"      ? 'F'
                   : f.tracker_state == "recovered" ? 'R'
                   : f.tracker_state == "detecting" ? 'd'
                   : f.tracker_state == "started"   ? 's'
                                                    : 't';
    out += (c == 't' && f.target_visible_fraction < 0.5) ? 'T' : c;
  }
  return out;
}

// The `pillar` scenario through the rendered camera: the walker passes behind the pillar, the
// tracker must fail while they are hidden and follow them again once they are back, and the
// controller must never be handed a box that is not finite.
TEST(VisionInTheLoop, TrackerFailsBehindThePillarAndRecoversWhenThePersonReappears) {
  const Scenario s = LoadScenario("pillar", {"sensor.model=vision"});
  auto c = MakeController("servo", s);
  RunOptions options;
  std::vector<VisionFrame> frames;
  options.vision.on_frame = [&frames](const VisionFrame& f) { frames.push_back(f); };
  const RunResult r = RunClosedLoop(s, *c, options);
  ASSERT_EQ(frames.size(), r.rows.size());
  const std::string timeline = Timeline(frames);

  // Hidden: (almost) nothing of the walker in view, here because the pillar is in the way.
  constexpr double kHidden = 0.02;
  const auto hidden = [&](const VisionFrame& f) { return f.target_visible_fraction < kHidden; };
  const auto first_hidden = std::find_if(frames.begin(), frames.end(), hidden);
  ASSERT_NE(first_hidden, frames.end()) << "the pillar never hid the walker";
  const auto last_hidden = std::find_if(frames.rbegin(), frames.rend(), hidden).base() - 1;
  const auto failed = [](const VisionFrame& f) { return f.tracker_state == "failed"; };
  for (auto f = first_hidden; f <= last_hidden; ++f) {
    if (hidden(*f)) {
      EXPECT_TRUE(failed(*f)) << "not in the failure state while the walker was hidden, frame "
                              << f->frame_index << "\n" << timeline;
    }
  }

  // Back in view: tracking again, on the walker, until the end of the run.
  const auto back = std::find_if(last_hidden + 1, frames.end(), [](const VisionFrame& f) {
    return f.tracker_state == "tracking" || f.tracker_state == "recovered";
  });
  ASSERT_NE(back, frames.end()) << "never tracking again after the pillar\n" << timeline;
  EXPECT_LT(back - last_hidden, 40) << "re-found only after " << back - last_hidden << " frames\n"
                                    << timeline;
  int on_target = 0, after = 0;
  for (auto f = back; f != frames.end(); ++f, ++after) {
    on_target += f->has_box && IoU(f->box, f->target_truth) > 0.5 ? 1 : 0;
  }
  EXPECT_GT(on_target, 0.9 * after) << timeline;
  EXPECT_GT(IoU(frames.back().box, frames.back().target_truth), 0.5) << timeline;

  for (std::size_t i = 0; i < r.rows.size(); ++i) {
    const TraceRow& row = r.rows[i];
    EXPECT_EQ(row.valid, frames[i].has_box) << "row " << i;
    if (row.valid) {
      EXPECT_TRUE(std::isfinite(row.u_px) && std::isfinite(row.v_px) && std::isfinite(row.v2_px))
          << "a non-finite box reached the controller at t = " << row.t_s;
    }
    EXPECT_FALSE(failed(frames[i]) && row.valid) << "the held box of a failed track was used";
  }
  EXPECT_EQ(r.metrics.limit_violations, 0);
}

TEST(VisionInTheLoop, RenderingAndTrackingAreDeterministic) {
  std::ostringstream a, b;
  WriteTraceCsv(RunVision(1.5).rows, a);
  WriteTraceCsv(RunVision(1.5).rows, b);
  EXPECT_EQ(a.str(), b.str());
}

}  // namespace
}  // namespace pantilt::sim
