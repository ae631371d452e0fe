// Every hostile input of hostile_inputs.cpp gets the contract's 4xx as problem+json
// naming the field, from the same api/ calls the server makes; valid inputs next to them are
// accepted (so the table cannot pass by rejecting everything).
#include "tests/unit/api/hostile_inputs.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <iostream>
#include <map>
#include <set>
#include <string>

#include <nlohmann/json.hpp>

#include "api/problem.h"
#include "api/routes.h"

namespace shiptwin::api::hostile {
namespace {

using nlohmann::json;

bool NamesPointer(const Problem& p, const std::string& pointer) {
  if (p.errors.empty()) return pointer.empty();
  return std::any_of(p.errors.begin(), p.errors.end(),
                     [&](const FieldProblem& e) { return e.pointer == pointer; });
}

std::string Short(const std::string& s) { return s.size() > 200 ? s.substr(0, 200) + "..." : s; }

TEST(HostileInputs, EveryRowGetsItsStatusAndPointer) {
  const core::TwinConfig current;  // the defaults: control 50 Hz, telemetry 10 Hz
  std::map<int, int> by_status;
  std::set<std::string> names;
  for (const Input& in : Inputs()) {
    EXPECT_TRUE(names.insert(in.name).second) << "duplicate row name " << in.name;
    const std::optional<Problem> answer = ApiAnswer(in, current);
    ASSERT_TRUE(answer.has_value()) << in.name << ": accepted";
    EXPECT_EQ(answer->status, in.status) << in.name << ": " << Short(ProblemJson(*answer));
    EXPECT_TRUE(NamesPointer(*answer, in.pointer))
        << in.name << ": should name '" << Short(in.pointer) << "'; got "
        << Short(ProblemJson(*answer));
    // Always a complete problem+json document, whatever bytes came in.
    const json doc = json::parse(ProblemJson(*answer));
    EXPECT_EQ(doc["status"], in.status) << in.name;
    EXPECT_TRUE(doc["type"].is_string() && doc["title"].is_string() && doc["detail"].is_string())
        << in.name;
    EXPECT_GE(in.status, 400);
    EXPECT_LT(in.status, 500);
    ++by_status[in.status];
  }
  // Every kind of answer the issue asks for is exercised.
  EXPECT_GT(by_status[400], 50);
  EXPECT_GT(by_status[413], 5);
  EXPECT_GT(by_status[422], 100);
  std::cout << "hostile inputs: " << Inputs().size() << " rows";
  for (const auto& [status, n] : by_status) std::cout << ", " << n << " x " << status;
  std::cout << "\n";
}

// The nearest valid inputs are accepted: the table does not pass by rejecting everything.
TEST(HostileInputs, NeighboursAreAccepted) {
  const core::TwinConfig current;
  struct Ok {
    RouteId route;
    Target target;
    std::string text;
  } ok[] = {
      {RouteId::kCreateTwin, Target::kBody, ""},
      {RouteId::kCreateTwin, Target::kBody, "{}"},
      {RouteId::kCreateTwin, Target::kBody, R"({"name": ")" + std::string(64, 'n') + "\"}"},
      {RouteId::kCreateTwin, Target::kBody, R"({"name": "Ünïcödé ⛵ name"})"},
      {RouteId::kCreateTwin, Target::kBody,
       R"({"speed_mps": 3, "sea": {"sea_state": 0, "encounter_angle_deg": 180}, "seed": 9007199254740991})"},
      {RouteId::kCreateTwin, Target::kBody, R"({"sea": {"sea_state": 6.0}, "seed": 0})"},
      {RouteId::kCreateTwin, Target::kBody, R"({"heading": {"setpoint_deg": -180}})"},
      {RouteId::kCreateTwin, Target::kBody, R"({"control_hz": 100, "telemetry_hz": 100})"},
      {RouteId::kCreateTwin, Target::kBody, R"({"time_scale": 100, "metrics_window_s": 3600})"},
      {RouteId::kSetHeading, Target::kBody, R"({"setpoint_deg": 179.999})"},
      {RouteId::kSetSeaState, Target::kBody, R"({"hs_m": 14, "t1_s": 20})"},
      {RouteId::kSetController, Target::kBody, R"({"mode": "off"})"},
      {RouteId::kPatchTwin, Target::kBody, R"({"telemetry_hz": 25, "name": "n"})"},
      {RouteId::kForkTwin, Target::kBody, R"({"id": "fork-1", "changes": {"speed_mps": 10}})"},
      {RouteId::kForecastTwin, Target::kBody,
       R"({"horizon_s": 3600, "include_trajectory": true, "output_interval_s": 1})"},
      {RouteId::kListTwins, Target::kQuery, "limit=500&cursor=abc"},
      {RouteId::kGetTelemetry, Target::kQuery, "last_s=1e9&format=csv"},
      {RouteId::kStreamTwin, Target::kQuery, "hz=100&since_seq=0"},
      {RouteId::kNmeaTwin, Target::kQuery, "hz=0.1"},
      {RouteId::kNmeaTwin, Target::kQuery, "hz=50"},
      {RouteId::kNmeaTwin, Target::kQuery, "hz=2.5"},
      {RouteId::kNmeaTwin, Target::kQuery, ""},
      {RouteId::kStreamFleet, Target::kClientOp,
       R"({"op": "subscribe", "twins": ["a"], "hz": 100})"},
      {RouteId::kStreamFleet, Target::kClientOp,
       R"({"op": "resume", "since_seq": 0, "twin": "a"})"},
  };
  for (const Ok& o : ok) {
    Input in{"ok", o.route, o.target, o.text, 0, ""};
    const std::optional<Problem> answer = ApiAnswer(in, current);
    EXPECT_FALSE(answer.has_value()) << o.text << ": " << (answer ? ProblemJson(*answer) : "");
  }
}

// Measurement bodies: whole-body failures get their problem, bodies with a bad item / row /
// line are taken (202) with that item rejected for the row's reason at the row's pointer.
TEST(HostileInputs, MeasurementBodies) {
  std::map<int, int> by_status;
  std::set<std::string> names, reasons;
  for (const MeasurementInput& in : MeasurementInputs()) {
    EXPECT_TRUE(names.insert(in.name).second) << "duplicate row name " << in.name;
    const Result<ParsedMeasurements> r = MeasurementApiAnswer(in.content_type, in.text, 100);
    ++by_status[in.status];
    if (in.status == 202) {
      ASSERT_TRUE(r.ok()) << in.name << ": " << Short(ProblemJson(r.problem()));
      const auto& rejected = r.value().rejected;
      ASSERT_EQ(rejected.size(), 1u) << in.name;
      EXPECT_EQ(rejected[0].pointer, in.pointer) << in.name << ": " << rejected[0].detail;
      EXPECT_EQ(rejected[0].reason, in.reason) << in.name << ": " << rejected[0].detail;
      reasons.insert(in.reason);
      // The good item / row / line next to it is taken; the bad one is not.
      ASSERT_EQ(r.value().items.size(), 1u) << in.name;
      EXPECT_NE(r.value().items[0].pointer, in.pointer) << in.name;
      continue;
    }
    ASSERT_FALSE(r.ok()) << in.name << ": accepted";
    EXPECT_EQ(r.problem().status, in.status) << in.name << ": " << Short(ProblemJson(r.problem()));
    EXPECT_TRUE(NamesPointer(r.problem(), in.pointer))
        << in.name << ": should name '" << Short(in.pointer) << "'; got "
        << Short(ProblemJson(r.problem()));
    const json doc = json::parse(ProblemJson(r.problem()));
    EXPECT_EQ(doc["status"], in.status) << in.name;
  }
  // Every reason a body can carry is a row (non_finite only in CSV text, the rest in each form
  // where it applies).
  for (std::string_view reason : MeasurementRejectReasonNames()) {
    if (reason == "bad_timestamp") continue;  // Signal K only: a stream message, not a body
    EXPECT_TRUE(reasons.count(std::string(reason))) << "no row for " << reason;
  }
  EXPECT_GT(by_status[202], 50);
  EXPECT_GT(by_status[400], 10);
  EXPECT_GE(by_status[413], 5);
  EXPECT_GT(by_status[422], 10);
  std::cout << "measurement rows: " << MeasurementInputs().size();
  for (const auto& [status, n] : by_status) std::cout << ", " << n << " x " << status;
  std::cout << "\n";
}

TEST(HostileInputs, MeasurementNeighboursAreAccepted) {
  for (const auto& [type, body] : MeasurementNeighbours()) {
    const Result<ParsedMeasurements> r = MeasurementApiAnswer(type, body, 100);
    ASSERT_TRUE(r.ok()) << Short(body) << ": " << ProblemJson(r.problem());
    EXPECT_TRUE(r.value().rejected.empty())
        << Short(body) << ": " << r.value().rejected.front().pointer << " "
        << r.value().rejected.front().detail;
  }
}

}  // namespace
}  // namespace shiptwin::api::hostile
