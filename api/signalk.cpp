#include "api/signalk.h"

#include <cmath>
#include <cstdio>
#include <cstring>
#include <numbers>

#include "api/json_body.h"
#include "api/json_text.h"
#include "core/waves.h"

namespace shiptwin::api::signalk {

using nlohmann::json;

namespace {

constexpr double kTwoPi = 2 * std::numbers::pi;
constexpr double kRadToDeg = 180.0 / std::numbers::pi;

uint32_t Rotl(uint32_t x, int n) { return (x << n) | (x >> (32 - n)); }

// [0, 2 pi).
double Wrap2Pi(double a) {
  if (!std::isfinite(a)) return a;
  double w = std::fmod(a, kTwoPi);
  if (w < 0) w += kTwoPi;
  return w >= kTwoPi ? 0.0 : w;
}

// [-pi, pi).
double WrapPi(double a) {
  const double w = Wrap2Pi(a + std::numbers::pi);
  return std::isfinite(w) ? w - std::numbers::pi : w;
}

double SignificantWaveHeight(const core::SeaConfig& sea) {
  return sea.custom ? sea.hs_m : core::SeaStatePresetFor(sea.sea_state).hs_m;
}
double MeanPeriod(const core::SeaConfig& sea) {
  return sea.custom ? sea.t1_s : core::SeaStatePresetFor(sea.sea_state).t1_s;
}

// A leaf's value: a number, an object of up to three numbers, or a string.
struct Value {
  enum class Kind { kNumber, kObject, kText } kind = Kind::kNumber;
  double number = 0;
  std::array<std::pair<std::string_view, double>, 3> members{};
  size_t member_count = 0;
  std::string_view text;
};

Value Number(double x) {
  Value v;
  v.number = x;
  return v;
}

using Getter = Value (*)(const VesselInput&);

struct Row {
  PathInfo info;
  Getter get;
};

// The path table: every delta, meta delta and full-model leaf is derived from it.
const std::vector<Row>& Table() {
  static const std::vector<Row> rows = {
      {{"navigation.headingTrue", "rad",
        "True heading: the model's heading psi wrapped to [0, 2 pi), clockwise from north"},
       [](const VesselInput& in) { return Number(Wrap2Pi(in.sample.psi_rad)); }},
      {{"navigation.rateOfTurn", "rad/s",
        "Rate of turn, +ve is change to starboard: the model's psi_dot (r cos(phi) in the "
        "paper's kinematics, r in MSS's)"},
       [](const VesselInput& in) { return Number(in.sample.rot_rad_s); }},
      {{"navigation.attitude", "rad",
        "Attitude: roll = phi (+ve is list to starboard), yaw = psi wrapped to [-pi, pi) (+ve "
        "to starboard of north); pitch is not sent (the model has no pitch)"},
       [](const VesselInput& in) {
         Value v;
         v.kind = Value::Kind::kObject;
         v.members[0] = {"roll", in.sample.phi_rad};
         v.members[1] = {"yaw", WrapPi(in.sample.psi_rad)};
         v.member_count = 2;
         return v;
       }},
      {{"navigation.position", "deg",
        "Dead-reckoned position (WGS84), latitude and longitude in degrees (+ve north, east)"},
       [](const VesselInput& in) {
         Value v;
         v.kind = Value::Kind::kObject;
         v.members[0] = {"latitude", in.sample.lat_rad * kRadToDeg};
         v.members[1] = {"longitude", in.sample.lon_rad * kRadToDeg};
         v.member_count = 2;
         return v;
       }},
      {{"navigation.courseOverGroundTrue", "rad",
        "Course over ground (true), [0, 2 pi) clockwise from north"},
       [](const VesselInput& in) { return Number(Wrap2Pi(in.sample.cog_rad)); }},
      {{"navigation.speedOverGround", "m/s", "Speed over ground (forward speed and sway)"},
       [](const VesselInput& in) { return Number(in.sample.sog_mps); }},
      {{"navigation.speedThroughWater", "m/s", "Speed through the water: the forward speed U"},
       [](const VesselInput& in) { return Number(in.sample.u_mps); }},
      {{"steering.rudderAngle", "rad",
        "Rudder angle, +ve is rudder to starboard (turns the ship to starboard): -delta"},
       [](const VesselInput& in) { return Number(-in.sample.delta_rad); }},
      {{"steering.rudderAngleTarget", "rad",
        "Commanded rudder angle, +ve is rudder to starboard: -delta_cmd"},
       [](const VesselInput& in) { return Number(-in.sample.delta_cmd_rad); }},
      {{"steering.autopilot.target.headingTrue", "rad",
        "Heading autopilot setpoint psi_d wrapped to [0, 2 pi)"},
       [](const VesselInput& in) { return Number(Wrap2Pi(in.sample.psi_d_rad)); }},
      {{"shiptwin.rollRate", "rad/s", "Roll rate p, +ve rolls the starboard side down"},
       [](const VesselInput& in) { return Number(in.sample.p_rad_s); }},
      {{"shiptwin.swayVelocity", "m/s", "Sway velocity v, +ve to starboard"},
       [](const VesselInput& in) { return Number(in.sample.v_mps); }},
      {{"shiptwin.fins.force", "N", "Fin roll-stabiliser force, +ve rolls the ship to starboard"},
       [](const VesselInput& in) { return Number(in.sample.fin_force_n); }},
      {{"shiptwin.fins.forceTarget", "N", "Commanded fin force, same sign as shiptwin.fins.force"},
       [](const VesselInput& in) { return Number(in.sample.fin_force_cmd_n); }},
      {{"shiptwin.fins.angle", "rad",
        "Fin angle (fin force / K_fin(U)), same sign as shiptwin.fins.force"},
       [](const VesselInput& in) { return Number(in.sample.fin_angle_rad); }},
      {{"shiptwin.rollReduction", "ratio",
        "Roll reduction over the metrics window against the uncontrolled shadow plant (1 = all "
        "roll removed, 0 = none, negative = worse)"},
       [](const VesselInput& in) { return Number(in.sample.rsr_roll_pct / 100.0); }},
      {{"shiptwin.rollRateReduction", "ratio",
        "Roll-rate reduction over the metrics window, as shiptwin.rollReduction"},
       [](const VesselInput& in) { return Number(in.sample.rsr_roll_rate_pct / 100.0); }},
      {{"shiptwin.uncontrolledRoll", "rad",
        "Roll of the uncontrolled shadow plant in the same sea, +ve is list to starboard"},
       [](const VesselInput& in) { return Number(in.sample.phi_shadow_rad); }},
      {{"shiptwin.sea.significantWaveHeight", "m", "Significant wave height Hs of the sea"},
       [](const VesselInput& in) { return Number(SignificantWaveHeight(in.config.sea)); }},
      {{"shiptwin.sea.meanPeriod", "s", "Mean wave period T1 of the sea"},
       [](const VesselInput& in) { return Number(MeanPeriod(in.config.sea)); }},
      {{"shiptwin.sea.encounterAngle", "rad", "Wave encounter angle: 0 following, pi head seas"},
       [](const VesselInput& in) { return Number(in.config.sea.encounter_angle_rad); }},
      {{"shiptwin.simulationTime", "s", "Simulated time since the twin's last reset"},
       [](const VesselInput& in) { return Number(in.sample.t_s); }},
      {{"shiptwin.status", "", "Twin status: running, paused or faulted"},
       [](const VesselInput& in) {
         Value v;
         v.kind = Value::Kind::kText;
         v.text = core::kTwinStatusNames[static_cast<size_t>(in.sample.status)];
         return v;
       }},
  };
  return rows;
}

void AppendValue(std::string& out, const Value& v) {
  switch (v.kind) {
    case Value::Kind::kNumber:
      AppendJsonNumber(out, v.number);
      return;
    case Value::Kind::kText:
      AppendJsonString(out, v.text);
      return;
    case Value::Kind::kObject:
      out += '{';
      for (size_t i = 0; i < v.member_count; ++i) {
        if (i > 0) out += ',';
        AppendJsonKey(out, v.members[i].first);
        AppendJsonNumber(out, v.members[i].second);
      }
      out += '}';
      return;
  }
}

json ToJson(const Value& v) {
  auto number = [](double x) { return std::isfinite(x) ? json(x) : json(nullptr); };
  switch (v.kind) {
    case Value::Kind::kNumber:
      return number(v.number);
    case Value::Kind::kText:
      return std::string(v.text);
    case Value::Kind::kObject: {
      json o = json::object();
      for (size_t i = 0; i < v.member_count; ++i) {
        o[std::string(v.members[i].first)] = number(v.members[i].second);
      }
      return o;
    }
  }
  return nullptr;
}

bool Selected(const PathMask& mask, size_t i) {
  return mask.empty() || (i < mask.size() && mask[i]);
}

json Meta(const PathInfo& p) {
  json m = {{"description", std::string(p.description)}};
  if (!p.units.empty()) m["units"] = std::string(p.units);
  return m;
}

void AppendHead(std::string& out, const VesselInput& in) {
  out += "{\"context\":";
  AppendJsonString(out, VesselContext(in.twin_id));
  out += ",\"updates\":[{\"source\":";
  AppendJsonValue(out, Source());
  out += ",\"timestamp\":";
  AppendJsonString(out, Timestamp(in.wall_unix_ns));
}

}  // namespace

const std::array<uint8_t, 16> kTwinNamespace = {0xa1, 0xf0, 0xc4, 0xd2, 0x5e, 0x3b, 0x4c, 0x7a,
                                                0x9b, 0x1d, 0x2f, 0x6e, 0x8a, 0x0c, 0x3d, 0x57};

// FIPS 180-4 §6.1: 512-bit blocks, message padded with 0x80, zeros and the 64-bit big-endian
// bit length; 80 rounds over the message schedule W.
std::array<uint8_t, 20> Sha1(std::string_view data) {
  uint32_t h[5] = {0x67452301u, 0xEFCDAB89u, 0x98BADCFEu, 0x10325476u, 0xC3D2E1F0u};
  std::string msg(data);
  const uint64_t bits = static_cast<uint64_t>(data.size()) * 8;
  msg += static_cast<char>(0x80);
  while (msg.size() % 64 != 56) msg += '\0';
  for (int i = 7; i >= 0; --i) msg += static_cast<char>((bits >> (8 * i)) & 0xff);
  for (size_t block = 0; block < msg.size(); block += 64) {
    uint32_t w[80];
    for (int t = 0; t < 16; ++t) {
      const auto* p = reinterpret_cast<const unsigned char*>(msg.data() + block + 4 * t);
      w[t] = (uint32_t{p[0]} << 24) | (uint32_t{p[1]} << 16) | (uint32_t{p[2]} << 8) | p[3];
    }
    for (int t = 16; t < 80; ++t) w[t] = Rotl(w[t - 3] ^ w[t - 8] ^ w[t - 14] ^ w[t - 16], 1);
    uint32_t a = h[0], b = h[1], c = h[2], d = h[3], e = h[4];
    for (int t = 0; t < 80; ++t) {
      uint32_t f, k;
      if (t < 20) {
        f = (b & c) | (~b & d);
        k = 0x5A827999u;
      } else if (t < 40) {
        f = b ^ c ^ d;
        k = 0x6ED9EBA1u;
      } else if (t < 60) {
        f = (b & c) | (b & d) | (c & d);
        k = 0x8F1BBCDCu;
      } else {
        f = b ^ c ^ d;
        k = 0xCA62C1D6u;
      }
      const uint32_t temp = Rotl(a, 5) + f + e + k + w[t];
      e = d;
      d = c;
      c = Rotl(b, 30);
      b = a;
      a = temp;
    }
    h[0] += a;
    h[1] += b;
    h[2] += c;
    h[3] += d;
    h[4] += e;
  }
  std::array<uint8_t, 20> out{};
  for (int i = 0; i < 5; ++i) {
    for (int j = 0; j < 4; ++j) out[4 * i + j] = static_cast<uint8_t>(h[i] >> (24 - 8 * j));
  }
  return out;
}

std::string UuidV5(const std::array<uint8_t, 16>& name_space, std::string_view name) {
  std::string input(reinterpret_cast<const char*>(name_space.data()), name_space.size());
  input.append(name);
  std::array<uint8_t, 20> hash = Sha1(input);
  hash[6] = static_cast<uint8_t>((hash[6] & 0x0f) | 0x50);  // version 5
  hash[8] = static_cast<uint8_t>((hash[8] & 0x3f) | 0x80);  // variant 10
  static constexpr char kHex[] = "0123456789abcdef";
  std::string out;
  out.reserve(36);
  for (int i = 0; i < 16; ++i) {
    if (i == 4 || i == 6 || i == 8 || i == 10) out += '-';
    out += kHex[hash[i] >> 4];
    out += kHex[hash[i] & 0x0f];
  }
  return out;
}

std::string VesselUrn(std::string_view twin_id) {
  return "urn:mrn:signalk:uuid:" + UuidV5(kTwinNamespace, twin_id);
}

std::string VesselContext(std::string_view twin_id) { return "vessels." + VesselUrn(twin_id); }

std::string Timestamp(int64_t unix_ns) {
  // Floor to milliseconds, then days since the epoch to a civil date (H. Hinnant's
  // civil_from_days, proleptic Gregorian).
  int64_t ms = unix_ns / 1'000'000;
  if (unix_ns % 1'000'000 < 0) --ms;
  int64_t days = ms / 86'400'000;
  int64_t ms_of_day = ms % 86'400'000;
  if (ms_of_day < 0) {
    ms_of_day += 86'400'000;
    --days;
  }
  const int64_t z = days + 719468;
  const int64_t era = (z >= 0 ? z : z - 146096) / 146097;
  const int64_t doe = z - era * 146097;
  const int64_t yoe = (doe - doe / 1460 + doe / 36524 - doe / 146096) / 365;
  const int64_t doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
  const int64_t mp = (5 * doy + 2) / 153;
  const int64_t day = doy - (153 * mp + 2) / 5 + 1;
  const int64_t month = mp < 10 ? mp + 3 : mp - 9;
  const int64_t year = yoe + era * 400 + (month <= 2 ? 1 : 0);
  char buf[40];
  std::snprintf(buf, sizeof buf, "%04lld-%02lld-%02lldT%02lld:%02lld:%02lld.%03lldZ",
                static_cast<long long>(year), static_cast<long long>(month),
                static_cast<long long>(day), static_cast<long long>(ms_of_day / 3'600'000),
                static_cast<long long>(ms_of_day / 60'000 % 60),
                static_cast<long long>(ms_of_day / 1000 % 60),
                static_cast<long long>(ms_of_day % 1000));
  return buf;
}

std::span<const PathInfo> Paths() {
  static const std::vector<PathInfo> infos = [] {
    std::vector<PathInfo> v;
    for (const Row& r : Table()) v.push_back(r.info);
    return v;
  }();
  return infos;
}

std::optional<size_t> PathIndex(std::string_view path) {
  const auto paths = Paths();
  for (size_t i = 0; i < paths.size(); ++i) {
    if (paths[i].path == path) return i;
  }
  return std::nullopt;
}

json PathValue(size_t index, const VesselInput& in) { return ToJson(Table()[index].get(in)); }

json Source() { return {{"label", std::string(kServerId)}, {"type", "simulator"}}; }

json SourcesModel() { return {{std::string(kServerId), Source()}}; }

std::string DeltaJson(const VesselInput& in, const PathMask& mask) {
  const auto& table = Table();
  std::string out;
  out.reserve(1400);
  AppendHead(out, in);
  out += ",\"values\":[";
  bool any = false;
  for (size_t i = 0; i < table.size(); ++i) {
    if (!Selected(mask, i)) continue;
    if (any) out += ',';
    any = true;
    out += "{\"path\":";
    AppendJsonString(out, table[i].info.path);
    out += ",\"value\":";
    AppendValue(out, table[i].get(in));
    out += '}';
  }
  if (!any) return {};
  out += "]}]}";
  return out;
}

std::string MetaDeltaJson(const VesselInput& in, const PathMask& mask) {
  const auto& table = Table();
  std::string out;
  AppendHead(out, in);
  out += ",\"values\":[{\"path\":\"\",\"value\":";
  AppendJsonValue(out, json{{"name", std::string(in.name)}, {"uuid", VesselUrn(in.twin_id)}});
  out += "}],\"meta\":[";
  bool any = false;
  for (size_t i = 0; i < table.size(); ++i) {
    if (!Selected(mask, i)) continue;
    if (any) out += ',';
    any = true;
    out += "{\"path\":";
    AppendJsonString(out, table[i].info.path);
    out += ",\"value\":";
    AppendJsonValue(out, Meta(table[i].info));
    out += '}';
  }
  out += "]}]}";
  return out;
}

json VesselModel(const VesselInput& in) {
  json vessel = {{"uuid", VesselUrn(in.twin_id)}, {"name", std::string(in.name)}};
  const std::string stamp = Timestamp(in.wall_unix_ns);
  for (const Row& r : Table()) {
    json* node = &vessel;
    std::string_view rest = r.info.path;
    while (true) {
      const size_t dot = rest.find('.');
      json& child = (*node)[std::string(rest.substr(0, dot))];
      node = &child;
      if (dot == std::string_view::npos) break;
      rest.remove_prefix(dot + 1);
    }
    *node = {{"value", ToJson(r.get(in))},
             {"$source", std::string(kServerId)},
             {"timestamp", stamp},
             {"meta", Meta(r.info)}};
  }
  return vessel;
}

std::string HelloJson(std::string_view self_twin_id, int64_t wall_unix_ns) {
  return JsonText(json{{"name", std::string(kServerId)},
                       {"version", std::string(kVersion)},
                       {"timestamp", Timestamp(wall_unix_ns)},
                       {"self", VesselContext(self_twin_id)},
                       {"roles", {"master", "main"}}});
}

json Discovery(std::string_view scheme, std::string_view host, std::string_view server_version) {
  const std::string ws = scheme == "https" ? "wss" : "ws";
  const std::string h(host);
  return {{"endpoints",
           {{"v1",
             {{"version", std::string(kVersion)},
              {"signalk-http", std::string(scheme) + "://" + h + "/signalk/v1/api/"},
              {"signalk-ws", ws + "://" + h + "/signalk/v1/stream"}}}}},
          {"server", {{"id", std::string(kServerId)}, {"version", std::string(server_version)}}}};
}

bool GlobMatch(std::string_view pattern, std::string_view text) {
  // Greedy with one backtrack point (the last `*`): O(|pattern| x |text|) at worst.
  size_t p = 0, t = 0, star = std::string_view::npos, mark = 0;
  while (t < text.size()) {
    if (p < pattern.size() && pattern[p] != '*' && pattern[p] == text[t]) {
      ++p;
      ++t;
    } else if (p < pattern.size() && pattern[p] == '*') {
      star = p++;
      mark = t;
    } else if (star != std::string_view::npos) {
      p = star + 1;
      t = ++mark;
    } else {
      return false;
    }
  }
  while (p < pattern.size() && pattern[p] == '*') ++p;
  return p == pattern.size();
}

PathMask MaskFor(std::string_view path_pattern) {
  const auto paths = Paths();
  PathMask mask(paths.size(), false);
  for (size_t i = 0; i < paths.size(); ++i) {
    const std::string_view path = paths[i].path;
    // A pattern also selects the leaves under a branch it names (navigation -> navigation.*).
    const bool branch = path.size() > path_pattern.size() && path[path_pattern.size()] == '.' &&
                        GlobMatch(path_pattern, path.substr(0, path_pattern.size()));
    mask[i] = GlobMatch(path_pattern, path) || branch;
  }
  return mask;
}

std::string ErrorJson(const ClientError& error) {
  json out = json::object();
  if (!error.request_id.empty()) out["requestId"] = error.request_id;
  out["state"] = "COMPLETED";
  out["statusCode"] = error.status;
  out["message"] = error.message;
  return JsonText(out);
}

namespace {

ParsedMessage Fail(int status, std::string message, std::string request_id = {}) {
  ParsedMessage out;
  out.error = ClientError{status, std::move(message), std::move(request_id)};
  return out;
}

// A period field: a number of ms in [kMinPeriodMs, kMaxPeriodMs]; 0 is "none" for minPeriod.
std::optional<std::string> ReadPeriod(const json& entry, const char* name, bool zero_ok,
                                      std::optional<double>& out) {
  auto it = entry.find(name);
  if (it == entry.end()) return std::nullopt;
  if (!it->is_number()) return std::string(name) + " must be a number of milliseconds";
  const double v = it->get<double>();
  if (zero_ok && v == 0) {
    out = 0.0;
    return std::nullopt;
  }
  if (!(v >= kMinPeriodMs && v <= kMaxPeriodMs)) {
    return std::string(name) + " must be within [" + std::to_string(int(kMinPeriodMs)) + ", " +
           std::to_string(int(kMaxPeriodMs)) + "] ms";
  }
  out = v;
  return std::nullopt;
}

std::optional<std::string> ReadPattern(const json& v, const char* what, std::string& out) {
  if (!v.is_string()) return std::string(what) + " must be a string";
  const auto& s = v.get_ref<const std::string&>();
  if (s.empty() || s.size() > kMaxPatternBytes) {
    return std::string(what) + " must be 1-" + std::to_string(kMaxPatternBytes) + " bytes";
  }
  for (unsigned char c : s) {
    if (c < 0x20 || c == 0x7f) return std::string(what) + " holds a control character";
  }
  out = s;
  return std::nullopt;
}

}  // namespace

ParsedMessage ParseClientMessage(std::string_view text) {
  if (text.size() > kMaxMessageBytes) {
    return Fail(413, "a message is at most " + std::to_string(kMaxMessageBytes) + " bytes");
  }
  JsonBodyLimits limits;
  limits.max_bytes = kMaxMessageBytes;
  limits.max_depth = 6;
  limits.max_array_length = kMaxPathsPerMessage;
  Result<json> parsed = ParseJsonBody(text, limits);
  if (!parsed.ok()) return Fail(400, "malformed message: " + parsed.problem().detail);
  const json& msg = parsed.value();
  if (!msg.is_object()) return Fail(400, "a message is a JSON object");
  std::string request_id;
  if (auto it = msg.find("requestId"); it != msg.end() && it->is_string()) {
    request_id = it->get<std::string>().substr(0, kMaxPatternBytes);
  }
  for (const char* request : {"get", "put", "list", "login", "accessRequest", "delete"}) {
    if (msg.contains(request)) {
      return Fail(405, std::string("'") + request + "' requests are not supported by this server",
                  request_id);
    }
  }
  if (msg.contains("updates")) {
    return Fail(405, "this server does not accept deltas from clients", request_id);
  }
  const bool sub = msg.contains("subscribe"), unsub = msg.contains("unsubscribe");
  if (!sub && !unsub) {
    if (msg.empty()) return ParsedMessage{ClientMessage{}, std::nullopt};
    return Fail(400, "unknown message: expected subscribe, unsubscribe or {} (keepalive)",
                request_id);
  }
  if (sub && unsub) return Fail(400, "subscribe and unsubscribe in one message", request_id);
  ClientMessage out;
  out.kind = sub ? ClientMessage::Kind::kSubscribe : ClientMessage::Kind::kUnsubscribe;
  out.context = "vessels.self";
  if (auto it = msg.find("context"); it != msg.end()) {
    if (auto e = ReadPattern(*it, "context", out.context)) return Fail(400, *e, request_id);
  }
  const json& list = msg.at(sub ? "subscribe" : "unsubscribe");
  if (!list.is_array() || list.empty()) {
    return Fail(400,
                std::string(sub ? "subscribe" : "unsubscribe") +
                    " must be a non-empty array of {path, ...}",
                request_id);
  }
  for (size_t i = 0; i < list.size(); ++i) {
    const json& entry = list[i];
    const std::string at = (sub ? "subscribe[" : "unsubscribe[") + std::to_string(i) + "]";
    if (!entry.is_object()) return Fail(400, at + " must be an object", request_id);
    PathSubscription p;
    if (auto it = entry.find("path"); it != entry.end()) {
      if (auto e = ReadPattern(*it, "path", p.path)) return Fail(400, at + ": " + *e, request_id);
    } else {
      return Fail(400, at + ": path is required", request_id);
    }
    if (sub) {
      if (auto e = ReadPeriod(entry, "period", false, p.period_ms)) {
        return Fail(400, at + ": " + *e, request_id);
      }
      if (auto e = ReadPeriod(entry, "minPeriod", true, p.min_period_ms)) {
        return Fail(400, at + ": " + *e, request_id);
      }
      if (auto it = entry.find("format"); it != entry.end()) {
        if (!it->is_string()) return Fail(400, at + ": format must be a string", request_id);
        if (*it == "full") return Fail(405, at + ": format 'full' is not supported", request_id);
        if (*it != "delta") return Fail(400, at + ": format is delta or full", request_id);
      }
      if (auto it = entry.find("policy"); it != entry.end()) {
        if (*it == "instant") {
          p.policy = Policy::kInstant;
        } else if (*it == "ideal") {
          p.policy = Policy::kIdeal;
        } else if (*it == "fixed") {
          p.policy = Policy::kFixed;
        } else {
          return Fail(400, at + ": policy is instant, ideal or fixed", request_id);
        }
      }
    }
    out.paths.push_back(std::move(p));
  }
  return ParsedMessage{std::move(out), std::nullopt};
}

}  // namespace shiptwin::api::signalk
