// The Signal K builders (api/signalk.h): SHA-1 and UUID v5 against published vectors, the vessel
// identity, timestamps, the path table and the documents derived from it, the signs of every
// exported angle and rate in a turn to starboard, path and context patterns, and the parsing of
// client messages (hostile ones included).
#include "api/signalk.h"

#include <chrono>
#include <cmath>
#include <numbers>
#include <set>
#include <string>

#include <gtest/gtest.h>

#include "api/units.h"
#include "core/twin.h"
#include "tests/unit/api/telemetry_sample.h"

namespace shiptwin::api::signalk {
namespace {

using nlohmann::json;

std::string Hex(const std::array<uint8_t, 20>& d) {
  static constexpr char kHex[] = "0123456789abcdef";
  std::string s;
  for (uint8_t b : d) {
    s += kHex[b >> 4];
    s += kHex[b & 15];
  }
  return s;
}

TEST(SignalKSha1, MatchesFips180Vectors) {
  // FIPS 180-4 examples (NIST CSRC "SHA1.pdf") and the one-million-'a' vector of RFC 3174.
  EXPECT_EQ(Hex(Sha1("")), "da39a3ee5e6b4b0d3255bfef95601890afd80709");
  EXPECT_EQ(Hex(Sha1("abc")), "a9993e364706816aba3e25717850c26c9cd0d89d");
  EXPECT_EQ(Hex(Sha1("abcdbcdecdefdefgefghfghighijhijkijkljklmklmnlmnomnopnopq")),
            "84983e441c3bd26ebaae4aa1f95129e5e54670f1");
  EXPECT_EQ(Hex(Sha1(std::string(1000000, 'a'))), "34aa973cd4c4daa4f61eeb2bdbad27316534016f");
  // Lengths around the padding boundary (55, 56, 63, 64 bytes) differ from each other.
  std::set<std::string> seen;
  for (size_t n : {55, 56, 57, 63, 64, 65, 119, 120}) seen.insert(Hex(Sha1(std::string(n, 'x'))));
  EXPECT_EQ(seen.size(), 8u);
}

TEST(SignalKUuid, MatchesRfc9562ExampleAndIsStablePerTwin) {
  // RFC 9562 Appendix A.4: UUIDv5 of "www.example.com" in the DNS namespace.
  const std::array<uint8_t, 16> dns = {0x6b, 0xa7, 0xb8, 0x10, 0x9d, 0xad, 0x11, 0xd1,
                                       0x80, 0xb4, 0x00, 0xc0, 0x4f, 0xd4, 0x30, 0xc8};
  EXPECT_EQ(UuidV5(dns, "www.example.com"), "2ed6657d-e927-568b-95e1-2665a8aea6a2");
  // shiptwin's namespace (values cross-checked with Python's uuid.uuid5).
  EXPECT_EQ(VesselUrn("demo"), "urn:mrn:signalk:uuid:c5bb16c7-132d-58e4-9151-d5dbcfb0cd5e");
  EXPECT_EQ(VesselUrn("a"), "urn:mrn:signalk:uuid:4e6c98b8-5d43-52b7-8665-ccaa31539ed9");
  EXPECT_EQ(VesselContext("twin-1"),
            "vessels.urn:mrn:signalk:uuid:37d24b32-55d7-554a-9579-cde346da0203");
  std::set<std::string> urns;
  for (int i = 0; i < 200; ++i) {
    const std::string id = "t" + std::to_string(i);
    const std::string u = UuidV5(kTwinNamespace, id);
    ASSERT_EQ(u.size(), 36u);
    EXPECT_EQ(u[14], '5') << u;                                     // version
    EXPECT_NE(std::string("89ab").find(u[19]), std::string::npos);  // variant 10
    EXPECT_EQ(u, UuidV5(kTwinNamespace, id));
    urns.insert(u);
  }
  EXPECT_EQ(urns.size(), 200u);
}

TEST(SignalKTimestamp, IsRfc3339UtcWithMilliseconds) {
  EXPECT_EQ(Timestamp(0), "1970-01-01T00:00:00.000Z");
  EXPECT_EQ(Timestamp(1709164800123'000'000), "2024-02-29T00:00:00.123Z");
  EXPECT_EQ(Timestamp(951782400999'999'999), "2000-02-29T00:00:00.999Z");  // floor, not round
  EXPECT_EQ(Timestamp(4102444799999'000'000), "2099-12-31T23:59:59.999Z");
  EXPECT_EQ(Timestamp(-1), "1969-12-31T23:59:59.999Z");
}

core::TwinConfig Calm() {
  core::TwinConfig c;
  c.sea.sea_state = 0;
  return c;
}

TEST(SignalKPaths, TableIsUniqueDescribedAndInSpecUnits) {
  std::set<std::string_view> names;
  for (const PathInfo& p : Paths()) {
    EXPECT_TRUE(names.insert(p.path).second) << p.path;
    EXPECT_FALSE(p.description.empty()) << p.path;
    EXPECT_EQ(PathIndex(p.path).value(), static_cast<size_t>(&p - Paths().data()));
  }
  // The units of the specification's keys (schemas/groups/navigation.json, steering.json).
  const std::pair<std::string_view, std::string_view> spec[] = {
      {"navigation.headingTrue", "rad"},           {"navigation.rateOfTurn", "rad/s"},
      {"navigation.courseOverGroundTrue", "rad"},  {"navigation.speedOverGround", "m/s"},
      {"navigation.speedThroughWater", "m/s"},     {"steering.rudderAngle", "rad"},
      {"steering.rudderAngleTarget", "rad"},       {"steering.autopilot.target.headingTrue", "rad"},
      {"shiptwin.rollReduction", "ratio"},         {"shiptwin.fins.force", "N"},
      {"shiptwin.sea.significantWaveHeight", "m"},
  };
  for (const auto& [path, units] : spec) {
    auto i = PathIndex(path);
    ASSERT_TRUE(i) << path;
    EXPECT_EQ(Paths()[*i].units, units) << path;
  }
  EXPECT_FALSE(PathIndex("navigation.attitude.pitch"));
}

TEST(SignalKDelta, CarriesEveryPathOfTheTableWithItsValue) {
  const core::TelemetrySample s = test_fixture::TelemetrySampleWithEveryField();
  const core::TwinConfig c = Calm();
  const VesselInput in{"demo", "Demo ship", s, c, 1709164800123'000'000};
  const json d = json::parse(DeltaJson(in));
  EXPECT_EQ(d["context"], VesselContext("demo"));
  ASSERT_EQ(d["updates"].size(), 1u);
  const json& u = d["updates"][0];
  EXPECT_EQ(u["source"], (json{{"label", "shiptwin"}, {"type", "simulator"}}));
  EXPECT_EQ(u["timestamp"], "2024-02-29T00:00:00.123Z");
  ASSERT_EQ(u["values"].size(), Paths().size());
  for (size_t i = 0; i < Paths().size(); ++i) {
    EXPECT_EQ(u["values"][i]["path"], Paths()[i].path);
    EXPECT_EQ(u["values"][i]["value"], PathValue(i, in)) << Paths()[i].path;
  }
  auto value = [&](std::string_view path) { return PathValue(*PathIndex(path), in); };
  const double two_pi = 2 * std::numbers::pi;
  EXPECT_NEAR(value("navigation.headingTrue").get<double>(), 7.0 - two_pi, 1e-12);
  EXPECT_NEAR(value("navigation.attitude")["yaw"].get<double>(), 7.0 - two_pi, 1e-12);
  EXPECT_FALSE(value("navigation.attitude").contains("pitch"));
  EXPECT_DOUBLE_EQ(value("navigation.attitude")["roll"].get<double>(), 0.1);
  EXPECT_DOUBLE_EQ(value("navigation.rateOfTurn").get<double>(), s.rot_rad_s);  // core's psi_dot
  EXPECT_DOUBLE_EQ(value("steering.rudderAngle").get<double>(), -0.04);
  EXPECT_DOUBLE_EQ(value("steering.rudderAngleTarget").get<double>(), -0.05);
  EXPECT_NEAR(value("steering.autopilot.target.headingTrue").get<double>(), DegToRad(10), 1e-15);
  EXPECT_DOUBLE_EQ(value("shiptwin.rollReduction").get<double>(), 0.915);
  EXPECT_DOUBLE_EQ(value("shiptwin.fins.force").get<double>(), 1.25e4);
  EXPECT_EQ(value("shiptwin.status"), "paused");
  EXPECT_DOUBLE_EQ(value("shiptwin.sea.significantWaveHeight").get<double>(), 0.0);
  EXPECT_DOUBLE_EQ(value("navigation.speedThroughWater").get<double>(), s.u_mps);
  EXPECT_DOUBLE_EQ(value("navigation.speedOverGround").get<double>(), s.sog_mps);
  EXPECT_NEAR(value("navigation.position")["latitude"].get<double>(), -33.85, 1e-12);
  EXPECT_NEAR(value("navigation.courseOverGroundTrue").get<double>(), s.cog_rad, 1e-15);
}

TEST(SignalKDelta, HeadingWrapsIntoZeroTwoPiForAnyUnwrappedHeading) {
  core::TelemetrySample s;
  const core::TwinConfig c = Calm();
  for (double psi = -20.0; psi <= 20.0; psi += 0.37) {
    s.psi_rad = psi;
    s.psi_d_rad = -psi;
    const VesselInput in{"x", "", s, c, 0};
    const double h = PathValue(*PathIndex("navigation.headingTrue"), in).get<double>();
    const double yaw = PathValue(*PathIndex("navigation.attitude"), in)["yaw"].get<double>();
    const double target =
        PathValue(*PathIndex("steering.autopilot.target.headingTrue"), in).get<double>();
    EXPECT_GE(h, 0);
    EXPECT_LT(h, 2 * std::numbers::pi);
    EXPECT_GE(yaw, -std::numbers::pi);
    EXPECT_LT(yaw, std::numbers::pi);
    EXPECT_GE(target, 0);
    EXPECT_LT(target, 2 * std::numbers::pi);
    EXPECT_NEAR(std::remainder(h - psi, 2 * std::numbers::pi), 0, 1e-9) << psi;
    EXPECT_NEAR(std::remainder(yaw - psi, 2 * std::numbers::pi), 0, 1e-9) << psi;
  }
}

TEST(SignalKDelta, MaskSelectsPathsAndAnEmptySelectionSendsNothing) {
  const core::TelemetrySample s = test_fixture::TelemetrySampleWithEveryField();
  const core::TwinConfig c = Calm();
  const VesselInput in{"demo", "", s, c, 0};
  auto paths_of = [&](std::string_view pattern) {
    std::set<std::string> out;
    const std::string text = DeltaJson(in, MaskFor(pattern));
    if (text.empty()) return out;
    const json delta = json::parse(text);
    for (const json& v : delta["updates"][0]["values"]) out.insert(v["path"]);
    return out;
  };
  EXPECT_EQ(paths_of("*").size(), Paths().size());
  EXPECT_EQ(paths_of("navigation.headingTrue"), std::set<std::string>{"navigation.headingTrue"});
  EXPECT_EQ(paths_of("steering.*"),
            (std::set<std::string>{"steering.rudderAngle", "steering.rudderAngleTarget",
                                   "steering.autopilot.target.headingTrue"}));
  EXPECT_EQ(paths_of("steering"), paths_of("steering.*"));  // a branch selects its leaves
  EXPECT_EQ(
      paths_of("*.headingTrue"),
      (std::set<std::string>{"navigation.headingTrue", "steering.autopilot.target.headingTrue"}));
  EXPECT_EQ(paths_of("shiptwin.fins.*").size(), 3u);
  EXPECT_TRUE(paths_of("environment.depth.belowTransducer").empty());
  EXPECT_TRUE(paths_of("navigation.head").empty());  // a prefix that is not a branch
  EXPECT_EQ(DeltaJson(in, MaskFor("nothing.here")), "");
}

TEST(SignalKMeta, MetaDeltaAndFullModelCarryUnitsAndDescriptions) {
  const core::TelemetrySample s = test_fixture::TelemetrySampleWithEveryField();
  const core::TwinConfig c = Calm();
  const VesselInput in{"demo", "Demo ship", s, c, 0};
  const json m = json::parse(MetaDeltaJson(in));
  const json& u = m["updates"][0];
  EXPECT_EQ(u["values"][0]["path"], "");
  EXPECT_EQ(u["values"][0]["value"]["name"], "Demo ship");
  EXPECT_EQ(u["values"][0]["value"]["uuid"], VesselUrn("demo"));
  ASSERT_EQ(u["meta"].size(), Paths().size());
  for (size_t i = 0; i < Paths().size(); ++i) {
    EXPECT_EQ(u["meta"][i]["path"], Paths()[i].path);
    EXPECT_EQ(u["meta"][i]["value"]["description"], Paths()[i].description);
    EXPECT_EQ(u["meta"][i]["value"].value("units", ""), Paths()[i].units);
  }
  const json only = json::parse(MetaDeltaJson(in, MaskFor("shiptwin.sea.*")));
  EXPECT_EQ(only["updates"][0]["meta"].size(), 3u);

  const json v = VesselModel(in);
  EXPECT_EQ(v["name"], "Demo ship");
  EXPECT_EQ(v["uuid"], VesselUrn("demo"));
  const json& leaf = v["navigation"]["headingTrue"];
  EXPECT_EQ(leaf["meta"]["units"], "rad");
  EXPECT_EQ(leaf["$source"], "shiptwin");
  EXPECT_EQ(leaf["timestamp"], "1970-01-01T00:00:00.000Z");
  EXPECT_EQ(v["steering"]["autopilot"]["target"]["headingTrue"]["value"],
            PathValue(*PathIndex("steering.autopilot.target.headingTrue"), in));
  EXPECT_EQ(v["shiptwin"]["fins"]["force"]["meta"]["units"], "N");
  EXPECT_EQ(SourcesModel()["shiptwin"], Source());
}

TEST(SignalKDocuments, HelloAndDiscovery) {
  const json h = json::parse(HelloJson("demo", 0));
  EXPECT_EQ(h["name"], "shiptwin");
  EXPECT_EQ(h["version"], kVersion);
  EXPECT_EQ(h["self"], VesselContext("demo"));
  EXPECT_EQ(h["roles"], (json{"master", "main"}));
  EXPECT_EQ(h["timestamp"], "1970-01-01T00:00:00.000Z");
  const json d = Discovery("http", "ship.local:8080", "1.2.3");
  EXPECT_EQ(d["endpoints"]["v1"]["version"], kVersion);
  EXPECT_EQ(d["endpoints"]["v1"]["signalk-http"], "http://ship.local:8080/signalk/v1/api/");
  EXPECT_EQ(d["endpoints"]["v1"]["signalk-ws"], "ws://ship.local:8080/signalk/v1/stream");
  EXPECT_EQ(d["server"], (json{{"id", "shiptwin"}, {"version", "1.2.3"}}));
  const json s = Discovery("https", "[::1]:443", "1");
  EXPECT_EQ(s["endpoints"]["v1"]["signalk-ws"], "wss://[::1]:443/signalk/v1/stream");
}

TEST(SignalKGlob, MatchesLikeSignalKServerAndStaysBounded) {
  EXPECT_TRUE(GlobMatch("*", ""));
  EXPECT_TRUE(GlobMatch("*", "vessels.urn:mrn:signalk:uuid:x"));
  EXPECT_TRUE(GlobMatch("vessels.*", "vessels.urn:mrn:signalk:uuid:x"));
  EXPECT_FALSE(GlobMatch("vessels.*", "aircraft.x"));
  EXPECT_TRUE(GlobMatch("propulsion.*.oilTemperature", "propulsion.port.oilTemperature"));
  EXPECT_FALSE(GlobMatch("propulsion.*.oilTemperature", "propulsion.port.oilPressure"));
  EXPECT_TRUE(GlobMatch("a*b*c", "aXXbYYc"));
  EXPECT_FALSE(GlobMatch("a*b*c", "aXXbYY"));
  EXPECT_FALSE(GlobMatch("abc", "ab"));
  EXPECT_FALSE(GlobMatch("", "a"));
  // The classic exponential case for backtracking matchers: linear here.
  const std::string pattern = std::string(64, '*') + "a*a*a*a*a*a*a*a*b";
  const std::string text(4096, 'a');
  const auto t0 = std::chrono::steady_clock::now();
  EXPECT_FALSE(GlobMatch(pattern, text));
  EXPECT_LT(std::chrono::steady_clock::now() - t0, std::chrono::seconds(2));
}

TEST(SignalKMessages, KeepaliveSubscribeUnsubscribe) {
  auto keep = ParseClientMessage("{}");
  ASSERT_TRUE(keep.message);
  EXPECT_EQ(keep.message->kind, ClientMessage::Kind::kKeepalive);

  auto sub = ParseClientMessage(
      R"({"context":"vessels.self","subscribe":[{"path":"navigation.speedThroughWater",)"
      R"("period":1000,"format":"delta","policy":"ideal","minPeriod":200},)"
      R"({"path":"navigation.logTrip","period":10000},{"path":"*","policy":"fixed"},)"
      R"({"path":"a","policy":"instant","minPeriod":0}]})");
  ASSERT_TRUE(sub.message) << sub.error->message;
  EXPECT_EQ(sub.message->kind, ClientMessage::Kind::kSubscribe);
  EXPECT_EQ(sub.message->context, "vessels.self");
  ASSERT_EQ(sub.message->paths.size(), 4u);
  EXPECT_EQ(sub.message->paths[0].period_ms, 1000);
  EXPECT_EQ(sub.message->paths[0].min_period_ms, 200);
  EXPECT_EQ(sub.message->paths[0].policy, Policy::kIdeal);
  EXPECT_EQ(sub.message->paths[1].period_ms, 10000);
  EXPECT_FALSE(sub.message->paths[1].min_period_ms);
  EXPECT_EQ(sub.message->paths[2].policy, Policy::kFixed);
  EXPECT_EQ(sub.message->paths[3].min_period_ms, 0);
  EXPECT_EQ(sub.message->paths[3].policy, Policy::kInstant);

  auto no_context = ParseClientMessage(R"({"subscribe":[{"path":"*"}]})");
  ASSERT_TRUE(no_context.message);
  EXPECT_EQ(no_context.message->context, "vessels.self");

  auto unsub = ParseClientMessage(R"({"context":"*","unsubscribe":[{"path":"*"}]})");
  ASSERT_TRUE(unsub.message);
  EXPECT_EQ(unsub.message->kind, ClientMessage::Kind::kUnsubscribe);
  EXPECT_EQ(unsub.message->context, "*");
  EXPECT_EQ(unsub.message->paths[0].path, "*");
}

TEST(SignalKMessages, HostileAndUnsupportedMessagesAreAnsweredNotThrown) {
  struct Case {
    std::string text;
    int status;
  };
  std::vector<Case> cases = {
      {"", 400},
      {"not json", 400},
      {"[]", 400},
      {"42", 400},
      {"null", 400},
      {R"("subscribe")", 400},
      {R"({"hello":1})", 400},
      {R"({"subscribe":[{"path":"*"}],"unsubscribe":[{"path":"*"}]})", 400},
      {R"({"subscribe":[]})", 400},
      {R"({"subscribe":{}})", 400},
      {R"({"subscribe":"*"})", 400},
      {R"({"subscribe":[1]})", 400},
      {R"({"subscribe":[{}]})", 400},
      {R"({"subscribe":[{"path":""}]})", 400},
      {R"({"subscribe":[{"path":7}]})", 400},
      {R"({"subscribe":[{"path":"a\u0001b"}]})", 400},
      {R"({"subscribe":[{"path":")" + std::string(257, 'a') + R"("}]})", 400},
      {R"({"context":5,"subscribe":[{"path":"*"}]})", 400},
      {R"({"context":"","subscribe":[{"path":"*"}]})", 400},
      {R"({"subscribe":[{"path":"*","period":0}]})", 400},
      {R"({"subscribe":[{"path":"*","period":-5}]})", 400},
      {R"({"subscribe":[{"path":"*","period":1e308}]})", 400},
      {R"({"subscribe":[{"path":"*","period":"1000"}]})", 400},
      {R"({"subscribe":[{"path":"*","minPeriod":1}]})", 400},
      {R"({"subscribe":[{"path":"*","policy":"sometimes"}]})", 400},
      {R"({"subscribe":[{"path":"*","policy":1}]})", 400},
      {R"({"subscribe":[{"path":"*","format":"xml"}]})", 400},
      {R"({"subscribe":[{"path":"*","format":"full"}]})", 405},
      {R"({"requestId":"r1","put":{"path":"a","value":1}})", 405},
      {R"({"requestId":"r2","get":{"path":"a"}})", 405},
      {R"({"login":{"username":"a","password":"b"}})", 405},
      {R"({"updates":[]})", 405},
      {std::string(40, '[') + std::string(40, ']'), 400},  // nesting beyond the limit
      {R"({"a":1,"a":2})", 400},                           // duplicate keys
      {"{\"subscribe\":[{\"path\":\"\xff\"}]}", 400},      // invalid UTF-8
  };
  std::string many = R"({"subscribe":[)";
  for (size_t i = 0; i <= kMaxPathsPerMessage; ++i)
    many += std::string(i ? "," : "") + "{\"path\":\"*\"}";
  cases.push_back({many + "]}", 400});
  cases.push_back({std::string(kMaxMessageBytes + 1, ' '), 413});
  for (const Case& c : cases) {
    ParsedMessage p;
    ASSERT_NO_THROW(p = ParseClientMessage(c.text)) << c.text.substr(0, 80);
    ASSERT_TRUE(p.error) << c.text.substr(0, 80);
    EXPECT_EQ(p.error->status, c.status) << c.text.substr(0, 80);
    const json answer = json::parse(ErrorJson(*p.error));
    EXPECT_EQ(answer["state"], "COMPLETED");
    EXPECT_EQ(answer["statusCode"], c.status);
  }
  EXPECT_EQ(json::parse(ErrorJson(*ParseClientMessage(cases[28].text).error))["requestId"], "r1");
}

// A twin turned to starboard (a larger heading setpoint, calm sea): every exported angle and
// rate has the specification's sign. Rudder to starboard is the model's negative delta.
TEST(SignalKSigns, TurnToStarboardExportsStarboardSigns) {
  for (double setpoint_deg : {10.0, 30.0, 60.0}) {
    core::TwinConfig config = Calm();
    config.heading_setpoint_rad = 0;
    core::Twin twin(config);
    twin.SetHeadingSetpoint(DegToRad(setpoint_deg));
    bool rudder_starboard = false, turning_starboard = false;
    double first_lon = 0;
    core::TelemetrySample s;
    const int ticks = static_cast<int>(8 * config.control_hz);  // 8 s
    for (int i = 0; i < ticks; ++i) {
      twin.Step();
      s = twin.Telemetry();
      if (i == 0) first_lon = s.lon_rad;
      const VesselInput in{"demo", "", s, config, 0};
      const double rudder = PathValue(*PathIndex("steering.rudderAngle"), in).get<double>();
      const double target = PathValue(*PathIndex("steering.rudderAngleTarget"), in).get<double>();
      const double rot = PathValue(*PathIndex("navigation.rateOfTurn"), in).get<double>();
      EXPECT_DOUBLE_EQ(rudder, -s.delta_rad);
      EXPECT_DOUBLE_EQ(target, -s.delta_cmd_rad);
      // rateOfTurn is the model's psi_dot: r cos(phi) in the paper's kinematics (the default),
      // of r's sign (cos(phi) > 0 at any roll the model survives).
      EXPECT_NEAR(rot, s.r_rad_s * std::cos(s.phi_rad), 1e-12) << i;
      EXPECT_TRUE(rot == 0 || (rot > 0) == (s.r_rad_s > 0)) << i;
      rudder_starboard = rudder_starboard || rudder > 0.01;
      turning_starboard = turning_starboard || rot > 1e-3;
    }
    EXPECT_TRUE(rudder_starboard) << setpoint_deg;
    EXPECT_TRUE(turning_starboard) << setpoint_deg;
    const VesselInput in{"demo", "", s, config, 0};
    const double heading = PathValue(*PathIndex("navigation.headingTrue"), in).get<double>();
    const json attitude = PathValue(*PathIndex("navigation.attitude"), in);
    EXPECT_GT(heading, 0.0) << setpoint_deg;
    EXPECT_LT(heading, DegToRad(setpoint_deg) * 1.5) << setpoint_deg;
    EXPECT_NEAR(attitude["yaw"].get<double>(), heading, 1e-12);   // in (0, pi): to starboard
    EXPECT_DOUBLE_EQ(attitude["roll"].get<double>(), s.phi_rad);  // + = list to starboard
    EXPECT_NEAR(PathValue(*PathIndex("steering.autopilot.target.headingTrue"), in).get<double>(),
                DegToRad(setpoint_deg), 1e-12);
    // Heading east of north: the course over ground is to starboard too, and the ship moves
    // east (longitude grows).
    const double cog = PathValue(*PathIndex("navigation.courseOverGroundTrue"), in).get<double>();
    EXPECT_GT(cog, 0.0) << setpoint_deg;
    EXPECT_LT(cog, std::numbers::pi) << setpoint_deg;
    EXPECT_GT(s.lon_rad, first_lon) << setpoint_deg;
    EXPECT_GT(PathValue(*PathIndex("navigation.speedThroughWater"), in).get<double>(), 0);
  }
}

}  // namespace
}  // namespace shiptwin::api::signalk
