// Bad input gets a clear error and changes nothing: every body and query row of the
// hostile-input table (tests/unit/api/hostile_inputs.cpp) goes through the server's router to a
// paused twin that has history and events; each gets the row's 4xx as problem+json naming the
// row's field, and afterwards the twin's configuration, whole engine state, seq, event log and
// history are byte for byte what they were, and no twin was created.
#include <gtest/gtest.h>

#include <algorithm>
#include <iostream>
#include <map>

#include <nlohmann/json.hpp>

#include "api/problem.h"
#include "api/snapshot.h"
#include "server/router.h"
#include "tests/unit/api/hostile_inputs.h"

namespace shiptwin::server {
namespace {

using nlohmann::json;
namespace hostile = api::hostile;

class HostileRouterTest : public ::testing::Test {
 protected:
  HostileRouterTest()
      : scheduler_(1, metrics_),
        registry_(scheduler_, metrics_, {20, 30.0}),
        files_(""),
        router_(RouterContext{registry_, metrics_, files_, ready_, 30.0, 2, "t"}) {
    ready_ = true;
    api::TwinSpec spec;
    spec.id = "a";
    spec.id_given = spec.seed_given = true;
    api::ResolveDefaults(spec, "a", 3);
    EXPECT_TRUE(registry_.Create(spec, TwinRegistry::CreateMode::kPost).ok());
    registry_.WithTwin("a", [&](TwinEntry& e, Shard&) {
      for (int i = 0; i < 40; ++i) {
        if (e.twin.Step().telemetry_due) PublishTelemetry(e, 1000 + i, metrics_);
      }
      e.twin.SetPaused(true);
      EmitEvent(e, api::EventKind::kPaused, json::object(), metrics_);
    });
  }

  std::string Fingerprint() {
    std::string out;
    registry_.WithTwin("a", [&](TwinEntry& e, Shard&) {
      out = api::EncodeSnapshotRecord(e.identity, e.twin);
      for (const EventRecord& ev : e.events) out += *ev.json;
      out += "|" + std::to_string(e.events_emitted) + "|" + std::to_string(e.history.size()) + "|" +
             std::to_string(e.history.newest().sample.seq);
    });
    return out + "|" + std::to_string(registry_.size());
  }

  ServerMetrics metrics_;
  Scheduler scheduler_;
  TwinRegistry registry_;
  StaticFiles files_;
  std::atomic<bool> ready_{false};
  Router router_;
};

TEST_F(HostileRouterTest, EveryRowIsRefusedAsTheContractSaysAndChangesNothing) {
  const std::string before = Fingerprint();
  std::map<int, int> by_status;
  int sent = 0;
  for (const hostile::Input& in : hostile::Inputs()) {
    if (in.target == hostile::Target::kClientOp) continue;  // WebSocket messages: not HTTP
    const api::Route& route = api::RouteFor(in.route);
    HttpRequest req;
    req.method = api::ToString(route.method);
    req.target = hostile::PathFor(in.route, "a");
    if (in.target == hostile::Target::kBody) {
      req.body = in.text;
      req.content_type = route.request_content_types.empty()
                             ? "application/json"
                             : std::string(route.request_content_types.front());
    } else {
      req.target += "?" + in.text;
    }
    HttpResponse r;
    if (route.websocket) {
      auto resolved = router_.ResolveStream(req);
      ASSERT_TRUE(std::holds_alternative<HttpResponse>(resolved)) << in.name << ": accepted";
      r = std::get<HttpResponse>(resolved);
    } else {
      r = router_.Handle(req);
    }
    ++sent;
    EXPECT_FALSE(static_cast<bool>(r.deferred)) << in.name << ": a forecast was started";
    EXPECT_EQ(r.status, in.status) << in.name << ": " << r.body.substr(0, 300);
    EXPECT_EQ(r.content_type, api::kProblemContentType) << in.name;
    const json doc = json::parse(r.body, nullptr, false);
    ASSERT_TRUE(doc.is_object()) << in.name;
    EXPECT_EQ(doc["status"], r.status) << in.name;
    bool named = in.pointer.empty() && (!doc.contains("errors") || doc["errors"].empty());
    for (const json& e : doc.value("errors", json::array())) {
      named = named || e.value("pointer", "") == in.pointer;
    }
    EXPECT_TRUE(named) << in.name << ": should name '" << in.pointer.substr(0, 80) << "' in "
                       << r.body.substr(0, 300);
    EXPECT_EQ(Fingerprint(), before) << in.name << " changed the twin";
    ++by_status[r.status];
  }
  EXPECT_GT(sent, 400);
  std::cout << "hostile rows through the router: " << sent;
  for (const auto& [status, n] : by_status) std::cout << ", " << n << " x " << status;
  std::cout << "\n";
}

// Server-edge inputs the table does not hold: content types, ids, and a refused request of each
// mutating route against the paused twin.
TEST_F(HostileRouterTest, ServerEdgeInputsChangeNothing) {
  const std::string before = Fingerprint();
  struct Case {
    std::string method, target, body, type;
    int status;
  };
  const std::string big(70 * 1024, ' ');
  const std::vector<Case> cases = {
      {"PUT", "/api/v1/twins/a/heading", R"({"setpoint_deg": 5})", "text/plain", 415},
      {"PUT", "/api/v1/twins/a/heading", R"({"setpoint_deg": 5})", "application/xml", 415},
      {"PUT", "/api/v1/twins/a/heading", R"({"setpoint_deg": 5})", "application/jsonx", 415},
      {"PUT", "/api/v1/twins/a/heading", R"({"setpoint_deg": 5})",
       "multipart/form-data; boundary=x", 415},
      {"PATCH", "/api/v1/twins/a", R"({"name": "x"})", "text/plain", 415},
      {"POST", "/api/v1/twins/a/fork", "{}", "application/x-www-form-urlencoded", 415},
      {"POST", "/api/v1/twins/a/forecast", R"({"horizon_s": 1})", "text/plain", 415},
      {"PUT", "/api/v1/twins/a/heading", "{" + big + "}", "application/json", 413},
      {"PUT", "/api/v1/twins/a/heading", "", "application/json", 400},
      {"PUT", "/api/v1/twins/A", "{}", "application/json", 422},  // upper case id
      {"PUT", "/api/v1/twins/-a", "{}", "application/json", 422},
      {"PUT", "/api/v1/twins/" + std::string(37, 'a'), "{}", "application/json", 422},
      {"PUT", "/api/v1/twins/a%2Fb", "{}", "application/json", 422},
      {"PUT", "/api/v1/twins/a", R"({"speed_mps": 9})", "application/json", 409},
      {"POST", "/api/v1/twins", R"({"id": "a"})", "application/json", 409},
      {"POST", "/api/v1/twins/a/fork", R"({"id": "a"})", "application/json", 409},
      {"GET", "/api/v1/twins/a/telemetry?last_s=5&last_s=6", "", "", 422},
      {"GET", "/api/v1/twins/a/telemetry?bogus=1", "", "", 422},
      {"GET", "/api/v1/twins?limit=5.5", "", "", 422},
      {"GET", "/api/v1/twins?limit=%zz", "", "", 400},
      {"DELETE", "/api/v1/twins/..", "", "", 404},
      {"BREW", "/api/v1/twins/a", "", "", 405},
  };
  for (const Case& c : cases) {
    HttpRequest req;
    req.method = c.method;
    req.target = c.target;
    req.body = c.body;
    req.content_type = c.type;
    HttpResponse r = router_.Handle(req);
    EXPECT_EQ(r.status, c.status) << c.method << " " << c.target << ": " << r.body.substr(0, 200);
    EXPECT_EQ(r.content_type, api::kProblemContentType) << c.target;
    EXPECT_EQ(Fingerprint(), before) << c.method << " " << c.target;
  }
  // The neighbours are accepted: the checks do not pass by refusing everything.
  HttpRequest ok;
  ok.method = "GET";
  ok.target = "/api/v1/twins?limit=5";
  EXPECT_EQ(router_.Handle(ok).status, 200);
  ok.target = "/api/v1/twins/a/telemetry?last_s=5";
  EXPECT_EQ(router_.Handle(ok).status, 200);
  HttpRequest stream;
  stream.method = "GET";
  stream.target = "/api/v1/twins/a/stream?hz=5&access_token=x";
  EXPECT_TRUE(std::holds_alternative<StreamTarget>(router_.ResolveStream(stream)));
  ok.target = "/api/v1/twins/a?access_token=x";  // only upgrades take it
  EXPECT_EQ(router_.Handle(ok).status, 422);
  HttpRequest heading;
  heading.method = "PUT";
  heading.target = "/api/v1/twins/a/heading";
  heading.body = R"({"setpoint_deg": 5})";
  heading.content_type = "application/json; charset=utf-8";
  EXPECT_EQ(router_.Handle(heading).status, 200);
  EXPECT_NE(Fingerprint(), before);
}

}  // namespace
}  // namespace shiptwin::server
