#include "tests/unit/api/hostile_inputs.h"

#include <string_view>
#include <utility>

#include <nlohmann/json.hpp>

#include "api/json_body.h"
#include "api/nmea.h"
#include "api/requests.h"
#include "api/signalk.h"
#include "api/stream_messages.h"
#include "api/twin_codec.h"

namespace shiptwin::api::hostile {

namespace {

using nlohmann::json;

constexpr RouteId kBodyRoutes[] = {
    RouteId::kCreateTwin,  RouteId::kPutTwin,       RouteId::kPatchTwin, RouteId::kSetHeading,
    RouteId::kSetSeaState, RouteId::kSetController, RouteId::kForkTwin,  RouteId::kForecastTwin};

std::string Nested(int depth) {
  std::string s = "{\"x\":";
  for (int i = 0; i < depth; ++i) s += '[';
  for (int i = 0; i < depth; ++i) s += ']';
  return s + "}";
}

std::string LongArray(size_t n) {
  std::string s = "{\"x\":[";
  for (size_t i = 0; i < n; ++i) s += i ? ",0" : "0";
  return s + "]}";
}

// The pointer of the element that crosses the depth limit of 32 in Nested(): /x/0/0/...
std::string NestedPointer() {
  std::string p = "/x";
  for (int i = 0; i < 31; ++i) p += "/0";
  return p;
}

class Table {
 public:
  void Add(std::string name, RouteId route, Target target, std::string text, int status,
           std::string pointer) {
    rows_.push_back({std::move(name), route, target, std::move(text), status, std::move(pointer)});
  }
  void Body(RouteId route, std::string name, std::string text, int status, std::string pointer) {
    Add(std::string(RouteFor(route).operation_id) + ": " + name, route, Target::kBody,
        std::move(text), status, std::move(pointer));
  }
  void Query(RouteId route, std::string text, int status, std::string pointer) {
    std::string name = std::string(RouteFor(route).operation_id) + " ?" + text.substr(0, 40);
    Add(std::move(name), route, Target::kQuery, std::move(text), status, std::move(pointer));
  }
  void Op(std::string name, std::string text, int status, std::string pointer) {
    Add("ws: " + name, RouteId::kStreamFleet, Target::kClientOp, std::move(text), status,
        std::move(pointer));
  }
  std::vector<Input> Take() { return std::move(rows_); }

 private:
  std::vector<Input> rows_;
};

void GenericBodyRows(Table& t) {
  for (RouteId r : kBodyRoutes) {
    t.Body(r, "unterminated object", "{", 400, "");
    t.Body(r, "not JSON", "not json", 400, "");
    t.Body(r, "unterminated member", R"({"name": )", 400, "/name");
    t.Body(r, "trailing comma", R"({"a": 1,})", 400, "");
    t.Body(r, "trailing garbage", R"({} {})", 400, "");
    t.Body(r, "single quotes", R"({'a': 1})", 400, "");
    t.Body(r, "comment", "{/* c */}", 400, "");
    t.Body(r, "top-level array", "[1, 2]", 400, "");
    t.Body(r, "top-level number", "42", 400, "");
    t.Body(r, "top-level string", R"("text")", 400, "");
    t.Body(r, "top-level true", "true", 400, "");
    t.Body(r, "duplicate key", R"({"name": "a", "name": "b"})", 400, "/name");
    t.Body(r, "NaN literal", R"({"x": NaN})", 400, "/x");
    t.Body(r, "-Infinity literal", R"({"x": -Infinity})", 400, "/x");
    t.Body(r, "number overflowing a double", R"({"x": 1e400})", 422, "/x");
    t.Body(r, "nesting 40 deep", Nested(40), 400, NestedPointer());
    t.Body(r, "array of 5000", LongArray(5000), 400, "/x/4096");
    t.Body(r, "body over 64 KiB", "{\"name\": \"" + std::string(70000, 'a') + "\"}", 413, "");
    t.Body(r, "invalid UTF-8 in a value", "{\"name\": \"\xC3\x28\"}", 400, "");
    t.Body(r, "invalid UTF-8 in a key", "{\"\xFF\xFE\": 1}", 400, "");
    t.Body(r, "overlong UTF-8", "{\"name\": \"\xC0\xAF\"}", 400, "");
    t.Body(r, "UTF-8 surrogate", "{\"name\": \"\xED\xA0\x80\"}", 400, "");
    t.Body(r, "lone surrogate escape", R"({"name": "\ud800"})", 400, "/name");
    t.Body(r, "control character in a string", "{\"name\": \"a\x01\"}", 400, "/name");
    t.Body(r, "unknown field", R"({"bogus": 1})", 422, "/bogus");
    t.Body(r, "60 KB unknown key", "{\"" + std::string(60000, 'k') + "\": 1}", 422,
           "/" + std::string(60000, 'k'));
    if (RouteFor(r).request_body_required) t.Body(r, "empty body", "", 400, "");
  }
}

void TwinConfigRows(Table& t) {
  for (RouteId r : {RouteId::kCreateTwin, RouteId::kPutTwin}) {
    auto b = [&](std::string name, std::string text, int status, std::string pointer) {
      t.Body(r, std::move(name), std::move(text), status, std::move(pointer));
    };
    b("id upper case", R"({"id": "Bad"})", 422, "/id");
    b("id 37 chars", R"({"id": ")" + std::string(37, 'a') + "\"}", 422, "/id");
    b("id leading dash", R"({"id": "-a"})", 422, "/id");
    b("id path trick", R"({"id": "../etc"})", 422, "/id");
    b("id empty", R"({"id": ""})", 422, "/id");
    b("id number", R"({"id": 7})", 400, "/id");
    b("name 65 chars", R"({"name": ")" + std::string(65, 'n') + "\"}", 422, "/name");
    b("name 60 KB", R"({"name": ")" + std::string(60000, 'n') + "\"}", 422, "/name");
    b("name number", R"({"name": 123})", 400, "/name");
    b("name null", R"({"name": null})", 400, "/name");
    b("name with escaped NUL", R"({"name": "a\u0000b"})", 422, "/name");
    b("name with escaped newline", R"({"name": "line\nforged: yes"})", 422, "/name");
    b("speed string", R"({"speed_mps": "7"})", 400, "/speed_mps");
    b("speed below", R"({"speed_mps": 2.999})", 422, "/speed_mps");
    b("speed above", R"({"speed_mps": 10.0001})", 422, "/speed_mps");
    b("speed huge", R"({"speed_mps": 1e308})", 422, "/speed_mps");
    b("speed negative", R"({"speed_mps": -7})", 422, "/speed_mps");
    b("speed array", R"({"speed_mps": [7]})", 400, "/speed_mps");
    b("model_variant unknown", R"({"model_variant": "fossen"})", 422, "/model_variant");
    b("model_variant number", R"({"model_variant": 1})", 400, "/model_variant");
    b("sea not an object", R"({"sea": 5})", 400, "/sea");
    b("sea null", R"({"sea": null})", 400, "/sea");
    b("sea_state 7", R"({"sea": {"sea_state": 7}})", 422, "/sea/sea_state");
    b("sea_state -1", R"({"sea": {"sea_state": -1}})", 422, "/sea/sea_state");
    b("sea_state 2.5", R"({"sea": {"sea_state": 2.5}})", 422, "/sea/sea_state");
    b("sea_state string", R"({"sea": {"sea_state": "5"}})", 400, "/sea/sea_state");
    b("sea_state huge", R"({"sea": {"sea_state": 18446744073709551616}})", 422, "/sea/sea_state");
    b("hs_m zero", R"({"sea": {"hs_m": 0, "t1_s": 7}})", 422, "/sea/hs_m");
    b("hs_m 15", R"({"sea": {"hs_m": 15, "t1_s": 7}})", 422, "/sea/hs_m");
    b("hs_m without t1_s", R"({"sea": {"hs_m": 2}})", 422, "/sea/t1_s");
    b("t1_s without hs_m", R"({"sea": {"t1_s": 7}})", 422, "/sea/hs_m");
    b("t1_s 1.9", R"({"sea": {"hs_m": 2, "t1_s": 1.9}})", 422, "/sea/t1_s");
    b("encounter angle 181", R"({"sea": {"encounter_angle_deg": 181}})", 422,
      "/sea/encounter_angle_deg");
    b("encounter angle -0.1", R"({"sea": {"encounter_angle_deg": -0.1}})", 422,
      "/sea/encounter_angle_deg");
    b("encounter mode unknown", R"({"sea": {"encounter_mode": "random"}})", 422,
      "/sea/encounter_mode");
    b("sea model jonswap", R"({"sea": {"model": "jonswap"}})", 422, "/sea/model");
    b("sea unknown member", R"({"sea": {"height": 2}})", 422, "/sea/height");
    b("heading 180", R"({"heading": {"setpoint_deg": 180}})", 422, "/heading/setpoint_deg");
    b("heading -180.5", R"({"heading": {"setpoint_deg": -180.5}})", 422, "/heading/setpoint_deg");
    b("heading bool", R"({"heading": {"setpoint_deg": true}})", 400, "/heading/setpoint_deg");
    b("controller mode pid", R"({"controller": {"mode": "pid"}})", 422, "/controller/mode");
    b("vsc gain zero", R"({"controller": {"vsc": {"k_roll_rad_s2": 0}}})", 422,
      "/controller/vsc/k_roll_rad_s2");
    b("vsc gain negative", R"({"controller": {"vsc": {"lambda_yaw_per_s": -1}}})", 422,
      "/controller/vsc/lambda_yaw_per_s");
    b("vsc gain overflow", R"({"controller": {"vsc": {"eps_roll_s_per_rad": 1e999}}})", 422,
      "/controller/vsc/eps_roll_s_per_rad");
    b("vsc unknown gain", R"({"controller": {"vsc": {"k_pitch": 1}}})", 422,
      "/controller/vsc/k_pitch");
    b("baseline gain negative", R"({"controller": {"baseline": {"k_psi": -0.1}}})", 422,
      "/controller/baseline/k_psi");
    b("baseline not an object", R"({"controller": {"baseline": [1]}})", 400,
      "/controller/baseline");
    b("rudder max 0", R"({"actuators": {"rudder_max_deg": 0}})", 422, "/actuators/rudder_max_deg");
    b("rudder max 46", R"({"actuators": {"rudder_max_deg": 46}})", 422,
      "/actuators/rudder_max_deg");
    b("rudder rate 31", R"({"actuators": {"rudder_rate_deg_s": 31}})", 422,
      "/actuators/rudder_rate_deg_s");
    b("rudder rate negative", R"({"actuators": {"rudder_rate_deg_s": -5}})", 422,
      "/actuators/rudder_rate_deg_s");
    b("fin max 36", R"({"actuators": {"fin_max_deg": 36}})", 422, "/actuators/fin_max_deg");
    b("fin rate 0", R"({"actuators": {"fin_rate_deg_s": 0}})", 422, "/actuators/fin_rate_deg_s");
    b("time constant 0.009", R"({"actuators": {"time_constant_s": 0.009}})", 422,
      "/actuators/time_constant_s");
    b("time constant 1.01", R"({"actuators": {"time_constant_s": 1.01}})", 422,
      "/actuators/time_constant_s");
    b("integrator euler", R"({"integrator": "euler"})", 422, "/integrator");
    b("control_hz 0", R"({"control_hz": 0})", 422, "/control_hz");
    b("control_hz negative", R"({"control_hz": -50})", 422, "/control_hz");
    b("control_hz 9.99", R"({"control_hz": 9.99})", 422, "/control_hz");
    b("control_hz 101", R"({"control_hz": 101})", 422, "/control_hz");
    b("telemetry_hz 0", R"({"telemetry_hz": 0})", 422, "/telemetry_hz");
    b("telemetry_hz negative", R"({"telemetry_hz": -10})", 422, "/telemetry_hz");
    b("telemetry_hz above control_hz", R"({"control_hz": 20, "telemetry_hz": 25})", 422,
      "/telemetry_hz");
    b("telemetry_hz not dividing", R"({"telemetry_hz": 7})", 422, "/telemetry_hz");
    b("time_scale 0", R"({"time_scale": 0})", 422, "/time_scale");
    b("time_scale negative", R"({"time_scale": -1})", 422, "/time_scale");
    b("time_scale 100.5", R"({"time_scale": 100.5})", 422, "/time_scale");
    b("time_scale tiny", R"({"time_scale": 1e-400})", 422, "/time_scale");
    // Below 0.001 a tick's period would leave the scheduler's clock arithmetic (1e-13 at 50 Hz
    // is 2e20 ns a tick): refused, whatever the digits.
    for (const char* tiny : {"1e-13", "5e-324", "1e-300", "2.2250738585072014e-308", "1e-12",
                             "0.0009999", "9.99e-4", "1e-4"}) {
      b(std::string("time_scale ") + tiny, std::string(R"({"time_scale": )") + tiny + "}", 422,
        "/time_scale");
    }
    b("seed negative", R"({"seed": -1})", 422, "/seed");
    b("seed 2^53", R"({"seed": 9007199254740992})", 422, "/seed");
    b("seed 2^64", R"({"seed": 18446744073709551616})", 422, "/seed");
    b("seed fraction", R"({"seed": 1.5})", 422, "/seed");
    b("seed string", R"({"seed": "1"})", 400, "/seed");
    b("initial phi 60", R"({"initial_state": {"phi_deg": 60}})", 422, "/initial_state/phi_deg");
    b("initial phi -75", R"({"initial_state": {"phi_deg": -75}})", 422, "/initial_state/phi_deg");
    b("initial v overflow", R"({"initial_state": {"v_mps": -1e400}})", 422, "/initial_state/v_mps");
    b("initial state unknown", R"({"initial_state": {"q_deg_s": 1}})", 422,
      "/initial_state/q_deg_s");
    b("metrics window 9", R"({"metrics_window_s": 9})", 422, "/metrics_window_s");
    b("metrics window 3601", R"({"metrics_window_s": 3601})", 422, "/metrics_window_s");
    b("every field wrong at once", R"({"speed_mps": 0, "sea": {"sea_state": 9}, "seed": -2})", 422,
      "/sea/sea_state");
  }
}

void RuntimeChangeRows(Table& t) {
  const RouteId h = RouteId::kSetHeading, s = RouteId::kSetSeaState, c = RouteId::kSetController;
  t.Body(h, "empty object", "{}", 422, "/setpoint_deg");
  t.Body(h, "setpoint 180", R"({"setpoint_deg": 180})", 422, "/setpoint_deg");
  t.Body(h, "setpoint 1e300", R"({"setpoint_deg": 1e300})", 422, "/setpoint_deg");
  t.Body(h, "setpoint string", R"({"setpoint_deg": "north"})", 400, "/setpoint_deg");
  t.Body(h, "setpoint null", R"({"setpoint_deg": null})", 400, "/setpoint_deg");
  t.Body(h, "extra member", R"({"setpoint_deg": 1, "rate_deg_s": 2})", 422, "/rate_deg_s");
  t.Body(s, "empty object", "{}", 422, "");
  t.Body(s, "sea_state 7", R"({"sea_state": 7})", 422, "/sea_state");
  t.Body(s, "sea_state fraction", R"({"sea_state": 4.5})", 422, "/sea_state");
  t.Body(s, "hs_m alone", R"({"hs_m": 2})", 422, "/t1_s");
  t.Body(s, "hs_m negative", R"({"hs_m": -2, "t1_s": 7})", 422, "/hs_m");
  t.Body(s, "t1_s 21", R"({"hs_m": 2, "t1_s": 21})", 422, "/t1_s");
  t.Body(s, "angle 200", R"({"encounter_angle_deg": 200})", 422, "/encounter_angle_deg");
  t.Body(s, "mode number", R"({"encounter_mode": 1})", 400, "/encounter_mode");
  t.Body(s, "model jonswap", R"({"model": "jonswap"})", 422, "/model");
  t.Body(s, "nested sea object", R"({"sea": {"sea_state": 3}})", 422, "/sea");
  t.Body(c, "empty object", "{}", 422, "");
  t.Body(c, "mode unknown", R"({"mode": "manual"})", 422, "/mode");
  t.Body(c, "mode null", R"({"mode": null})", 400, "/mode");
  t.Body(c, "vsc gain zero", R"({"vsc": {"k_yaw_rad_s2": 0}})", 422, "/vsc/k_yaw_rad_s2");
  t.Body(c, "vsc gain inf", R"({"vsc": {"k_yaw_rad_s2": 1e400}})", 422, "/vsc/k_yaw_rad_s2");
  t.Body(c, "vsc not an object", R"({"vsc": []})", 400, "/vsc");
  t.Body(c, "baseline gain negative", R"({"baseline": {"k_r_s": -4}})", 422, "/baseline/k_r_s");
  t.Body(c, "baseline unknown gain", R"({"baseline": {"k_i": 1}})", 422, "/baseline/k_i");

  const RouteId p = RouteId::kPatchTwin;
  t.Body(p, "name null", R"({"name": null})", 422, "/name");
  t.Body(p, "name 65", R"({"name": ")" + std::string(65, 'x') + "\"}", 422, "/name");
  t.Body(p, "name with tab", R"({"name": "a\tb"})", 422, "/name");
  t.Body(p, "speed 11", R"({"speed_mps": 11})", 422, "/speed_mps");
  t.Body(p, "speed null", R"({"speed_mps": null})", 422, "/speed_mps");
  t.Body(p, "time_scale 0", R"({"time_scale": 0})", 422, "/time_scale");
  t.Body(p, "time_scale 1000", R"({"time_scale": 1000})", 422, "/time_scale");
  for (const char* tiny : {"1e-13", "5e-324", "1e-300", "0.0009999", "-1e-13"}) {
    t.Body(p, std::string("time_scale ") + tiny, std::string(R"({"time_scale": )") + tiny + "}",
           422, "/time_scale");
  }
  t.Body(p, "telemetry_hz 0", R"({"telemetry_hz": 0})", 422, "/telemetry_hz");
  t.Body(p, "telemetry_hz 7", R"({"telemetry_hz": 7})", 422, "/telemetry_hz");
  t.Body(p, "telemetry_hz 60", R"({"telemetry_hz": 60})", 422, "/telemetry_hz");
  t.Body(p, "telemetry_hz string", R"({"telemetry_hz": "10"})", 400, "/telemetry_hz");
  t.Body(p, "id not patchable", R"({"id": "other"})", 422, "/id");
  t.Body(p, "control_hz not patchable", R"({"control_hz": 20})", 422, "/control_hz");
  t.Body(p, "sea not patchable", R"({"sea": {"sea_state": 3}})", 422, "/sea");

  const RouteId f = RouteId::kForkTwin;
  t.Body(f, "id upper case", R"({"id": "FORK"})", 422, "/id");
  t.Body(f, "id 40 chars", R"({"id": ")" + std::string(40, 'f') + "\"}", 422, "/id");
  t.Body(f, "name 65", R"({"name": ")" + std::string(65, 'x') + "\"}", 422, "/name");
  t.Body(f, "name with escape", R"({"name": "\u001b[31mred"})", 422, "/name");
  t.Body(f, "changes not an object", R"({"changes": []})", 400, "/changes");
  t.Body(f, "changes sea_state 9", R"({"changes": {"sea": {"sea_state": 9}}})", 422,
         "/changes/sea/sea_state");
  t.Body(f, "changes empty heading", R"({"changes": {"heading": {}}})", 422,
         "/changes/heading/setpoint_deg");
  t.Body(f, "changes time_scale", R"({"changes": {"time_scale": 2}})", 422, "/changes/time_scale");
  t.Body(f, "changes speed 2", R"({"changes": {"speed_mps": 2}})", 422, "/changes/speed_mps");

  const RouteId fc = RouteId::kForecastTwin;
  t.Body(fc, "no horizon", "{}", 422, "/horizon_s");
  t.Body(fc, "horizon 0", R"({"horizon_s": 0})", 422, "/horizon_s");
  t.Body(fc, "horizon negative", R"({"horizon_s": -5})", 422, "/horizon_s");
  t.Body(fc, "horizon 3601", R"({"horizon_s": 3601})", 422, "/horizon_s");
  t.Body(fc, "horizon 1e400", R"({"horizon_s": 1e400})", 422, "/horizon_s");
  t.Body(fc, "horizon string", R"({"horizon_s": "10"})", 400, "/horizon_s");
  t.Body(fc, "include_trajectory string", R"({"horizon_s": 10, "include_trajectory": "yes"})", 400,
         "/include_trajectory");
  t.Body(fc, "include_trajectory 1", R"({"horizon_s": 10, "include_trajectory": 1})", 400,
         "/include_trajectory");
  t.Body(fc, "interval not a tick multiple", R"({"horizon_s": 10, "output_interval_s": 0.013})",
         422, "/output_interval_s");
  t.Body(fc, "interval 0", R"({"horizon_s": 10, "output_interval_s": 0})", 422,
         "/output_interval_s");
  t.Body(fc, "interval denormal", R"({"horizon_s": 10, "output_interval_s": 5e-324})", 422,
         "/output_interval_s");
  t.Body(fc, "trajectory too long",
         R"({"horizon_s": 3600, "include_trajectory": true, "output_interval_s": 0.02})", 422,
         "/output_interval_s");
  t.Body(fc, "changes controller mode",
         R"({"horizon_s": 10, "changes": {"controller": {"mode": 3}}})", 400,
         "/changes/controller/mode");
  t.Body(fc, "changes unknown", R"({"horizon_s": 10, "changes": {"gravity": 1}})", 422,
         "/changes/gravity");
}

void QueryRows(Table& t) {
  const RouteId list = RouteId::kListTwins, tel = RouteId::kGetTelemetry,
                stream = RouteId::kStreamTwin, fleet = RouteId::kStreamFleet;
  t.Query(list, "limit=0", 422, "/query/limit");
  t.Query(list, "limit=501", 422, "/query/limit");
  t.Query(list, "limit=-1", 422, "/query/limit");
  t.Query(list, "limit=1.5", 422, "/query/limit");
  t.Query(list, "limit=abc", 400, "/query/limit");
  t.Query(list, "limit=", 400, "/query/limit");
  t.Query(list, "limit=99999999999999999999999", 422, "/query/limit");
  t.Query(list, "limit=5&limit=6", 422, "/query/limit");
  t.Query(list, "verbose=1", 422, "/query/verbose");
  t.Query(tel, "last_s=0", 422, "/query/last_s");
  t.Query(tel, "last_s=-10", 422, "/query/last_s");
  t.Query(tel, "last_s=nan", 400, "/query/last_s");
  t.Query(tel, "last_s=inf", 400, "/query/last_s");
  t.Query(tel, "last_s=1e400", 400, "/query/last_s");
  t.Query(tel, "last_s=10s", 400, "/query/last_s");
  t.Query(tel, "format=xml", 422, "/query/format");
  t.Query(tel, "format=CSV", 422, "/query/format");
  t.Query(stream, "hz=0", 422, "/query/hz");
  t.Query(stream, "hz=101", 422, "/query/hz");
  t.Query(stream, "hz=fast", 400, "/query/hz");
  t.Query(stream, "since_seq=-1", 422, "/query/since_seq");
  t.Query(stream, "since_seq=1.5", 422, "/query/since_seq");
  t.Query(stream, "since_seq=" + std::string(30, '9'), 422, "/query/since_seq");
  t.Query(fleet, "since_seq=5", 422, "/query/since_seq");
  t.Query(fleet, "hz=-5", 422, "/query/hz");
  const RouteId nmea = RouteId::kNmeaTwin;
  t.Query(nmea, "hz=0", 422, "/query/hz");
  t.Query(nmea, "hz=0.09", 422, "/query/hz");
  t.Query(nmea, "hz=50.001", 422, "/query/hz");
  t.Query(nmea, "hz=100", 422, "/query/hz");
  t.Query(nmea, "hz=-10", 422, "/query/hz");
  t.Query(nmea, "hz=1e400", 400, "/query/hz");
  t.Query(nmea, "hz=nan", 400, "/query/hz");
  t.Query(nmea, "hz=inf", 400, "/query/hz");
  t.Query(nmea, "hz=", 400, "/query/hz");
  t.Query(nmea, "hz=10Hz", 400, "/query/hz");
  t.Query(nmea, "hz=0x0a", 400, "/query/hz");
  t.Query(nmea, "hz=" + std::string(400, '9'), 400, "/query/hz");
  t.Query(nmea, "hz=10&hz=10", 422, "/query/hz");
  t.Query(nmea, "since_seq=1", 422, "/query/since_seq");
  t.Query(nmea, "access_token=0123456789abcdef", 422, "/query/access_token");
  t.Query(nmea, "format=csv", 422, "/query/format");
  const RouteId signalk = RouteId::kSignalKStream;
  t.Query(signalk, "subscribe=bogus", 422, "/query/subscribe");
  t.Query(signalk, "subscribe=", 422, "/query/subscribe");
  t.Query(signalk, "subscribe=ALL", 422, "/query/subscribe");
  t.Query(signalk, "subscribe=all&subscribe=none", 422, "/query/subscribe");
  t.Query(signalk, "sendCachedValues=maybe", 422, "/query/sendCachedValues");
  t.Query(signalk, "sendMeta=none", 422, "/query/sendMeta");
  t.Query(signalk, "hz=5", 422, "/query/hz");
  t.Query(signalk, "serverevents=all", 422, "/query/serverevents");
}

// Signal K stream messages (api/signalk.h ParseClientMessage): answered in the request/response
// shape with the status below, never by closing the stream.
void SignalKMessageRows(Table& t) {
  auto op = [&](std::string name, std::string text, int status) {
    t.Add("signalk ws: " + name, RouteId::kSignalKStream, Target::kClientOp, std::move(text),
          status, "");
  };
  op("empty", "", 400);
  op("not JSON", "subscribe me", 400);
  op("array", "[]", 400);
  op("number", "7", 400);
  op("unknown member", R"({"hello":"world"})", 400);
  op("both", R"({"subscribe":[{"path":"*"}],"unsubscribe":[{"path":"*"}]})", 400);
  op("subscribe not an array", R"({"subscribe":{"path":"*"}})", 400);
  op("subscribe empty", R"({"subscribe":[]})", 400);
  op("subscribe entry not an object", R"({"subscribe":["*"]})", 400);
  op("no path", R"({"subscribe":[{"period":1000}]})", 400);
  op("empty path", R"({"subscribe":[{"path":""}]})", 400);
  op("path not a string", R"({"subscribe":[{"path":["*"]}]})", 400);
  op("path too long", R"({"subscribe":[{"path":")" + std::string(300, '*') + R"("}]})", 400);
  op("path control character", R"({"subscribe":[{"path":"nav\u0000"}]})", 400);
  op("context not a string", R"({"context":{},"subscribe":[{"path":"*"}]})", 400);
  op("context too long",
     R"({"context":")" + std::string(300, 'v') + R"(","subscribe":[{"path":"*"}]})", 400);
  op("period zero", R"({"subscribe":[{"path":"*","period":0}]})", 400);
  op("period negative", R"({"subscribe":[{"path":"*","period":-1000}]})", 400);
  op("period huge", R"({"subscribe":[{"path":"*","period":1e300}]})", 400);
  op("period string", R"({"subscribe":[{"path":"*","period":"1000"}]})", 400);
  op("minPeriod below 10 ms", R"({"subscribe":[{"path":"*","minPeriod":5}]})", 400);
  op("policy unknown", R"({"subscribe":[{"path":"*","policy":"often"}]})", 400);
  op("format unknown", R"({"subscribe":[{"path":"*","format":"csv"}]})", 400);
  op("format full", R"({"subscribe":[{"path":"*","format":"full"}]})", 405);
  op("put request", R"({"requestId":"1","put":{"path":"steering.rudderAngle","value":1}})", 405);
  op("get request", R"({"requestId":"2","get":{"context":"vessels.self","path":"*"}})", 405);
  op("login request", R"({"requestId":"3","login":{"username":"u","password":"p"}})", 405);
  op("client delta", R"({"context":"vessels.self","updates":[]})", 405);
  op("unsubscribe empty", R"({"context":"*","unsubscribe":[]})", 400);
  op("unsubscribe no path", R"({"context":"*","unsubscribe":[{}]})", 400);
  op("nesting", std::string(64, '[') + std::string(64, ']'), 400);
  op("duplicate keys", R"({"subscribe":[{"path":"*"}],"subscribe":[{"path":"*"}]})", 400);
  op("invalid UTF-8", "{\"subscribe\":[{\"path\":\"\xC0\xAF\"}]}", 400);
  std::string many = R"({"subscribe":[)";
  for (int i = 0; i < 100; ++i) many += std::string(i ? "," : "") + R"({"path":"*"})";
  op("too many paths", many + "]}", 400);
  op("over 16 KiB", "{\"x\":\"" + std::string(17 * 1024, 'a') + "\"}", 413);
}

void ClientOpRows(Table& t) {
  t.Op("empty", "", 400, "");
  t.Op("not JSON", "subscribe me", 400, "");
  t.Op("array", R"(["subscribe"])", 400, "");
  t.Op("no op", R"({"twins": ["a"]})", 422, "/op");
  t.Op("op number", R"({"op": 1})", 400, "/op");
  t.Op("op null", R"({"op": null})", 400, "/op");
  t.Op("op unknown", R"({"op": "delete"})", 422, "/op");
  t.Op("op case", R"({"op": "PING"})", 422, "/op");
  t.Op("duplicate op", R"({"op": "ping", "op": "ping"})", 400, "/op");
  t.Op("subscribe no twins", R"({"op": "subscribe"})", 422, "/twins");
  t.Op("subscribe twins string", R"({"op": "subscribe", "twins": "a"})", 400, "/twins");
  t.Op("subscribe twin number", R"({"op": "subscribe", "twins": [1]})", 400, "/twins/0");
  t.Op("subscribe bad id", R"({"op": "subscribe", "twins": ["ok", "../x"]})", 422, "/twins/1");
  t.Op("subscribe long id", R"({"op": "subscribe", "twins": [")" + std::string(37, 'a') + "\"]}",
       422, "/twins/0");
  t.Op("subscribe hz 0", R"({"op": "subscribe", "twins": ["a"], "hz": 0})", 422, "/hz");
  t.Op("subscribe hz NaN", R"({"op": "subscribe", "twins": ["a"], "hz": NaN})", 400, "/hz");
  t.Op("subscribe hz overflow", R"({"op": "subscribe", "twins": ["a"], "hz": 1e400})", 422, "/hz");
  std::string many = R"({"op": "subscribe", "twins": [)";
  for (int i = 0; i < 1001; ++i) many += (i ? ",\"t" : "\"t") + std::to_string(i) + "\"";
  t.Op("subscribe 1001 twins", many + "]}", 400, "/twins/1000");
  t.Op("set_rate no hz", R"({"op": "set_rate"})", 422, "/hz");
  t.Op("set_rate hz 101", R"({"op": "set_rate", "hz": 101})", 422, "/hz");
  t.Op("set_rate hz negative", R"({"op": "set_rate", "hz": -1})", 422, "/hz");
  t.Op("set_rate hz string", R"({"op": "set_rate", "hz": "5"})", 400, "/hz");
  t.Op("set_rate hz bool", R"({"op": "set_rate", "hz": true})", 400, "/hz");
  t.Op("resume no since_seq", R"({"op": "resume"})", 422, "/since_seq");
  t.Op("resume since_seq -1", R"({"op": "resume", "since_seq": -1})", 422, "/since_seq");
  t.Op("resume since_seq fraction", R"({"op": "resume", "since_seq": 1.5})", 400, "/since_seq");
  t.Op("resume since_seq 2^64", R"({"op": "resume", "since_seq": 18446744073709551616})", 400,
       "/since_seq");
  t.Op("resume since_seq string", R"({"op": "resume", "since_seq": "5"})", 400, "/since_seq");
  t.Op("resume bad twin", R"({"op": "resume", "since_seq": 1, "twin": "A B"})", 422, "/twin");
  t.Op("ping extra", R"({"op": "ping", "payload": "x"})", 422, "/payload");
  t.Op("over 16 KiB", R"({"op": "ping", "pad": ")" + std::string(17000, 'p') + "\"}", 413, "");
  t.Op("nesting", R"({"op": {"a": {"b": {"c": {}}}}})", 400, "/op/a/b/c");
  t.Op("invalid UTF-8", "{\"op\": \"p\xFFing\"}", 400, "");
  t.Op("lone surrogate", R"({"op": "\udc00"})", 400, "/op");
}

// ---------------------------------------------------------------- measurement bodies

// "$" + between + "*HH" + CR LF.
std::string NmeaLine(std::string_view between, char start = '$') {
  static constexpr char kHex[] = "0123456789ABCDEF";
  const uint8_t sum = NmeaChecksum(between);
  return start + std::string(between) + "*" + kHex[sum >> 4] + kHex[sum & 15] + "\r\n";
}

std::string JsonItems(size_t n) {
  std::string s = R"({"items":[)";
  for (size_t i = 0; i < n; ++i) {
    s += (i ? ",{\"t_s\":" : "{\"t_s\":") + std::to_string(i) + ",\"phi_deg\":1}";
  }
  return s + "]}";
}

std::string CsvRows(size_t n) {
  std::string s = "t_s,phi_deg\n";
  for (size_t i = 0; i < n; ++i) s += std::to_string(i) + ",1\n";
  return s;
}

class MeasurementTable {
 public:
  void Add(std::string_view type, std::string name, std::string text, int status,
           std::string pointer, std::string reason = "") {
    const std::string form = type == kMeasurementJson  ? "json"
                             : type == kMeasurementCsv ? "csv"
                                                       : "nmea";
    rows_.push_back({"measurements " + form + ": " + name, std::string(type), std::move(text),
                     status, std::move(pointer), std::move(reason)});
  }
  std::vector<MeasurementInput> Take() { return std::move(rows_); }

 private:
  std::vector<MeasurementInput> rows_;
};

std::vector<MeasurementInput> BuildMeasurementRows() {
  MeasurementTable t;
  const auto j = [&](std::string name, std::string text, int status, std::string pointer,
                     std::string reason = "") {
    t.Add(kMeasurementJson, std::move(name), std::move(text), status, std::move(pointer),
          std::move(reason));
  };
  // JSON, whole body.
  j("empty body", "", 400, "");
  j("not JSON", "t_s,phi_deg\n1,2\n", 400, "");
  j("unterminated", R"({"items": [{"t_s": 1)", 400, "/items/0");
  j("top-level array", R"([{"t_s": 1, "phi_deg": 1}])", 400, "");
  j("top-level string", R"("items")", 400, "");
  j("no items", "{}", 422, "/items");
  j("items misspelt", R"({"item": []})", 422, "/item");
  j("extra member", R"({"items": [], "twin": "a"})", 422, "/twin");
  j("items object", R"({"items": {"t_s": 1}})", 400, "/items");
  j("items null", R"({"items": null})", 400, "/items");
  j("items number", R"({"items": 3})", 400, "/items");
  j("NaN literal", R"({"items": [{"t_s": 1, "phi_deg": NaN}]})", 400, "/items/0/phi_deg");
  j("Infinity literal", R"({"items": [{"t_s": Infinity}]})", 400, "/items/0/t_s");
  j("number beyond double", R"({"items": [{"t_s": 1, "phi_deg": -1e400}]})", 422,
    "/items/0/phi_deg");
  j("duplicate key", R"({"items": [{"t_s": 1, "t_s": 2, "phi_deg": 1}]})", 400, "/items/0/t_s");
  j("invalid UTF-8", "{\"items\": [{\"t_s\": 1, \"ph\xC0\xAF\": 1}]}", 400, "");
  j("10001 items", JsonItems(kMaxMeasurementItems + 1), 413, "/items");
  j("over 1 MiB", "{\"items\": [" + std::string(kMaxMeasurementBodyBytes, ' ') + "]}", 413, "");
  // JSON, one item rejected.
  const auto item = [&](std::string name, std::string bad, std::string pointer,
                        std::string reason) {
    j(std::move(name), R"({"items": [{"t_s": 1, "phi_deg": 1}, )" + bad + "]}", 202,
      std::move(pointer), std::move(reason));
  };
  item("item number", "7", "/items/1", "not_an_object");
  item("item array", R"([2, 1])", "/items/1", "not_an_object");
  item("item without t_s", R"({"phi_deg": 2})", "/items/1/t_s", "missing_time");
  item("unknown field", R"({"t_s": 2, "roll_deg": 2})", "/items/1/roll_deg", "unknown_field");
  item("SI name", R"({"t_s": 2, "phi_rad": 0.1})", "/items/1/phi_rad", "unknown_field");
  item("t_s string", R"({"t_s": "2", "phi_deg": 2})", "/items/1/t_s", "bad_type");
  item("phi bool", R"({"t_s": 2, "phi_deg": false})", "/items/1/phi_deg", "bad_type");
  item("t_s negative", R"({"t_s": -1, "phi_deg": 2})", "/items/1/t_s", "out_of_range");
  item("phi 61", R"({"t_s": 2, "phi_deg": 61})", "/items/1/phi_deg", "out_of_range");
  item("r 31", R"({"t_s": 2, "r_deg_s": 31})", "/items/1/r_deg_s", "out_of_range");
  item("rudder -46", R"({"t_s": 2, "delta_deg": -46})", "/items/1/delta_deg", "out_of_range");
  item("speed 16", R"({"t_s": 2, "speed_mps": 16})", "/items/1/speed_mps", "out_of_range");
  item("fin angle and force", R"({"t_s": 2, "fin_angle_deg": 1, "fin_force_n": 1})",
       "/items/1/fin_force_n", "conflict");
  item("time only", R"({"t_s": 2})", "/items/1", "no_channel");

  const auto c = [&](std::string name, std::string text, int status, std::string pointer,
                     std::string reason = "") {
    t.Add(kMeasurementCsv, std::move(name), std::move(text), status, std::move(pointer),
          std::move(reason));
  };
  // CSV, whole body.
  c("empty body", "", 400, "");
  c("blank lines", "\r\n\n", 400, "");
  c("no t_s column", "phi_deg,psi_deg\n1,2\n", 422, "/header");
  c("unknown column", "t_s,roll_deg\n1,2\n", 422, "/header/1");
  c("SI column name", "t_s,psi_rad\n1,2\n", 422, "/header/1");
  c("repeated column", "t_s,phi_deg,phi_deg\n1,2,3\n", 422, "/header/2");
  c("empty column name", "t_s,,phi_deg\n1,,2\n", 422, "/header/1");
  c("quoted header", "\"t_s\",phi_deg\n1,2\n", 422, "/header/0");
  c("JSON as CSV", R"({"items": [{"t_s": 1, "phi_deg": 1}]})", 422, "/header");
  c("10001 rows", CsvRows(kMaxMeasurementItems + 1), 413, "");
  c("a million commas", "t_s" + std::string(kMaxMeasurementBodyBytes - 3, ','), 422, "/header/1");
  c("over 1 MiB", "t_s,phi_deg\n" + std::string(kMaxMeasurementBodyBytes, '\n'), 413, "");
  // CSV, one row rejected.
  const auto row = [&](std::string name, std::string bad, std::string pointer, std::string reason) {
    c(std::move(name), "t_s,phi_deg,fin_angle_deg,fin_force_n\n0,1,,\n" + bad + "\n", 202,
      std::move(pointer), std::move(reason));
  };
  row("not a number", "1,abc,,", "/1/phi_deg", "malformed");
  row("hex number", "1,0x1,,", "/1/phi_deg", "malformed");
  row("quoted cell", "1,\"2\",,", "/1/phi_deg", "malformed");
  row("nan", "1,nan,,", "/1/phi_deg", "non_finite");
  row("inf", "1,,,inf", "/1/fin_force_n", "non_finite");
  row("beyond double", "1e999,1,,", "/1/t_s", "non_finite");
  row("phi 60.5", "1,60.5,,", "/1/phi_deg", "out_of_range");
  row("fin angle 40", "1,,40,", "/1/fin_angle_deg", "out_of_range");
  row("no t_s", ",1,,", "/1/t_s", "missing_time");
  row("short row", "1,1", "/1", "column_count");
  row("long row", "1,1,,,5", "/1", "column_count");
  row("fin angle and force", "1,,1,1", "/1/fin_force_n", "conflict");
  row("time only", "1,,,", "/1", "no_channel");

  const auto n = [&](std::string name, std::string text, int status, std::string pointer,
                     std::string reason = "") {
    t.Add(kMeasurementNmea, std::move(name), std::move(text), status, std::move(pointer),
          std::move(reason));
  };
  // NMEA, whole body.
  n("empty body", "", 400, "");
  n("blank lines", "\r\n\r\n", 400, "");
  n("over 1 MiB", std::string(kMaxMeasurementBodyBytes + 1, '$'), 413, "");
  std::string lines;
  for (size_t i = 0; i <= kMaxNmeaLines; ++i) lines += i % 2 ? "\n" : "x\n";
  n("10001 lines", lines, 413, "");
  // NMEA, one line rejected (line 0 is a good roll).
  const std::string roll = NmeaLine("IIXDR,A,1.5,D,ROLL");
  const auto line = [&](std::string name, std::string bad, std::string pointer,
                        std::string reason) {
    n(std::move(name), roll + bad, 202, std::move(pointer), std::move(reason));
  };
  std::string hdt = NmeaLine("HEHDT,12.0,T");
  line("bad checksum", hdt.substr(0, hdt.size() - 4) + "00\r\n", "/1", "bad_checksum");
  line("no checksum", "$HEHDT,12.0,T\r\n", "/1", "missing_checksum");
  line("one hex digit", "$HEHDT,12.0,T*2\r\n", "/1", "malformed");
  line("83 characters", NmeaLine("GPTXT," + std::string(71, 'x')), "/1", "line_too_long");
  line("4 KiB line", "$" + std::string(4096, 'A') + "\r\n", "/1", "line_too_long");
  line("no start", hdt.substr(1), "/1", "malformed");
  line("control byte", NmeaLine("HEHDT,12.0\x01,T"), "/1", "malformed");
  line("non-ASCII", NmeaLine("HEHDT,12.0\xC2\xB0,T"), "/1", "malformed");
  line("short address", NmeaLine("HE,12.0,T"), "/1", "malformed");
  line("unknown sentence", NmeaLine("GPXYZ,1,2"), "/1", "unknown_sentence");
  line("proprietary", NmeaLine("PGRMZ,246,f,3"), "/1", "unknown_sentence");
  line("HDT empty heading", NmeaLine("HEHDT,,T"), "/1/1", "malformed");
  line("HDT not a number", NmeaLine("HEHDT,1e2,T"), "/1/1", "malformed");
  line("HDT heading 721", NmeaLine("HEHDT,721.0,T"), "/1/1", "out_of_range");
  line("HDT too few fields", NmeaLine("HEHDT,12.0"), "/1", "malformed");
  line("THS mode V", NmeaLine("HETHS,12.0,V"), "/1/2", "invalid_status");
  line("ROT status V", NmeaLine("TIROT,12.0,V"), "/1/2", "invalid_status");
  line("ROT 1801 deg/min", NmeaLine("TIROT,1801.0,A"), "/1/1", "out_of_range");
  line("RSA status V", NmeaLine("IIRSA,5.0,V,,V"), "/1/2", "invalid_status");
  line("RSA 46", NmeaLine("IIRSA,46.0,A,,V"), "/1/1", "out_of_range");
  line("XDR roll twice", NmeaLine("IIXDR,A,2.0,D,ROLL"), "/1/2", "duplicate_channel");
  line("XDR roll unit", NmeaLine("IIXDR,A,2.0,R,ROLL"), "/1/1", "malformed");
  line("XDR odd fields", NmeaLine("IIXDR,A,2.0,D"), "/1", "malformed");
  line("VHW no speed", NmeaLine("IIVHW,,T,,M,,N,,K"), "/1/5", "malformed");
  line("VHW 31 knots", NmeaLine("IIVHW,,T,,M,31.00,N,,K"), "/1/5", "out_of_range");
  line("HDT twice", hdt + NmeaLine("HEHDT,13.0,T"), "/2/1", "duplicate_channel");
  line("THS disagrees", hdt + NmeaLine("HETHS,12.5,A"), "/2/1", "duplicate_channel");
  return t.Take();
}

std::vector<Input> Build() {
  Table t;
  GenericBodyRows(t);
  TwinConfigRows(t);
  RuntimeChangeRows(t);
  QueryRows(t);
  ClientOpRows(t);
  SignalKMessageRows(t);
  return t.Take();
}

QueryParameters SplitQuery(std::string_view q) {
  QueryParameters out;
  while (!q.empty()) {
    const size_t amp = q.find('&');
    const std::string_view pair = q.substr(0, amp);
    q = amp == std::string_view::npos ? std::string_view{} : q.substr(amp + 1);
    const size_t eq = pair.find('=');
    out.emplace_back(std::string(pair.substr(0, eq)), eq == std::string_view::npos
                                                          ? std::string()
                                                          : std::string(pair.substr(eq + 1)));
  }
  return out;
}

template <class T>
std::optional<Problem> ProblemOf(const Result<T>& r) {
  if (r.ok()) return std::nullopt;
  return r.problem();
}

}  // namespace

std::vector<Input> Inputs() {
  static const std::vector<Input> rows = Build();
  return rows;
}

std::optional<Problem> ApiAnswer(const Input& input, const core::TwinConfig& current) {
  const Route& route = RouteFor(input.route);
  switch (input.target) {
    case Target::kQuery:
      return ProblemOf(ParseRouteQuery(route, SplitQuery(input.text)));
    case Target::kClientOp:
      if (input.route == RouteId::kSignalKStream) {
        const signalk::ParsedMessage m = signalk::ParseClientMessage(input.text);
        if (!m.error) return std::nullopt;
        return MakeProblem(m.error->status, m.error->message, {{"", m.error->message}});
      }
      return ProblemOf(ParseClientOp(input.text));
    case Target::kBody:
      break;
  }
  // As the router reads a body: empty = {} unless the route requires one.
  json body = json::object();
  if (input.text.empty()) {
    if (route.request_body_required) {
      return MakeProblem(400, "a JSON body is required", {{"", "missing body"}});
    }
  } else {
    Result<json> parsed = ParseJsonBody(input.text);
    if (!parsed.ok()) return parsed.problem();
    body = std::move(parsed).value();
  }
  switch (input.route) {
    case RouteId::kCreateTwin:
    case RouteId::kPutTwin:
      return ProblemOf(ParseTwinSpec(body));
    case RouteId::kPatchTwin:
      return ProblemOf(ParseTwinPatch(body, current));
    case RouteId::kSetHeading:
      return ProblemOf(ParseHeadingBody(body, current));
    case RouteId::kSetSeaState:
      return ProblemOf(ParseSeaBody(body, current));
    case RouteId::kSetController:
      return ProblemOf(ParseControllerBody(body, current));
    case RouteId::kForkTwin:
      return ProblemOf(ParseForkBody(body, current));
    case RouteId::kForecastTwin:
      return ProblemOf(ParseForecastBody(body, current));
    default:
      return std::nullopt;
  }
}

std::vector<MeasurementInput> MeasurementInputs() {
  static const std::vector<MeasurementInput> rows = BuildMeasurementRows();
  return rows;
}

std::vector<std::pair<std::string, std::string>> MeasurementNeighbours() {
  const std::string json_type(kMeasurementJson), csv(kMeasurementCsv), nmea(kMeasurementNmea);
  return {
      {json_type, R"({"items": []})"},
      {json_type, R"({"items": [{"t_s": 0, "phi_deg": -60, "p_deg_s": 90, "r_deg_s": -30,
                     "psi_deg": 720, "delta_deg": 45, "fin_angle_deg": -35, "speed_mps": 15},
                    {"t_s": 1e10, "psi_deg": -360, "fin_force_n": 1e7, "speed_mps": 0}]})"},
      {json_type, JsonItems(kMaxMeasurementItems)},
      {csv, "t_s,phi_deg\n"},
      {csv, "speed_mps,t_s,phi_deg\r\n7,1,\r\n,2,-3.5\r\n"},
      {csv, CsvRows(kMaxMeasurementItems)},
      {nmea, NmeaLine("HEHDT,12.0,T") + NmeaLine("HETHS,12.0,S") + NmeaLine("TIROT,-3.0,A") +
                 NmeaLine("IIRSA,2.0,A,,V") + NmeaLine("IIXDR,A,-1.5,D,ROLL") +
                 NmeaLine("IIVHW,,T,,M,14.50,N,26.85,K")},
      {nmea, NmeaLine("GPRMC,120000.00,A,5000.0000,N,00100.0000,W,7.50,90.0,171226,,,S")},
      {nmea, NmeaLine("GPTXT," + std::string(70, 'x'))},  // 82 characters with CR LF
  };
}

Result<ParsedMeasurements> MeasurementApiAnswer(std::string_view content_type,
                                                std::string_view text, double stamp_t_s) {
  if (content_type == kMeasurementCsv) return ParseMeasurementsCsv(text);
  if (content_type == kMeasurementNmea) return ParseMeasurementsNmea(text, stamp_t_s);
  return ParseMeasurementsJson(text);
}

std::string PathFor(RouteId route, const std::string& id) {
  std::string path(RouteFor(route).path);
  const size_t at = path.find("{id}");
  if (at != std::string::npos) path.replace(at, 4, id);
  return path;
}

}  // namespace shiptwin::api::hostile
