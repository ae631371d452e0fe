// Views (views.h): telemetry frames, CSV, metrics, twin view, events, stream messages and
// forecasts carry exactly the contract's names and values (the documents of view_oracle.h), in
// the wire's one number and string form (json_text.h, docs/api.md "Conventions").
#include "api/views.h"

#include <gtest/gtest.h>

#include <bit>
#include <cmath>
#include <limits>
#include <random>
#include <set>
#include <string>
#include <vector>

#include "api/json_text.h"
#include "api/openapi.h"
#include "api/units.h"
#include "core/sea_inversion.h"
#include "tests/unit/api/json_oracle.h"
#include "tests/unit/api/telemetry_sample.h"
#include "tests/unit/api/view_oracle.h"
#include "tests/unit/core/measured_feed.h"

namespace shiptwin::api {
namespace {

using nlohmann::json;

// The contract's lists, restated here as the oracle.
const std::vector<std::string> kContractTelemetry = {"twin",
                                                     "seq",
                                                     "t_s",
                                                     "phi_deg",
                                                     "p_deg_s",
                                                     "psi_deg",
                                                     "r_deg_s",
                                                     "v_mps",
                                                     "psi_d_deg",
                                                     "delta_cmd_deg",
                                                     "delta_deg",
                                                     "fin_force_cmd_n",
                                                     "fin_force_n",
                                                     "fin_angle_deg",
                                                     "w_rudder_deg",
                                                     "w_fin_n",
                                                     "s1",
                                                     "s2",
                                                     "eta",
                                                     "phi_shadow_deg",
                                                     "rsr_roll_pct",
                                                     "rsr_roll_rate_pct",
                                                     "rot_deg_s",
                                                     "u_mps",
                                                     "lat_deg",
                                                     "lon_deg",
                                                     "cog_deg",
                                                     "sog_mps",
                                                     "nis",
                                                     "sd_v_mps",
                                                     "sd_p_deg_s",
                                                     "sd_r_deg_s",
                                                     "sd_phi_deg",
                                                     "sd_psi_deg",
                                                     "phi_meas_deg",
                                                     "psi_meas_deg",
                                                     "advised_delta_deg",
                                                     "advised_fin_force_n",
                                                     "nis_dof",
                                                     "tracking",
                                                     "status",
                                                     "tick_wall_unix_ns"};
const std::vector<std::string> kContractMetrics = {"rms_roll_deg",
                                                   "rms_roll_rate_deg_s",
                                                   "rms_roll_shadow_deg",
                                                   "rms_roll_rate_shadow_deg_s",
                                                   "rsr_roll_pct",
                                                   "rsr_roll_rate_pct",
                                                   "rudder_max_deg",
                                                   "rudder_rms_deg",
                                                   "fin_force_max_n",
                                                   "fin_force_rms_n",
                                                   "rudder_rate_limited_pct",
                                                   "fin_rate_limited_pct",
                                                   "heading_error_rms_deg",
                                                   "eta_max",
                                                   "duration_s"};

core::TelemetrySample Sample() { return test_fixture::TelemetrySampleWithEveryField(); }

std::vector<std::string> Keys(const json& j) {
  std::vector<std::string> k;
  for (auto it = j.begin(); it != j.end(); ++it) k.push_back(it.key());
  return k;
}

TEST(Views, TelemetryFieldNamesAreTheContracts) {
  std::vector<std::string> names(TelemetryFieldNames().begin(), TelemetryFieldNames().end());
  EXPECT_EQ(names, kContractTelemetry);
}

// The wire names come from the core lists by the unit rule: rad -> _deg, rad/s -> _deg_s.
TEST(Views, WireFieldsFollowTheUnitRule) {
  for (std::span<const WireField> list : {TelemetrySampleFields(), MetricFields()}) {
    for (const WireField& f : list) {
      EXPECT_EQ(f.key, ",\"" + f.name + "\":");
      EXPECT_FALSE(f.name.ends_with("_rad") || f.name.ends_with("_rad_s")) << f.name;
      if (f.degrees) {
        EXPECT_TRUE(f.unit == "deg" || f.unit == "deg/s") << f.name;
        EXPECT_TRUE(f.name.ends_with(f.unit == "deg" ? "_deg" : "_deg_s")) << f.name;
      } else {
        EXPECT_TRUE(f.unit != "rad" && f.unit != "rad/s") << f.name;
      }
      EXPECT_FALSE(f.description.empty()) << f.name;
    }
  }
  EXPECT_EQ(TelemetrySampleFields()[2].name, "phi_deg");
  EXPECT_EQ(TelemetrySampleFields()[3].unit, "deg/s");  // p_deg_s
  EXPECT_EQ(TelemetrySampleFields()[6].unit, "m/s");    // v_mps
  std::vector<std::string> numeric(TelemetryNumericFieldNames().begin(),
                                   TelemetryNumericFieldNames().end());
  // The doubles: every field but twin, seq, the enums, the integer nis_dof and the wall time.
  std::vector<std::string> want;
  for (auto it = kContractTelemetry.begin() + 2; it != kContractTelemetry.end() - 2; ++it) {
    if (*it != "tracking" && *it != "nis_dof") want.push_back(*it);
  }
  EXPECT_EQ(numeric, want);
  EXPECT_EQ(kTelemetryNumericFieldCount, want.size());
}

TEST(Views, TelemetryFrameHasExactlyTheFieldsInOrder) {
  const std::string text = TelemetryFrameJson("ship-1", Sample(), 1700000000123456789);
  const json j = json::parse(text);
  std::vector<std::string> want = {"type"};
  want.insert(want.end(), kContractTelemetry.begin(), kContractTelemetry.end());
  std::set<std::string> got_set;
  for (const auto& k : Keys(j)) got_set.insert(k);
  EXPECT_EQ(got_set, std::set<std::string>(want.begin(), want.end()));
  // Order on the wire: parse keys in textual order.
  size_t pos = 0;
  for (const std::string& k : want) {
    const size_t at = text.find("\"" + k + "\":", pos);
    ASSERT_NE(at, std::string::npos) << k;
    pos = at;
  }
  EXPECT_EQ(j["type"], "telemetry");
  EXPECT_EQ(j["twin"], "ship-1");
  EXPECT_EQ(j["seq"], 42);
  EXPECT_EQ(j["status"], "paused");
  EXPECT_EQ(j["tick_wall_unix_ns"], 1700000000123456789);
  EXPECT_EQ(j["phi_deg"].get<double>(), RadToDeg(0.1));
  EXPECT_EQ(j["psi_deg"].get<double>(), RadToDeg(7.0));
  EXPECT_EQ(j["psi_d_deg"].get<double>(), RadToDeg(DegToRad(10)));
  EXPECT_EQ(j["fin_force_n"].get<double>(), 1.25e4);
  EXPECT_EQ(j["w_fin_n"].get<double>(), -300.5);
  EXPECT_EQ(j["t_s"].get<double>(), 12.5);
  EXPECT_EQ(j["rsr_roll_rate_pct"].get<double>(), 88.25);
  EXPECT_TRUE(test_oracle::IsDocumentText(
      text, test_oracle::TelemetryFrameJson("ship-1", Sample(), 1700000000123456789)));
  const auto values = TelemetryNumericValues(Sample());
  for (size_t i = 0; i < values.size(); ++i) {
    EXPECT_EQ(values[i], test_oracle::kTelemetryNumeric[i].get(Sample()));
  }
}

TEST(Views, DoublesAreShortestRoundTrip) {
  core::TelemetrySample s = Sample();
  s.t_s = 0.1 + 0.2;  // 0.30000000000000004
  s.v_mps = 1e-300;
  const std::string text = TelemetryFrameJson("a", s, 0);
  EXPECT_NE(text.find("\"t_s\":0.30000000000000004,"), std::string::npos) << text;
  EXPECT_EQ(json::parse(text)["v_mps"].get<double>(), 1e-300);
  std::string out;
  AppendJsonNumber(out, 7.0);
  EXPECT_EQ(out, "7");
}

TEST(Views, NonFiniteValuesAreNull) {
  core::TelemetrySample s = Sample();
  s.phi_rad = std::numeric_limits<double>::quiet_NaN();
  s.p_rad_s = std::numeric_limits<double>::infinity();
  const json j = json::parse(TelemetryFrameJson("a", s, 0));
  EXPECT_TRUE(j["phi_deg"].is_null());
  EXPECT_TRUE(j["p_deg_s"].is_null());
}

// The estimator's telemetry: degrees by the unit rule, the tracking status by name, the
// measured values null until measured (a default sample: a simulated twin's).
TEST(Views, EstimatorTelemetryFields) {
  const json j = json::parse(TelemetryFrameJson("a", Sample(), 0));
  EXPECT_EQ(j["tracking"], "degraded");
  EXPECT_EQ(j["nis"], 3.75);
  EXPECT_EQ(j["nis_dof"], 3);
  EXPECT_TRUE(j["nis_dof"].is_number_integer());
  EXPECT_EQ(j["sd_v_mps"], 0.02);
  EXPECT_EQ(j["sd_p_deg_s"].get<double>(), RadToDeg(0.0015));
  EXPECT_EQ(j["sd_r_deg_s"].get<double>(), RadToDeg(0.0007));
  EXPECT_EQ(j["sd_phi_deg"].get<double>(), RadToDeg(0.0006));
  EXPECT_EQ(j["sd_psi_deg"].get<double>(), RadToDeg(0.0011));
  EXPECT_EQ(j["phi_meas_deg"].get<double>(), RadToDeg(0.11));
  EXPECT_EQ(j["psi_meas_deg"].get<double>(), RadToDeg(6.9));
  EXPECT_EQ(j["advised_delta_deg"].get<double>(), RadToDeg(-0.03));
  EXPECT_EQ(j["advised_fin_force_n"], 2.5e3);
  const json sim = json::parse(TelemetryFrameJson("s", core::TelemetrySample{}, 0));
  EXPECT_EQ(sim["tracking"], "none");
  EXPECT_TRUE(sim["phi_meas_deg"].is_null());
  EXPECT_TRUE(sim["psi_meas_deg"].is_null());
  EXPECT_EQ(sim["nis"], 0);
  EXPECT_EQ(sim["sd_phi_deg"], 0);
  // Every non-finite value of the new doubles is null, each on its own.
  for (const char* name :
       {"nis", "sd_v_mps", "sd_p_deg_s", "sd_r_deg_s", "sd_phi_deg", "sd_psi_deg", "phi_meas_deg",
        "psi_meas_deg", "advised_delta_deg", "advised_fin_force_n"}) {
    for (double bad :
         {std::numeric_limits<double>::quiet_NaN(), std::numeric_limits<double>::infinity(),
          -std::numeric_limits<double>::infinity()}) {
      core::TelemetrySample t = Sample();
      core::TelemetrySample::Visit(t, [&](auto& member, const core::FieldInfo& info) {
        if constexpr (std::is_same_v<std::remove_cvref_t<decltype(member)>, double>) {
          std::string wire(info.name);
          if (wire.ends_with("_rad_s")) wire.replace(wire.size() - 6, 6, "_deg_s");
          if (wire.ends_with("_rad")) wire.replace(wire.size() - 4, 4, "_deg");
          if (wire == name) member = bad;
        }
      });
      const std::string text = TelemetryFrameJson("a", t, 0);
      const json f = json::parse(text);
      EXPECT_TRUE(f[name].is_null()) << name << " " << bad;
      EXPECT_TRUE(test_oracle::IsDocumentText(text, test_oracle::TelemetryFrameJson("a", t, 0)))
          << name;
      std::string csv;
      AppendTelemetryCsvRow(csv, "a", t, 0);
      EXPECT_NE(csv.find(std::isnan(bad) ? ",nan,"
                         : bad > 0       ? ",inf,"
                                         : ",-inf,"),
                std::string::npos)
          << csv;
    }
  }
}

// The members of an object against an OpenAPI schema's properties, recursively through
// objects, arrays of objects and $refs: the same names, nothing missing, nothing extra.
void ExpectSameMembers(const json& value, const json& schema, const json& schemas,
                       const std::string& at) {
  const json& s =
      schema.contains("$ref")
          ? schemas[std::string(schema["$ref"]).substr(std::string("#/components/schemas/").size())]
          : schema;
  if (value.is_array() && s.contains("items")) {
    for (const json& e : value) ExpectSameMembers(e, s["items"], schemas, at + "/*");
    return;
  }
  if (!value.is_object() || !s.contains("properties")) return;
  std::set<std::string> have, want;
  for (auto it = value.begin(); it != value.end(); ++it) have.insert(it.key());
  for (auto it = s["properties"].begin(); it != s["properties"].end(); ++it) want.insert(it.key());
  EXPECT_EQ(have, want) << at;
  for (auto it = value.begin(); it != value.end(); ++it) {
    if (s["properties"].contains(it.key())) {
      ExpectSameMembers(*it, s["properties"][it.key()], schemas, at + "/" + it.key());
    }
  }
}

// A measured twin's estimate.sea: nulls before the first item (with the prior), then the
// estimate with its spreads, every branch of the inversion in following seas and the chosen
// one by the prior's T1; the members are the OpenAPI document's SeaEstimate. Off, or on a
// simulated twin, there is no sea member.
TEST(Views, EstimateSeaObject) {
  core::TwinConfig truth;
  truth.seed = 4;
  truth.sea.sea_state = 5;
  truth.sea.encounter_angle_rad = 45 * core::kDegToRad;  // following seas: three branches
  core::TwinConfig cfg = truth;
  cfg.source = core::TwinSource::kMeasured;
  core::Twin twin(cfg);
  const json schemas = OpenApiDocument()["components"]["schemas"];
  auto sea_of = [](const core::Twin& t) {
    std::string text;
    AppendEstimateSeaJson(text, t);
    return text.empty() ? json() : json::parse(text);
  };
  const json before = sea_of(twin);
  ExpectSameMembers(before, schemas["SeaEstimate"], schemas, "");
  EXPECT_TRUE(before["omega0_rad_s"].is_null());
  EXPECT_TRUE(before["hs_m"].is_null());
  EXPECT_TRUE(before["branch"].is_null());
  EXPECT_TRUE(before["branches"].empty());
  EXPECT_EQ(before["note"], "no measurement yet");
  EXPECT_EQ(before["prior"]["hs_m"], 2.5);
  EXPECT_EQ(before["prior"]["t1_s"], 7.5);
  EXPECT_EQ(before["prior"]["kw_fin"].get<double>(), twin.wave_filter().kw_fin);
  EXPECT_EQ(before["roll_mode"]["estimated"], false);

  core::testing::ShipFeed feed(truth, 10, 8);
  for (int i = 0; i < 600; ++i) ASSERT_TRUE(twin.Measure(feed.Next()).applied);
  const json j = sea_of(twin);
  ExpectSameMembers(j, schemas["SeaEstimate"], schemas, "");
  const core::EstimatorState& e = twin.state().estimator;
  const core::SeaReading r = core::ReadSea(twin.estimator_model(), e);
  EXPECT_EQ(j["omega0_rad_s"].get<double>(), r.waves.omega0_rad_s);
  EXPECT_DOUBLE_EQ(j["kw_fin_sd"].get<double>(), r.waves.kw_fin * r.sd[core::kSeaLnKwFin]);
  EXPECT_EQ(j["kw_rudder"].get<double>(), r.waves.kw_rudder);
  EXPECT_TRUE(j["note"].is_null());
  // 45 deg at 7 m/s: the rising and falling sides of w_e(w) and the overtaking waves.
  ASSERT_EQ(j["branches"].size(), 3u);
  const core::SeaInversion inv =
      core::InvertSea(r.waves.omega0_rad_s, r.waves.kw_fin, core::ReportedSea(e).P(0, 0),
                      core::ReportedSea(e).P(1, 1), core::ReportedSea(e).P(0, 1),
                      twin.wave_filter().encounter_angle_rad, twin.config().speed_mps, 7.5);
  ASSERT_EQ(inv.count, 3);
  for (int i = 0; i < 3; ++i) {
    EXPECT_EQ(j["branches"][i]["t1_s"].get<double>(), inv.branches[i].t1_s);
    EXPECT_EQ(j["branches"][i]["overtaking"], inv.branches[i].overtaking);
  }
  EXPECT_TRUE(j["branches"][2]["overtaking"].get<bool>());
  const int chosen = j["branch"].get<int>();
  EXPECT_EQ(chosen, inv.chosen);
  EXPECT_EQ(j["hs_m"], j["branches"][chosen]["hs_m"]);
  EXPECT_EQ(j["t1_s"], j["branches"][chosen]["t1_s"]);
  for (const json& b : j["branches"]) {
    EXPECT_GE(std::abs(b["t1_s"].get<double>() - 7.5), std::abs(j["t1_s"].get<double>() - 7.5));
  }
  // The twin view carries it as estimate.sea; the estimate's wave-input spread uses its gains.
  const json view = json::parse(TwinViewText({"m1", ""}, twin, false));
  EXPECT_EQ(view["estimate"]["sea"], j);
  EXPECT_EQ(view["config"]["sea_estimation"], json({{"enabled", true}, {"roll_mode", false}}));
  EXPECT_EQ(view["sea_effective"]["kw_fin"].get<double>(), twin.wave_filter().kw_fin);

  core::TwinConfig off = cfg;
  off.sea_estimation.enabled = false;
  EXPECT_TRUE(sea_of(core::Twin(off)).is_null());
  EXPECT_FALSE(
      json::parse(TwinViewText({"m2", ""}, core::Twin(off), false))["estimate"].contains("sea"));
  EXPECT_TRUE(sea_of(core::Twin(truth)).is_null());
}

// A measured twin's estimate object: every member, sd in wire units (degrees where the name
// says so, the wave inputs through the filter gains), nulls before the first item.
TEST(Views, EstimateObject) {
  core::EstimatorState e;
  e.initialised = true;
  e.status = core::TrackingStatus::kTracking;
  e.nis = 2.5;
  e.nis_dof = 3;
  e.nis_inside = 0.875;
  e.updates = 1200;
  e.gated = 7;
  e.resets = 1;
  for (int i = 0; i < core::kEstStates; ++i) e.P(i, i) = 1e-4 * (i + 1) * (i + 1);
  e.P(0, 1) = e.P(1, 0) = 5e-5;  // off-diagonal terms do not enter
  core::WaveFilterParams waves;
  waves.kw_rudder = -0.02;
  waves.kw_fin = 3000;
  EstimateClock clock{.clock_offset_s = 1.7e9, .last_item_age_s = 0.125};
  std::string text = "x";
  AppendEstimateJson(text, e, 1000.5, waves, clock);
  ASSERT_EQ(text[0], 'x');
  const json j = json::parse(text.substr(1));
  auto sd = [&](int i) { return 1e-2 * (i + 1); };
  const json want = {{"tracking", "tracking"},
                     {"nis", 2.5},
                     {"nis_dof", 3},
                     {"nis_inside", 0.875},
                     {"updates", 1200},
                     {"gated", 7},
                     {"resets", 1},
                     {"origin_s", 1000.5},
                     {"clock_offset_s", 1.7e9},
                     {"last_item_age_s", 0.125},
                     {"sd",
                      {{"v_mps", std::sqrt(e.P(0, 0))},
                       {"p_deg_s", RadToDeg(std::sqrt(e.P(1, 1)))},
                       {"r_deg_s", RadToDeg(std::sqrt(e.P(2, 2)))},
                       {"phi_deg", RadToDeg(std::sqrt(e.P(3, 3)))},
                       {"psi_deg", RadToDeg(std::sqrt(e.P(4, 4)))},
                       {"delta_deg", RadToDeg(std::sqrt(e.P(5, 5)))},
                       {"fin_force_n", std::sqrt(e.P(6, 6))},
                       {"w_rudder_deg", RadToDeg(0.02 * std::sqrt(e.P(8, 8)))},
                       {"w_fin_n", 3000 * std::sqrt(e.P(10, 10))}}}};
  EXPECT_EQ(j, want) << j.dump();
  EXPECT_NEAR(j["sd"]["phi_deg"].get<double>(), RadToDeg(sd(3)), 1e-12);
  EXPECT_TRUE(test_oracle::IsDocumentText(text.substr(1), want));
  std::vector<std::string> names;
  for (auto it = j["sd"].begin(); it != j["sd"].end(); ++it) names.push_back(it.key());
  EXPECT_EQ(names.size(), EstimateSdNames().size());
  // Before the first item: no origin, no clock, no spread.
  core::EstimatorState fresh;
  std::string before;
  AppendEstimateJson(before, fresh, std::numeric_limits<double>::quiet_NaN(), waves, {});
  const json b = json::parse(before);
  EXPECT_EQ(b["tracking"], "converging");
  EXPECT_EQ(b["updates"], 0);
  EXPECT_TRUE(b["origin_s"].is_null());
  EXPECT_TRUE(b["clock_offset_s"].is_null());
  EXPECT_TRUE(b["last_item_age_s"].is_null());
  for (auto it = b["sd"].begin(); it != b["sd"].end(); ++it) {
    EXPECT_TRUE(it->is_null()) << it.key();
  }
}

struct TestRejection {
  size_t index;
  std::string pointer, reason, detail;
};

TEST(Views, MeasureAck) {
  const std::vector<TestRejection> rejected = {
      {2, "/items/2/phi_deg", "out_of_range", "must be in [-60, 60] deg, got 75"},
      {5, "/items/5", "out_of_order", "t_s 11.5 is before the last applied item's 12"},
      {7, "/items/7/psi_deg", "non_finite", "quote \" and\nnewline"}};
  std::string rest;
  AppendMeasureAckJson(rest, 40, rejected, 1, 12.25, core::TrackingStatus::kConverging, false);
  const json want_rest = {
      {"accepted", 40},
      {"rejected", json::array({{{"index", 2},
                                 {"pointer", "/items/2/phi_deg"},
                                 {"reason", "out_of_range"},
                                 {"detail", "must be in [-60, 60] deg, got 75"}},
                                {{"index", 5},
                                 {"pointer", "/items/5"},
                                 {"reason", "out_of_order"},
                                 {"detail", "t_s 11.5 is before the last applied item's 12"}},
                                {{"index", 7},
                                 {"pointer", "/items/7/psi_deg"},
                                 {"reason", "non_finite"},
                                 {"detail", "quote \" and\nnewline"}}})},
      {"ignored", 1},
      {"t_s", 12.25},
      {"tracking", "converging"}};
  EXPECT_TRUE(test_oracle::IsDocumentText(rest, want_rest)) << rest;
  EXPECT_TRUE(rest.starts_with("{\"accepted\":40,"));
  std::string msg;
  AppendMeasureAckJson(msg, 0, std::vector<TestRejection>{}, 0,
                       std::numeric_limits<double>::quiet_NaN(), core::TrackingStatus::kStale,
                       true);
  const json want_msg = {{"type", "measure_ack"}, {"accepted", 0},  {"rejected", json::array()},
                         {"ignored", 0},          {"t_s", nullptr}, {"tracking", "stale"}};
  EXPECT_TRUE(test_oracle::IsDocumentText(msg, want_msg)) << msg;
  EXPECT_TRUE(msg.starts_with("{\"type\":\"measure_ack\","));
}

TEST(Views, CsvColumnsAreTheTelemetryNames) {
  std::string header = TelemetryCsvHeader();
  ASSERT_EQ(header.back(), '\n');
  header.pop_back();
  std::vector<std::string> cols;
  size_t start = 0;
  while (true) {
    const size_t comma = header.find(',', start);
    cols.push_back(header.substr(start, comma - start));
    if (comma == std::string::npos) break;
    start = comma + 1;
  }
  EXPECT_EQ(cols, kContractTelemetry);
  std::string rows;
  AppendTelemetryCsvRow(rows, "ship-1", Sample(), 99);
  AppendTelemetryCsvRow(rows, "ship-1", Sample(), 100);
  EXPECT_EQ(std::count(rows.begin(), rows.end(), '\n'), 2);
  const std::string first = rows.substr(0, rows.find('\n'));
  EXPECT_EQ(std::count(first.begin(), first.end(), ','), static_cast<long>(cols.size() - 1));
  EXPECT_EQ(first.rfind("ship-1,42,12.5,", 0), 0u) << first;
  EXPECT_NE(first.find(",paused,99"), std::string::npos) << first;
}

TEST(Views, StateOmitsFrameMetadata) {
  std::string text;
  AppendTelemetryStateJson(text, Sample());
  const json st = json::parse(text);
  EXPECT_FALSE(st.contains("type"));
  EXPECT_FALSE(st.contains("twin"));
  EXPECT_FALSE(st.contains("tick_wall_unix_ns"));
  EXPECT_EQ(st.size(), kContractTelemetry.size() - 2);
  EXPECT_EQ(st["phi_deg"].get<double>(), RadToDeg(0.1));
  EXPECT_TRUE(test_oracle::IsDocumentText(text, test_oracle::TelemetryStateJson(Sample())));
}

TEST(Views, MetricsBlocks) {
  std::vector<std::string> names(MetricNames().begin(), MetricNames().end());
  EXPECT_EQ(names, kContractMetrics);
  core::MetricsReport rep;
  rep.since_reset.rms_roll_rad = DegToRad(2);
  rep.since_reset.rms_roll_rate_rad_s = 0.01;
  rep.since_reset.heading_error_rms_rad = 0.02;
  rep.since_reset.fin_force_max_n = 5e4;
  rep.window.rsr_roll_pct = 90;
  rep.window.duration_s = 60;
  rep.window.eta_max = std::numeric_limits<double>::quiet_NaN();
  std::string text;
  AppendMetricsJson(text, rep);
  EXPECT_TRUE(test_oracle::IsDocumentText(text, test_oracle::MetricsJson(rep)));
  const json m = json::parse(text);
  EXPECT_EQ(Keys(m), (std::vector<std::string>{"since_reset", "window"}));
  std::set<std::string> got;
  for (const auto& k : Keys(m["window"])) got.insert(k);
  EXPECT_EQ(got, std::set<std::string>(kContractMetrics.begin(), kContractMetrics.end()));
  EXPECT_NEAR(m["since_reset"]["rms_roll_deg"].get<double>(), 2.0, 1e-12);
  EXPECT_EQ(m["since_reset"]["rms_roll_rate_deg_s"].get<double>(), RadToDeg(0.01));
  EXPECT_EQ(m["since_reset"]["heading_error_rms_deg"].get<double>(), RadToDeg(0.02));
  EXPECT_EQ(m["since_reset"]["fin_force_max_n"], 5e4);
  EXPECT_EQ(m["window"]["rsr_roll_pct"], 90.0);
  EXPECT_EQ(m["window"]["duration_s"], 60.0);
  EXPECT_TRUE(m["window"]["eta_max"].is_null());
  EXPECT_NE(text.find("\"duration_s\":60}"), std::string::npos) << text;  // not 60.0
  const JsonMember extra[] = {{"twin", "\"a\""}, {"t_s", "1.5"}};
  std::string with;
  AppendMetricsJson(with, rep, extra);
  json want = test_oracle::MetricsJson(rep);
  want["twin"] = "a";
  want["t_s"] = 1.5;
  EXPECT_TRUE(test_oracle::IsDocumentText(with, want));
}

TEST(Views, TwinView) {
  core::TwinConfig cfg;
  cfg.seed = 9;
  core::Twin twin(cfg);
  for (int i = 0; i < 25; ++i) twin.Step();
  TwinSpec id;
  id.id = "v1";
  id.name = "Viewed";
  const std::string text = TwinViewText(id, twin, true);
  const json v = json::parse(text);
  for (const char* k : {"id", "name", "status", "fault_reason", "t_s", "seq", "config", "state",
                        "metrics", "limits", "sea_effective"}) {
    EXPECT_TRUE(v.contains(k)) << k;
  }
  EXPECT_EQ(v["id"], "v1");
  EXPECT_EQ(v["name"], "Viewed");
  EXPECT_EQ(v["status"], "running");
  EXPECT_TRUE(v["fault_reason"].is_null());
  EXPECT_EQ(v["t_s"].get<double>(), twin.state().t_s);
  EXPECT_EQ(v["seq"], 5);
  EXPECT_EQ(v["config"]["seed"], 9);
  EXPECT_EQ(v["config"]["id"], "v1");
  EXPECT_EQ(v["state"]["seq"], 5);
  EXPECT_TRUE(v["metrics"].contains("window"));
  EXPECT_EQ(v["limits"]["rudder_max_deg"], 40.0);
  EXPECT_NEAR(v["limits"]["fin_force_max_n"].get<double>(), 1.5e5 / 23.0 * 28.8, 1e-6);
  EXPECT_EQ(v["sea_effective"]["hs_m"], 2.5);
  EXPECT_FALSE(json::parse(TwinViewText(id, twin, false)).contains("state"));
  // One number form: integral values without ".0" (nlohmann's dump wrote "10.0", "40.0").
  EXPECT_NE(text.find("\"telemetry_hz\":10,"), std::string::npos) << text;
  EXPECT_NE(text.find("\"rudder_max_deg\":40,"), std::string::npos) << text;
  EXPECT_NE(text.find("\"hs_m\":2.5,"), std::string::npos) << text;

  twin.Fault("test fault");
  const json f = json::parse(TwinViewText(id, twin, false));
  EXPECT_EQ(f["status"], "faulted");
  EXPECT_EQ(f["fault_reason"], "test fault");
}

TEST(Views, Events) {
  std::vector<std::string> kinds;
  for (EventKind k : AllEventKinds()) kinds.push_back(ToWire(k));
  EXPECT_EQ(kinds, (std::vector<std::string>{"setpoint_changed", "sea_changed",
                                             "controller_changed", "paused", "resumed", "reset",
                                             "faulted", "deleted", "restored"}));
  std::string text;
  AppendEventJson(text, EventKind::kSetpointChanged, "a", 3.5, 7, R"({"setpoint_deg":10})", 2, 9);
  const json e = json::parse(text);
  EXPECT_EQ(e["type"], "event");
  EXPECT_EQ(e["kind"], "setpoint_changed");
  EXPECT_EQ(e["twin"], "a");
  EXPECT_EQ(e["t_s"], 3.5);
  EXPECT_EQ(e["seq"], 7);
  EXPECT_EQ(e["details"]["setpoint_deg"], 10);
  EXPECT_EQ(e["event_id"], 2);
  EXPECT_EQ(e["wall_unix_ns"], 9);
}

// The event written as text is the oracle's document.
TEST(Views, EventTextIsTheDocument) {
  const std::vector<json> details = {json::object(),
                                     {{"setpoint_deg", 12.5}, {"previous_deg", -0.1}},
                                     {{"reason", "diverged: \"phi\" = nan\n"}},
                                     {{"sea", {{"sea_state", 5}}}, {"previous", nullptr}}};
  const std::vector<std::string> twins = {"a", "b-2", "caf\xC3\xA9"};
  const std::vector<double> times = {0.0, 3.52, 1e-7, NAN, 86400.125};
  int n = 0;
  for (EventKind kind : AllEventKinds()) {
    for (size_t i = 0; i < details.size(); ++i) {
      const std::string& twin = twins[(static_cast<size_t>(n) + i) % twins.size()];
      const double t_s = times[(static_cast<size_t>(n) + i) % times.size()];
      const json dom = test_oracle::EventJson(ToWire(kind), twin, t_s, 40 + i, details[i], 9 + i,
                                              int64_t{1765000000123456789});
      std::string text;
      AppendEventJson(text, kind, twin, t_s, 40 + i, JsonText(details[i]), 9 + i,
                      int64_t{1765000000123456789});
      ASSERT_TRUE(test_oracle::IsDocumentText(text, dom)) << ToWire(kind);
      ++n;
    }
  }
  EXPECT_EQ(n, 9 * 4);
}

TEST(Views, StreamMessages) {
  core::Twin twin{core::TwinConfig{}};
  TwinSpec id;
  id.id = "h";
  const std::string view = TwinViewText(id, twin, false);
  const json hello = json::parse(HelloJson(123, view));
  EXPECT_EQ(hello["type"], "hello");
  EXPECT_EQ(hello["schema_version"], std::string(kSchemaVersion));
  EXPECT_EQ(hello["server_time_unix_ns"], 123);
  EXPECT_EQ(hello["twin"], json::parse(view));
  EXPECT_FALSE(hello["twin"].contains("state"));
  EXPECT_EQ(hello["twin"]["name"], "h");
  const json fleet = json::parse(HelloJson(5));
  EXPECT_EQ(fleet, json({{"type", "hello"}, {"schema_version", "1"}, {"server_time_unix_ns", 5}}));
  EXPECT_EQ(json::parse(GapJson("h", 3, 9)),
            json({{"type", "gap"}, {"twin", "h"}, {"from_seq", 3}, {"to_seq", 9}}));
  const Problem problem = MakeProblem(404, "no such \"twin\"\n");
  const std::string err = ErrorMessageJson(problem);
  EXPECT_TRUE(test_oracle::IsDocumentText(
      err, json({{"type", "error"}, {"problem", ProblemToJson(problem)}})));
  EXPECT_EQ(json::parse(PongJson(1)), json({{"type", "pong"}, {"server_time_unix_ns", 1}}));
}

TEST(Views, ForecastResult) {
  core::TwinConfig cfg;
  cfg.sea.encounter_mode = core::EncounterMode::kFollowsHeading;
  core::Twin twin{cfg};
  std::vector<core::TelemetrySample> traj = {twin.Telemetry()};
  for (int i = 0; i < 30; ++i) twin.Step();
  traj.push_back(twin.Telemetry());
  for (bool with : {true, false}) {
    std::string text;
    AppendForecastJson(text, 10, twin, traj, with);
    ASSERT_TRUE(test_oracle::IsDocumentText(text, test_oracle::ForecastJson(10, twin, traj, with)));
    EXPECT_EQ(json::parse(text).contains("trajectory"), with);
  }
  const JsonMember from[] = {{"twin", "\"f\""}, {"from_seq", "3"}};
  std::string text;
  AppendForecastJson(text, 10, twin, traj, false, from);
  json want = test_oracle::ForecastJson(10, twin, traj, false);
  want["twin"] = "f";
  want["from_seq"] = 3;
  EXPECT_TRUE(test_oracle::IsDocumentText(text, want));
}

// The one number form: std::to_chars' shortest round trip ("10", "0.1", "1e-05"), null when not
// finite; it reads back as the same double.
TEST(Views, JsonNumberIsShortestRoundTrip) {
  const std::vector<std::pair<double, std::string>> pinned = {
      {10.0, "10"},        {0.1, "0.1"},
      {1e-5, "1e-05"},     {7.0, "7"},
      {-0.0, "-0"},        {2.5, "2.5"},
      {1e21, "1e+21"},     {123456789.0, "123456789"},
      {NAN, "null"},       {INFINITY, "null"},
      {-INFINITY, "null"}, {0.30000000000000004, "0.30000000000000004"}};
  for (const auto& [v, want] : pinned) {
    std::string got;
    AppendJsonNumber(got, v);
    EXPECT_EQ(got, want);
  }
  std::mt19937_64 rng(3);
  for (int i = 0; i < 100000; ++i) {
    const uint64_t bits = rng();
    const double v = i % 2 ? std::bit_cast<double>(bits)
                           : static_cast<double>(static_cast<int64_t>(bits % 2000001) - 1000000) /
                                 std::pow(10.0, static_cast<double>(bits % 9));
    std::string got;
    AppendJsonNumber(got, v);
    if (!std::isfinite(v)) {
      ASSERT_EQ(got, "null");
      continue;
    }
    char buf[32];
    ASSERT_EQ(got, std::string(buf, std::to_chars(buf, buf + sizeof buf, v).ptr));
    ASSERT_EQ(std::bit_cast<uint64_t>(json::parse(got).get<double>()), std::bit_cast<uint64_t>(v))
        << got;
  }
}

TEST(Views, JsonStringIsTheDocumentsDump) {
  std::vector<std::string> values = {"",
                                     "plain",
                                     "q\"uote",
                                     "back\\slash",
                                     "\b\f\n\r\t",
                                     std::string("nul\0x", 5),
                                     "\x01\x1f\x7f",
                                     "caf\xC3\xA9",
                                     "\xE2\x9B\xB5",
                                     "bad \xC3\x28",
                                     "\xff",
                                     "trunc \xE2\x9B",
                                     "\xED\xA0\x80",
                                     "/slash"};
  for (int c = 0; c < 256; ++c) values.emplace_back(1, static_cast<char>(c));
  // Random byte strings, mostly bytes of UTF-8 sequences (leads, continuations, invalid ones).
  std::mt19937_64 rng(11);
  const unsigned char pool[] = {'a',  '"',  '\\', '\n', 0x01, 0x7f, 0x80, 0x8f, 0x90, 0x9f, 0xa0,
                                0xbf, 0xc0, 0xc2, 0xdf, 0xe0, 0xed, 0xef, 0xf0, 0xf4, 0xf5, 0xff};
  for (int i = 0; i < 20000; ++i) {
    std::string v(rng() % 9, ' ');
    for (char& c : v) c = static_cast<char>(pool[rng() % sizeof pool]);
    values.push_back(v);
  }
  for (const std::string& v : values) {
    std::string got;
    AppendJsonString(got, v);
    ASSERT_EQ(got, json(v).dump(-1, ' ', false, json::error_handler_t::replace)) << v;
  }
}

// A nlohmann document is written in the same forms (numbers, strings), members in key order.
TEST(Views, JsonValueUsesTheSameWriters) {
  const json doc = {{"b", {1.0, 0.1, -3, 18446744073709551615ull, nullptr, true, false}},
                    {"a", {{"s", "caf\xC3\xA9 \"q\" \xff"}, {"n", NAN}, {"e", 1e-5}}},
                    {"empty", json::object()},
                    {"list", json::array()}};
  const std::string text = JsonText(doc);
  EXPECT_EQ(text,
            "{\"a\":{\"e\":1e-05,\"n\":null,\"s\":\"caf\xC3\xA9 \\\"q\\\" \xEF\xBF\xBD\"},"
            "\"b\":[1,0.1,-3,18446744073709551615,null,true,false],\"empty\":{},\"list\":[]}");
  EXPECT_TRUE(test_oracle::IsDocumentText(text, doc));
  std::string members = "{\"x\":1";
  const JsonMember m[] = {{"y", "[2]"}, {"z", "\"3\""}};
  AppendJsonMembers(members, m);
  EXPECT_EQ(members, R"({"x":1,"y":[2],"z":"3")");
}

// The view written as text is the oracle's document with the extra members set:
// configurations, controller modes, ticks, runtime changes, paused, faulted (also by a
// non-finite state), names and fault reasons that need escaping or are not UTF-8.
TEST(Views, TwinViewTextIsTheDocumentsDump) {
  const std::vector<std::string> bodies = {
      R"({})",
      R"({"model_variant": "mss", "integrator": "cvode", "seed": 5})",
      R"({"sea": {"hs_m": 3.25, "t1_s": 8.1, "encounter_angle_deg": 47.3,
          "encounter_mode": "follows_heading"}, "controller": {"mode": "baseline"}})",
      R"({"sea": {"sea_state": 0}, "controller": {"mode": "off"}, "speed_mps": 3.3})",
      R"({"control_hz": 100, "telemetry_hz": 25, "time_scale": 0.5, "metrics_window_s": 10,
          "initial_state": {"phi_deg": 12.5, "v_mps": -0.3, "psi_deg": 710}})",
      R"({"heading": {"setpoint_deg": -179.9}, "actuators": {"fin_max_deg": 0.7,
          "rudder_rate_deg_s": 0.1}, "controller": {"vsc": {"k_roll_rad_s2": 1e-5}}})"};
  const std::vector<std::pair<std::string, std::string>> identities = {
      {"a1", ""},         {"a1", "Ship A"},  {"b-2", "caf\xC3\xA9 \xE2\x9B\xB5"},
      {"c", "tab\there"}, {"d", "bad \xff"}, {"", ""}};
  const std::string rtf = [] {
    std::string t;
    AppendJsonNumber(t, 0.99891);
    return t;
  }();
  const std::vector<std::vector<JsonMember>> extras = {
      {},
      {{"real_time_factor", rtf}, {"tick_lateness_max_s", "1e-05"}},
      {{"tick_lateness_max_s", "0"}, {"real_time_factor", "null"}, {"aaa", "1"}, {"zzz", "[]"}},
      {{"forked_from", "\"b-2\""}, {"m", "2"}}};
  int n = 0;
  for (size_t b = 0; b < bodies.size(); ++b) {
    Result<TwinSpec> parsed = ParseTwinSpec(json::parse(bodies[b]));
    ASSERT_TRUE(parsed.ok()) << bodies[b];
    for (int variant = 0; variant < 7; ++variant) {
      TwinSpec spec = parsed.value();
      spec.id = identities[(b + static_cast<size_t>(variant)) % identities.size()].first;
      spec.name = identities[(b + static_cast<size_t>(variant)) % identities.size()].second;
      core::TwinConfig config = spec.config;
      if (variant == 6) config.initial_state.v_mps = std::numeric_limits<double>::quiet_NaN();
      core::Twin twin(config);
      for (int i = 0; i < variant * 40; ++i) twin.Step();
      if (variant == 2) twin.SetHeadingSetpoint(DegToRad(33.3));
      if (variant == 3) {
        core::ControllerConfig c = config.controller;
        c.mode = core::ControllerMode::kBaseline;
        twin.SetController(c);
        twin.Step();
        twin.SetPaused(true);
      }
      if (variant == 4) twin.Fault("diverged: \"x\" = nan\nat t=3.2 s");
      if (variant == 5)
        twin.Fault(
            "d\xC3\xA9"
            "faut \xC3\x28");
      for (int i = 0; i < 3; ++i) twin.Step();
      for (bool include_state : {true, false}) {
        for (const std::vector<JsonMember>& extra : extras) {
          json dom = test_oracle::TwinViewJson(spec, twin, include_state);
          for (const JsonMember& m : extra) dom[std::string(m.key)] = json::parse(m.value_json);
          const std::string text = TwinViewText(spec, twin, include_state, extra);
          ASSERT_TRUE(test_oracle::IsDocumentText(text, dom))
              << bodies[b] << " variant " << variant;
          std::string appended = "[";
          AppendTwinViewJson(appended, spec, twin, include_state, extra);
          ASSERT_EQ(appended, "[" + text);
          ++n;
        }
      }
    }
  }
  EXPECT_EQ(n, 6 * 7 * 2 * 4);
}

}  // namespace
}  // namespace shiptwin::api
