// trace.csv read back: what the controller saw, by column name, and a malformed field named.
#include "pantilt/robot/trace.h"

#include <cmath>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include <gtest/gtest.h>

namespace pantilt::robot {
namespace {

std::vector<TraceRow> TwoRows() {
  TraceRow a;
  a.t_s = 0.025;
  a.u_px = 321.5;
  a.v_px = 250.25;
  a.v2_px = 150.125;
  a.valid = true;
  a.alpha_rad = 0.1;
  a.beta_rad = -0.05;
  a.robot_x_m = 1.5;
  a.robot_y_m = -0.25;
  a.robot_theta_rad = 0.75;
  TraceRow b = a;
  b.t_s = 0.05;
  b.valid = true;
  b.diagnostics.target_lost = true;  // a predicted box: not what the tracker saw
  return {a, b};
}

TEST(TraceCsv, ObservationsReadBackByColumnName) {
  std::stringstream csv;
  WriteTraceCsv(TwoRows(), csv);
  const std::vector<control::Observation> obs = ReadTraceObservations(csv, "test.csv");
  ASSERT_EQ(obs.size(), 2u);
  EXPECT_DOUBLE_EQ(obs[0].t_s, 0.025);
  EXPECT_DOUBLE_EQ(obs[0].u_px, 321.5);
  EXPECT_DOUBLE_EQ(obs[0].v_px, 250.25);
  EXPECT_DOUBLE_EQ(obs[0].v2_px, 150.125);
  EXPECT_TRUE(obs[0].valid);
  EXPECT_DOUBLE_EQ(obs[0].alpha_rad, 0.1);
  EXPECT_DOUBLE_EQ(obs[0].beta_rad, -0.05);
  EXPECT_DOUBLE_EQ(obs[0].odom_x_m, 1.5);
  EXPECT_DOUBLE_EQ(obs[0].odom_y_m, -0.25);
  EXPECT_DOUBLE_EQ(obs[0].odom_theta_rad, 0.75);
  EXPECT_FALSE(obs[1].valid);
}

TEST(TraceCsv, AMalformedFieldIsNamedByLineAndColumn) {
  std::stringstream csv;
  WriteTraceCsv(TwoRows(), csv);
  std::string text = csv.str();
  const std::size_t second_row = text.find('\n', text.find('\n') + 1) + 1;
  text.replace(second_row, text.find(',', second_row) - second_row, "0.05x");
  std::stringstream bad(text);
  try {
    ReadTraceObservations(bad, "run/trace.csv");
    FAIL() << "no error";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("run/trace.csv:3: column 't': '0.05x'"),
              std::string::npos)
        << e.what();
  }
  std::stringstream not_a_trace("a,b\n1,2\n");
  EXPECT_THROW(ReadTraceObservations(not_a_trace, "x.csv"), std::runtime_error);
  std::stringstream empty;
  EXPECT_THROW(ReadTraceObservations(empty, "x.csv"), std::runtime_error);
}

}  // namespace
}  // namespace pantilt::robot
