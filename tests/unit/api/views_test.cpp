// Views (views.h): telemetry frames, CSV, metrics, twin view and stream messages carry exactly
// the contract's names (docs/api.md "WebSocket", "Twin view").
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
#include "api/units.h"
#include "tests/unit/api/json_oracle.h"
#include "tests/unit/api/telemetry_sample.h"

namespace shiptwin::api {
namespace {

using nlohmann::json;

// The contract's lists, restated here as the oracle.
const std::vector<std::string> kContractTelemetry = {"twin",         "seq",
                                                     "t_s",          "phi_deg",
                                                     "p_deg_s",      "psi_deg",
                                                     "r_deg_s",      "v_mps",
                                                     "psi_d_deg",    "delta_cmd_deg",
                                                     "delta_deg",    "fin_force_cmd_n",
                                                     "fin_force_n",  "fin_angle_deg",
                                                     "w_rudder_deg", "w_fin_n",
                                                     "s1",           "s2",
                                                     "eta",          "phi_shadow_deg",
                                                     "rsr_roll_pct", "rsr_roll_rate_pct",
                                                     "status",       "tick_wall_unix_ns"};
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
}

TEST(Views, DoublesAreShortestRoundTrip) {
  core::TelemetrySample s = Sample();
  s.t_s = 0.1 + 0.2;  // 0.30000000000000004
  s.v_mps = 1e-300;
  const std::string text = TelemetryFrameJson("a", s, 0);
  EXPECT_NE(text.find("\"t_s\":0.30000000000000004,"), std::string::npos) << text;
  EXPECT_EQ(json::parse(text)["v_mps"].get<double>(), 1e-300);
  std::string out;
  AppendDouble(out, 7.0);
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
  const json st = TelemetryStateJson(Sample());
  EXPECT_FALSE(st.contains("type"));
  EXPECT_FALSE(st.contains("twin"));
  EXPECT_FALSE(st.contains("tick_wall_unix_ns"));
  EXPECT_EQ(st.size(), kContractTelemetry.size() - 2);
  EXPECT_EQ(st["phi_deg"].get<double>(), RadToDeg(0.1));
}

TEST(Views, MetricsBlocks) {
  std::vector<std::string> names(MetricNames().begin(), MetricNames().end());
  EXPECT_EQ(names, kContractMetrics);
  core::MetricsReport rep;
  rep.since_reset.rms_roll = DegToRad(2);
  rep.since_reset.fin_force_max = 5e4;
  rep.window.rsr_roll_pct = 90;
  rep.window.duration_s = 60;
  const json m = MetricsJson(rep);
  EXPECT_EQ(Keys(m), (std::vector<std::string>{"since_reset", "window"}));
  std::set<std::string> got;
  for (const auto& k : Keys(m["window"])) got.insert(k);
  EXPECT_EQ(got, std::set<std::string>(kContractMetrics.begin(), kContractMetrics.end()));
  EXPECT_NEAR(m["since_reset"]["rms_roll_deg"].get<double>(), 2.0, 1e-12);
  EXPECT_EQ(m["since_reset"]["fin_force_max_n"], 5e4);
  EXPECT_EQ(m["window"]["rsr_roll_pct"], 90.0);
  EXPECT_EQ(m["window"]["duration_s"], 60.0);
}

TEST(Views, TwinView) {
  core::TwinConfig cfg;
  cfg.seed = 9;
  core::Twin twin(cfg);
  for (int i = 0; i < 25; ++i) twin.Step();
  TwinSpec id;
  id.id = "v1";
  id.name = "Viewed";
  const json v = TwinViewJson(id, twin, true);
  for (const char* k :
       {"id", "name", "status", "fault_reason", "t_s", "seq", "config", "state", "metrics"}) {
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
  EXPECT_FALSE(TwinViewJson(id, twin, false).contains("state"));

  twin.Fault("test fault");
  const json f = TwinViewJson(id, twin, false);
  EXPECT_EQ(f["status"], "faulted");
  EXPECT_EQ(f["fault_reason"], "test fault");
}

TEST(Views, Events) {
  std::vector<std::string> kinds;
  for (EventKind k : AllEventKinds()) kinds.push_back(ToWire(k));
  EXPECT_EQ(kinds, (std::vector<std::string>{"setpoint_changed", "sea_changed",
                                             "controller_changed", "paused", "resumed", "reset",
                                             "faulted", "deleted", "restored"}));
  const json e = EventJson(EventKind::kSetpointChanged, "a", 3.5, 7, {{"setpoint_deg", 10}});
  EXPECT_EQ(e["type"], "event");
  EXPECT_EQ(e["kind"], "setpoint_changed");
  EXPECT_EQ(e["twin"], "a");
  EXPECT_EQ(e["t_s"], 3.5);
  EXPECT_EQ(e["seq"], 7);
  EXPECT_EQ(e["details"]["setpoint_deg"], 10);
}

// The event written as text is EventJson's document with event_id and wall_unix_ns set.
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
      json dom = EventJson(kind, twin, t_s, 40 + i, details[i]);
      dom["event_id"] = 9 + i;
      dom["wall_unix_ns"] = int64_t{1765000000123456789};
      std::string text;
      AppendEventJson(text, kind, twin, t_s, 40 + i, details[i].dump(), 9 + i,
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
  const json hello = HelloJson(id, twin, 123);
  EXPECT_EQ(hello["type"], "hello");
  EXPECT_EQ(hello["schema_version"], std::string(kSchemaVersion));
  EXPECT_EQ(hello["server_time_unix_ns"], 123);
  EXPECT_FALSE(hello["twin"].contains("state"));
  EXPECT_EQ(hello["twin"]["name"], "h");
  EXPECT_EQ(FleetHelloJson(5)["type"], "hello");
  const json gap = GapJson("h", 3, 9);
  EXPECT_EQ(gap["type"], "gap");
  EXPECT_EQ(gap["from_seq"], 3);
  EXPECT_EQ(gap["to_seq"], 9);
  const json err = ErrorMessageJson(MakeProblem(404, "no such twin"));
  EXPECT_EQ(err["type"], "error");
  EXPECT_EQ(err["problem"]["status"], 404);
  EXPECT_EQ(PongJson(1)["type"], "pong");
}

TEST(Views, ForecastResult) {
  core::Twin twin{core::TwinConfig{}};
  std::vector<core::TelemetrySample> traj = {twin.Telemetry(), twin.Telemetry()};
  const json f = ForecastJson(10, twin, traj, true);
  EXPECT_EQ(f["horizon_s"], 10.0);
  EXPECT_EQ(f["trajectory"].size(), 2u);
  EXPECT_TRUE(f["metrics"].contains("since_reset"));
  EXPECT_FALSE(ForecastJson(10, twin, traj, false).contains("trajectory"));
}

// AppendJsonNumber prints a double as the document's dump does ("1.0", "1e-05", null), with the
// shortest round-trip digits (closest of them) where grisu2's differ.
TEST(Views, JsonNumberIsTheDocumentsDump) {
  std::mt19937_64 rng(3);
  std::vector<double> values = {0.0,       -0.0,
                                1.0,       -1.0,
                                0.1,       7,
                                1e-5,      1e-4,
                                1e15,      1e16,
                                1e17,      1e21,
                                1e22,      123456789012345678.0,
                                5e-324,    1.7976931348623157e308,
                                NAN,       INFINITY,
                                -INFINITY, 0.30000000000000004,
                                2.5,       1.0 / 3,
                                100,       9007199254740993.0};
  for (int i = 0; i < 200000; ++i) {
    const uint64_t bits = rng();
    values.push_back(i % 2 ? std::bit_cast<double>(bits)
                           : static_cast<double>(static_cast<int64_t>(bits % 2000001) - 1000000) /
                                 std::pow(10.0, static_cast<double>(bits % 9)));
  }
  size_t shorter = 0;
  for (double v : values) {
    std::string got;
    AppendJsonNumber(got, v);
    const std::string want = json(v).dump();
    if (got == want) continue;
    // grisu2's digits are not always the shortest, nor of the shortest the closest; std::to_chars'
    // are both. Laid out the same way, the text must read back as the same double and be no
    // longer.
    ASSERT_TRUE(std::isfinite(v)) << want;
    ASSERT_LE(got.size(), want.size()) << got << " vs " << want;
    ASSERT_EQ(std::bit_cast<uint64_t>(json::parse(got).get<double>()), std::bit_cast<uint64_t>(v))
        << got;
    ASSERT_EQ(got.find('e') == std::string::npos, want.find('e') == std::string::npos) << got;
    ++shorter;
  }
  EXPECT_LT(shorter, values.size() / 200) << shorter;  // 232 of these 200,024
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
  for (const std::string& v : values) {
    std::string got;
    AppendJsonStringDump(got, v);
    ASSERT_EQ(got, json(v).dump(-1, ' ', false, json::error_handler_t::replace)) << v;
  }
}

// The view written as text is the document with the extra members set (json_oracle.h):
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
      {{"tick_lateness_max_s", "0.0"}, {"real_time_factor", "null"}, {"aaa", "1"}, {"zzz", "[]"}},
      {{"status", "\"overridden\""}, {"status", "\"last wins\""}, {"config", "{}"}, {"m", "2"}}};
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
          json dom = TwinViewJson(spec, twin, include_state);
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
