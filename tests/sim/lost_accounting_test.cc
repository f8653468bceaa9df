#include "pantilt/sim/lost_accounting.h"

#include <algorithm>
#include <cmath>
#include <sstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "pantilt/sim/closed_loop.h"
#include "pantilt/sim/controller_factory.h"

namespace pantilt::sim {
namespace {

constexpr double kDt = 0.025;

// A robot at the origin looking along +x at a person 2 m ahead; each test moves the pan or the
// person to take them out of the image.
struct Trace {
  Scenario scenario;
  std::vector<robot::TraceRow> rows;
  double beta_rad = 0.0;

  Trace() {
    scenario.sensor.model = SensorModel::kNoisy;
    beta_rad = std::atan2(scenario.person.body.centre_height_m() - scenario.rig.mount_height_m,
                          2.0);
  }
  // n rows, pan at alpha, the person walking from x at speed along +x, lost or not.
  void Add(int n, double alpha_rad, bool lost, double speed_mps = 0.0) {
    for (int i = 0; i < n; ++i) {
      robot::TraceRow r;
      r.t_s = static_cast<double>(rows.size()) * kDt;
      r.alpha_rad = alpha_rad;
      r.beta_rad = beta_rad;
      r.human_x_m = rows.empty() ? 2.0 : rows.back().human_x_m + speed_mps * kDt;
      r.diagnostics.target_lost = lost;
      // The pan of 1.5 rad turns the person 2 m ahead out of a 640 px image; the simulator's
      // visibility rule hides them in an occlusion window.
      r.in_image = alpha_rad == 0.0;
      bool windowed = false;
      for (const auto& [t0, t1] : scenario.sensor.occlusions_s) windowed |= r.t_s >= t0 && r.t_s <= t1;
      r.visible = r.in_image && !windowed;
      rows.push_back(r);
    }
  }
  double t(int row) const { return rows[static_cast<std::size_t>(row)].t_s; }
};

TEST(LostAccounting, SplitsLostTimeThreeWaysAndTimesTheReacquisitions) {
  Trace tr;
  tr.Add(10, 0.0, false);  // 0-9 tracked
  tr.Add(5, 0.0, true);    // 10-14 dropouts in view: no outage, no re-acquisition
  tr.Add(10, 1.5, true);   // 15-24 pan away: out of the image
  tr.Add(4, 0.0, true);    // 25-28 back in view, no box yet
  tr.Add(6, 0.0, false);   // 29-34 re-acquired 4 steps after the person came back
  tr.scenario.sensor.occlusions_s = {{34.5 * kDt, 39.5 * kDt}};
  tr.Add(7, 0.0, true);    // 35-41: hidden 35-39, available from 40, box at 42
  tr.Add(8, 0.0, false);   // 42-49
  tr.Add(5, 1.5, true, 4.0);  // 50-54 out of the image while the person runs at 4 m/s
  tr.Add(30, 0.0, true);      // 55-84 back in view and never re-acquired

  const LostAccounting a = AccountLostTime(tr.scenario, tr.rows);
  EXPECT_EQ(a.steps, 85);
  EXPECT_EQ(a.lost_steps, 5 + 10 + 4 + 7 + 5 + 30);
  EXPECT_EQ(a.out_of_image_steps, 10);
  EXPECT_EQ(a.out_of_reach_steps, 5);
  EXPECT_EQ(a.no_box_in_view_steps, 5 + 4 + 7 + 30);
  ASSERT_EQ(a.reacquire_s.size(), 2u);
  EXPECT_NEAR(a.reacquire_s[0], tr.t(29) - tr.t(25), 1e-12);
  EXPECT_NEAR(a.reacquire_s[1], tr.t(42) - tr.t(40), 1e-12);
  EXPECT_EQ(a.reacquire_missed, 1);
}

TEST(LostAccounting, AnOutageTheControllerNeverNoticedTakesNoTime) {
  Trace tr;
  tr.Add(5, 0.0, false);
  tr.Add(3, 1.5, false);  // out of the image, but a (late) box still came
  tr.Add(5, 0.0, false);
  const LostAccounting a = AccountLostTime(tr.scenario, tr.rows);
  ASSERT_EQ(a.reacquire_s.size(), 1u);
  EXPECT_EQ(a.reacquire_s[0], 0.0);
  EXPECT_EQ(a.out_of_image_steps, 3);
  EXPECT_EQ(a.no_box_in_view_steps, 0);
}

TEST(LostAccounting, AShortSpellBackInViewBelongsToTheOutage) {
  Trace tr;
  tr.Add(5, 0.0, false);
  tr.Add(5, 1.5, true);
  tr.Add(4, 0.0, true);   // 0.1 s back in view, below kMinAvailableSpell_s
  tr.Add(5, 1.5, true);
  tr.Add(3, 0.0, true);   // back at row 19
  tr.Add(2, 0.0, false);  // box at 22
  const LostAccounting a = AccountLostTime(tr.scenario, tr.rows);
  ASSERT_EQ(a.reacquire_s.size(), 1u);
  EXPECT_NEAR(a.reacquire_s[0], tr.t(22) - tr.t(19), 1e-12);
  EXPECT_EQ(a.reacquire_missed, 0);
}

TEST(LostAccounting, TooCloseToFrameIsOutOfReach) {
  Trace tr;
  // A narrow lens and a tilt that stops at 0.3 rad: within 1 m the head is above the image.
  tr.scenario.camera.fx_px = tr.scenario.camera.fy_px = 1000.0;
  tr.scenario.rig.tilt.max_position = 0.3;
  tr.Add(1, 0.0, false);
  tr.rows[0].human_x_m = 0.5;
  EXPECT_TRUE(ViewAt(tr.scenario, tr.rows[0], nullptr).out_of_reach);
  tr.rows[0].human_x_m = 2.0;
  EXPECT_FALSE(ViewAt(tr.scenario, tr.rows[0], nullptr).out_of_reach);
}

// Boxes the re-acquisition gate refused are counted from the trace's diagnostics into the
// metrics, summary.json's refused_boxes and trace.csv's box_refused column; the steps stay lost.
TEST(LostAccounting, RefusedBoxesAreCountedAndReported) {
  Trace tr;
  tr.Add(10, 0.0, false);
  tr.Add(6, 0.0, true);
  tr.rows[12].diagnostics.box_refused = true;
  tr.rows[14].diagnostics.box_refused = true;
  tr.Add(4, 0.0, false);
  EXPECT_EQ(AccountLostTime(tr.scenario, tr.rows).refused_boxes, 2);
  const Metrics m = ComputeMetrics(tr.scenario, tr.rows, false);
  EXPECT_EQ(m.refused_boxes, 2);
  const auto controller = MakeController("servo", tr.scenario);
  const auto j = nlohmann::json::parse(SummaryJson(tr.scenario, *controller, 1, m));
  EXPECT_EQ(j["metrics"]["refused_boxes"], 2);
  std::ostringstream csv;
  robot::WriteTraceCsv(tr.rows, csv);
  std::istringstream lines(csv.str());
  std::string header, row;
  std::getline(lines, header);
  const auto cells = [](const std::string& line) {
    std::vector<std::string> out;
    std::istringstream in(line);
    for (std::string cell; std::getline(in, cell, ',');) out.push_back(cell);
    return out;
  };
  const std::vector<std::string> names = cells(header);
  const auto column = std::find(names.begin(), names.end(), "box_refused");
  ASSERT_NE(column, names.end()) << header;
  const auto index = static_cast<std::size_t>(column - names.begin());
  for (int i = 0; i <= 12; ++i) std::getline(lines, row);
  EXPECT_EQ(cells(row).at(index), "1") << row;
  std::getline(lines, row);  // row 13: accepted
  EXPECT_EQ(cells(row).at(index), "0") << row;
}

TEST(LostAccounting, NoSamplesGiveNullNotZero) {
  EXPECT_TRUE(std::isnan(Median({})));
  EXPECT_EQ(Median({3.0, 1.0, 2.0}), 2.0);
  EXPECT_EQ(Median({4.0, 1.0, 2.0, 3.0}), 2.5);
  Scenario s;
  const auto controller = MakeController("servo", s);
  const Metrics m = ComputeMetrics(s, {}, false);
  const auto j = nlohmann::json::parse(SummaryJson(s, *controller, 1, m));
  EXPECT_TRUE(j["metrics"]["lost_fraction"].is_null());
  EXPECT_TRUE(j["metrics"]["out_of_image_fraction"].is_null());
  EXPECT_TRUE(j["metrics"]["reacquire_s_median"].is_null());
  EXPECT_TRUE(j["metrics"]["reacquire_s_max"].is_null());
  EXPECT_EQ(j["metrics"]["reacquisitions"], 0);
  EXPECT_TRUE(j["reacquire_times_s"].empty());
}

}  // namespace
}  // namespace pantilt::sim
