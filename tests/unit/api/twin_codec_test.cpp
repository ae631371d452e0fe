// Twin configuration codec (twin_codec.h) and the schema table it is driven by.
#include "api/twin_codec.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>
#include <regex>
#include <set>
#include <string>
#include <thread>
#include <vector>

#include "api/config_schema.h"
#include "api/json_body.h"
#include "api/units.h"
#include "core/twin.h"
#include "tests/unit/api/json_oracle.h"

namespace shiptwin::api {
namespace {

using nlohmann::json;

Result<TwinSpec> Parse(const std::string& text, const ParseOptions& opts = {}) {
  auto body = ParseJsonBody(text);
  if (!body.ok()) return std::move(body).problem();
  return ParseTwinSpec(body.value(), opts);
}

bool HasPointer(const Problem& p, const std::string& pointer) {
  return std::any_of(p.errors.begin(), p.errors.end(),
                     [&](const FieldProblem& e) { return e.pointer == pointer; });
}

// Every wire-visible field of two configurations, compared exactly (radians included).
void ExpectSameConfig(const core::TwinConfig& a, const core::TwinConfig& b) {
  EXPECT_EQ(a.speed_mps, b.speed_mps);
  EXPECT_EQ(a.vessel.variant, b.vessel.variant);
  EXPECT_EQ(a.sea.sea_state, b.sea.sea_state);
  EXPECT_EQ(a.sea.custom, b.sea.custom);
  if (a.sea.custom) {
    EXPECT_EQ(a.sea.hs_m, b.sea.hs_m);
    EXPECT_EQ(a.sea.t1_s, b.sea.t1_s);
  }
  EXPECT_EQ(a.sea.encounter_angle_rad, b.sea.encounter_angle_rad);
  EXPECT_EQ(a.sea.encounter_mode, b.sea.encounter_mode);
  EXPECT_EQ(a.heading_setpoint_rad, b.heading_setpoint_rad);
  EXPECT_EQ(a.controller.mode, b.controller.mode);
  EXPECT_EQ(a.controller.vsc.lambda_roll_per_s, b.controller.vsc.lambda_roll_per_s);
  EXPECT_EQ(a.controller.vsc.k_roll_rad_s2, b.controller.vsc.k_roll_rad_s2);
  EXPECT_EQ(a.controller.vsc.eps_roll_s_per_rad, b.controller.vsc.eps_roll_s_per_rad);
  EXPECT_EQ(a.controller.vsc.lambda_yaw_per_s, b.controller.vsc.lambda_yaw_per_s);
  EXPECT_EQ(a.controller.vsc.k_yaw_rad_s2, b.controller.vsc.k_yaw_rad_s2);
  EXPECT_EQ(a.controller.vsc.eps_yaw_s_per_rad, b.controller.vsc.eps_yaw_s_per_rad);
  EXPECT_EQ(a.controller.baseline.k_psi, b.controller.baseline.k_psi);
  EXPECT_EQ(a.controller.baseline.k_r_s, b.controller.baseline.k_r_s);
  EXPECT_EQ(a.controller.baseline.k_phi_n_per_rad, b.controller.baseline.k_phi_n_per_rad);
  EXPECT_EQ(a.controller.baseline.k_p_n_s_per_rad, b.controller.baseline.k_p_n_s_per_rad);
  EXPECT_EQ(a.actuators.rudder_max_rad, b.actuators.rudder_max_rad);
  EXPECT_EQ(a.actuators.rudder_rate_rad_s, b.actuators.rudder_rate_rad_s);
  EXPECT_EQ(a.actuators.fin_max_rad, b.actuators.fin_max_rad);
  EXPECT_EQ(a.actuators.fin_rate_rad_s, b.actuators.fin_rate_rad_s);
  EXPECT_EQ(a.actuators.time_constant_s, b.actuators.time_constant_s);
  EXPECT_EQ(a.integrator, b.integrator);
  EXPECT_EQ(a.control_hz, b.control_hz);
  EXPECT_EQ(a.telemetry_hz, b.telemetry_hz);
  EXPECT_EQ(a.time_scale, b.time_scale);
  EXPECT_EQ(a.seed, b.seed);
  EXPECT_EQ(a.metrics_window_s, b.metrics_window_s);
  EXPECT_EQ(a.initial_state.v_mps, b.initial_state.v_mps);
  EXPECT_EQ(a.initial_state.p_rad_s, b.initial_state.p_rad_s);
  EXPECT_EQ(a.initial_state.r_rad_s, b.initial_state.r_rad_s);
  EXPECT_EQ(a.initial_state.phi_rad, b.initial_state.phi_rad);
  EXPECT_EQ(a.initial_state.psi_rad, b.initial_state.psi_rad);
  EXPECT_EQ(a.source, b.source);
  if (a.source == core::TwinSource::kMeasured) {
    EXPECT_EQ(a.feed_from, b.feed_from);
    EXPECT_EQ(a.sensors.phi_sigma_rad, b.sensors.phi_sigma_rad);
    EXPECT_EQ(a.sensors.p_sigma_rad_s, b.sensors.p_sigma_rad_s);
    EXPECT_EQ(a.sensors.r_sigma_rad_s, b.sensors.r_sigma_rad_s);
    EXPECT_EQ(a.sensors.psi_sigma_rad, b.sensors.psi_sigma_rad);
    EXPECT_EQ(a.sensors.delta_sigma_rad, b.sensors.delta_sigma_rad);
    EXPECT_EQ(a.sensors.fin_angle_sigma_rad, b.sensors.fin_angle_sigma_rad);
    EXPECT_EQ(a.sensors.fin_force_sigma_n, b.sensors.fin_force_sigma_n);
    EXPECT_EQ(a.sensors.speed_sigma_mps, b.sensors.speed_sigma_mps);
    EXPECT_EQ(a.sensors.gate_sigma, b.sensors.gate_sigma);
    EXPECT_EQ(a.sensors.stale_after_s, b.sensors.stale_after_s);
    EXPECT_EQ(a.sensors.nmea_latency_s, b.sensors.nmea_latency_s);
  } else {
    EXPECT_EQ(a.vessel_scale.roll_damping, b.vessel_scale.roll_damping);
    EXPECT_EQ(a.vessel_scale.roll_restoring, b.vessel_scale.roll_restoring);
    EXPECT_EQ(a.vessel_scale.roll_inertia, b.vessel_scale.roll_inertia);
    EXPECT_EQ(a.vessel_scale.fin_effectiveness, b.vessel_scale.fin_effectiveness);
    EXPECT_EQ(a.vessel_scale.rudder_lift, b.vessel_scale.rudder_lift);
    EXPECT_EQ(a.vessel_scale.yaw_damping, b.vessel_scale.yaw_damping);
  }
}

TEST(TwinCodec, EmptyBodyGivesCoreDefaults) {
  auto r = Parse("{}");
  ASSERT_TRUE(r.ok()) << r.problem().detail;
  ExpectSameConfig(r->config, core::TwinConfig{});
  EXPECT_FALSE(r->seed_given);
  EXPECT_FALSE(r->id_given);
  EXPECT_FALSE(r->name_given);
}

TEST(TwinCodec, TableDefaultsAreTheEffectiveDefaults) {
  TwinSpec spec;
  spec.id = "d";
  spec.name = "d";
  const json effective = TwinConfigJson(spec);
  int checked = 0;
  TwinSpec measured = spec;
  measured.config.source = core::TwinSource::kMeasured;
  const json effective_measured = TwinConfigJson(measured);
  for (const FieldSpec& f : TwinConfigFields()) {
    if (f.default_json.empty()) continue;
    const json want = json::parse(f.default_json);
    if (!FieldAppliesTo(f, core::TwinSource::kSimulated)) {
      // A measured twin's field: in its effective defaults, not in a simulated twin's.
      const json::json_pointer ptr{std::string(f.pointer)};
      ASSERT_TRUE(effective_measured.contains(ptr)) << f.pointer;
      EXPECT_EQ(effective_measured[ptr], want) << f.pointer;
      EXPECT_FALSE(effective.contains(ptr)) << f.pointer;
      ++checked;
      continue;
    }
    const json::json_pointer ptr{std::string(f.pointer)};
    ASSERT_TRUE(effective.contains(ptr)) << f.pointer;
    EXPECT_EQ(effective[ptr], want) << f.pointer;
    ++checked;
  }
  EXPECT_EQ(checked, 55);  // every row with a literal default (the measured ones included)
}

TEST(TwinCodec, ContractDefaultsAndRanges) {
  // The contract's table, restated as the oracle for the schema table.
  struct Want {
    const char* ptr;
    double min;
    bool min_ex;
    double max;
    bool max_ex;
  };
  const Want wants[] = {
      {"/speed_mps", 3, false, 10, false},
      {"/sea/sea_state", 0, false, 6, false},
      {"/sea/hs_m", 0, true, 14, false},
      {"/sea/t1_s", 2, false, 20, false},
      {"/sea/encounter_angle_deg", 0, false, 180, false},
      {"/heading/setpoint_deg", -180, false, 180, true},
      {"/actuators/rudder_max_deg", 0, true, 45, false},
      {"/actuators/rudder_rate_deg_s", 0, true, 30, false},
      {"/actuators/fin_max_deg", 0, true, 35, false},
      {"/actuators/fin_rate_deg_s", 0, true, 30, false},
      {"/actuators/time_constant_s", 0.01, false, 1, false},
      {"/control_hz", 10, false, 100, false},
      {"/time_scale", 0.001, false, 100, false},
      {"/seed", 0, false, 9007199254740991.0, false},
      {"/initial_state/phi_deg", -60, true, 60, true},
      {"/position/lat_deg", -90, false, 90, false},
      {"/position/lon_deg", -180, false, 180, true},
  };
  for (const Want& w : wants) {
    const FieldSpec* f = FindField(TwinConfigFields(), w.ptr);
    ASSERT_NE(f, nullptr) << w.ptr;
    ASSERT_TRUE(f->min && f->max) << w.ptr;
    EXPECT_EQ(*f->min, w.min) << w.ptr;
    EXPECT_EQ(f->min_exclusive, w.min_ex) << w.ptr;
    EXPECT_EQ(*f->max, w.max) << w.ptr;
    EXPECT_EQ(f->max_exclusive, w.max_ex) << w.ptr;
  }
  for (const char* gain : {"lambda_roll_per_s", "k_roll_rad_s2", "eps_roll_s_per_rad",
                           "lambda_yaw_per_s", "k_yaw_rad_s2", "eps_yaw_s_per_rad"}) {
    const FieldSpec* f = FindField(TwinConfigFields(), std::string("/controller/vsc/") + gain);
    ASSERT_NE(f, nullptr) << gain;
    EXPECT_TRUE(f->min && *f->min == 0 && f->min_exclusive && !f->max) << gain;
  }
  for (const char* gain : {"k_psi", "k_r_s", "k_phi_n_per_rad", "k_p_n_s_per_rad"}) {
    const FieldSpec* f = FindField(TwinConfigFields(), std::string("/controller/baseline/") + gain);
    ASSERT_NE(f, nullptr) << gain;
    EXPECT_TRUE(f->min && *f->min == 0 && !f->min_exclusive && !f->max) << gain;
  }
  EXPECT_EQ(FindField(TwinConfigFields(), "/model_variant")->enum_values,
            (std::vector<std::string_view>{"paper", "mss"}));
  EXPECT_EQ(FindField(TwinConfigFields(), "/integrator")->enum_values,
            (std::vector<std::string_view>{"rk4", "cvode"}));
  EXPECT_EQ(FindField(TwinConfigFields(), "/controller/mode")->enum_values,
            (std::vector<std::string_view>{"vsc", "baseline", "off"}));
  EXPECT_EQ(FindField(TwinConfigFields(), "/sea/encounter_mode")->enum_values,
            (std::vector<std::string_view>{"fixed", "follows_heading"}));
  EXPECT_EQ(FindField(TwinConfigFields(), "/sea/model")->enum_values,
            (std::vector<std::string_view>{"filtered_noise"}));
  EXPECT_EQ(*FindField(TwinConfigFields(), "/name")->max, 64);
  // The documented start position: open water in the Tyrrhenian Sea.
  EXPECT_EQ(FindField(TwinConfigFields(), "/position/lat_deg")->default_json, "40.5");
  EXPECT_EQ(FindField(TwinConfigFields(), "/position/lon_deg")->default_json, "12.5");
}

TEST(TwinCodec, BindingsCoverEveryLeafRow) {
  std::set<std::string_view> leaves, bound;
  for (const FieldSpec& f : TwinConfigFields()) {
    if (f.type != FieldType::kObject) leaves.insert(f.pointer);
  }
  for (std::string_view p : TwinConfigBindingPointers()) {
    EXPECT_TRUE(bound.insert(p).second) << "bound twice: " << p;
  }
  EXPECT_EQ(leaves, bound);
}

TEST(TwinCodec, DegreesBecomeRadians) {
  auto r = Parse(R"({"sea": {"encounter_angle_deg": 90}, "heading": {"setpoint_deg": -45},
                     "actuators": {"rudder_max_deg": 30}, "initial_state": {"phi_deg": 5,
                     "p_deg_s": 1}})");
  ASSERT_TRUE(r.ok()) << r.problem().detail;
  EXPECT_DOUBLE_EQ(r->config.sea.encounter_angle_rad, core::kPi / 2);
  EXPECT_DOUBLE_EQ(r->config.heading_setpoint_rad, -core::kPi / 4);
  EXPECT_DOUBLE_EQ(r->config.actuators.rudder_max_rad, 30 * core::kPi / 180);
  EXPECT_DOUBLE_EQ(r->config.initial_state.phi_rad, 5 * core::kPi / 180);
  EXPECT_DOUBLE_EQ(r->config.initial_state.p_rad_s, core::kPi / 180);
}

TEST(TwinCodec, EnumsAndCustomSea) {
  auto r = Parse(R"({"model_variant": "mss", "integrator": "cvode",
                     "controller": {"mode": "baseline", "baseline": {"k_psi": 2}},
                     "sea": {"hs_m": 3, "t1_s": 8, "encounter_mode": "follows_heading"}})");
  ASSERT_TRUE(r.ok()) << r.problem().detail;
  EXPECT_EQ(r->config.vessel.variant, core::ModelVariant::kMss);
  EXPECT_EQ(r->config.integrator, core::IntegratorKind::kCvode);
  EXPECT_EQ(r->config.controller.mode, core::ControllerMode::kBaseline);
  EXPECT_EQ(r->config.controller.baseline.k_psi, 2);
  EXPECT_TRUE(r->config.sea.custom);
  EXPECT_EQ(r->config.sea.hs_m, 3);
  EXPECT_EQ(r->config.sea.t1_s, 8);
  EXPECT_EQ(r->config.sea.encounter_mode, core::EncounterMode::kFollowsHeading);
}

TEST(TwinCodec, RoundTripOfHandPickedSpecs) {
  for (const char* text :
       {R"({})", R"({"id": "a", "name": "Ship A", "seed": 42})",
        R"({"id": "x-1", "speed_mps": 3.3, "sea": {"sea_state": 0}, "heading": {"setpoint_deg":
           -180}, "seed": 9007199254740991, "telemetry_hz": 25, "control_hz": 100})",
        R"({"sea": {"hs_m": 0.001, "t1_s": 19.99, "encounter_angle_deg": 0.1},
            "initial_state": {"phi_deg": -59.999, "psi_deg": 720, "v_mps": -1.5,
            "r_deg_s": 0.3}, "actuators": {"fin_max_deg": 0.7, "time_constant_s": 0.01},
            "metrics_window_s": 10, "time_scale": 100, "model_variant": "mss"})"}) {
    auto first = Parse(text);
    ASSERT_TRUE(first.ok()) << text << ": " << first.problem().detail;
    TwinSpec spec = first.value();
    ResolveDefaults(spec, "made", 77);
    const json wire = TwinConfigJson(spec);
    auto again = ParseTwinSpec(wire);
    ASSERT_TRUE(again.ok()) << wire.dump() << ": " << again.problem().detail;
    EXPECT_EQ(again->id, spec.id);
    EXPECT_EQ(again->name, spec.name);
    ExpectSameConfig(again->config, spec.config);
    EXPECT_EQ(TwinConfigJson(again.value()), wire);
  }
}

TEST(TwinCodec, RoundTripOfRandomSpecs) {
  std::mt19937_64 rng(12345);
  std::uniform_real_distribution<double> u01(0.0, 1.0);
  for (int iter = 0; iter < 300; ++iter) {
    json body = json::object();
    for (const FieldSpec& f : TwinConfigFields()) {
      if (f.pointer == "/id" || f.pointer == "/name" || f.pointer == "/telemetry_hz" ||
          f.pointer == "/control_hz" || f.pointer == "/sea/hs_m" || f.pointer == "/sea/t1_s") {
        continue;
      }
      if (u01(rng) < 0.4) continue;
      const json::json_pointer ptr{std::string(f.pointer)};
      if (f.type == FieldType::kNumber) {
        const double lo = f.min.value_or(-1000), hi = f.max.value_or(1000);
        double v = lo + (hi - lo) * u01(rng);
        if ((f.min_exclusive && v <= lo) || (f.max_exclusive && v >= hi)) continue;
        body[ptr] = v;
      } else if (f.type == FieldType::kInteger) {
        body[ptr] = static_cast<uint64_t>(
            f.min.value_or(0) + std::floor((f.max.value_or(1e6) - f.min.value_or(0)) * u01(rng)));
      } else if (f.type == FieldType::kEnum) {
        body[ptr] = f.enum_values[rng() % f.enum_values.size()];
      }
    }
    if (u01(rng) < 0.5) {
      body["sea"]["hs_m"] = 14 * (1 - u01(rng));
      body["sea"]["t1_s"] = 2 + 18 * u01(rng);
    }
    // The fields of the other source are refused (TheOtherSourcesFieldsAre422AtTheirPointers).
    const bool measured = body.value("source", "simulated") == "measured";
    body.erase(measured ? "vessel" : "sensors");
    if (measured && u01(rng) < 0.5) body["feed_from"] = "feed-" + std::to_string(iter);
    const double ctl[] = {10, 20, 25, 50, 100};
    body["control_hz"] = ctl[rng() % 5];
    body["telemetry_hz"] = 1.0 * (body["control_hz"].get<double>() / 10.0);
    body["id"] = "t" + std::to_string(iter);
    auto first = ParseTwinSpec(body);
    ASSERT_TRUE(first.ok()) << body.dump() << ": " << first.problem().detail;
    TwinSpec spec = first.value();
    ResolveDefaults(spec, "unused", rng());
    auto again = ParseTwinSpec(TwinConfigJson(spec));
    ASSERT_TRUE(again.ok()) << again.problem().detail;
    ExpectSameConfig(again->config, spec.config);
    EXPECT_TRUE(SameConfiguration(again.value(), spec));
  }
}

TEST(TwinCodec, WireDegreesRoundTripsAndStaysShort) {
  for (double d : {0.0, 10.0, 135.0, -180.0, 28.8, 23.0, 0.1, 179.99999, 45.0, -59.999}) {
    const double rad = DegToRad(d);
    EXPECT_EQ(DegToRad(WireDegrees(rad)), rad) << d;
    EXPECT_EQ(WireDegrees(rad), d) << d;  // these decimals are the shortest forms
  }
  // Zero prints as 0, never -0.
  EXPECT_FALSE(std::signbit(WireDegrees(0.0)));
  EXPECT_FALSE(std::signbit(WireDegrees(-0.0)));
  std::string text;
  TwinSpec minus_zero;
  minus_zero.config.heading_setpoint_rad = -0.0;
  AppendTwinConfigJson(text, minus_zero);
  EXPECT_NE(text.find(R"("heading":{"setpoint_deg":0})"), std::string::npos) << text;
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> deg(-720, 720);
  for (int i = 0; i < 100000; ++i) {
    const double rad = DegToRad(deg(rng));
    ASSERT_EQ(DegToRad(WireDegrees(rad)), rad);
  }
}

struct BadCase {
  const char* body;
  int status;
  const char* pointer;
};

TEST(TwinCodec, EveryErrorNamesItsPointer) {
  const BadCase cases[] = {
      {R"({"speed_mps": -3})", 422, "/speed_mps"},
      {R"({"speed_mps": 10.5})", 422, "/speed_mps"},
      {R"({"speed_mps": "7"})", 400, "/speed_mps"},
      {R"({"speed_mps": null})", 400, "/speed_mps"},
      {R"({"sped_mps": 7})", 422, "/sped_mps"},
      {R"({"model_variant": "fast"})", 422, "/model_variant"},
      {R"({"model_variant": 1})", 400, "/model_variant"},
      {R"({"sea": 5})", 400, "/sea"},
      {R"({"sea": {"sea_state": 7}})", 422, "/sea/sea_state"},
      {R"({"sea": {"sea_state": 2.5}})", 422, "/sea/sea_state"},
      {R"({"sea": {"sea_state": -1}})", 422, "/sea/sea_state"},
      {R"({"sea": {"hs_m": 0, "t1_s": 5}})", 422, "/sea/hs_m"},
      {R"({"sea": {"hs_m": 14.01, "t1_s": 5}})", 422, "/sea/hs_m"},
      {R"({"sea": {"hs_m": 2, "t1_s": 1.9}})", 422, "/sea/t1_s"},
      {R"({"sea": {"hs_m": 2}})", 422, "/sea/t1_s"},
      {R"({"sea": {"t1_s": 6}})", 422, "/sea/hs_m"},
      {R"({"sea": {"encounter_angle_deg": 181}})", 422, "/sea/encounter_angle_deg"},
      {R"({"sea": {"encounter_angle_deg": -0.5}})", 422, "/sea/encounter_angle_deg"},
      {R"({"sea": {"encounter_mode": "drift"}})", 422, "/sea/encounter_mode"},
      {R"({"sea": {"model": "jonswap_sines"}})", 422, "/sea/model"},
      {R"({"sea": {"wind": 3}})", 422, "/sea/wind"},
      {R"({"heading": {"setpoint_deg": 180}})", 422, "/heading/setpoint_deg"},
      {R"({"heading": {"setpoint_deg": -180.01}})", 422, "/heading/setpoint_deg"},
      {R"({"heading": {"setpoint_deg": "north"}})", 400, "/heading/setpoint_deg"},
      {R"({"controller": {"mode": "pid"}})", 422, "/controller/mode"},
      {R"({"controller": {"vsc": {"k_roll_rad_s2": 0}}})", 422, "/controller/vsc/k_roll_rad_s2"},
      {R"({"controller": {"vsc": {"lambda_yaw": 1}}})", 422, "/controller/vsc/lambda_yaw"},
      {R"({"controller": {"baseline": {"k_psi": -1}}})", 422, "/controller/baseline/k_psi"},
      {R"({"controller": {"baseline": []}})", 400, "/controller/baseline"},
      {R"({"actuators": {"rudder_max_deg": 0}})", 422, "/actuators/rudder_max_deg"},
      {R"({"actuators": {"rudder_max_deg": 46}})", 422, "/actuators/rudder_max_deg"},
      {R"({"actuators": {"rudder_rate_deg_s": 31}})", 422, "/actuators/rudder_rate_deg_s"},
      {R"({"actuators": {"fin_max_deg": 35.5}})", 422, "/actuators/fin_max_deg"},
      {R"({"actuators": {"fin_rate_deg_s": 0}})", 422, "/actuators/fin_rate_deg_s"},
      {R"({"actuators": {"time_constant_s": 0.009}})", 422, "/actuators/time_constant_s"},
      {R"({"integrator": "euler"})", 422, "/integrator"},
      {R"({"control_hz": 9})", 422, "/control_hz"},
      {R"({"control_hz": 101})", 422, "/control_hz"},
      {R"({"telemetry_hz": 0.5})", 422, "/telemetry_hz"},
      {R"({"telemetry_hz": 60})", 422, "/telemetry_hz"},
      {R"({"telemetry_hz": 7})", 422, "/telemetry_hz"},
      {R"({"control_hz": 20, "telemetry_hz": 25})", 422, "/telemetry_hz"},
      {R"({"time_scale": 0})", 422, "/time_scale"},
      {R"({"time_scale": 100.5})", 422, "/time_scale"},
      {R"({"seed": -1})", 422, "/seed"},
      {R"({"seed": 1.5})", 422, "/seed"},
      {R"({"seed": 9007199254740992})", 422, "/seed"},
      {R"({"seed": 18446744073709551615})", 422, "/seed"},
      {R"({"seed": "3"})", 400, "/seed"},
      {R"({"id": "Bad_Id"})", 422, "/id"},
      {R"({"id": "-leading"})", 422, "/id"},
      {R"({"id": "abcdefghijklmnopqrstuvwxyz0123456789x"})", 422, "/id"},
      {R"({"id": 5})", 400, "/id"},
      {R"({"name": "01234567890123456789012345678901234567890123456789012345678901234"})", 422,
       "/name"},
      {R"({"metrics_window_s": 5})", 422, "/metrics_window_s"},
      {R"({"initial_state": {"phi_deg": 60}})", 422, "/initial_state/phi_deg"},
      {R"({"initial_state": {"phi_deg": -60}})", 422, "/initial_state/phi_deg"},
      {R"({"initial_state": {"theta_deg": 1}})", 422, "/initial_state/theta_deg"},
      {R"({"initial_state": {"v_mps": true}})", 400, "/initial_state/v_mps"},
  };
  for (const BadCase& c : cases) {
    auto r = Parse(c.body);
    ASSERT_FALSE(r.ok()) << c.body;
    EXPECT_EQ(r.problem().status, c.status) << c.body << ": " << r.problem().detail;
    EXPECT_TRUE(HasPointer(r.problem(), c.pointer))
        << c.body << " should name " << c.pointer << "; got " << ProblemJson(r.problem());
  }
}

TEST(TwinCodec, EveryBadFieldIsListed) {
  auto r = Parse(R"({"speed_mps": 11, "sea": {"sea_state": 9, "colour": "blue"},
                     "controller": {"mode": "x"}, "bogus": 1, "time_scale": -1})");
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.problem().status, 422);
  for (const char* p : {"/speed_mps", "/sea/sea_state", "/sea/colour", "/controller/mode", "/bogus",
                        "/time_scale"}) {
    EXPECT_TRUE(HasPointer(r.problem(), p)) << p;
  }
  EXPECT_EQ(r.problem().errors.size(), 6u);
  // One wrong type among range errors makes the whole answer a 400, still listing all.
  auto mixed = Parse(R"({"speed_mps": "fast", "control_hz": 1})");
  ASSERT_FALSE(mixed.ok());
  EXPECT_EQ(mixed.problem().status, 400);
  EXPECT_EQ(mixed.problem().errors.size(), 2u);
}

TEST(TwinCodec, BoundaryValuesAreAccepted) {
  for (const char* ok :
       {R"({"speed_mps": 3})", R"({"speed_mps": 10})", R"({"sea": {"hs_m": 14, "t1_s": 2}})",
        R"({"sea": {"hs_m": 1e-9, "t1_s": 20}})", R"({"heading": {"setpoint_deg": -180}})",
        R"({"heading": {"setpoint_deg": 179.999999}})", R"({"time_scale": 100})", R"({"seed": 0})",
        R"({"seed": 9007199254740991})", R"({"seed": 3.0})",
        R"({"control_hz": 10, "telemetry_hz": 10})", R"({"control_hz": 100, "telemetry_hz": 1})",
        R"({"actuators": {"rudder_max_deg": 45, "time_constant_s": 1}})",
        R"({"initial_state": {"phi_deg": 59.99}})", R"({"id": "a"})",
        R"({"id": "abcdefghijklmnopqrstuvwxyz0123456789"})",
        R"({"controller": {"baseline": {"k_psi": 0}}})", R"({"control_hz": 30})"}) {
    auto r = Parse(ok);
    EXPECT_TRUE(r.ok()) << ok << ": " << (r.ok() ? "" : ProblemJson(r.problem()));
  }
}

TEST(TwinCodec, NameCountsCodePoints) {
  std::string name;
  for (int i = 0; i < 64; ++i) name += "\xC3\xA9";  // 64 x U+00E9, 128 bytes
  EXPECT_TRUE(Parse(R"({"name": ")" + name + "\"}").ok());
  EXPECT_FALSE(Parse(R"({"name": ")" + name + "e\"}").ok());
}

TEST(TwinCodec, SeedFlagAndResolveDefaults) {
  auto r = Parse(R"({"name": "n"})");
  ASSERT_TRUE(r.ok());
  TwinSpec spec = r.value();
  EXPECT_FALSE(spec.seed_given);
  ResolveDefaults(spec, "made-1", 0xFFFFFFFFFFFFFFFFull);
  EXPECT_EQ(spec.id, "made-1");
  EXPECT_EQ(spec.name, "n");
  EXPECT_EQ(spec.config.seed, kMaxSeed);  // drawn seeds are folded into [0, 2^53 - 1]
  EXPECT_EQ(TwinConfigJson(spec)["seed"], kMaxSeed);

  auto given = Parse(R"({"id": "mine", "seed": 5})");
  ASSERT_TRUE(given.ok());
  spec = given.value();
  EXPECT_TRUE(spec.seed_given);
  ResolveDefaults(spec, "ignored", 99);
  EXPECT_EQ(spec.id, "mine");
  EXPECT_EQ(spec.name, "mine");  // name defaults to the id
  EXPECT_EQ(spec.config.seed, 5u);
}

TEST(TwinCodec, IdCanBeRefused) {
  ParseOptions opts;
  opts.allow_id = false;
  auto r = Parse(R"({"id": "abc"})", opts);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.problem().status, 422);
  EXPECT_TRUE(HasPointer(r.problem(), "/id"));
}

TEST(TwinCodec, NotAnObject) {
  for (const char* text : {"[]", "3", "\"x\"", "null"}) {
    auto r = Parse(text);
    ASSERT_FALSE(r.ok()) << text;
    EXPECT_EQ(r.problem().status, 400) << text;
  }
}

TEST(TwinCodec, SameConfiguration) {
  TwinSpec a = Parse(R"({"id": "a", "seed": 1})").value();
  TwinSpec b = Parse(R"({"id": "a", "seed": 1, "speed_mps": 7})").value();
  EXPECT_TRUE(SameConfiguration(a, b));
  TwinSpec c = Parse(R"({"id": "a", "seed": 2})").value();
  EXPECT_FALSE(SameConfiguration(a, c));
  EXPECT_TRUE(SameConfiguration(a, c, true));
  TwinSpec d = Parse(R"({"id": "a", "seed": 1, "sea": {"sea_state": 3}})").value();
  EXPECT_FALSE(SameConfiguration(a, d));
}

TEST(TwinCodec, ConfigJsonOmitsHsT1ForPresets) {
  const json j = ConfigJson(core::TwinConfig{});
  EXPECT_FALSE(j["sea"].contains("hs_m"));
  EXPECT_FALSE(j.contains("id"));
  EXPECT_EQ(j["sea"]["sea_state"], 5);
  EXPECT_EQ(j["sea"]["encounter_angle_deg"], 135.0);
  EXPECT_EQ(j["actuators"]["fin_max_deg"], 28.8);
  EXPECT_EQ(SeaJson(core::SeaConfig{})["encounter_mode"], "fixed");
  EXPECT_EQ(ControllerJson(core::ControllerConfig{})["vsc"]["k_yaw_rad_s2"], 0.003);
}

// The fins' servo time constant: absent, the fins follow time_constant_s (as every earlier
// configuration did); given, it is in the effective configuration and the fins lag by it.
TEST(TwinCodec, FinTimeConstantIsItsOwnFieldDefaultingToTheRuddersOne) {
  auto plain = ParseTwinSpec(json::parse(R"({"actuators": {"time_constant_s": 0.3}})"));
  ASSERT_TRUE(plain.ok());
  EXPECT_FALSE(plain->config.actuators.fin_time_constant_given);
  EXPECT_FALSE(TwinConfigJson(*plain)["actuators"].contains("fin_time_constant_s"));
  auto own = ParseTwinSpec(
      json::parse(R"({"actuators": {"time_constant_s": 0.3, "fin_time_constant_s": 1}})"));
  ASSERT_TRUE(own.ok()) << ProblemJson(own.problem());
  EXPECT_EQ(TwinConfigJson(*own)["actuators"]["fin_time_constant_s"], 1);
  auto back = ParseTwinSpec(TwinConfigJson(*own));
  ASSERT_TRUE(back.ok());
  EXPECT_TRUE(SameConfiguration(*back, *own));
  for (const char* bad : {R"({"actuators": {"fin_time_constant_s": 0.005}})",
                          R"({"actuators": {"fin_time_constant_s": 1.5}})"}) {
    auto e = ParseTwinSpec(json::parse(bad));
    ASSERT_FALSE(e.ok()) << bad;
    EXPECT_EQ(e.problem().status, 422);
    EXPECT_EQ(e.problem().errors.at(0).pointer, "/actuators/fin_time_constant_s");
  }
  // A roll-damping fin command from a heeled start: the slower fin servo has moved less after
  // 0.2 s; given equal to time_constant_s, the twin is the one without it, to the last bit.
  auto fins_after = [](core::TwinConfig c) {
    c.sea.sea_state = 0;
    c.initial_state.phi_rad = DegToRad(10);
    c.controller.mode = core::ControllerMode::kBaseline;
    core::Twin twin(c);
    for (int i = 0; i < 10; ++i) twin.Step();
    return twin.Telemetry();
  };
  const core::TelemetrySample a = fins_after(plain->config), b = fins_after(own->config);
  EXPECT_GT(std::abs(a.fin_force_n), 1.5 * std::abs(b.fin_force_n));
  core::TwinConfig same = plain->config;
  same.actuators.fin_time_constant_given = true;
  same.actuators.fin_time_constant_s = 0.3;
  const core::TelemetrySample c = fins_after(same);
  EXPECT_EQ(c.fin_force_n, a.fin_force_n);
  EXPECT_EQ(c.phi_rad, a.phi_rad);
}

// The fields of one source: sensors and feed_from only on a measured twin, vessel only on a
// simulated one; given for the other source, each is a 422 at the member with a detail naming
// the source, beside any other problem of the body.
TEST(TwinCodec, TheOtherSourcesFieldsAre422AtTheirPointers) {
  struct Case {
    const char* body;
    std::vector<std::string> pointers;
    const char* source;  // the twin's source the details name
  };
  const Case cases[] = {
      {R"({"sensors": {"phi_sigma_deg": 0.1}})", {"/sensors"}, "simulated"},
      {R"({"sensors": {}})", {"/sensors"}, "simulated"},
      {R"({"source": "simulated", "sensors": {"gate_sigma": 4}})", {"/sensors"}, "simulated"},
      {R"({"feed_from": "demo"})", {"/feed_from"}, "simulated"},
      {R"({"source": "simulated", "feed_from": "demo", "sensors": {}})",
       {"/feed_from", "/sensors"},
       "simulated"},
      {R"({"source": "measured", "vessel": {"scale": {"roll_damping": 1.2}}})",
       {"/vessel"},
       "measured"},
      {R"({"source": "measured", "vessel": {}})", {"/vessel"}, "measured"},
      {R"({"source": "measured", "vessel": {"scale": {}}, "speed_mps": 11})",
       {"/vessel", "/speed_mps"},
       "measured"},
  };
  for (const Case& c : cases) {
    auto r = Parse(c.body);
    ASSERT_FALSE(r.ok()) << c.body;
    EXPECT_EQ(r.problem().status, 422) << c.body;
    EXPECT_EQ(r.problem().errors.size(), c.pointers.size()) << ProblemJson(r.problem());
    for (const std::string& p : c.pointers) {
      EXPECT_TRUE(HasPointer(r.problem(), p)) << c.body << " should name " << p;
    }
    for (const FieldProblem& e : r.problem().errors) {
      if (e.pointer == "/speed_mps") continue;
      EXPECT_NE(e.detail.find(std::string("source is ") + c.source), std::string::npos) << e.detail;
      EXPECT_NE(e.detail.find(c.source == std::string("measured") ? "only on a simulated twin"
                                                                  : "only on a measured twin"),
                std::string::npos)
          << e.detail;
    }
  }
  // The same fields on their own source are accepted.
  for (const char* ok :
       {R"({"source": "measured", "sensors": {"phi_sigma_deg": 0.1}, "feed_from": "demo"})",
        R"({"source": "measured"})", R"({"vessel": {"scale": {"roll_damping": 1.2}}})",
        R"({"source": "simulated", "vessel": {"scale": {"yaw_damping": 0.5}}})"}) {
    auto r = Parse(ok);
    EXPECT_TRUE(r.ok()) << ok << ": " << (r.ok() ? "" : ProblemJson(r.problem()));
  }
  // A bad source is reported once, without the source rules piling on.
  auto bad = Parse(R"({"source": "replayed", "sensors": {}})");
  ASSERT_FALSE(bad.ok());
  EXPECT_EQ(bad.problem().errors.size(), 1u) << ProblemJson(bad.problem());
  EXPECT_TRUE(HasPointer(bad.problem(), "/source"));
}

TEST(TwinCodec, MeasuredFieldsLandInTheConfiguration) {
  auto r = Parse(R"({"source": "measured", "feed_from": "demo-2",
                     "sensors": {"phi_sigma_deg": 0.2, "p_sigma_deg_s": 0.5,
                                 "fin_force_sigma_n": 500, "gate_sigma": 4,
                                 "stale_after_s": 3, "nmea_latency_s": 0.25}})");
  ASSERT_TRUE(r.ok()) << ProblemJson(r.problem());
  const core::TwinConfig& c = r->config;
  EXPECT_EQ(c.source, core::TwinSource::kMeasured);
  EXPECT_EQ(c.feed_from, "demo-2");
  EXPECT_EQ(c.sensors.phi_sigma_rad, DegToRad(0.2));
  EXPECT_EQ(c.sensors.p_sigma_rad_s, DegToRad(0.5));
  EXPECT_EQ(c.sensors.fin_force_sigma_n, 500);
  EXPECT_EQ(c.sensors.gate_sigma, 4);
  EXPECT_EQ(c.sensors.stale_after_s, 3);
  EXPECT_EQ(c.sensors.nmea_latency_s, 0.25);
  EXPECT_EQ(c.sensors.psi_sigma_rad, core::SensorConfig{}.psi_sigma_rad);  // not given
  auto s = Parse(R"({"vessel": {"scale": {"roll_damping": 0.8, "roll_restoring": 1.2,
                     "roll_inertia": 2, "fin_effectiveness": 0.5, "rudder_lift": 1.5,
                     "yaw_damping": 1.1}}})");
  ASSERT_TRUE(s.ok()) << ProblemJson(s.problem());
  const core::VesselScale& k = s->config.vessel_scale;
  EXPECT_EQ(s->config.source, core::TwinSource::kSimulated);
  EXPECT_EQ(k.roll_damping, 0.8);
  EXPECT_EQ(k.roll_restoring, 1.2);
  EXPECT_EQ(k.roll_inertia, 2);
  EXPECT_EQ(k.fin_effectiveness, 0.5);
  EXPECT_EQ(k.rudder_lift, 1.5);
  EXPECT_EQ(k.yaw_damping, 1.1);
  for (const char* bad : {R"({"vessel": {"scale": {"roll_damping": 0.49}}})",
                          R"({"vessel": {"scale": {"yaw_damping": 2.01}}})",
                          R"({"source": "measured", "sensors": {"phi_sigma_deg": 0}})",
                          R"({"source": "measured", "sensors": {"gate_sigma": 1}})",
                          R"({"source": "measured", "sensors": {"stale_after_s": 0.05}})",
                          R"({"source": "measured", "sensors": {"nmea_latency_s": 11}})",
                          R"({"source": "measured", "sensors": {"bias_deg": 1}})"}) {
    auto e = Parse(bad);
    ASSERT_FALSE(e.ok()) << bad;
    EXPECT_EQ(e.problem().status, 422) << bad;
    EXPECT_EQ(e.problem().errors.size(), 1u) << ProblemJson(e.problem());
  }
}

// feed_from is a string leaf holding a twin id: validated as ids are (type, pattern, length),
// and never the twin's own id.
TEST(TwinCodec, FeedFromIsATwinId) {
  const std::string measured = R"({"source": "measured", "feed_from": )";
  for (const std::string& ok : {std::string("\"a\""), std::string("\"demo\""),
                                std::string("\"0-a-\""), "\"" + std::string(36, 'z') + "\""}) {
    auto r = Parse(measured + ok + "}");
    ASSERT_TRUE(r.ok()) << ok << ": " << ProblemJson(r.problem());
    EXPECT_EQ(json(r->config.feed_from).dump(), ok);
  }
  struct Bad {
    std::string value;
    int status;
  };
  const Bad bad[] = {{"\"\"", 422},
                     {"\"Demo\"", 422},
                     {"\"-demo\"", 422},
                     {"\"a_b\"", 422},
                     {"\"" + std::string(37, 'z') + "\"", 422},
                     {"\"line\\nbreak\"", 422},
                     {"5", 400},
                     {"null", 400},
                     {"[\"demo\"]", 400},
                     {"{}", 400}};
  for (const Bad& b : bad) {
    auto r = Parse(measured + b.value + "}");
    ASSERT_FALSE(r.ok()) << b.value;
    EXPECT_EQ(r.problem().status, b.status) << b.value << ": " << ProblemJson(r.problem());
    ASSERT_EQ(r.problem().errors.size(), 1u) << ProblemJson(r.problem());
    EXPECT_EQ(r.problem().errors[0].pointer, "/feed_from");
  }
  const FieldSpec* row = FindField(TwinConfigFields(), "/feed_from");
  ASSERT_NE(row, nullptr);
  EXPECT_EQ(row->type, FieldType::kString);
  EXPECT_EQ(row->pattern, kTwinIdPattern);
  EXPECT_EQ(*row->max, 36);
  EXPECT_EQ(row->source_only, "measured");
  EXPECT_TRUE(row->default_json.empty());
  // Not the twin itself: the body's id at parse time, the server's id through CheckFeedNotSelf.
  auto self = Parse(R"({"id": "ship", "source": "measured", "feed_from": "ship"})");
  ASSERT_FALSE(self.ok());
  EXPECT_TRUE(HasPointer(self.problem(), "/feed_from"));
  auto later = Parse(R"({"source": "measured", "feed_from": "ship"})");
  ASSERT_TRUE(later.ok());
  TwinSpec spec = later.value();
  EXPECT_FALSE(CheckFeedNotSelf(spec));
  ResolveDefaults(spec, "other", 1);
  EXPECT_FALSE(CheckFeedNotSelf(spec));
  spec.id = "ship";
  const std::optional<Problem> p = CheckFeedNotSelf(spec);
  ASSERT_TRUE(p);
  EXPECT_EQ(p->status, 422);
  EXPECT_EQ(p->errors.at(0).pointer, "/feed_from");
  TwinSpec unfed;
  unfed.id = "ship";
  unfed.config.source = core::TwinSource::kMeasured;
  EXPECT_FALSE(CheckFeedNotSelf(unfed));
}

// The effective configuration holds the fields of the twin's source and parses back to the
// same twin (GET -> PUT) for both sources.
TEST(TwinCodec, EffectiveConfigurationOfEachSourceRoundTrips) {
  const char* bodies[] = {
      R"({"id": "sim", "seed": 1})",
      R"({"id": "sim-2", "seed": 2, "source": "simulated",
          "vessel": {"scale": {"roll_damping": 0.8, "yaw_damping": 1.3}}})",
      R"({"id": "meas", "seed": 3, "source": "measured"})",
      R"({"id": "meas-2", "seed": 4, "source": "measured", "feed_from": "sim",
          "sensors": {"phi_sigma_deg": 0.07, "speed_sigma_mps": 0.2, "stale_after_s": 5}})",
  };
  for (const char* text : bodies) {
    auto first = Parse(text);
    ASSERT_TRUE(first.ok()) << text << ": " << ProblemJson(first.problem());
    const TwinSpec& spec = first.value();
    const json wire = TwinConfigJson(spec);
    const bool measured = spec.config.source == core::TwinSource::kMeasured;
    EXPECT_EQ(wire["source"], measured ? "measured" : "simulated") << wire.dump();
    EXPECT_EQ(wire.contains("sensors"), measured) << wire.dump();
    EXPECT_EQ(wire.contains("vessel"), !measured) << wire.dump();
    EXPECT_EQ(wire.contains("feed_from"), !spec.config.feed_from.empty()) << wire.dump();
    if (measured) {
      EXPECT_EQ(wire["sensors"].size(), 11u);
      EXPECT_EQ(wire["sensors"]["psi_sigma_deg"], 0.1);
    } else {
      EXPECT_EQ(wire["vessel"]["scale"].size(), 6u);
    }
    auto again = ParseTwinSpec(wire);
    ASSERT_TRUE(again.ok()) << wire.dump() << ": " << ProblemJson(again.problem());
    EXPECT_EQ(TwinConfigJson(again.value()), wire);
    EXPECT_TRUE(SameConfiguration(again.value(), spec));
    EXPECT_EQ(again->config.feed_from, spec.config.feed_from);
    EXPECT_EQ(again->config.sensors.phi_sigma_rad, spec.config.sensors.phi_sigma_rad);
    EXPECT_EQ(again->config.vessel_scale.roll_damping, spec.config.vessel_scale.roll_damping);
    std::string text_form;
    AppendTwinConfigJson(text_form, spec);
    EXPECT_EQ(json::parse(text_form), wire);
  }
  // Twins of different sources are different configurations (PUT answers 409), and so are
  // two measured twins with other sensors or another feed.
  TwinSpec sim = Parse(R"({"id": "a", "seed": 1})").value();
  TwinSpec meas = Parse(R"({"id": "a", "seed": 1, "source": "measured"})").value();
  EXPECT_FALSE(SameConfiguration(sim, meas));
  EXPECT_FALSE(SameConfiguration(meas, sim));
  TwinSpec noisy = Parse(R"({"id": "a", "seed": 1, "source": "measured",
                             "sensors": {"psi_sigma_deg": 0.3}})")
                       .value();
  EXPECT_FALSE(SameConfiguration(meas, noisy));
  TwinSpec fed = Parse(R"({"id": "a", "seed": 1, "source": "measured", "feed_from": "b"})").value();
  EXPECT_FALSE(SameConfiguration(meas, fed));
  EXPECT_TRUE(SameConfiguration(fed, fed));
  // What the other source would hold is not part of the configuration.
  TwinSpec scaled_meas = meas;
  scaled_meas.config.vessel_scale.roll_damping = 2;
  EXPECT_TRUE(SameConfiguration(meas, scaled_meas));
  EXPECT_EQ(TwinConfigJson(meas), TwinConfigJson(scaled_meas));
}

TEST(TwinCodec, ValidIds) {
  EXPECT_TRUE(IsValidTwinId("a"));
  EXPECT_TRUE(IsValidTwinId("0-a-"));
  EXPECT_FALSE(IsValidTwinId(""));
  EXPECT_FALSE(IsValidTwinId("-a"));
  EXPECT_FALSE(IsValidTwinId("aB"));
  EXPECT_FALSE(IsValidTwinId(std::string(37, 'a')));
  EXPECT_TRUE(IsValidTwinId(std::string(36, 'a')));
}

// A TwinSpec with random fields: valid values, bounds, just outside them, non-finite ones,
// radians no degree value maps to, odd rate pairs, long or control-character names, bad ids.
// mild: mostly valid values, so that many are accepted.
TwinSpec RandomSpec(std::mt19937_64& rng, bool mild = false) {
  std::uniform_real_distribution<double> u01(0.0, 1.0);
  auto pick = [&](std::initializer_list<double> values) {
    return *(values.begin() + static_cast<std::ptrdiff_t>(rng() % values.size()));
  };
  auto num = [&](double lo, double hi, double typical) {
    switch (mild && rng() % 8 != 0 ? 9 : rng() % 10) {
      case 0:
        return lo;
      case 1:
        return hi;
      case 2:
        return std::nextafter(lo, -INFINITY);
      case 3:
        return std::nextafter(hi, INFINITY);
      case 4:
        return pick({NAN, INFINITY, -INFINITY, -0.0, 0.0, 1e300, -1e-300});
      case 5:
        return lo + (hi - lo) * u01(rng) * 1.5 - (hi - lo) * 0.25;
      default:
        return u01(rng) < 0.5 ? typical : lo + (hi - lo) * u01(rng);
    }
  };
  auto rad = [&](double lo_deg, double hi_deg, double typical_rad) {
    const uint64_t k = rng() % 4;
    if (k == 0) return typical_rad;
    if (k == 1) return DegToRad(num(lo_deg, hi_deg, RadToDeg(typical_rad)));
    if (k == 2) return num(lo_deg, hi_deg, 0) * 0.0174532925199433;  // not DegToRad of anything
    return std::nextafter(DegToRad(num(lo_deg, hi_deg, 1)), INFINITY);
  };
  TwinSpec s;
  core::TwinConfig& c = s.config;
  const uint64_t idk = mild ? 7 : rng() % 8;
  s.id = idk == 0   ? ""
         : idk == 1 ? std::string(37, 'a')
         : idk == 2 ? "-bad"
         : idk == 3 ? "Upper"
                    : "t-" + std::to_string(rng() % 1000);
  const uint64_t nk = mild ? 4 + rng() % 4 : rng() % 8;
  s.name = nk == 0   ? ""
           : nk == 1 ? std::string(65, 'n')
           : nk == 2 ? std::string(64, 'n')
           : nk == 3 ? "line\nforged"
           : nk == 4 ? "caf\xC3\xA9 \xE2\x9B\xB5"
                     : s.id;
  s.id_given = rng() % 2 == 0;
  s.name_given = rng() % 2 == 0;
  s.seed_given = rng() % 2 == 0;
  if (rng() % 2) c.speed_mps = num(3, 10, 7);
  if (rng() % 3 == 0) c.vessel.variant = core::ModelVariant::kMss;
  if (rng() % 2) c.sea.sea_state = static_cast<int>(rng() % 10) - 2;
  c.sea.custom = rng() % 2 == 0;
  if (rng() % 2) c.sea.hs_m = num(0, 14, 2.5);
  if (rng() % 2) c.sea.t1_s = num(2, 20, 7.5);
  if (rng() % 2) c.sea.encounter_angle_rad = rad(0, 180, c.sea.encounter_angle_rad);
  if (rng() % 3 == 0) c.sea.encounter_mode = core::EncounterMode::kFollowsHeading;
  if (rng() % 2) c.heading_setpoint_rad = rad(-180, 180, c.heading_setpoint_rad);
  c.controller.mode = static_cast<core::ControllerMode>(rng() % 3);
  for (double* g : {&c.controller.vsc.lambda_roll_per_s, &c.controller.vsc.k_roll_rad_s2,
                    &c.controller.vsc.eps_roll_s_per_rad, &c.controller.baseline.k_psi,
                    &c.controller.baseline.k_p_n_s_per_rad}) {
    if (rng() % 3 == 0) *g = num(0, 100, *g);
  }
  if (rng() % 2) c.actuators.rudder_max_rad = rad(0, 45, c.actuators.rudder_max_rad);
  if (rng() % 2) c.actuators.fin_rate_rad_s = rad(0, 30, c.actuators.fin_rate_rad_s);
  if (rng() % 3 == 0) c.actuators.time_constant_s = num(0.01, 1, 0.1);
  if (rng() % 3 == 0) c.integrator = core::IntegratorKind::kCvode;
  if (rng() % (mild ? 8 : 2) == 1)
    c.control_hz = pick({10, 20, 25, 50, 100, 9.5, 101, 30, NAN, 1e-3});
  if (rng() % (mild ? 8 : 2) == 1)
    c.telemetry_hz = pick({1, 5, 10, 25, 50, 100, 7, 0.5, 200, 3, INFINITY});
  if (rng() % 3 == 0) c.time_scale = num(0, 100, 1);
  const uint64_t sk = rng() % 4;
  c.seed = sk == 0 && !mild ? rng() : sk == 1 ? kMaxSeed + (rng() % 3) : rng() % 1000;
  if (rng() % 3 == 0) c.metrics_window_s = num(10, 3600, 60);
  if (rng() % 2) c.initial_state.phi_rad = rad(-60, 60, 0);
  if (rng() % 3 == 0) c.initial_state.v_mps = num(-5, 5, 0);
  if (rng() % 3 == 0) c.initial_state.psi_rad = rad(-720, 720, 0);
  if (rng() % 3 == 0) c.source = core::TwinSource::kMeasured;
  if (rng() % 3 == 0) c.sensors.phi_sigma_rad = rad(0, 10, c.sensors.phi_sigma_rad);
  if (rng() % 4 == 0) c.sensors.gate_sigma = num(2, 100, 5);
  if (rng() % 3 == 0) c.vessel_scale.roll_inertia = num(0.5, 2, 1);
  const uint64_t fk = rng() % 6;
  c.feed_from = fk == 0 ? "demo" : fk == 1 && !mild ? "Not-An-Id" : fk == 2 ? s.id : "";
  return s;
}

// The configuration document built member by member from the table rows (the production code
// has one writer, the text; this is its oracle): every leaf's value at its pointer, null = absent.
json ConfigOracle(const TwinSpec& spec) {
  json out = json::object();
  if (!spec.id.empty()) out["id"] = spec.id;
  if (!spec.name.empty() || !spec.id.empty()) out["name"] = spec.name;
  for (const ConfigLeaf& leaf : TwinConfigLeaves()) {
    if (!FieldAppliesTo(*leaf.row, spec.config.source)) continue;  // the other source's field
    json value = leaf.Get(spec.config);
    if (!value.is_null()) out[json::json_pointer(std::string(leaf.row->pointer))] = value;
  }
  return out;
}

// The configuration written as text is the document (json_oracle.h: the writer sorts the members
// as the document's map does, omits null members and never writes an empty object).
TEST(TwinCodec, ConfigTextIsTheDocumentsDump) {
  std::mt19937_64 rng(77);
  for (int iter = 0; iter < 3000; ++iter) {
    TwinSpec spec = RandomSpec(rng, iter % 2 == 1);
    if (iter % 7 == 0) spec.id.clear();
    if (iter % 11 == 0) spec.name = "bad \xC3\x28 utf-8";
    std::string got = "prefix";
    AppendTwinConfigJson(got, spec);
    ASSERT_TRUE(got.starts_with("prefix"));
    ASSERT_TRUE(test_oracle::IsDocumentText(got.substr(6), ConfigOracle(spec)));
    if (iter % 11 != 0) {
      ASSERT_EQ(TwinConfigJson(spec), json::parse(ConfigOracle(spec).dump()));  // NaN: null
    }
  }
}

// SameConfiguration answers what comparing the two documents answers: a spec against what it
// parses back to, random pairs, and a spec against itself changed in one field.
TEST(TwinCodec, SameConfigurationMatchesTheDocumentComparison) {
  std::mt19937_64 rng(2024);
  int accepted = 0, refused = 0, same = 0;
  for (int iter = 0; iter < 4000; ++iter) {
    const TwinSpec spec = RandomSpec(rng, iter % 2 == 1);
    const Result<TwinSpec> back = ParseTwinSpec(TwinConfigJson(spec));
    if (!back.ok()) {
      ++refused;
      continue;
    }
    ++accepted;
    for (const TwinSpec* other : {&back.value(), &spec}) {
      for (bool ignore_seed : {false, true}) {
        json a = TwinConfigJson(*other), b = TwinConfigJson(spec);
        if (ignore_seed) {
          a.erase("seed");
          b.erase("seed");
        }
        ASSERT_EQ(SameConfiguration(*other, spec, ignore_seed), a == b);
        same += a == b ? 1 : 0;
      }
    }
  }
  // Pairs of different random specs, and a spec against itself changed in one field.
  for (int iter = 0; iter < 2000; ++iter) {
    const TwinSpec a = RandomSpec(rng);
    TwinSpec b = iter % 2 ? RandomSpec(rng) : a;
    if (iter % 4 == 0) b.config.seed = a.config.seed + 1;
    if (iter % 8 == 2) b.config.sea.custom = !a.config.sea.custom;
    if (iter % 8 == 6) b.config.sea.hs_m = a.config.sea.hs_m + 1;
    for (bool ignore_seed : {false, true}) {
      json ja = TwinConfigJson(a), jb = TwinConfigJson(b);
      if (ignore_seed) {
        ja.erase("seed");
        jb.erase("seed");
      }
      ASSERT_EQ(SameConfiguration(a, b, ignore_seed), ja == jb) << ja.dump() << jb.dump();
    }
  }
  EXPECT_GT(accepted, 100);
  EXPECT_GT(refused, 1000);
  EXPECT_GT(same, 100);
}

// MatchesPattern must answer exactly what std::regex_match with the ECMAScript pattern answers
// (it used to build the regex on every check): every pattern of the tables, on every string of
// up to two bytes, on three-byte strings over the bytes that matter, and on random strings.
TEST(ConfigSchema, PatternMatchersAgreeWithStdRegex) {
  std::set<std::string> patterns;
  for (auto table : {TwinConfigFields(), ForecastFields(), ForkFields(), RuntimeChangeFields(),
                     ScenarioFields(), ScenarioEventFields(), PatchFields()}) {
    for (const FieldSpec& f : table) {
      if (!f.pattern.empty()) patterns.insert(std::string(f.pattern));
    }
  }
  ASSERT_EQ(patterns.size(), 2u);  // the id and the name pattern
  std::vector<std::string> inputs = {"",
                                     "a",
                                     "0-a-",
                                     "-a",
                                     "aB",
                                     "line\nforged",
                                     "caf\xC3\xA9",
                                     std::string(35, 'a'),
                                     std::string(36, 'a'),
                                     std::string(37, 'a'),
                                     std::string(36, 'a') + "\n",
                                     std::string("a\0b", 3),
                                     "tab\there",
                                     "del\x7f",
                                     "\xff\xfe"};
  for (int a = 0; a < 256; ++a) {
    inputs.emplace_back(1, static_cast<char>(a));
    for (int b = 0; b < 256; ++b) inputs.push_back({static_cast<char>(a), static_cast<char>(b)});
  }
  const std::string edge = std::string("az09-") + '\0' + "\x1f\x20\x7e\x7f\x80\xbf\xc3\xff\n\r";
  for (char a : edge) {
    for (char b : edge) {
      for (char c : edge) inputs.push_back({a, b, c});
    }
  }
  std::mt19937_64 rng(42);
  const std::string id_chars = "abcdefghijklmnopqrstuvwxyz0123456789-";
  for (int i = 0; i < 4000; ++i) {
    const size_t n = rng() % 41;
    std::string s;
    for (size_t k = 0; k < n; ++k) {
      s.push_back(rng() % 8 == 0 ? static_cast<char>(rng() % 256)
                                 : id_chars[rng() % id_chars.size()]);
    }
    inputs.push_back(std::move(s));
  }
  for (const std::string& p : patterns) {
    const std::regex re(p, std::regex::ECMAScript);
    size_t accepted = 0;
    for (const std::string& s : inputs) {
      const bool want = std::regex_match(s, re);
      accepted += want ? 1 : 0;
      ASSERT_EQ(MatchesPattern(p, s), want)
          << p << " on " << json(s).dump(-1, ' ', true, json::error_handler_t::replace);
    }
    EXPECT_GT(accepted, 0u);
    EXPECT_LT(accepted, inputs.size());
  }
}

TEST(ConfigSchema, OtherPatternsAreCompiledOnceAndShared) {
  EXPECT_TRUE(MatchesPattern("^a+b?$", "aaab"));
  EXPECT_FALSE(MatchesPattern("^a+b?$", "aaabb"));
  EXPECT_FALSE(MatchesPattern("(", "("));  // does not compile: matches nothing
  EXPECT_FALSE(MatchesPattern("(", ""));
  // From several threads at once (the server validates bodies on its workers; TSan stage).
  std::vector<std::thread> threads;
  std::vector<int> matched(4, 0);
  for (int t = 0; t < 4; ++t) {
    threads.emplace_back([t, &matched] {
      const std::string pattern = "^x{" + std::to_string(t + 1) + "}$";
      for (int i = 0; i < 200; ++i) {
        matched[static_cast<size_t>(t)] +=
            MatchesPattern(pattern, std::string(static_cast<size_t>(t + 1), 'x')) &&
                    !MatchesPattern("^[0-9]+$", "12a") && MatchesPattern("^[0-9]+$", "12")
                ? 1
                : 0;
      }
    });
  }
  for (std::thread& th : threads) th.join();
  for (int m : matched) EXPECT_EQ(m, 200);
}

}  // namespace
}  // namespace shiptwin::api
