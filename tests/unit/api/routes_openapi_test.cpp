// The routes table (routes.h) against the contract, the matcher, and the OpenAPI document
// (openapi.h) against both the routes table and the schema table (config_schema.h).
#include <gtest/gtest.h>

#include <functional>
#include <set>
#include <string>
#include <utility>

#include "api/config_schema.h"
#include "api/measurements.h"
#include "api/openapi.h"
#include "api/routes.h"
#include "api/views.h"

namespace shiptwin::api {
namespace {

using nlohmann::json;

std::string Lower(const char* s) {
  std::string out(s);
  for (char& c : out) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return out;
}

TEST(Routes, TheContractsRoutesAndNoOthers) {
  // docs/api.md "REST" (under /api/v1), the WebSocket routes, the NMEA stream and the probes.
  const std::set<std::pair<std::string, std::string>> want = {
      {"POST", "/api/v1/twins"},
      {"PUT", "/api/v1/twins/{id}"},
      {"GET", "/api/v1/twins"},
      {"GET", "/api/v1/twins/{id}"},
      {"PATCH", "/api/v1/twins/{id}"},
      {"DELETE", "/api/v1/twins/{id}"},
      {"PUT", "/api/v1/twins/{id}/heading"},
      {"PUT", "/api/v1/twins/{id}/sea-state"},
      {"PUT", "/api/v1/twins/{id}/controller"},
      {"POST", "/api/v1/twins/{id}/pause"},
      {"POST", "/api/v1/twins/{id}/resume"},
      {"POST", "/api/v1/twins/{id}/reset"},
      {"POST", "/api/v1/twins/{id}/fork"},
      {"POST", "/api/v1/twins/{id}/forecast"},
      {"POST", "/api/v1/twins/{id}/polar"},
      {"GET", "/api/v1/jobs"},
      {"GET", "/api/v1/jobs/{job}"},
      {"DELETE", "/api/v1/jobs/{job}"},
      {"GET", "/api/v1/twins/{id}/telemetry"},
      {"GET", "/api/v1/twins/{id}/events"},
      {"GET", "/api/v1/twins/{id}/metrics"},
      {"POST", "/api/v1/twins/{id}/measurements"},
      {"GET", "/api/v1/openapi.json"},
      {"GET", "/api/v1/version"},
      {"GET", "/api/v1/sea-states"},
      {"GET", "/api/v1/stream"},
      {"GET", "/api/v1/twins/{id}/stream"},
      {"GET", "/api/v1/twins/{id}/nmea"},
      {"GET", "/livez"},
      {"GET", "/readyz"},
      {"GET", "/metrics"},
      {"GET", "/signalk"},
      {"GET", "/signalk/v1/api/"},
      {"GET", "/signalk/v1/api/vessels"},
      {"GET", "/signalk/v1/api/vessels/{vessel}"},
      {"GET", "/signalk/v1/api/vessels/{vessel}/{path}"},
      {"GET", "/api/v1/nmea"},
      {"GET", "/signalk/v1/api/self"},
      {"GET", "/signalk/v1/api/sources"},
      {"GET", "/signalk/v1/stream"},
      {"POST", "/signalk/v1/auth/login"}};
  std::set<std::pair<std::string, std::string>> got;
  std::set<std::string_view> op_ids;
  std::set<int> ids;
  for (const Route& r : Routes()) {
    EXPECT_TRUE(got.insert({ToString(r.method), std::string(r.path)}).second) << r.path;
    EXPECT_TRUE(op_ids.insert(r.operation_id).second) << r.operation_id;
    EXPECT_TRUE(ids.insert(static_cast<int>(r.id)).second) << r.operation_id;
    EXPECT_EQ(&RouteFor(r.id), &r);
    EXPECT_FALSE(r.summary.empty());
  }
  EXPECT_EQ(got, want);
  EXPECT_EQ(ids.size(), static_cast<size_t>(RouteId::kSignalKLogin) + 1);
}

TEST(Routes, SignalKTemplates) {
  auto root = MatchRoute(Method::kGet, "/signalk/v1/api/");
  ASSERT_EQ(root.kind, RouteMatch::Kind::kFound);
  EXPECT_EQ(root.route->id, RouteId::kSignalKModel);
  EXPECT_EQ(MatchRoute(Method::kGet, "/signalk/v1/api").kind, RouteMatch::Kind::kNotFound);
  auto vessel = MatchRoute(Method::kGet, "/signalk/v1/api/vessels/urn:mrn:signalk:uuid:x");
  ASSERT_EQ(vessel.kind, RouteMatch::Kind::kFound);
  EXPECT_EQ(vessel.route->id, RouteId::kSignalKVessel);
  EXPECT_EQ(vessel.id, "urn:mrn:signalk:uuid:x");
  for (std::string_view rest :
       {"navigation", "navigation/headingTrue", "navigation/headingTrue/value", "a/b/c/d/e/f"}) {
    auto deep = MatchRoute(Method::kGet, "/signalk/v1/api/vessels/self/" + std::string(rest));
    ASSERT_EQ(deep.kind, RouteMatch::Kind::kFound) << rest;
    EXPECT_EQ(deep.route->id, RouteId::kSignalKVesselPath);
    EXPECT_EQ(deep.id, "self");
    EXPECT_EQ(deep.rest, rest);
  }
  for (std::string_view bad :
       {"/signalk/v1/api/vessels/self/", "/signalk/v1/api/vessels//x",
        "/signalk/v1/api/vessels/self/a//b", "/signalk/v1/api/vessels/self/a/"}) {
    EXPECT_EQ(MatchRoute(Method::kGet, bad).kind, RouteMatch::Kind::kNotFound) << bad;
  }
  EXPECT_EQ(MatchRoute(Method::kGet, "/signalk/v1/auth/login").kind,
            RouteMatch::Kind::kMethodNotAllowed);
}

TEST(Routes, Matching) {
  auto m = MatchRoute(Method::kPut, "/api/v1/twins/ship-7/heading");
  ASSERT_EQ(m.kind, RouteMatch::Kind::kFound);
  EXPECT_EQ(m.route->id, RouteId::kSetHeading);
  EXPECT_EQ(m.id, "ship-7");

  m = MatchRoute(Method::kGet, "/api/v1/twins");
  ASSERT_EQ(m.kind, RouteMatch::Kind::kFound);
  EXPECT_EQ(m.route->id, RouteId::kListTwins);

  m = MatchRoute(Method::kDelete, "/api/v1/twins/a");
  ASSERT_EQ(m.kind, RouteMatch::Kind::kFound);
  EXPECT_EQ(m.route->id, RouteId::kDeleteTwin);

  m = MatchRoute(Method::kPost, "/api/v1/twins/a/heading");
  EXPECT_EQ(m.kind, RouteMatch::Kind::kMethodNotAllowed);
  EXPECT_EQ(AllowHeader(m.allowed), "PUT");

  m = MatchRoute(Method::kPost, "/api/v1/twins/a");
  EXPECT_EQ(m.kind, RouteMatch::Kind::kMethodNotAllowed);
  EXPECT_EQ(AllowHeader(m.allowed), "GET, PUT, PATCH, DELETE");

  m = MatchRoute(Method::kGet, "/api/v1/twins/a/stream");
  ASSERT_EQ(m.kind, RouteMatch::Kind::kFound);
  EXPECT_TRUE(m.route->websocket);

  for (const char* p : {"/api/v1/twins/", "/api/v1/twins//heading", "/api/v1/twins/a/heading/x",
                        "/api/v1", "/", "/api/v2/twins", "/livez/", "api/v1/twins"}) {
    EXPECT_EQ(MatchRoute(Method::kGet, p).kind, RouteMatch::Kind::kNotFound) << p;
  }
  EXPECT_EQ(ParseMethod("PATCH"), Method::kPatch);
  EXPECT_FALSE(ParseMethod("get"));
  EXPECT_FALSE(ParseMethod("TRACE"));
}

TEST(OpenApi, ListsExactlyTheRoutes) {
  const json doc = json::parse(OpenApiJson());
  EXPECT_EQ(doc["openapi"], "3.0.3");
  std::set<std::pair<std::string, std::string>> in_doc, in_table;
  for (auto p = doc["paths"].begin(); p != doc["paths"].end(); ++p) {
    for (auto op = p.value().begin(); op != p.value().end(); ++op) {
      in_doc.insert({op.key(), p.key()});
    }
  }
  for (const Route& r : Routes()) {
    in_table.insert({Lower(ToString(r.method)), std::string(r.path)});
    const json& op = doc["paths"][std::string(r.path)][Lower(ToString(r.method))];
    EXPECT_EQ(op["operationId"], std::string(r.operation_id));
    EXPECT_TRUE(op["responses"].contains(std::to_string(r.success_status))) << r.operation_id;
    for (int s : r.error_statuses) {
      EXPECT_TRUE(op["responses"].contains(std::to_string(s))) << r.operation_id << " " << s;
      EXPECT_TRUE(
          op["responses"][std::to_string(s)]["content"].contains("application/problem+json"));
    }
    if (!r.request_schema.empty()) {
      EXPECT_TRUE(op.contains("requestBody")) << r.operation_id;
    }
  }
  EXPECT_EQ(in_doc, in_table);
  // Query parameters come from the table too (with their ranges).
  const json& stream = doc["paths"]["/api/v1/twins/{id}/stream"]["get"]["parameters"];
  std::set<std::string> names;
  for (const json& p : stream) names.insert(p["name"]);
  EXPECT_EQ(names, (std::set<std::string>{"id", "hz", "since_seq", "Sec-WebSocket-Protocol"}));
  for (const json& p : stream) {
    if (p["name"] == "hz") {
      EXPECT_EQ(p["schema"]["maximum"], 100.0);
      EXPECT_EQ(p["schema"]["exclusiveMinimum"], true);
    }
  }
  const json& list = doc["paths"]["/api/v1/twins"]["get"]["parameters"];
  ASSERT_EQ(list.size(), 2u);
  EXPECT_EQ(list[0]["name"], "limit");
  EXPECT_EQ(list[0]["schema"]["maximum"], 500.0);
  EXPECT_EQ(list[0]["schema"]["default"], 100);
}

// Each table row's type, range, exclusivity, enum and default appear in `schema`.
void ExpectRowsIn(std::span<const FieldSpec> table, const json& root_schema, const json& doc) {
  auto resolve = [&](const json& s) -> const json& {
    if (s.contains("$ref")) {
      const std::string ref = s["$ref"];
      return doc["components"]["schemas"][ref.substr(ref.rfind('/') + 1)];
    }
    return s;
  };
  for (const FieldSpec& f : table) {
    // Walk the pointer's tokens through "properties".
    const json* s = &root_schema;
    std::string_view rest = f.pointer;
    while (!rest.empty()) {
      rest.remove_prefix(1);
      const size_t slash = rest.find('/');
      const std::string token(rest.substr(0, slash));
      rest = slash == std::string_view::npos ? std::string_view{} : rest.substr(slash);
      const json& obj = resolve(*s);
      ASSERT_TRUE(obj.contains("properties") && obj["properties"].contains(token)) << f.pointer;
      s = &obj["properties"][token];
    }
    const json& got = resolve(*s);
    switch (f.type) {
      case FieldType::kNumber:
        EXPECT_EQ(got["type"], "number") << f.pointer;
        break;
      case FieldType::kInteger:
        EXPECT_EQ(got["type"], "integer") << f.pointer;
        break;
      case FieldType::kEnum:
      case FieldType::kString:
        EXPECT_EQ(got["type"], "string") << f.pointer;
        break;
      case FieldType::kBoolean:
        EXPECT_EQ(got["type"], "boolean") << f.pointer;
        break;
      case FieldType::kObject:
        EXPECT_EQ(got["type"], "object") << f.pointer;
        break;
      case FieldType::kArray:
        EXPECT_EQ(got["type"], "array") << f.pointer;
        break;
    }
    if (f.type == FieldType::kNumber || f.type == FieldType::kInteger) {
      if (f.min) {
        EXPECT_EQ(got["minimum"].get<double>(), *f.min) << f.pointer;
        EXPECT_EQ(got.value("exclusiveMinimum", false), f.min_exclusive) << f.pointer;
      } else {
        EXPECT_FALSE(got.contains("minimum")) << f.pointer;
      }
      if (f.max) {
        EXPECT_EQ(got["maximum"].get<double>(), *f.max) << f.pointer;
        EXPECT_EQ(got.value("exclusiveMaximum", false), f.max_exclusive) << f.pointer;
      } else {
        EXPECT_FALSE(got.contains("maximum")) << f.pointer;
      }
    }
    if (f.type == FieldType::kEnum) {
      std::vector<std::string> want(f.enum_values.begin(), f.enum_values.end());
      EXPECT_EQ(got["enum"].get<std::vector<std::string>>(), want) << f.pointer;
    }
    if (f.type == FieldType::kString) {
      if (f.max) {
        EXPECT_EQ(got["maxLength"].get<double>(), *f.max) << f.pointer;
      }
      if (!f.pattern.empty()) {
        EXPECT_EQ(got["pattern"], std::string(f.pattern)) << f.pointer;
      }
    }
    if (!f.default_json.empty() && !s->contains("$ref")) {
      EXPECT_EQ(got["default"], json::parse(f.default_json)) << f.pointer;
    }
    if (!f.unit.empty() && !s->contains("$ref")) {
      EXPECT_NE(got["description"].get<std::string>().find("Unit: " + std::string(f.unit)),
                std::string::npos)
          << f.pointer;
    }
  }
}

TEST(OpenApi, EverySchemaRowIsInTheDocument) {
  const json doc = json::parse(OpenApiJson());
  const json& schemas = doc["components"]["schemas"];
  ExpectRowsIn(TwinConfigFields(), schemas["TwinConfig"], doc);
  ExpectRowsIn(RuntimeChangeFields(), schemas["RuntimeChange"], doc);
  ExpectRowsIn(PatchFields(), schemas["TwinPatch"], doc);
  ExpectRowsIn(ForecastFields(), schemas["ForecastRequest"], doc);
  ExpectRowsIn(ForkFields(), schemas["ForkRequest"], doc);
  EXPECT_EQ(schemas["ForecastRequest"]["required"], json::array({"horizon_s"}));
  EXPECT_EQ(schemas["HeadingRequest"]["required"], json::array({"setpoint_deg"}));
  EXPECT_EQ(schemas["TwinConfig"]["additionalProperties"], false);
  EXPECT_EQ(schemas["TwinConfig"]["properties"]["sea"]["additionalProperties"], false);
  // Sub-bodies are the same rows as the configuration's.
  EXPECT_EQ(schemas["SeaStateRequest"]["properties"],
            schemas["TwinConfig"]["properties"]["sea"]["properties"]);
  EXPECT_EQ(schemas["ControllerRequest"]["properties"],
            schemas["TwinConfig"]["properties"]["controller"]["properties"]);
}

// The measurements route: three body forms, 202 with the ack, the problem statuses of the
// contract; the item schema is core::Measurement's list by the wire rule.
TEST(OpenApi, MeasurementsRouteAndSchemas) {
  const Route& r = RouteFor(RouteId::kPostMeasurements);
  EXPECT_EQ(r.method, Method::kPost);
  EXPECT_EQ(r.success_status, 202);
  EXPECT_TRUE(r.request_body_required);
  EXPECT_EQ(r.error_statuses, (std::vector<int>{400, 404, 409, 413, 415, 422, 429}));
  auto m = MatchRoute(Method::kPost, "/api/v1/twins/ship-1/measurements");
  ASSERT_EQ(m.kind, RouteMatch::Kind::kFound);
  EXPECT_EQ(m.route->id, RouteId::kPostMeasurements);
  EXPECT_EQ(m.id, "ship-1");
  EXPECT_EQ(MatchRoute(Method::kGet, "/api/v1/twins/ship-1/measurements").kind,
            RouteMatch::Kind::kMethodNotAllowed);

  const json doc = json::parse(OpenApiJson());
  const json& op = doc["paths"]["/api/v1/twins/{id}/measurements"]["post"];
  const json& content = op["requestBody"]["content"];
  EXPECT_EQ(content["application/json"]["schema"]["$ref"], "#/components/schemas/MeasurementBatch");
  EXPECT_EQ(content["text/csv"]["schema"]["type"], "string");
  EXPECT_EQ(content["text/plain"]["schema"]["type"], "string");
  EXPECT_EQ(op["responses"]["202"]["content"]["application/json"]["schema"]["$ref"],
            "#/components/schemas/MeasurementAck");
  const json& schemas = doc["components"]["schemas"];
  ExpectRowsIn(MeasurementItemFields(), schemas["MeasurementItem"], doc);
  std::set<std::string> item_names;
  for (const FieldSpec& f : MeasurementItemFields()) item_names.insert(std::string(f.pointer));
  EXPECT_EQ(item_names,
            (std::set<std::string>{"/t_s", "/phi_deg", "/p_deg_s", "/r_deg_s", "/psi_deg",
                                   "/delta_deg", "/fin_angle_deg", "/fin_force_n", "/speed_mps"}));
  // The document's item is the parsers' (api/measurements.h): the same names and wire ranges.
  ASSERT_EQ(MeasurementItemFields().size(), MeasurementFields().size());
  for (size_t i = 0; i < MeasurementFields().size(); ++i) {
    const FieldSpec& row = MeasurementItemFields()[i];
    const MeasurementField& parsed = MeasurementFields()[i];
    EXPECT_EQ(row.pointer, "/" + parsed.name);
    ASSERT_TRUE(row.min && row.max) << row.pointer;
    EXPECT_EQ(*row.min, parsed.wire_min) << row.pointer;
    EXPECT_EQ(*row.max, parsed.wire_max) << row.pointer;
    EXPECT_EQ(row.unit == "deg" || row.unit == "deg/s", parsed.degrees) << row.pointer;
  }
  EXPECT_EQ(schemas["MeasurementItem"]["required"], json::array({"t_s"}));
  EXPECT_EQ(schemas["MeasurementItem"]["additionalProperties"], false);
  EXPECT_EQ(schemas["MeasurementItem"]["properties"]["phi_deg"]["maximum"], 60.0);
  EXPECT_EQ(schemas["MeasurementItem"]["properties"]["r_deg_s"]["minimum"], -30.0);
  EXPECT_EQ(schemas["MeasurementBatch"]["properties"]["items"]["maxItems"], kMaxMeasurementItems);
  EXPECT_EQ(schemas["MeasurementAck"]["required"],
            json::array({"accepted", "ignored", "rejected", "t_s", "tracking"}));
  EXPECT_EQ(schemas["MeasurementRejection"]["required"],
            json::array({"index", "pointer", "reason", "detail"}));
  EXPECT_EQ(schemas["MeasureAckMessage"]["properties"]["type"]["enum"],
            json::array({"measure_ack"}));
  bool in_server_messages = false;
  for (const json& ref : schemas["ServerMessage"]["oneOf"]) {
    in_server_messages =
        in_server_messages || ref["$ref"] == "#/components/schemas/MeasureAckMessage";
  }
  EXPECT_TRUE(in_server_messages);
  // The twin view's estimate: every member, and sd's in wire units.
  EXPECT_EQ(schemas["TwinView"]["properties"]["estimate"]["$ref"], "#/components/schemas/Estimate");
  std::set<std::string> est;
  for (auto it = schemas["Estimate"]["properties"].begin();
       it != schemas["Estimate"]["properties"].end(); ++it) {
    est.insert(it.key());
  }
  EXPECT_EQ(est, (std::set<std::string>{"tracking", "nis", "nis_dof", "nis_inside", "updates",
                                        "gated", "resets", "origin_s", "clock_offset_s",
                                        "last_item_age_s", "sd", "sea"}));
  EXPECT_EQ(schemas["Estimate"]["properties"]["sea"]["$ref"], "#/components/schemas/SeaEstimate");
  std::set<std::string> sd;
  for (std::string_view n : EstimateSdNames()) sd.insert(std::string(n));
  std::set<std::string> sd_doc;
  for (auto it = schemas["Estimate"]["properties"]["sd"]["properties"].begin();
       it != schemas["Estimate"]["properties"]["sd"]["properties"].end(); ++it) {
    sd_doc.insert(it.key());
  }
  EXPECT_EQ(sd_doc, sd);
  EXPECT_TRUE(sd.contains("phi_deg") && sd.contains("p_deg_s") && sd.contains("fin_force_n"));
  // The telemetry's enum and integer members are typed as such.
  const json& frame = schemas["TelemetryFrame"]["properties"];
  EXPECT_EQ(frame["tracking"]["enum"],
            json::array({"none", "converging", "tracking", "degraded", "stale"}));
  EXPECT_EQ(frame["nis_dof"]["type"], "integer");
  EXPECT_EQ(frame["phi_meas_deg"]["type"], "number");
  EXPECT_EQ(frame["phi_meas_deg"]["nullable"], true);
}

// The fields of one source say so in the document, and the config schema has them all.
TEST(OpenApi, SourceOnlyFieldsAreDescribed) {
  const json doc = json::parse(OpenApiJson());
  const json& config = doc["components"]["schemas"]["TwinConfig"]["properties"];
  EXPECT_EQ(config["source"]["enum"], json::array({"simulated", "measured"}));
  EXPECT_EQ(config["source"]["default"], "simulated");
  for (const char* key : {"sensors", "feed_from"}) {
    EXPECT_NE(config[key]["description"].get<std::string>().find("Only on a measured twin"),
              std::string::npos)
        << key;
  }
  EXPECT_NE(config["vessel"]["description"].get<std::string>().find("Only on a simulated twin"),
            std::string::npos);
  EXPECT_EQ(config["feed_from"]["pattern"], std::string(kTwinIdPattern));
  EXPECT_EQ(config["feed_from"]["maxLength"], 36);
  EXPECT_FALSE(config["feed_from"].contains("default"));
  EXPECT_EQ(config["sensors"]["properties"]["phi_sigma_deg"]["default"], 0.05);
  EXPECT_EQ(config["vessel"]["properties"]["scale"]["properties"]["roll_damping"]["minimum"], 0.5);
}

TEST(OpenApi, ViewSchemasMatchTheViews) {
  const json doc = json::parse(OpenApiJson());
  const json& schemas = doc["components"]["schemas"];
  std::set<std::string> frame;
  for (auto it = schemas["TelemetryFrame"]["properties"].begin();
       it != schemas["TelemetryFrame"]["properties"].end(); ++it) {
    frame.insert(it.key());
  }
  std::set<std::string> want = {"type"};
  for (std::string_view n : TelemetryFieldNames()) want.insert(std::string(n));
  EXPECT_EQ(frame, want);
  std::set<std::string> metrics;
  for (auto it = schemas["MetricsBlock"]["properties"].begin();
       it != schemas["MetricsBlock"]["properties"].end(); ++it) {
    metrics.insert(it.key());
  }
  std::set<std::string> want_m;
  for (std::string_view n : MetricNames()) want_m.insert(std::string(n));
  EXPECT_EQ(metrics, want_m);
  std::vector<std::string> kinds;
  for (EventKind k : AllEventKinds()) kinds.push_back(ToWire(k));
  EXPECT_EQ(schemas["Event"]["properties"]["kind"]["enum"].get<std::vector<std::string>>(), kinds);
  EXPECT_EQ(schemas["Problem"]["properties"]["errors"]["items"]["$ref"],
            "#/components/schemas/FieldProblem");
}

TEST(OpenApi, EveryRefResolves) {
  const json doc = json::parse(OpenApiJson());
  int refs = 0;
  std::function<void(const json&)> walk = [&](const json& j) {
    if (j.is_object()) {
      if (j.contains("$ref")) {
        const std::string ref = j["$ref"];
        ASSERT_EQ(ref.rfind("#/components/schemas/", 0), 0u) << ref;
        EXPECT_TRUE(doc["components"]["schemas"].contains(ref.substr(21))) << ref;
        ++refs;
      }
      for (auto it = j.begin(); it != j.end(); ++it) walk(it.value());
    } else if (j.is_array()) {
      for (const json& e : j) walk(e);
    }
  };
  walk(doc);
  EXPECT_GT(refs, 50);
}

TEST(Routes, ParseRouteQueryTypesTheValuesFromTheTable) {
  auto list = ParseRouteQuery(RouteFor(RouteId::kListTwins), {{"limit", "500"}, {"cursor", "a-1"}});
  ASSERT_TRUE(list.ok()) << ProblemJson(list.problem());
  EXPECT_EQ(list.value()["limit"], 500);
  EXPECT_TRUE(list.value()["limit"].is_number_integer());
  EXPECT_EQ(list.value()["cursor"], "a-1");
  auto tel = ParseRouteQuery(RouteFor(RouteId::kGetTelemetry), {{"last_s", "2.5e1"}});
  ASSERT_TRUE(tel.ok());
  EXPECT_EQ(tel.value()["last_s"], 25.0);
  EXPECT_TRUE(ParseRouteQuery(RouteFor(RouteId::kGetTwin), {}).ok());
  // A name the route does not take, unless the caller allows it (access_token on upgrades).
  auto token = ParseRouteQuery(RouteFor(RouteId::kStreamTwin), {{"access_token", "k"}});
  ASSERT_FALSE(token.ok());
  EXPECT_EQ(token.problem().status, 422);
  EXPECT_EQ(token.problem().errors.at(0).pointer, "/query/access_token");
  const std::string_view allowed[] = {"access_token"};
  EXPECT_TRUE(
      ParseRouteQuery(RouteFor(RouteId::kStreamTwin), {{"access_token", "k"}, {"hz", "5"}}, allowed)
          .ok());
  // Every bad parameter is listed, each by its own pointer.
  auto bad = ParseRouteQuery(RouteFor(RouteId::kStreamTwin),
                             {{"hz", "0"}, {"since_seq", "x"}, {"zoom", "2"}});
  ASSERT_FALSE(bad.ok());
  EXPECT_EQ(bad.problem().errors.size(), 3u) << ProblemJson(bad.problem());
}

}  // namespace
}  // namespace shiptwin::api
