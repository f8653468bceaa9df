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

// The servo law through the rendered camera, every frame's tracker report kept.
RunResult RunServoRecordingFrames(const Scenario& s, std::vector<VisionFrame>* frames) {
  auto c = MakeController("servo", s);
  RunOptions options;
  options.vision.on_frame = [frames](const VisionFrame& f) { frames->push_back(f); };
  return RunClosedLoop(s, *c, options);
}

// The `pillar` scenario through the rendered camera: the walker passes behind the pillar, the
// tracker must fail while they are hidden and follow them again once they are back, and the
// controller must never be handed a box that is not finite.
TEST(VisionInTheLoop, TrackerFailsBehindThePillarAndRecoversWhenThePersonReappears) {
  const Scenario s = LoadScenario("pillar", {"sensor.model=vision"});
  std::vector<VisionFrame> frames;
  const RunResult r = RunServoRecordingFrames(s, &frames);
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

// Issue 19, safe re-acquisition, through the rendered camera: on pillar-turnback the walker goes
// behind the pillar with their look-alike (sprite 1) standing in view to the right. FlowTrack++
// jumps to the look-alike without a gap and with a confident score (S_t 1.0), so only the
// prediction can tell: the limit layer refuses the jump, counts it, and searches where the
// walker went. What this does not do (control/README.md): once the prediction's uncertainty has
// grown to cover the look-alike (about 0.6 s here) it is taken, since nothing in the tracker's
// score separates the two people.
TEST(VisionInTheLoop, TheJumpToALookAlikeIsRefusedAndCounted) {
  const Scenario s = LoadScenario(
      "pillar-turnback", {"sensor.model=vision", "camera.width_px=320", "camera.height_px=240",
                          "camera.fx_px=100", "target.H_px=35", "duration_s=3"});
  std::vector<VisionFrame> frames;
  const RunResult r = RunServoRecordingFrames(s, &frames);
  ASSERT_EQ(frames.size(), r.rows.size());
  const std::string timeline = Timeline(frames);
  // The tracker's jump: a box whose centre lies more than 20 px (of 320) from the one before.
  const auto centre_u = [](const PixelBox& b) { return b.x_px + 0.5 * b.width_px; };
  std::size_t jump = 0, last_box = 0;
  for (std::size_t i = 1; i < frames.size() && jump == 0; ++i) {
    if (!frames[i].has_box) continue;
    if (last_box > 0 && std::abs(centre_u(frames[i].box) - centre_u(frames[last_box].box)) > 20.0) {
      jump = i;
    }
    last_box = i;
  }
  ASSERT_GT(jump, 0u) << "the tracker never left the walker: the scene no longer tests this\n"
                      << timeline;
  EXPECT_GT(frames[jump].score, 0.9) << "the look-alike's score is no longer confident";
  EXPECT_TRUE(r.rows[jump].diagnostics.box_refused) << "the jump reached the controller";
  EXPECT_TRUE(r.rows[jump].diagnostics.target_lost);
  EXPECT_LT(IoU(frames[jump].box, frames[jump].target_truth), 0.1) << "not a jump off the walker";
  // Refused, not taken, for a while: no box off the walker reaches the controller.
  const auto on_walker = [](const VisionFrame& f) { return IoU(f.box, f.target_truth) > 0.3; };
  for (std::size_t i = jump; i < jump + 12 && i < r.rows.size(); ++i) {
    EXPECT_FALSE(frames[i].has_box && !on_walker(frames[i]) && !r.rows[i].diagnostics.box_refused)
        << "look-alike box taken " << (i - jump) << " frames after the jump\n" << timeline;
  }
  EXPECT_GE(r.metrics.refused_boxes, 12);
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
