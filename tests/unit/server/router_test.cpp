// server/router without sockets: every route of api/routes.h's table is dispatched, every error
// status of the contract comes back as problem+json naming the field, and the twin operations
// (create, PUT, list/paging, PATCH, heading/sea/controller with events, pause/resume/reset, fork,
// forecast, telemetry JSON/CSV, events, metrics, delete) do what the contract says. Twins are
// stepped by hand here (the scheduler's workers are not started) so results are exact.
#include "server/router.h"

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <sstream>

#include <unistd.h>

#include <gtest/gtest.h>

#include "api/routes.h"
#include "api/signalk.h"
#include "api/twin_codec.h"
#include "api/views.h"
#include "core/waves.h"
#include "server/scheduler.h"
#include "server/twin_registry.h"
#include "tests/unit/api/json_oracle.h"
#include "tests/unit/server/twin_view_oracle.h"

namespace shiptwin::server {
namespace {

using nlohmann::json;
using test_oracle::TwinView;
namespace fs = std::filesystem;

class RouterTest : public ::testing::Test {
 protected:
  explicit RouterTest(double history_s = 30.0)
      : scheduler_(1, metrics_),
        registry_(scheduler_, metrics_, {20, history_s}),
        static_root_(fs::temp_directory_path() /
                     ("shiptwin-router-test-" + std::to_string(::getpid()))),
        static_files_(static_root_.string()),
        jobs_(JobOptions{.idle_priority = false}, metrics_),
        router_([&] {
          RouterContext c{registry_, metrics_, static_files_, ready_, history_s, 2, "9.9.9"};
          c.jobs = &jobs_;
          return c;
        }()) {
    fs::create_directories(static_root_ / "js");
    std::ofstream(static_root_ / "index.html") << "<!doctype html><title>shiptwin</title>";
    std::ofstream(static_root_ / "js" / "app.js") << "console.log(1)";
    std::ofstream(static_root_.parent_path() / "shiptwin-router-secret.txt") << "TOP-SECRET-BYTES";
    ready_ = true;
  }
  ~RouterTest() override {
    std::error_code ec;
    fs::remove_all(static_root_, ec);
    fs::remove(static_root_.parent_path() / "shiptwin-router-secret.txt", ec);
  }

  HttpResponse Call(const std::string& method, const std::string& target,
                    const std::string& body = "", const std::string& type = "application/json") {
    HttpRequest r;
    r.method = method;
    r.target = target;
    r.body = body;
    if (!body.empty()) r.content_type = type;
    return router_.Handle(r);
  }
  static json Json(const HttpResponse& r) { return json::parse(r.body); }

  std::string Create(const json& body = json::object()) {
    HttpResponse r = Call("POST", "/api/v1/twins", body.dump());
    EXPECT_EQ(r.status, 201) << r.body;
    return Json(r)["id"].get<std::string>();
  }

  // Steps a twin `ticks` control ticks as a worker would (history + fan-out).
  void Advance(const std::string& id, int ticks) {
    ASSERT_TRUE(registry_.WithTwin(id, [&](TwinEntry& e, Shard&) {
      for (int i = 0; i < ticks; ++i) {
        const core::StepResult s = e.twin.Step();
        if (s.telemetry_due) PublishTelemetry(e, 1000 + i, metrics_);
      }
    }));
  }

  void ExpectProblem(const HttpResponse& r, int status, const std::string& pointer = "") {
    EXPECT_EQ(r.status, status) << r.body;
    EXPECT_EQ(r.content_type, "application/problem+json");
    const json p = Json(r);
    EXPECT_EQ(p["status"], status);
    EXPECT_TRUE(p.contains("type") && p.contains("title") && p.contains("detail")) << r.body;
    if (!pointer.empty()) {
      bool named = false;
      for (const auto& e : p["errors"]) named = named || e["pointer"] == pointer;
      EXPECT_TRUE(named) << "no error at " << pointer << " in " << r.body;
    }
  }

  ServerMetrics metrics_;
  Scheduler scheduler_;
  TwinRegistry registry_;
  fs::path static_root_;
  StaticFiles static_files_;
  std::atomic<bool> ready_{false};
  JobManager jobs_;
  Router router_;
};

// Each route's answer carries something only its own handler writes (a switch without a default:
// a route added to the table without a case here is a -Wswitch error, and warnings are errors).
std::string HandlerMark(api::RouteId id) {
  using api::RouteId;
  switch (id) {
    case RouteId::kCreateTwin:
    case RouteId::kGetTwin:
    case RouteId::kPutTwin:
    case RouteId::kPatchTwin:
    case RouteId::kSetHeading:
    case RouteId::kSetSeaState:
    case RouteId::kSetController:
    case RouteId::kPauseTwin:
    case RouteId::kResumeTwin:
    case RouteId::kResetTwin:
      return "\"sea_effective\"";  // a twin view
    case RouteId::kListTwins:
      return "\"scope\"";
    case RouteId::kDeleteTwin:
      return "";  // 204, no body; the twin's absence is checked after the loop
    case RouteId::kForkTwin:
      return "\"forked_from\"";
    case RouteId::kForecastTwin:
      return "\"from_seq\"";
    case RouteId::kPolarTwin:
      return "\"status\":\"queued\"";
    case RouteId::kListJobs:
      return "{\"items\":[{\"id\":\"j-";
    case RouteId::kGetJob:
      return "\"kind\":\"polar\"";
    case RouteId::kDeleteJob:
      return "\"status\":\"cancelled\"";
    case RouteId::kGetTelemetry:
      return "\"history_s\"";
    case RouteId::kGetEvents:
      return "\"setpoint_changed\"";
    case RouteId::kGetTwinMetrics:
      return "\"since_reset\"";
    case RouteId::kPostMeasurements:
      return "\"accepted\":1";  // the measured twin's ack
    case RouteId::kStreamTwin:
    case RouteId::kStreamFleet:
      return "WebSocket endpoint";
    case RouteId::kNmeaTwin:
      return "";  // the stream's 200 has no body here (the HTTP session streams it)
    case RouteId::kNmeaInfo:
      return "\"tcp\":null";  // the test's router has no --nmea-port
    case RouteId::kGetOpenApi:
      return "\"openapi\"";
    case RouteId::kGetVersion:
      return "\"api_version\"";
    case RouteId::kGetSeaStates:
      return "\"sea_state\":6";  // the last preset (the test's twins are in sea state 2)
    case RouteId::kLivez:
      return "\"live\"";
    case RouteId::kReadyz:
      return "\"ready\"";
    case RouteId::kPrometheusMetrics:
      return "# TYPE shiptwin_twins gauge";
    case RouteId::kSignalKDiscovery:
      return "\"signalk-ws\"";
    case RouteId::kSignalKModel:
      return "\"vessels\"";
    case RouteId::kSignalKVessels:
      return "\"uuid\"";
    case RouteId::kSignalKVessel:
      return "\"navigation\"";
    case RouteId::kSignalKVesselPath:
      return "\"units\":\"rad\"";  // navigation/headingTrue's meta
    case RouteId::kSignalKSelf:
      return "\"vessels.urn:mrn:signalk:uuid:";
    case RouteId::kSignalKSources:
      return "\"simulator\"";
    case RouteId::kSignalKStream:
      return "WebSocket endpoint";
    case RouteId::kSignalKLogin:
      return "login is not implemented";
  }
  return "no such route";
}

// Every row of api/routes.h's table, in the table's order, reaches its own handler: the answer
// has the route's success status, the route's label, and the handler's mark; the DELETE row gets
// a twin of its own so that the rows after it still have one. The loop must visit every row.
TEST_F(RouterTest, EveryRouteOfTheTableIsDispatched) {
  const std::string id = Create({{"name", "probe"}});
  const std::string doomed = Create({{"name", "the DELETE row's"}});
  const std::string measured = Create({{"name", "the measurements row's"}, {"source", "measured"}});
  Advance(id, 10);
  std::vector<api::RouteId> dispatched;
  std::string job;  // the polar row's job, for the job rows after it
  for (const api::Route& route : api::Routes()) {
    std::string path(route.path);
    const std::string& twin = route.id == api::RouteId::kDeleteTwin         ? doomed
                              : route.id == api::RouteId::kPostMeasurements ? measured
                                                                            : id;
    if (auto p = path.find("{id}"); p != std::string::npos) path.replace(p, 4, twin);
    if (auto p = path.find("{job}"); p != std::string::npos) path.replace(p, 5, job);
    if (auto p = path.find("{vessel}"); p != std::string::npos) {
      path.replace(p, 8, api::signalk::VesselUrn(twin));
    }
    if (auto p = path.find("{path}"); p != std::string::npos) {
      path.replace(p, 6, "navigation/headingTrue");
    }
    std::string body;
    if (route.id == api::RouteId::kForecastTwin) body = R"({"horizon_s":0.1})";
    // Long enough to be running still when the DELETE row cancels it (a few ms later).
    if (route.id == api::RouteId::kPolarTwin) {
      body = R"({"headings_deg":[0],"speeds_mps":[7],"horizon_s":3600,"seeds":32,
               "criteria":{"roll_rms_deg":4}})";
    }
    if (route.id == api::RouteId::kSetHeading) body = R"({"setpoint_deg":1})";
    if (route.id == api::RouteId::kSetSeaState) body = R"({"sea_state":2})";
    if (route.id == api::RouteId::kSetController) body = R"({"mode":"off"})";
    if (route.id == api::RouteId::kPatchTwin) body = R"({"name":"x"})";
    if (route.id == api::RouteId::kForkTwin) body = R"({"id":"forked"})";
    if (route.id == api::RouteId::kPostMeasurements) body = R"({"items":[{"t_s":5,"phi_deg":1}]})";
    if (route.id == api::RouteId::kPutTwin) {
      path = "/api/v1/twins/put-" + std::to_string(&route - api::Routes().data());
      body = "{}";  // PUT takes a body (the routes table says it is required)
    }
    HttpRequest r;
    r.method = api::ToString(route.method);
    r.target = path;
    r.body = body;
    if (!body.empty())
      r.content_type = route.request_content_types.empty()
                           ? "application/json"
                           : std::string(route.request_content_types.front());
    HttpResponse res = router_.Handle(r);
    EXPECT_EQ(res.route, route.path);
    if (res.deferred) res = res.deferred();  // the forecast runs as a deferred job
    if (route.id == api::RouteId::kPolarTwin && res.status == 202) job = Json(res)["id"];
    const int expected = route.websocket ? 426 : route.success_status;  // 426: plain GET
    EXPECT_EQ(res.status, expected) << route.path << ": " << res.body;
    EXPECT_NE(res.body.find(HandlerMark(route.id)), std::string::npos)
        << route.path << ": " << res.body.substr(0, 300);
    dispatched.push_back(route.id);
  }
  // Every row was visited, each once (41 routes today).
  ASSERT_EQ(dispatched.size(), api::Routes().size());
  EXPECT_EQ(dispatched.size(), 41u);
  for (size_t i = 0; i < dispatched.size(); ++i) {
    EXPECT_EQ(std::count(dispatched.begin(), dispatched.end(), dispatched[i]), 1) << i;
  }
  // The mutations took effect on the twins they named.
  ExpectProblem(Call("GET", "/api/v1/twins/" + doomed), 404);
  EXPECT_EQ(Call("GET", "/api/v1/twins/forked").status, 200);
  const json v = Json(Call("GET", "/api/v1/twins/" + id));
  EXPECT_EQ(v["name"], "x");
  EXPECT_EQ(v["config"]["heading"]["setpoint_deg"], 1.0);
  EXPECT_EQ(v["config"]["sea"]["sea_state"], 2);
  EXPECT_EQ(v["config"]["controller"]["mode"], "off");
  std::vector<std::string> kinds;
  const json events = Json(Call("GET", "/api/v1/twins/" + id + "/events"));
  for (const auto& e : events["items"]) kinds.push_back(e["kind"]);
  EXPECT_EQ(kinds, (std::vector<std::string>{"setpoint_changed", "sea_changed",
                                             "controller_changed", "paused", "resumed", "reset"}));
}

// GET /twins/{id}/nmea as the router answers it (the HTTP session streams a GET's 200): the
// content type and proxy headers of the stream, 404 for an unknown twin, hz checked against
// the route's range [0.1, 50] (422 outside, 400 not a number), no other parameter.
TEST_F(RouterTest, NmeaRouteChecksTwinAndRate) {
  const std::string id = Create({{"name", "nmea"}});
  const std::string base = "/api/v1/twins/" + id + "/nmea";
  for (const std::string q : {"", "?hz=0.1", "?hz=10", "?hz=50", "?hz=1e1", "?hz=25.5"}) {
    const HttpResponse r = Call("GET", base + q);
    EXPECT_EQ(r.status, 200) << q << ": " << r.body;
    EXPECT_EQ(r.content_type, "text/plain; charset=us-ascii") << q;
    EXPECT_EQ(r.route, "/api/v1/twins/{id}/nmea");
    bool no_buffering = false;
    for (const auto& [name, value] : r.headers) no_buffering |= name == "X-Accel-Buffering";
    EXPECT_TRUE(no_buffering) << q;
  }
  for (const std::string q : {"?hz=0", "?hz=0.09", "?hz=50.01", "?hz=-1", "?hz=1e9", "?rate=5",
                              "?hz=10&hz=10", "?access_token=abc"}) {
    ExpectProblem(Call("GET", base + q), 422);
  }
  for (const std::string q : {"?hz=fast", "?hz=", "?hz=nan", "?hz=inf", "?hz=0x10"}) {
    ExpectProblem(Call("GET", base + q), 400);
  }
  ExpectProblem(Call("GET", "/api/v1/twins/nope/nmea"), 404);
  ExpectProblem(Call("POST", base, "{}"), 405);
}

// GET /sea-states answers core's presets, every one in order, with the values the wave model
// uses (clients read them there instead of keeping a copy).
TEST_F(RouterTest, SeaStatesAreTheWaveModelsPresets) {
  const HttpResponse r = Call("GET", "/api/v1/sea-states");
  ASSERT_EQ(r.status, 200) << r.body;
  EXPECT_EQ(r.content_type, "application/json");
  const json items = Json(r)["items"];
  ASSERT_EQ(items.size(), static_cast<size_t>(core::kMaxSeaState + 1)) << r.body;
  for (int s = 0; s <= core::kMaxSeaState; ++s) {
    const json& item = items[static_cast<size_t>(s)];
    EXPECT_EQ(item.size(), 3u) << item;
    EXPECT_EQ(item["sea_state"], s);
    EXPECT_EQ(item["hs_m"].get<double>(), core::SeaStatePresetFor(s).hs_m) << s;
    EXPECT_EQ(item["t1_s"].get<double>(), core::SeaStatePresetFor(s).t1_s) << s;
  }
  EXPECT_EQ(items[3]["hs_m"].get<double>(), 0.3);  // the paper's two sea states
  EXPECT_EQ(items[5]["hs_m"].get<double>(), 2.5);
  ExpectProblem(Call("POST", "/api/v1/sea-states", "{}"), 405);
}

TEST_F(RouterTest, RouteLabelsAreTemplates) {
  const std::string id = Create();
  EXPECT_EQ(Call("GET", "/api/v1/twins/" + id).route, "/api/v1/twins/{id}");
  EXPECT_EQ(Call("GET", "/").route, "static");
  EXPECT_EQ(Call("GET", "/api/v1/nothing").route, "unmatched");
}

TEST_F(RouterTest, CreateAnswers201WithLocationAndTheEffectiveConfiguration) {
  HttpResponse r =
      Call("POST", "/api/v1/twins", R"({"name":"alpha","seed":3,"sea":{"sea_state":3}})");
  ASSERT_EQ(r.status, 201) << r.body;
  const json v = Json(r);
  const std::string id = v["id"];
  EXPECT_TRUE(api::IsValidTwinId(id));
  bool located = false;
  for (const auto& [k, val] : r.headers) located |= k == "Location" && val == "/api/v1/twins/" + id;
  EXPECT_TRUE(located);
  EXPECT_EQ(v["name"], "alpha");
  EXPECT_EQ(v["status"], "running");
  EXPECT_EQ(v["config"]["seed"], 3);
  EXPECT_EQ(v["config"]["sea"]["sea_state"], 3);
  EXPECT_TRUE(v.contains("state"));
  EXPECT_TRUE(v.contains("real_time_factor"));
  EXPECT_TRUE(v.contains("tick_lateness_max_s"));
  // No seed given: the server draws one and echoes it.
  const json drawn = Json(Call("POST", "/api/v1/twins", "{}"));
  EXPECT_TRUE(drawn["config"]["seed"].is_number_unsigned());
  // An empty body is the default configuration.
  EXPECT_EQ(Call("POST", "/api/v1/twins").status, 201);
}

TEST_F(RouterTest, TwinViewsWrittenAsTextAreTheDocumentsBytes) {
  const std::string a = Create({{"name", "caf\u00e9 \"quoted\""}, {"seed", 9}});
  const std::string b = Create({{"controller", {{"mode", "baseline"}}}});
  Advance(a, 260);
  ASSERT_EQ(Call("PUT", "/api/v1/twins/" + b + "/heading", R"({"setpoint_deg": 12.5})").status,
            200);
  Advance(b, 3);
  for (const std::string& id : {a, b}) {
    json expected;
    ASSERT_TRUE(
        registry_.WithTwin(id, [&](TwinEntry& e, Shard&) { expected = TwinView(e, true); }));
    const std::string body = Call("GET", "/api/v1/twins/" + id).body;
    ASSERT_TRUE(body.ends_with("\n"));
    EXPECT_TRUE(test_oracle::IsDocumentText(body.substr(0, body.size() - 1), expected));
  }
  // The list: items without state, in id order, then next_cursor and scope.
  json items = json::array();
  for (const std::string& id : {std::min(a, b), std::max(a, b)}) {
    registry_.WithTwin(id, [&](TwinEntry& e, Shard&) { items.push_back(TwinView(e, false)); });
  }
  const std::string list = Call("GET", "/api/v1/twins").body;
  EXPECT_TRUE(test_oracle::IsDocumentText(
      list.substr(0, list.size() - 1),
      {{"items", items}, {"next_cursor", nullptr}, {"scope", "replica"}}));
  const json first_page = Json(Call("GET", "/api/v1/twins?limit=1"));
  EXPECT_EQ(first_page["next_cursor"], std::min(a, b));
  // A fork's answer: the new twin's view plus forked_from.
  HttpResponse fork = Call("POST", "/api/v1/twins/" + a + "/fork", R"({"id": "f1"})");
  ASSERT_EQ(fork.status, 201);
  json expected;
  registry_.WithTwin("f1", [&](TwinEntry& e, Shard&) { expected = TwinView(e, true); });
  expected["forked_from"] = a;
  EXPECT_TRUE(test_oracle::IsDocumentText(fork.body.substr(0, fork.body.size() - 1), expected));
}

TEST_F(RouterTest, ForkIdsKeepTheSourcesRoutingKey) {
  EXPECT_EQ(RoutingKey("ship"), "ship");
  EXPECT_EQ(RoutingKey("ship-1"), "ship-1");
  EXPECT_EQ(RoutingKey("ship--a1b2"), "ship");
  EXPECT_EQ(RoutingKey("ship--a--b"), "ship");
  auto fork_id = [&](const std::string& source) {
    HttpResponse r = Call("POST", "/api/v1/twins/" + source + "/fork", "{}");
    EXPECT_EQ(r.status, 201) << r.body;
    return Json(r)["id"].get<std::string>();
  };
  ASSERT_EQ(Call("PUT", "/api/v1/twins/ship", "{}").status, 201);
  const std::string first = fork_id("ship");
  EXPECT_EQ(first.substr(0, 6), "ship--");
  EXPECT_EQ(first.size(), 16u);  // 10 random characters
  EXPECT_TRUE(api::IsValidTwinId(first));
  // A fork of the fork keeps the key, and two forks get different ids.
  const std::string second = fork_id(first);
  EXPECT_EQ(RoutingKey(second), "ship");
  EXPECT_NE(second, first);
  // A long key leaves a shorter suffix (at least 4 characters) ...
  const std::string key30(30, 'k');
  ASSERT_EQ(Call("PUT", "/api/v1/twins/" + key30, "{}").status, 201);
  const std::string short_suffix = fork_id(key30);
  EXPECT_EQ(short_suffix.size(), 36u);
  EXPECT_EQ(RoutingKey(short_suffix), key30);
  // ... and a key without room for one gets a plain server-made id.
  const std::string key31(31, 'q');
  ASSERT_EQ(Call("PUT", "/api/v1/twins/" + key31, "{}").status, 201);
  const std::string plain = fork_id(key31);
  EXPECT_EQ(plain.size(), 10u);
  EXPECT_EQ(plain.find("--"), std::string::npos);
}

TEST_F(RouterTest, CreateTakesTheIdFromXTwinId) {
  HttpRequest r;
  r.method = "POST";
  r.target = "/api/v1/twins";
  r.twin_id_header = "my-ship";
  EXPECT_EQ(router_.Handle(r).status, 201);
  ExpectProblem(router_.Handle(r), 409, "/id");
  r.twin_id_header = "Bad Id";
  ExpectProblem(router_.Handle(r), 422, "/id");
}

TEST_F(RouterTest, PutCreatesIsIdempotentAndRefusesAnotherConfiguration) {
  const std::string body = R"({"name":"p","seed":9,"heading":{"setpoint_deg":5}})";
  HttpResponse a = Call("PUT", "/api/v1/twins/fixed-1", body);
  EXPECT_EQ(a.status, 201) << a.body;
  EXPECT_EQ(Call("PUT", "/api/v1/twins/fixed-1", body).status, 200);
  ExpectProblem(Call("PUT", "/api/v1/twins/fixed-1", R"({"name":"p","seed":10})"), 409, "/id");
  ExpectProblem(Call("PUT", "/api/v1/twins/fixed-2", R"({"id":"other"})"), 422, "/id");
  ExpectProblem(Call("PUT", "/api/v1/twins/UPPER", "{}"), 422, "/id");
}

TEST_F(RouterTest, ListPagesWithACursor) {
  for (int i = 0; i < 5; ++i) {
    EXPECT_EQ(Call("PUT", "/api/v1/twins/t" + std::to_string(i), "{}").status, 201);
  }
  std::vector<std::string> seen;
  std::string cursor;
  for (int page = 0; page < 10; ++page) {
    HttpResponse r =
        Call("GET", "/api/v1/twins?limit=2" + (cursor.empty() ? "" : "&cursor=" + cursor));
    ASSERT_EQ(r.status, 200);
    const json j = Json(r);
    for (const auto& item : j["items"]) {
      seen.push_back(item["id"]);
      EXPECT_FALSE(item.contains("state"));
    }
    if (j["next_cursor"].is_null()) break;
    cursor = j["next_cursor"];
  }
  EXPECT_EQ(seen, (std::vector<std::string>{"t0", "t1", "t2", "t3", "t4"}));
  EXPECT_EQ(Json(Call("GET", "/api/v1/twins"))["scope"], "replica");
  EXPECT_EQ(Json(Call("GET", "/api/v1/twins"))["items"].size(), 5u);
  ExpectProblem(Call("GET", "/api/v1/twins?limit=501"), 422, "/query/limit");
  ExpectProblem(Call("GET", "/api/v1/twins?limit=0"), 422, "/query/limit");
  ExpectProblem(Call("GET", "/api/v1/twins?cursor=%20x"), 422, "/query/cursor");
}

TEST_F(RouterTest, ErrorStatusesAreProblemsNamingTheField) {
  const std::string id = Create();
  ExpectProblem(Call("POST", "/api/v1/twins", "{not json"), 400);
  ExpectProblem(Call("POST", "/api/v1/twins", R"({"speed_mps":"fast"})"), 400, "/speed_mps");
  ExpectProblem(Call("POST", "/api/v1/twins", R"({"speed_mps":-3})"), 422, "/speed_mps");
  ExpectProblem(Call("POST", "/api/v1/twins", R"({"sea":{"hs_m":99}})"), 422, "/sea/hs_m");
  ExpectProblem(Call("POST", "/api/v1/twins", R"({"bogus":1})"), 422, "/bogus");
  ExpectProblem(Call("POST", "/api/v1/twins", "{}", "text/plain"), 415);
  ExpectProblem(Call("POST", "/api/v1/twins", "{\"name\":\"" + std::string(70000, 'x') + "\"}"),
                413);
  ExpectProblem(Call("GET", "/api/v1/twins/nope"), 404);
  ExpectProblem(Call("PUT", "/api/v1/twins/" + id + "/heading", R"({"setpoint_deg":"north"})"), 400,
                "/setpoint_deg");
  ExpectProblem(Call("PUT", "/api/v1/twins/" + id + "/heading", R"({"setpoint_deg":180})"), 422,
                "/setpoint_deg");
  ExpectProblem(Call("PUT", "/api/v1/twins/" + id + "/heading", ""), 400);
  ExpectProblem(Call("PATCH", "/api/v1/twins/" + id, R"({"time_scale":null})",
                     "application/merge-patch+json"),
                422, "/time_scale");
  ExpectProblem(Call("POST", "/api/v1/twins/" + id + "/forecast", R"({"horizon_s":4000})"), 422,
                "/horizon_s");
  HttpResponse not_allowed = Call("DELETE", "/api/v1/twins");
  ExpectProblem(not_allowed, 405);
  bool allow = false;
  for (const auto& [k, v] : not_allowed.headers) {
    allow |=
        k == "Allow" && v.find("GET") != std::string::npos && v.find("POST") != std::string::npos;
  }
  EXPECT_TRUE(allow);
  ExpectProblem(Call("BREW", "/api/v1/twins"), 405);
  ExpectProblem(Call("GET", "/api/v1/nothing"), 404);
}

TEST_F(RouterTest, MaxTwinsAnswers429) {
  for (int i = 0; i < 20; ++i) Create();
  ExpectProblem(Call("POST", "/api/v1/twins", "{}"), 429);
  EXPECT_EQ(
      Call("DELETE",
           "/api/v1/twins/" +
               Json(Call("GET", "/api/v1/twins?limit=1"))["items"][0]["id"].get<std::string>())
          .status,
      204);
  EXPECT_EQ(Call("POST", "/api/v1/twins", "{}").status, 201);
}

TEST_F(RouterTest, HeadingSeaAndControllerChangesEmitEventsAndReachTelemetry) {
  const std::string id = Create({{"seed", 1}});
  HttpResponse h = Call("PUT", "/api/v1/twins/" + id + "/heading", R"({"setpoint_deg":10})");
  ASSERT_EQ(h.status, 200) << h.body;
  EXPECT_EQ(Json(h)["config"]["heading"]["setpoint_deg"], 10.0);
  ASSERT_EQ(Call("PUT", "/api/v1/twins/" + id + "/sea-state",
                 R"({"sea_state":3,"encounter_angle_deg":90})")
                .status,
            200);
  ASSERT_EQ(Call("PUT", "/api/v1/twins/" + id + "/controller", R"({"mode":"baseline"})").status,
            200);
  Advance(id, 10);
  const json events = Json(Call("GET", "/api/v1/twins/" + id + "/events"));
  ASSERT_EQ(events["items"].size(), 3u);
  EXPECT_EQ(events["items"][0]["kind"], "setpoint_changed");
  EXPECT_EQ(events["items"][0]["details"]["setpoint_deg"], 10.0);
  EXPECT_EQ(events["items"][1]["kind"], "sea_changed");
  EXPECT_EQ(events["items"][1]["details"]["sea"]["encounter_angle_deg"], 90.0);
  EXPECT_EQ(events["items"][2]["kind"], "controller_changed");
  EXPECT_EQ(events["items"][2]["details"]["controller"]["mode"], "baseline");
  for (const auto& e : events["items"]) {
    EXPECT_EQ(e["type"], "event");
    EXPECT_EQ(e["twin"], id);
    EXPECT_TRUE(e.contains("t_s") && e.contains("seq"));
  }
  const json tel = Json(Call("GET", "/api/v1/twins/" + id + "/telemetry"));
  ASSERT_EQ(tel["items"].size(), 2u);  // 10 ticks at 50 Hz, frames at 10 Hz
  EXPECT_EQ(tel["items"][1]["psi_d_deg"], 10.0);
  const json view = Json(Call("GET", "/api/v1/twins/" + id));
  EXPECT_EQ(view["config"]["sea"]["sea_state"], 3);
  EXPECT_EQ(view["config"]["controller"]["mode"], "baseline");
}

TEST_F(RouterTest, PauseResumeReset) {
  const std::string id = Create();
  Advance(id, 50);
  EXPECT_EQ(Json(Call("POST", "/api/v1/twins/" + id + "/pause"))["status"], "paused");
  EXPECT_EQ(Call("POST", "/api/v1/twins/" + id + "/pause").status, 200);  // idempotent
  Advance(id, 50);  // paused: does not advance
  EXPECT_DOUBLE_EQ(Json(Call("GET", "/api/v1/twins/" + id))["t_s"].get<double>(), 1.0);
  EXPECT_EQ(Json(Call("POST", "/api/v1/twins/" + id + "/resume"))["status"], "running");
  const json reset = Json(Call("POST", "/api/v1/twins/" + id + "/reset"));
  EXPECT_EQ(reset["t_s"], 0.0);
  EXPECT_EQ(reset["seq"], 10);  // 1 s at 10 Hz; seq keeps counting across a reset
  std::vector<std::string> kinds;
  const json events = Json(Call("GET", "/api/v1/twins/" + id + "/events"));
  for (const auto& e : events["items"]) kinds.push_back(e["kind"]);
  EXPECT_EQ(kinds, (std::vector<std::string>{"paused", "resumed", "reset"}));
  // A faulted twin cannot be paused or resumed, only reset.
  registry_.WithTwin(id, [](TwinEntry& e, Shard&) { e.twin.Fault("injected"); });
  const json faulted = Json(Call("GET", "/api/v1/twins/" + id));
  EXPECT_EQ(faulted["status"], "faulted");
  EXPECT_EQ(faulted["fault_reason"], "injected");
  ExpectProblem(Call("POST", "/api/v1/twins/" + id + "/resume"), 409);
  EXPECT_EQ(Json(Call("POST", "/api/v1/twins/" + id + "/reset"))["status"], "running");
}

TEST_F(RouterTest, PatchChangesNameSpeedTimeScaleAndTelemetryRate) {
  const std::string id = Create();
  HttpResponse r = Call("PATCH", "/api/v1/twins/" + id,
                        R"({"name":"renamed","time_scale":4,"telemetry_hz":25,"speed_mps":5})",
                        "application/merge-patch+json");
  ASSERT_EQ(r.status, 200) << r.body;
  const json v = Json(r);
  EXPECT_EQ(v["name"], "renamed");
  EXPECT_EQ(v["config"]["time_scale"], 4.0);
  EXPECT_EQ(v["config"]["telemetry_hz"], 25.0);
  EXPECT_EQ(v["config"]["speed_mps"], 5.0);
  registry_.WithTwin(id, [](TwinEntry& e, Shard&) {
    EXPECT_EQ(e.history.capacity(), HistoryCapacity(30.0, 25.0));
    EXPECT_NEAR(e.period_ns, 1e9 / (50.0 * 4.0), 1e-6);
  });
  ExpectProblem(
      Call("PATCH", "/api/v1/twins/" + id, R"({"telemetry_hz":7})", "application/merge-patch+json"),
      422, "/telemetry_hz");
  ExpectProblem(
      Call("PATCH", "/api/v1/twins/" + id, R"({"seed":1})", "application/merge-patch+json"), 422,
      "/seed");
  ExpectProblem(Call("PATCH", "/api/v1/twins/" + id, R"({"name":"x"})", "text/plain"), 415);
}

TEST_F(RouterTest, ForkContinuesFromTheExactState) {
  const std::string id = Create({{"seed", 4}});
  Advance(id, 123);
  HttpResponse r = Call("POST", "/api/v1/twins/" + id + "/fork", R"({"id":"copy","name":"copy"})");
  ASSERT_EQ(r.status, 201) << r.body;
  const json fork = Json(r);
  const json src = Json(Call("GET", "/api/v1/twins/" + id));
  EXPECT_EQ(fork["id"], "copy");
  EXPECT_EQ(fork["t_s"], src["t_s"]);
  EXPECT_EQ(fork["seq"], src["seq"]);
  EXPECT_EQ(fork["state"], src["state"]);
  EXPECT_EQ(fork["config"]["seed"], src["config"]["seed"]);
  // Same future, bit for bit, until one of them changes.
  Advance(id, 77);
  Advance("copy", 77);
  EXPECT_EQ(Json(Call("GET", "/api/v1/twins/copy"))["state"],
            Json(Call("GET", "/api/v1/twins/" + id))["state"]);
  // A fork with changes diverges; the source is untouched.
  HttpResponse changed = Call("POST", "/api/v1/twins/" + id + "/fork",
                              R"({"changes":{"heading":{"setpoint_deg":30}}})");
  ASSERT_EQ(changed.status, 201) << changed.body;
  EXPECT_EQ(Json(changed)["config"]["heading"]["setpoint_deg"], 30.0);
  EXPECT_EQ(Json(Call("GET", "/api/v1/twins/" + id))["config"]["heading"]["setpoint_deg"], 0.0);
  ExpectProblem(Call("POST", "/api/v1/twins/" + id + "/fork", R"({"id":"copy"})"), 409, "/id");
  ExpectProblem(Call("POST", "/api/v1/twins/nope/fork", "{}"), 404);
}

TEST_F(RouterTest, ForecastWithoutChangesEqualsTheLiveTwinLaterAndLeavesItUntouched) {
  const std::string id = Create({{"seed", 8}, {"telemetry_hz", 50}});
  Advance(id, 37);
  const json before = Json(Call("GET", "/api/v1/twins/" + id));
  HttpResponse pending =
      Call("POST", "/api/v1/twins/" + id + "/forecast",
           R"({"horizon_s":2,"include_trajectory":true,"output_interval_s":0.5})");
  ASSERT_TRUE(static_cast<bool>(pending.deferred)) << pending.status << pending.body;
  EXPECT_EQ(metrics_.forecasts_in_flight.load(), 1);
  HttpResponse done = pending.deferred();
  pending.deferred = nullptr;
  // The answer still counts until its bytes are written (the session drops `hold` then).
  EXPECT_EQ(metrics_.forecasts_in_flight.load(), 1);
  ASSERT_TRUE(done.hold != nullptr);
  done.hold.reset();
  EXPECT_EQ(metrics_.forecasts_in_flight.load(), 0);
  EXPECT_EQ(metrics_.forecast_cpu_in_flight_us.load(), 0);
  ASSERT_EQ(done.status, 200) << done.body;
  const json f = Json(done);
  EXPECT_EQ(f["twin"], id);
  EXPECT_EQ(f["from_t_s"], before["t_s"]);
  EXPECT_EQ(f["trajectory"].size(), 5u);  // start + every 0.5 s over 2 s
  // The live twin did not move.
  EXPECT_EQ(Json(Call("GET", "/api/v1/twins/" + id))["state"], before["state"]);
  // Stepped 100 ticks (2 s at 50 Hz), the live twin is where the forecast said, bit for bit.
  Advance(id, 100);
  const json later = Json(Call("GET", "/api/v1/twins/" + id));
  EXPECT_EQ(f["t_s"], later["t_s"]);
  EXPECT_EQ(f["seq"], later["seq"]);
  EXPECT_EQ(f["state"], later["state"]);
  EXPECT_EQ(f["metrics"], later["metrics"]);
  // With a change the prediction differs.
  HttpResponse worse = Call("POST", "/api/v1/twins/" + id + "/forecast",
                            R"({"horizon_s":2,"changes":{"sea":{"sea_state":6}}})");
  ASSERT_TRUE(static_cast<bool>(worse.deferred));
  EXPECT_NE(Json(worse.deferred())["state"], f["state"]);
}

TEST_F(RouterTest, ForecastsInFlightAreBounded) {
  const std::string id = Create();
  HttpResponse a = Call("POST", "/api/v1/twins/" + id + "/forecast", R"({"horizon_s":1})");
  HttpResponse b = Call("POST", "/api/v1/twins/" + id + "/forecast", R"({"horizon_s":1})");
  ASSERT_TRUE(a.deferred && b.deferred);
  ExpectProblem(Call("POST", "/api/v1/twins/" + id + "/forecast", R"({"horizon_s":1})"), 429);
  a.deferred = nullptr;  // dropping a job releases its slot
  EXPECT_TRUE(static_cast<bool>(
      Call("POST", "/api/v1/twins/" + id + "/forecast", R"({"horizon_s":1})").deferred));
}

TEST_F(RouterTest, TelemetryAsJsonAndCsv) {
  const std::string id = Create({{"seed", 2}});
  Advance(id, 500);  // 10 s, 100 frames
  const json all = Json(Call("GET", "/api/v1/twins/" + id + "/telemetry"));
  EXPECT_EQ(all["items"].size(), 100u);
  EXPECT_EQ(all["history_s"], 30.0);
  EXPECT_TRUE(all["next_cursor"].is_null());
  const json last = Json(Call("GET", "/api/v1/twins/" + id + "/telemetry?last_s=2"));
  ASSERT_EQ(last["items"].size(), 21u);  // t 8.0 .. 10.0
  EXPECT_EQ(last["items"][0]["type"], "telemetry");
  EXPECT_EQ(last["items"][20]["seq"], 100);
  // Beyond --history-s is clamped, not refused.
  EXPECT_EQ(Json(Call("GET", "/api/v1/twins/" + id + "/telemetry?last_s=900"))["last_s"], 30.0);

  HttpResponse csv = Call("GET", "/api/v1/twins/" + id + "/telemetry?last_s=1&format=csv");
  ASSERT_EQ(csv.status, 200);
  EXPECT_EQ(csv.content_type.rfind("text/csv", 0), 0u);
  std::istringstream lines(csv.body);
  std::string header;
  std::getline(lines, header);
  std::string expected;
  for (auto name : api::TelemetryFieldNames())
    expected += (expected.empty() ? "" : ",") + std::string(name);
  EXPECT_EQ(header, expected);
  int rows = 0;
  for (std::string line; std::getline(lines, line);) ++rows;
  EXPECT_EQ(rows, 11);
  HttpRequest accept;
  accept.method = "GET";
  accept.target = "/api/v1/twins/" + id + "/telemetry?last_s=1";
  accept.accept = "text/csv";
  EXPECT_EQ(router_.Handle(accept).body, csv.body);
  ExpectProblem(Call("GET", "/api/v1/twins/" + id + "/telemetry?format=xml"), 422, "/query/format");
  ExpectProblem(Call("GET", "/api/v1/twins/" + id + "/telemetry?last_s=-1"), 422, "/query/last_s");
  ExpectProblem(Call("GET", "/api/v1/twins/nope/telemetry"), 404);
}

// Forecast admission by cost: the estimate (ticks x the measured cost of the integrator's tick)
// against one forecast's budget (422) and, with those in flight, against the total (429); a
// cheap forecast still gets in beside an expensive one; a cancelled job stops early (503).
TEST_F(RouterTest, ForecastsAreAdmittedByTheirCost) {
  Router router(
      RouterContext{registry_, metrics_, static_files_, ready_, 30.0, 8, "t", 10, 12, nullptr});
  auto call = [&](const std::string& id, const std::string& body) {
    HttpRequest r;
    r.method = "POST";
    r.target = "/api/v1/twins/" + id + "/forecast";
    r.body = body;
    r.content_type = "application/json";
    return router.Handle(r);
  };
  const std::string cvode = Create({{"integrator", "cvode"}});
  const std::string rk4 = Create();
  const CostModel& costs = registry_.costs();
  // A horizon whose estimate is 70 % of the per-forecast budget, and one at 120 % of it.
  const double tick_s = costs.TickCostNs(core::IntegratorKind::kCvode) * 1e-9;
  const double ok_h = std::floor(0.7 * 10 / tick_s / 50),
               over_h = std::ceil(1.2 * 10 / tick_s / 50);
  ASSERT_LE(over_h, 3600) << "the CVODE prior is too cheap for this test";
  ExpectProblem(call(cvode, json{{"horizon_s", over_h}}.dump()), 422, "/horizon_s");
  ExpectProblem(call(cvode, R"({"horizon_s": 3600})"), 422, "/horizon_s");  // the finding
  HttpResponse first = call(cvode, json{{"horizon_s", ok_h}}.dump());
  ASSERT_TRUE(static_cast<bool>(first.deferred)) << first.body;
  EXPECT_NEAR(static_cast<double>(metrics_.forecast_cpu_in_flight_us.load()) * 1e-6, 7, 0.1);
  HttpResponse second = call(cvode, json{{"horizon_s", ok_h}}.dump());  // 14 > 12 in flight
  ExpectProblem(second, 429);
  EXPECT_FALSE(std::find(second.headers.begin(), second.headers.end(),
                         std::pair<std::string, std::string>{"Retry-After", "1"}) ==
               second.headers.end());
  HttpResponse cheap = call(rk4, R"({"horizon_s": 3600})");  // RK4: a fraction of a second
  ASSERT_TRUE(static_cast<bool>(cheap.deferred)) << cheap.body;
  first = HttpResponse{};  // dropped: its cost is given back
  HttpResponse again = call(cvode, json{{"horizon_s", ok_h}}.dump());
  ASSERT_TRUE(static_cast<bool>(again.deferred)) << again.body;
  // Cancelled (client gone): stops at the first check, answers 503, counts.
  again.cancel->store(true);
  HttpResponse stopped = again.deferred();
  ExpectProblem(stopped, 503);
  EXPECT_EQ(metrics_.forecasts_cancelled_total.load(), 1u);
  again = HttpResponse{};
  cheap = HttpResponse{};
  EXPECT_EQ(metrics_.forecasts_in_flight.load(), 0);
  EXPECT_EQ(metrics_.forecast_cpu_in_flight_us.load(), 0);
}

// An ensemble's estimate is its ticks x its members: N members of a horizon cost N times one
// forecast of it, against the budget (422 naming /ensemble too) and in flight.
TEST_F(RouterTest, AnEnsemblesCostScalesWithItsMembers) {
  Router router(
      RouterContext{registry_, metrics_, static_files_, ready_, 30.0, 8, "t", 10, 12, nullptr});
  auto call = [&](const std::string& id, const json& body) {
    HttpRequest r;
    r.method = "POST";
    r.target = "/api/v1/twins/" + id + "/forecast";
    r.body = body.dump();
    r.content_type = "application/json";
    return router.Handle(r);
  };
  const std::string cvode = Create({{"integrator", "cvode"}});
  const double tick_s = registry_.costs().TickCostNs(core::IntegratorKind::kCvode) * 1e-9;
  const double h = std::floor(0.3 * 10 / tick_s / 50);  // one member: 30 % of the budget
  ASSERT_GE(h, 1) << "the CVODE prior is too dear for this test";
  const double one_s = h * 50 * tick_s;
  HttpResponse three = call(cvode, {{"horizon_s", h}, {"ensemble", 3}});
  ASSERT_TRUE(static_cast<bool>(three.deferred)) << three.body;
  EXPECT_NEAR(static_cast<double>(metrics_.forecast_cpu_in_flight_us.load()) * 1e-6, 3 * one_s,
              1e-3);
  three = HttpResponse{};
  EXPECT_EQ(metrics_.forecast_cpu_in_flight_us.load(), 0);
  const HttpResponse four = call(cvode, {{"horizon_s", h}, {"ensemble", 4}});  // 120 %
  ExpectProblem(four, 422, "/ensemble");
  ExpectProblem(four, 422, "/horizon_s");
  EXPECT_NE(four.body.find("4 members"), std::string::npos) << four.body;
}

// The trajectory limit counts points after the start: 3600 s at 0.18 s (20,000 of them) is
// allowed, one more interval is not.
TEST_F(RouterTest, ForecastTrajectoryOf20000PointsIsAllowed) {
  const std::string id = Create();
  HttpResponse ok =
      Call("POST", "/api/v1/twins/" + id + "/forecast",
           R"({"horizon_s": 3600, "include_trajectory": true, "output_interval_s": 0.18})");
  ASSERT_TRUE(static_cast<bool>(ok.deferred)) << ok.body;
  const json f = Json(ok.deferred());
  EXPECT_EQ(f["trajectory"].size(), 20001u);  // the start and 20,000 more
  ExpectProblem(
      Call("POST", "/api/v1/twins/" + id + "/forecast",
           R"({"horizon_s": 3600, "include_trajectory": true, "output_interval_s": 0.16})"),
      422, "/output_interval_s");
  ExpectProblem(
      Call("POST", "/api/v1/twins/" + id + "/forecast",
           R"({"horizon_s": 3600.02, "include_trajectory": true, "output_interval_s": 0.18})"),
      422);
}

// Telemetry answers are pages of at most `limit` frames; the cursor chain gives every frame once.
TEST_F(RouterTest, TelemetryIsPaged) {
  const std::string id = Create({{"seed", 2}, {"telemetry_hz", 50}});
  Advance(id, 3000);  // 60 s at 50 Hz; the ring keeps 30 s = 1500 frames
  const std::string base = "/api/v1/twins/" + id + "/telemetry";
  const json all = Json(Call("GET", base));
  EXPECT_EQ(all["items"].size(), 1500u);  // under the default page
  EXPECT_TRUE(all["next_cursor"].is_null());
  std::vector<uint64_t> seqs;
  std::string target = base + "?limit=400&last_s=20";
  for (int page = 0; page < 10; ++page) {
    const json p = Json(Call("GET", target));
    ASSERT_LE(p["items"].size(), 400u);
    for (const auto& item : p["items"]) seqs.push_back(item["seq"].get<uint64_t>());
    if (p["next_cursor"].is_null()) break;
    EXPECT_EQ(p["next_cursor"], std::to_string(seqs.back()));
    target = base + "?limit=400&cursor=" + p["next_cursor"].get<std::string>();
  }
  ASSERT_EQ(seqs.size(), 1001u);  // the last 20 s at 50 Hz, both ends included
  for (size_t i = 1; i < seqs.size(); ++i) EXPECT_EQ(seqs[i], seqs[i - 1] + 1);
  EXPECT_EQ(seqs.back(), 3000u);
  HttpResponse csv = Call("GET", base + "?limit=10&format=csv");
  bool header = false;
  for (const auto& [name, value] : csv.headers) header = header || name == "X-Next-Cursor";
  EXPECT_TRUE(header);
  for (const char* bad : {"limit=0", "limit=5001", "limit=1.5", "cursor=abc", "cursor=-1",
                          "cursor=", "cursor=1e3", "cursor=99999999999999999999"}) {
    const HttpResponse r = Call("GET", base + "?" + bad);
    EXPECT_EQ(r.status, 422) << bad << ": " << r.body;
  }
}

TEST_F(RouterTest, TwinMetricsHaveBothBlocks) {
  const std::string id = Create();
  Advance(id, 100);
  const json m = Json(Call("GET", "/api/v1/twins/" + id + "/metrics"));
  for (const char* block : {"since_reset", "window"}) {
    for (auto name : api::MetricNames()) EXPECT_TRUE(m[block].contains(std::string(name))) << name;
  }
  EXPECT_DOUBLE_EQ(m["since_reset"]["duration_s"].get<double>(), 2.0);
}

// The stream's hello carries GET /twins/{id}'s view (without state), timing included, and is
// queued before anything else.
TEST_F(RouterTest, HelloCarriesTheTwinViewOfGet) {
  const std::string id = Create({{"name", "hello \"you\""}, {"telemetry_hz", 25}});
  Advance(id, 7);
  auto sink = std::make_shared<StreamSink>();
  auto hello = registry_.Subscribe(id, sink, 0, true, std::nullopt, nullptr);
  ASSERT_TRUE(hello.ok());
  StreamItem item;
  ASSERT_TRUE(sink->Pop(item));
  EXPECT_EQ(item.text, hello.value());
  const json h = json::parse(*item.text);
  EXPECT_EQ(h["type"], "hello");
  json expected;
  registry_.WithTwin(id, [&](TwinEntry& e, Shard&) { expected = TwinView(e, false); });
  const size_t at = item.text->find(",\"twin\":{") + 8;
  ASSERT_TRUE(item.text->ends_with("}}"));
  EXPECT_TRUE(
      test_oracle::IsDocumentText(item.text->substr(at, item.text->size() - at - 1), expected))
      << *item.text;
  ASSERT_TRUE(h["twin"].contains("real_time_factor"));
  ASSERT_TRUE(h["twin"].contains("tick_lateness_max_s"));
  json got = Json(Call("GET", "/api/v1/twins/" + id));
  got.erase("state");
  EXPECT_EQ(h["twin"], got);
  EXPECT_NE(item.text->find("\"telemetry_hz\":25,"), std::string::npos) << *item.text;
}

TEST_F(RouterTest, DeleteTellsStreamsAndRemovesTheTwin) {
  const std::string id = Create();
  auto per_twin = std::make_shared<StreamSink>();
  auto fleet = std::make_shared<StreamSink>();
  ASSERT_TRUE(registry_.Subscribe(id, per_twin, 0, true, std::nullopt, nullptr).ok());
  ASSERT_TRUE(registry_.Subscribe(id, fleet, 0, false, std::nullopt, nullptr).ok());
  EXPECT_EQ(Call("DELETE", "/api/v1/twins/" + id).status, 204);
  ExpectProblem(Call("GET", "/api/v1/twins/" + id), 404);
  ExpectProblem(Call("DELETE", "/api/v1/twins/" + id), 404);
  StreamItem item;
  ASSERT_TRUE(per_twin->Pop(item));  // hello
  ASSERT_TRUE(per_twin->Pop(item));
  EXPECT_NE(item.text->find("\"deleted\""), std::string::npos);
  ASSERT_TRUE(per_twin->Pop(item));
  EXPECT_EQ(item.kind, StreamItem::Kind::kClose);
  EXPECT_EQ(item.close_code, 1000);
  ASSERT_TRUE(fleet->Pop(item));  // hello
  ASSERT_TRUE(fleet->Pop(item));
  EXPECT_NE(item.text->find("\"deleted\""), std::string::npos);
  EXPECT_FALSE(fleet->Pop(item));  // the fleet stream stays open
}

TEST_F(RouterTest, ProbesMetricsOpenApiVersion) {
  EXPECT_EQ(Call("GET", "/livez").status, 200);
  EXPECT_EQ(Call("GET", "/readyz").status, 200);
  ready_ = false;
  ExpectProblem(Call("GET", "/readyz"), 503);
  EXPECT_EQ(Call("GET", "/livez").status, 200);
  ready_ = true;
  HttpResponse m = Call("GET", "/metrics");
  EXPECT_EQ(m.content_type.rfind("text/plain; version=0.0.4", 0), 0u);
  EXPECT_NE(m.body.find("# TYPE shiptwin_twins gauge"), std::string::npos);
  const json doc = Json(Call("GET", "/api/v1/openapi.json"));
  EXPECT_EQ(doc["openapi"].get<std::string>().substr(0, 1), "3");
  const json v = Json(Call("GET", "/api/v1/version"));
  EXPECT_TRUE(v.contains("version") && v.contains("schema_version"));
}

TEST_F(RouterTest, StaticFilesStayInsideTheirFolder) {
  HttpResponse index = Call("GET", "/");
  EXPECT_EQ(index.status, 200);
  EXPECT_EQ(index.content_type, "text/html; charset=utf-8");
  EXPECT_NE(index.body.find("shiptwin"), std::string::npos);
  HttpResponse js = Call("GET", "/js/app.js?v=2");
  EXPECT_EQ(js.status, 200);
  EXPECT_EQ(js.content_type, "text/javascript; charset=utf-8");
  // Path tricks are refused (400) before the file system is touched; what is not there is 404.
  const std::string secret_abs =
      (static_root_.parent_path() / "shiptwin-router-secret.txt").string();
  const std::vector<std::pair<std::string, int>> cases = {
      {"/../shiptwin-router-secret.txt", 400},
      {"/%2e%2e/shiptwin-router-secret.txt", 400},
      {"/js/../../shiptwin-router-secret.txt", 400},
      {"/js/%2E%2E/%2e%2e/shiptwin-router-secret.txt", 400},
      {"/js%2f..%2f..%2fshiptwin-router-secret.txt", 400},  // encoded slashes
      {"/js%2F%2E%2E%2Findex.html", 400},
      {"/js%5c..%5c..%5cshiptwin-router-secret.txt", 400},  // encoded backslashes
      {"/js\\..\\x", 400},
      {"/%00", 400},
      {"/index.html%00.js", 400},
      {"/" + secret_abs, 400},  // "//tmp/...": an absolute path
      {"/%2f" + secret_abs.substr(1), 400},
      {"/./index.html", 400},
      {"/js/%", 400},  // malformed escape
      {"/js/%zz", 400},
      {"/a%0d%0aSet-Cookie:x", 400},  // control characters
      {"/nope.html", 404},
      {"/js/", 404},
  };
  for (const auto& [bad, status] : cases) {
    HttpResponse r = Call("GET", bad);
    EXPECT_EQ(r.status, status) << bad;
    EXPECT_EQ(r.content_type, "application/problem+json") << bad;
    EXPECT_EQ(r.body.find("TOP-SECRET-BYTES"), std::string::npos) << bad;
  }
  fs::create_symlink(static_root_.parent_path() / "shiptwin-router-secret.txt",
                     static_root_ / "link.txt");
  EXPECT_EQ(Call("GET", "/link.txt").status, 404);  // a symlink out of the folder
  EXPECT_EQ(Call("POST", "/", "{}").status, 405);
  EXPECT_EQ(ContentTypeFor("a.svg"), "image/svg+xml");
  EXPECT_EQ(ContentTypeFor("a.css"), "text/css; charset=utf-8");
  EXPECT_EQ(ContentTypeFor("a.png"), "image/png");
  EXPECT_EQ(ContentTypeFor("a.ico"), "image/x-icon");
}

TEST_F(RouterTest, StreamUpgradesAreResolved) {
  const std::string id = Create();
  HttpRequest r;
  r.method = "GET";
  r.target = "/api/v1/twins/" + id + "/stream?hz=2&since_seq=5";
  auto ok = router_.ResolveStream(r);
  ASSERT_TRUE(std::holds_alternative<StreamTarget>(ok));
  EXPECT_EQ(std::get<StreamTarget>(ok).twin_id, id);
  EXPECT_EQ(std::get<StreamTarget>(ok).hz, 2.0);
  EXPECT_EQ(std::get<StreamTarget>(ok).since_seq, 5u);
  r.target = "/api/v1/stream";
  ASSERT_TRUE(std::holds_alternative<StreamTarget>(router_.ResolveStream(r)));
  EXPECT_EQ(std::get<StreamTarget>(router_.ResolveStream(r)).route, api::RouteId::kStreamFleet);
  r.target = "/api/v1/twins/nope/stream";
  EXPECT_EQ(std::get<HttpResponse>(router_.ResolveStream(r)).status, 404);
  r.target = "/api/v1/twins/" + id + "/stream?hz=0";
  EXPECT_EQ(std::get<HttpResponse>(router_.ResolveStream(r)).status, 422);
  r.target = "/api/v1/twins/" + id + "/stream?since_seq=x";
  EXPECT_EQ(std::get<HttpResponse>(router_.ResolveStream(r)).status, 400);  // wrong type
  r.target = "/api/v1/twins/" + id;
  EXPECT_EQ(std::get<HttpResponse>(router_.ResolveStream(r)).status, 404);
}

// The router checks query parameters from the same table the OpenAPI document is generated
// from: for every declared parameter, a value past each bound (and outside each enum) is refused
// naming /query/<name>, and a value inside is accepted.
TEST_F(RouterTest, QueryParametersAreCheckedAgainstTheRoutesTable) {
  const std::string id = Create();
  int checked = 0;
  for (const api::Route& route : api::Routes()) {
    if (route.method != api::Method::kGet || route.query.empty()) continue;
    std::string path(route.path);
    if (auto p = path.find("{id}"); p != std::string::npos) path.replace(p, 4, id);
    for (const api::FieldSpec& spec : route.query) {
      const std::string name(spec.pointer);
      std::vector<std::string> bad;
      std::string good;
      if (spec.min) {
        std::string v;
        api::AppendJsonNumber(v, spec.min_exclusive ? *spec.min : *spec.min - 1);
        bad.push_back(v);
        api::AppendJsonNumber(good, *spec.min + 1);
      }
      if (spec.max) {
        std::string v;
        api::AppendJsonNumber(v, spec.max_exclusive ? *spec.max : *spec.max + 1);
        bad.push_back(v);
      }
      if (spec.type == api::FieldType::kEnum) {
        bad.push_back("not-a-member");
        good = std::string(spec.enum_values.front());
      }
      for (const std::string& v : bad) {
        HttpRequest r;
        r.method = "GET";
        r.target = path + "?" + name + "=" + v;
        HttpResponse res =
            route.websocket ? std::get<HttpResponse>(router_.ResolveStream(r)) : router_.Handle(r);
        ExpectProblem(res, 422, "/query/" + name);
        ++checked;
      }
      if (!good.empty() && !route.websocket) {
        EXPECT_EQ(Call("GET", path + "?" + name + "=" + good).status, 200) << path << " " << name;
      }
      if (spec.type == api::FieldType::kNumber || spec.type == api::FieldType::kInteger) {
        HttpRequest r;
        r.method = "GET";
        r.target = path + "?" + name + "=abc";
        HttpResponse res =
            route.websocket ? std::get<HttpResponse>(router_.ResolveStream(r)) : router_.Handle(r);
        ExpectProblem(res, 400, "/query/" + name);
      }
    }
  }
  EXPECT_GE(checked, 5);  // limit (2 bounds), last_s, format, hz (2 bounds), since_seq
}

// --history-s 0: no ring is allocated, the telemetry answer is empty and every resume is a gap
// up to the current frame; live frames still flow.
class RouterNoHistoryTest : public RouterTest {
 protected:
  RouterNoHistoryTest() : RouterTest(0.0) {}
};

TEST_F(RouterNoHistoryTest, NothingIsKeptAndResumeIsAGap) {
  const std::string id = Create({{"telemetry_hz", 10}});
  auto sink = std::make_shared<StreamSink>();
  ASSERT_TRUE(registry_.Subscribe(id, sink, 10.0, true, std::nullopt, nullptr).ok());
  Advance(id, 100);  // 20 frames
  size_t live = 0;
  StreamItem item;
  while (sink->Pop(item)) live += item.kind == StreamItem::Kind::kTelemetry ? 1 : 0;
  EXPECT_EQ(live, 20u);
  registry_.WithTwin(id, [&](TwinEntry& e, Shard&) {
    EXPECT_EQ(e.history.capacity(), 0u);
    EXPECT_EQ(e.history.allocated_bytes(), 0u);
  });
  const json all = Json(Call("GET", "/api/v1/twins/" + id + "/telemetry"));
  EXPECT_EQ(all["items"].size(), 0u);
  EXPECT_EQ(all["history_s"], 0.0);
  EXPECT_EQ(Call("GET", "/api/v1/twins/" + id + "/telemetry?format=csv").body.find('\n') + 1,
            Call("GET", "/api/v1/twins/" + id + "/telemetry?format=csv").body.size());
  auto replay = registry_.Resume(id, sink, 5);
  ASSERT_TRUE(replay.ok());
  ASSERT_TRUE(replay->gap.has_value());
  EXPECT_EQ(replay->gap->first, 6u);
  EXPECT_EQ(replay->gap->second, 20u);
  EXPECT_TRUE(replay->records.empty());
  // A change of telemetry rate keeps the ring empty.
  EXPECT_EQ(Call("PATCH", "/api/v1/twins/" + id, R"({"telemetry_hz": 25})",
                 "application/merge-patch+json")
                .status,
            200);
  Advance(id, 10);
  registry_.WithTwin(id, [&](TwinEntry& e, Shard&) { EXPECT_EQ(e.history.size(), 0u); });
}

TEST_F(RouterTest, StreamsGetStridedFramesAndResumeWithAGap) {
  const std::string id = Create({{"telemetry_hz", 10}});
  auto sink = std::make_shared<StreamSink>();
  ASSERT_TRUE(registry_.Subscribe(id, sink, 5.0, true, std::nullopt, nullptr).ok());
  Advance(id, 100);  // 20 frames at 10 Hz; a 5 Hz client sees every second one
  std::vector<uint64_t> seqs;
  StreamItem item;
  while (sink->Pop(item)) {
    if (item.kind == StreamItem::Kind::kTelemetry) seqs.push_back(item.seq);
  }
  ASSERT_EQ(seqs.size(), 10u);
  for (size_t i = 1; i < seqs.size(); ++i) EXPECT_EQ(seqs[i] - seqs[i - 1], 2u);
  EXPECT_TRUE(registry_.SetRate(id, sink.get(), 0));
  // 30 s history at 10 Hz = 300 frames; after 500 frames, asking since 10 gives a gap 11..200.
  Advance(id, 2400);
  auto replay = registry_.Resume(id, sink, 10);
  ASSERT_TRUE(replay.ok());
  ASSERT_TRUE(replay->gap.has_value());
  EXPECT_EQ(replay->gap->first, 11u);
  EXPECT_EQ(replay->gap->second, 200u);
  EXPECT_EQ(replay->records.size(), 300u);
  EXPECT_EQ(replay->records.front().sample.seq, 201u);
  // Queued live frames up to now were discarded; the marker follows; new frames continue after.
  bool marker = false;
  while (sink->Pop(item)) {
    EXPECT_NE(item.kind, StreamItem::Kind::kTelemetry);
    marker |= item.kind == StreamItem::Kind::kReplay;
  }
  EXPECT_TRUE(marker);
  Advance(id, 5);
  ASSERT_TRUE(sink->Pop(item));
  EXPECT_EQ(item.seq, 501u);
  // Not subscribed / unknown twin.
  auto other = std::make_shared<StreamSink>();
  EXPECT_EQ(registry_.Resume(id, other, 1).problem().status, 422);
  EXPECT_EQ(registry_.Resume("nope", sink, 1).problem().status, 404);
}

}  // namespace
}  // namespace shiptwin::server
