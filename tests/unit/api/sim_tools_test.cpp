// tools/shiptwin-sim pieces: the CSV columns of the contract, event timing, paper statistics.
#include <gtest/gtest.h>

#include <sstream>
#include <string>
#include <vector>

#include "api/scenario.h"
#include "api/units.h"
#include "api/views.h"
#include "tools/paper.h"
#include "tools/sim_run.h"

namespace shiptwin::tools {
namespace {

std::vector<std::string> SplitLine(const std::string& line) {
  std::vector<std::string> out;
  std::stringstream ss(line);
  std::string cell;
  while (std::getline(ss, cell, ',')) out.push_back(cell);
  return out;
}

// The sim writes the server's CSV (one dialect): the API's telemetry columns.
TEST(SimCsv, ColumnsAreTheApis) {
  auto sc = api::ParseScenarioText(R"({"duration_s": 0.2})");
  ASSERT_TRUE(sc.ok());
  std::ostringstream out;
  RunScenario(sc.value(), &out);
  std::stringstream csv(out.str());
  std::string header, row;
  std::getline(csv, header);
  std::getline(csv, row);
  EXPECT_EQ(header + "\n", api::TelemetryCsvHeader());
  std::vector<std::string> want(api::TelemetryFieldNames().begin(),
                                api::TelemetryFieldNames().end());
  EXPECT_EQ(SplitLine(header), want);
  EXPECT_EQ(SplitLine(row).size(), want.size());
  EXPECT_EQ(row.rfind("sim,0,0,", 0), 0u) << row;   // twin, seq, t_s
  EXPECT_TRUE(row.ends_with(",running,0")) << row;  // status, tick_wall_unix_ns (no wall clock)
}

TEST(SimRun, RowsEventsAndDeterminism) {
  auto sc = api::ParseScenarioText(R"({"seed": 4, "duration_s": 10, "output_interval_s": 0.5,
      "controller": {"mode": "off"},
      "events": [{"t_s": 2.5, "heading": {"setpoint_deg": 10}},
                 {"t_s": 1.01, "controller": {"mode": "vsc"}}]})");
  ASSERT_TRUE(sc.ok()) << api::ProblemJson(sc.problem());
  std::ostringstream a, b;
  const RunSummary s1 = RunScenario(sc.value(), &a);
  const RunSummary s2 = RunScenario(sc.value(), &b);
  EXPECT_EQ(a.str(), b.str());
  EXPECT_EQ(s1.final_state_hash, s2.final_state_hash);
  EXPECT_EQ(s1.ticks, 500u);
  EXPECT_EQ(s1.rows, 21u);
  EXPECT_EQ(s1.events_applied, 2u);
  std::stringstream csv(a.str());
  std::string line;
  std::getline(csv, line);  // header
  std::vector<std::vector<std::string>> rows;
  while (std::getline(csv, line)) rows.push_back(SplitLine(line));
  ASSERT_EQ(rows.size(), 21u);
  EXPECT_EQ(rows[0][2], "0");  // t_s
  EXPECT_EQ(rows[1][2], "0.5");
  EXPECT_EQ(rows[20][2], "10");
  // psi_d_deg (column 8) switches at the 2.5 s row, where the event applies before the row.
  EXPECT_EQ(std::stod(rows[4][8]), 0.0);
  EXPECT_EQ(std::stod(rows[5][8]), api::RadToDeg(api::DegToRad(10)));
  // The rudder command (delta_cmd_deg) is zero while the controller is off (until 1.01 s).
  EXPECT_EQ(std::stod(rows[2][9]), 0.0);
  EXPECT_NE(std::stod(rows[4][9]), 0.0);
  // Another seed gives other waves.
  api::Scenario other = sc.value();
  other.twin.config.seed = 5;
  std::ostringstream c;
  RunScenario(other, &c);
  EXPECT_NE(a.str(), c.str());
}

TEST(PaperStats, QuantileMeanStd) {
  std::vector<double> v;
  for (int i = 1; i <= 100; ++i) v.push_back(i);
  EXPECT_EQ(Quantile(v, 0.99), 99);
  EXPECT_EQ(Quantile(v, 1.0), 100);
  EXPECT_EQ(Quantile(v, 0.5), 50);
  EXPECT_EQ(Quantile({3.0}, 0.99), 3.0);
  const std::vector<double> w = {1, 2, 3, 4};
  EXPECT_DOUBLE_EQ(Mean(w), 2.5);
  EXPECT_DOUBLE_EQ(SampleStd(w), std::sqrt(5.0 / 3.0));
  EXPECT_EQ(SampleStd(std::vector<double>{1.0}), 0.0);
}

TEST(Paper, CasesAndOneRun) {
  ASSERT_EQ(PaperCases().size(), 6u);
  EXPECT_EQ(PaperCases()[0].paper_rsr_roll_rate, 89.0501);
  EXPECT_EQ(PaperCases()[5].paper_rsr_roll, 91.6357);
  const PaperRun r = RunPaperCase(PaperCases()[5], 1);  // SS5 / 135
  EXPECT_FALSE(r.faulted);
  // The controller must reduce roll against the shadow plant on the same waves.
  EXPECT_GT(r.rsr_roll, 50.0);
  EXPECT_GT(r.rsr_roll_rate, 50.0);
  EXPECT_GT(r.shadow_rms_roll_deg, r.controlled_rms_roll_deg);
  EXPECT_LE(r.rudder_p99_after_320s_deg, r.rudder_max_after_320s_deg);
  EXPECT_LE(r.rudder_max_after_320s_deg, r.rudder_max_deg);
  ASSERT_TRUE(r.heading_t9_s.has_value());
  EXPECT_GT(*r.heading_t9_s, 0.0);
  // Same seed, same figures.
  const PaperRun again = RunPaperCase(PaperCases()[5], 1);
  EXPECT_EQ(again.rsr_roll, r.rsr_roll);
  const PaperSummary s = Summarise(PaperCases()[5], {r, again});
  EXPECT_EQ(s.rsr_roll_std, 0.0);
  EXPECT_EQ(s.per_seed.size(), 2u);
}

TEST(Paper, ThreadCountDoesNotChangeResults) {
  const auto one = RunPaper(2, 1);
  const auto three = RunPaper(2, 3);
  ASSERT_EQ(one.size(), three.size());
  for (size_t i = 0; i < one.size(); ++i) {
    EXPECT_EQ(one[i].rsr_roll, three[i].rsr_roll);
    EXPECT_EQ(one[i].aggregate.fin_force_max_n, three[i].aggregate.fin_force_max_n);
  }
  const auto json = PaperJson(one, 1.0);
  ASSERT_EQ(json["cases"].size(), 6u);
  for (const char* key : {"sea_state",
                          "encounter_angle_deg",
                          "rsr_roll",
                          "rsr_roll_std",
                          "rsr_roll_rate",
                          "rsr_roll_rate_std",
                          "paper_rsr_roll",
                          "paper_rsr_roll_rate",
                          "rudder_max_deg",
                          "rudder_p99_after_320s_deg",
                          "rudder_max_after_320s_deg",
                          "fin_force_max_n",
                          "fin_force_max_after_320s_n",
                          "rudder_rate_limited_pct",
                          "fin_rate_limited_pct",
                          "shadow_rms_roll_deg",
                          "heading_t9_s",
                          "heading_overshoot_deg",
                          "eta_max",
                          "per_seed"}) {
    EXPECT_TRUE(json["cases"][0].contains(key)) << key;
  }
  EXPECT_EQ(json["cases"][0]["per_seed"].size(), 2u);
  EXPECT_TRUE(json.contains("wall_s"));
}

}  // namespace
}  // namespace shiptwin::tools
