// shiptwin-sim track (tools/track.h): the estimator over a recorded log. The logs are written
// here from a simulated ship with sensor noise, as the API's CSV and as stamped or un-stamped
// NMEA 0183 (the server's own sentence set), and the estimate is held to the ship's truth.
#include "tools/track.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <sstream>
#include <string>
#include <vector>

#include "api/json_text.h"
#include "api/nmea.h"
#include "api/units.h"
#include "tests/unit/core/measured_feed.h"

namespace shiptwin::tools {
namespace {

using core::testing::ShipFeed;

core::TwinConfig Ship(int sea_state, double angle_deg, uint64_t seed) {
  core::TwinConfig cfg;
  cfg.seed = seed;
  cfg.sea.sea_state = sea_state;
  cfg.sea.encounter_angle_rad = core::Deg(angle_deg);
  cfg.controller.mode = core::ControllerMode::kVsc;
  return cfg;
}

std::vector<std::string> Split(const std::string& line) {
  std::vector<std::string> out;
  std::stringstream ss(line);
  std::string cell;
  while (std::getline(ss, cell, ',')) out.push_back(cell);
  if (!line.empty() && line.back() == ',') out.emplace_back();
  return out;
}

std::vector<std::vector<std::string>> Rows(const std::string& csv) {
  std::vector<std::vector<std::string>> rows;
  std::stringstream ss(csv);
  for (std::string line; std::getline(ss, line);) rows.push_back(Split(line));
  return rows;
}

size_t Column(std::string_view name) {
  const auto cols = TrackCsvColumns();
  return static_cast<size_t>(std::find(cols.begin(), cols.end(), name) - cols.begin());
}

// The API's CSV form of `n` noisy samples; `truth` gets the ship's roll (deg) at each.
std::string CsvLog(ShipFeed& feed, int n, std::vector<double>& truth) {
  std::string log = "t_s,phi_deg,r_deg_s,psi_deg,delta_deg,fin_force_n,speed_mps\n";
  for (int i = 0; i < n; ++i) {
    const core::Measurement m = feed.Next();
    truth.push_back(api::RadToDeg(feed.truth().state().x[core::kPlant + core::kPhi]));
    for (double v :
         {m.t_s, api::RadToDeg(m.phi_rad), api::RadToDeg(m.r_rad_s), api::RadToDeg(m.psi_rad),
          api::RadToDeg(m.delta_rad), m.fin_force_n, m.speed_mps}) {
      if (log.back() != '\n') log.push_back(',');
      api::AppendShortestDouble(log, v);
    }
    log.push_back('\n');
  }
  return log;
}

// RMS of the roll estimate's error after `skip` rows.
double RollErrorRmsDeg(const std::string& csv, const std::vector<double>& truth, size_t skip) {
  const auto rows = Rows(csv);
  double sum = 0;
  size_t n = 0;
  for (size_t i = skip; i + 1 < rows.size() && i < truth.size(); ++i) {
    const double e = std::stod(rows[i + 1][Column("phi_deg")]) - truth[i];
    sum += e * e;
    ++n;
  }
  return n ? std::sqrt(sum / static_cast<double>(n)) : 1e9;
}

TrackOptions OptionsFor(const core::TwinConfig& ship) {
  TrackOptions opt;
  opt.config.sea = ship.sea;
  return opt;
}

TEST(Track, ACsvLogOfANoisyShipIsTrackedAndTheSameTwice) {
  for (const auto& [sea, angle] : {std::pair{5, 90.0}, {3, 135.0}, {5, 45.0}}) {
    SCOPED_TRACE(::testing::Message() << "SS" << sea << "/" << angle);
    const core::TwinConfig ship = Ship(sea, angle, 31);
    ShipFeed feed(ship, 10, 32);
    std::vector<double> truth;
    const std::string log = CsvLog(feed, 1500, truth);
    const TrackResult r = TrackLog(log, OptionsFor(ship));
    ASSERT_TRUE(r.error.empty()) << r.error;
    EXPECT_EQ(r.items, 1500u);
    EXPECT_EQ(r.applied, 1500u);
    EXPECT_EQ(r.rejected, 0u);
    const auto rows = Rows(r.csv);
    ASSERT_EQ(rows.size(), 1501u);
    const std::vector<std::string_view> columns = TrackCsvColumns();
    const std::vector<std::string> header(columns.begin(), columns.end());
    EXPECT_EQ(rows[0], header);
    for (const auto& row : rows) ASSERT_EQ(row.size(), header.size());
    const double err = RollErrorRmsDeg(r.csv, truth, 300);
    std::printf("track CSV SS%d/%.0f: roll error RMS %.4f deg after 30 s\n", sea, angle, err);
    EXPECT_LT(err, 0.15);
    EXPECT_NE(rows.back()[Column("tracking")], "none");
    EXPECT_EQ(rows[1][Column("t_s")], "0");
    EXPECT_GT(std::stod(rows.back()[Column("sd_phi_deg")]), 0);
    // The same log gives the same output.
    EXPECT_EQ(TrackLog(log, OptionsFor(ship)).csv, r.csv);
  }
}

TEST(Track, BadRowsAndOutOfOrderItemsAreCountedNotFatal) {
  const core::TwinConfig ship = Ship(5, 90, 41);
  ShipFeed feed(ship, 10, 42);
  std::vector<double> truth;
  std::string log = CsvLog(feed, 100, truth);
  // Swap rows 50 and 51 (the later one first: the earlier is then out of order), spoil row 10.
  std::vector<std::string> lines;
  std::stringstream ss(log);
  for (std::string line; std::getline(ss, line);) lines.push_back(line);
  std::swap(lines[51], lines[52]);
  lines[11] = "x,1,2,3,4,5,6";
  std::string edited;
  for (const auto& l : lines) edited += l + "\n";
  const TrackResult r = TrackLog(edited, OptionsFor(ship));
  ASSERT_TRUE(r.error.empty()) << r.error;
  EXPECT_EQ(r.rejected, 1u);
  EXPECT_EQ(r.out_of_order, 1u);
  EXPECT_EQ(r.applied, 98u);
  EXPECT_FALSE(r.problems.empty());
  EXPECT_FALSE(TrackLog("", OptionsFor(ship)).error.empty());
  EXPECT_FALSE(TrackLog("phi_deg\n1\n", OptionsFor(ship)).error.empty());  // no t_s column
}

// A long log crosses the parser's per-body limits: it is parsed in chunks, every row applied.
TEST(Track, ALogLongerThanOneBodyIsTrackedWhole) {
  const core::TwinConfig ship = Ship(3, 90, 51);
  ShipFeed feed(ship, 20, 52);
  std::vector<double> truth;
  const std::string log = CsvLog(feed, 12000, truth);
  const TrackResult r = TrackLog(log, OptionsFor(ship));
  ASSERT_TRUE(r.error.empty()) << r.error;
  EXPECT_EQ(r.applied, 12000u);
}

// The server's NMEA sentence set of the ship's noisy sample, each line after its Unix stamp.
std::string NmeaLog(ShipFeed& feed, int n, std::vector<double>& truth, bool stamped) {
  std::string log;
  for (int i = 0; i < n; ++i) {
    const core::Measurement m = feed.Next();
    truth.push_back(api::RadToDeg(feed.truth().state().x[core::kPlant + core::kPhi]));
    core::TelemetrySample s = feed.truth().Telemetry();
    s.phi_rad = m.phi_rad;
    s.psi_rad = m.psi_rad;
    s.delta_rad = m.delta_rad;
    const double unix_s = 1.7e9 + m.t_s;
    const std::string set =
        api::NmeaSentenceSet(s, static_cast<int64_t>(std::llround(unix_s * 1e9)));
    std::stringstream lines(set);
    for (std::string line; std::getline(lines, line);) {
      if (stamped) {
        char stamp[32];
        std::snprintf(stamp, sizeof stamp, "%.3f ", unix_s);
        log += stamp;
      }
      log += line + "\n";
    }
  }
  return log;
}

TEST(Track, NmeaLogsStampedOrAtAGivenRate) {
  const core::TwinConfig ship = Ship(5, 90, 61);
  for (bool stamped : {true, false}) {
    SCOPED_TRACE(stamped ? "stamped" : "un-stamped");
    ShipFeed feed(ship, 10, 62);
    std::vector<double> truth;
    const std::string log = NmeaLog(feed, 1200, truth, stamped);
    TrackOptions opt = OptionsFor(ship);
    opt.format = LogFormat::kNmea;
    if (!stamped) {
      EXPECT_FALSE(TrackLog(log, opt).error.empty());  // needs --hz
      opt.nmea_hz = 10;
    }
    const TrackResult r = TrackLog(log, opt);
    ASSERT_TRUE(r.error.empty()) << r.error;
    EXPECT_EQ(r.rejected, 0u) << (r.problems.empty() ? "" : r.problems[0]);
    EXPECT_EQ(r.applied, 1200u) << (r.problems.empty() ? "" : r.problems[0]);
    const double err = RollErrorRmsDeg(r.csv, truth, 300);
    std::printf("track NMEA (%s): roll error RMS %.4f deg after 30 s\n",
                stamped ? "stamped" : "10 Hz", err);
    EXPECT_LT(err, 0.2);
    EXPECT_EQ(TrackLog(log, opt).csv, r.csv);
  }
}

}  // namespace
}  // namespace shiptwin::tools
