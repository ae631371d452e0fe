// Writes the fuzz targets' seed corpora and dictionaries into <tests/fuzz> (the output is
// committed; rerun after a wire change):
//   corpus/http_request/  valid requests for every route, the hostile table's bodies and
//                         queries as requests (tests/unit/api/hostile_inputs.cpp), path tricks
//   corpus/client_op/     valid client messages and the table's WebSocket rows
//   corpus/measurements/  measurement bodies (JSON, CSV, NMEA 0183, Signal K deltas): valid
//                         ones, what api/nmea.cpp and api/signalk.cpp send, and the hostile
//                         table's measurement rows
//   corpus/snapshot/      valid snapshot files (RK4, CVODE, paused, faulted, follows_heading,
//                         mid-bumpless, extras), damaged ones, and single record payloads;
//                         the golden schema-1 file (tests/fixtures/state) and its payloads
//   <target>.dict         field names, enum values, routes, markers
// Deterministic: the same source writes the same files.
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <functional>
#include <iterator>
#include <set>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "api/config_schema.h"
#include "api/measurements.h"
#include "api/nmea.h"
#include "api/routes.h"
#include "api/signalk.h"
#include "api/snapshot.h"
#include "api/twin_codec.h"
#include "tests/unit/api/hostile_inputs.h"

namespace {

namespace fs = std::filesystem;
using nlohmann::json;
using namespace shiptwin;

constexpr size_t kMaxSeedBytes = 4096;  // larger rows only once (413 and long keys)

std::string Slug(const std::string& name) {
  std::string s;
  for (char c : name) {
    const bool ok = (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9');
    if (ok) {
      s.push_back(c);
    } else if (!s.empty() && s.back() != '-') {
      s.push_back('-');
    }
    if (s.size() >= 60) break;
  }
  while (!s.empty() && s.back() == '-') s.pop_back();
  return s;
}

class Dir {
 public:
  explicit Dir(fs::path path) : path_(std::move(path)) {
    fs::remove_all(path_);
    fs::create_directories(path_);
  }
  void Write(const std::string& name, const std::string& bytes) {
    char prefix[8];
    std::snprintf(prefix, sizeof prefix, "%03d-", count_++);
    std::ofstream(path_ / (prefix + Slug(name)), std::ios::binary) << bytes;
  }
  int count() const { return count_; }

 private:
  fs::path path_;
  int count_ = 0;
};

std::string Request(const std::string& method, const std::string& target,
                    const std::string& body = "", const std::string& type = "application/json",
                    const std::string& extra_headers = "") {
  std::string r = method + " " + target + " HTTP/1.1\r\nHost: 127.0.0.1\r\n";
  if (!body.empty()) r += "Content-Type: " + type + "\r\n";
  r += extra_headers + "\r\n";
  return r + body;
}

void HttpCorpus(const fs::path& root) {
  Dir d(root / "corpus" / "http_request");
  using api::RouteId;
  using api::hostile::PathFor;
  // One valid request per route.
  for (const api::Route& r : api::Routes()) {
    const std::string path = PathFor(r.id, "a");
    std::string body;
    switch (r.id) {
      case RouteId::kCreateTwin:
        body = R"({"name": "seed", "sea": {"sea_state": 3}, "seed": 5})";
        break;
      case RouteId::kPutTwin:
        body = R"({"speed_mps": 8, "controller": {"mode": "baseline"}})";
        break;
      case RouteId::kPatchTwin:
        body = R"({"name": "renamed", "time_scale": 2, "telemetry_hz": 5})";
        break;
      case RouteId::kSetHeading:
        body = R"({"setpoint_deg": 25})";
        break;
      case RouteId::kSetSeaState:
        body = R"({"hs_m": 3, "t1_s": 8, "encounter_mode": "follows_heading"})";
        break;
      case RouteId::kSetController:
        body = R"({"mode": "vsc", "vsc": {"k_roll_rad_s2": 0.3}})";
        break;
      case RouteId::kForkTwin:
        body = R"({"id": "b", "changes": {"heading": {"setpoint_deg": 5}}})";
        break;
      case RouteId::kForecastTwin:
        body = R"({"horizon_s": 1, "include_trajectory": true, "output_interval_s": 0.2})";
        break;
      default:
        break;
    }
    const std::string type =
        r.request_content_types.empty() ? "" : std::string(r.request_content_types.front());
    d.Write(std::string("ok ") + std::string(r.operation_id),
            Request(api::ToString(r.method), path, body, type));
  }
  d.Write("ok put new", Request("PUT", "/api/v1/twins/new-twin", "{}"));
  d.Write("ok x-twin-id",
          Request("POST", "/api/v1/twins", "{}", "application/json", "X-Twin-Id: chosen-1\r\n"));
  d.Write("ok telemetry csv", Request("GET", "/api/v1/twins/a/telemetry?last_s=1&format=csv"));
  d.Write("ok telemetry accept",
          Request("GET", "/api/v1/twins/a/telemetry", "", "", "Accept: text/csv\r\n"));
  d.Write("ok list paged", Request("GET", "/api/v1/twins?limit=1&cursor=a"));
  d.Write("ok stream query", Request("GET", "/api/v1/twins/a/stream?hz=2&since_seq=1"));
  d.Write("ok resume faulted", Request("POST", "/api/v1/twins/f/resume"));
  d.Write("ok reset faulted", Request("POST", "/api/v1/twins/f/reset"));
  d.Write("ok static", Request("GET", "/"));
  d.Write("ok static js", Request("GET", "/js/app.js"));
  // Requests the router must refuse whatever the body.
  for (const std::string& t : std::vector<std::string>{
           "/../../etc/passwd", "/%2e%2e/%2e%2e/etc/passwd", "/js/..%2f..%2fx", "/js\\..\\x",
           "//etc/passwd", "/api/v1/twins/a/", "/api/v1/twins/A", "/api/v1/twins/a%2Fb/heading",
           "/api/v1/twins/" + std::string(40, 'a'), "/api/v1/twins?limit=1&limit=2",
           "/api/v1/twins?%zz", "/api", "/api/v2/twins", "/index.html%00.js"}) {
    d.Write(std::string("trick ") + t, Request("GET", t));
  }
  d.Write("bad x-twin-id",
          Request("POST", "/api/v1/twins", "{}", "application/json", "X-Twin-Id: ../../x\r\n"));
  d.Write("unknown method", Request("BREW", "/api/v1/twins"));
  d.Write("delete collection", Request("DELETE", "/api/v1/twins"));
  d.Write("wrong content type",
          Request("PUT", "/api/v1/twins/a/heading", R"({"setpoint_deg": 1})", "text/plain"));
  d.Write("merge patch type on heading",
          Request("PUT", "/api/v1/twins/a/heading", R"({"setpoint_deg": 1})",
                  "application/merge-patch+json"));
  // The hostile table, as requests.
  std::set<std::string> big_kinds;
  for (const api::hostile::Input& in : api::hostile::Inputs()) {
    if (in.target == api::hostile::Target::kClientOp) continue;
    if (in.text.size() > kMaxSeedBytes) {
      const std::string kind = in.name.substr(in.name.find(':') + 1);
      if (!big_kinds.insert(kind).second) continue;
    }
    const api::Route& r = api::RouteFor(in.route);
    const std::string path = PathFor(in.route, "a");
    if (in.target == api::hostile::Target::kQuery) {
      d.Write(in.name, Request("GET", path + "?" + in.text));
    } else {
      const std::string type =
          r.request_content_types.empty() ? "" : std::string(r.request_content_types.front());
      d.Write(in.name, Request(api::ToString(r.method), path, in.text, type));
    }
  }
  // The edge's head rules: transfer codings (case, whitespace, lists, obs-fold, repeats, with
  // Content-Length, HTTP/1.0) and Host shapes (IPv6 forms, ports, case, repeats, none).
  auto raw = [](const std::string& version, const std::string& headers,
                const std::string& body = "") {
    return "POST /api/v1/twins " + version + "\r\nContent-Type: application/json\r\n" + headers +
           "\r\n" + body;
  };
  const std::string chunk = "2\r\n{}\r\n0\r\n\r\n";
  for (const std::string& te :
       {"chunked", "CHUNKED", " chunked\t", "gzip", "identity", "x-foo", "gzip, chunked",
        "chunked, identity", "chunked, chunked", "chunked;q=1", ", chunked", "gzip\r\n chunked",
        "chunked\r\nTransfer-Encoding: chunked"}) {
    d.Write("te " + te, raw("HTTP/1.1", "Host: 127.0.0.1\r\nTransfer-Encoding: " + te + "\r\n",
                            chunk + "DELETE /api/v1/twins/a HTTP/1.1\r\n\r\n"));
  }
  d.Write("te with length", raw("HTTP/1.1",
                                "Host: 127.0.0.1\r\nTransfer-Encoding: chunked\r\n"
                                "Content-Length: 7\r\n",
                                chunk));
  d.Write("te in 1.0", raw("HTTP/1.0", "Transfer-Encoding: chunked\r\n", chunk));
  for (const std::string& host : {"localhost:8080", "LOCALHOST.", "[::1]:8080", "[0:0:0:0:0:0:0:1]",
                                  "[::ffff:127.0.0.1]", "rebind.evil.example:8080", "127.1",
                                  "user@localhost", "[fe80::1%25eth0]", "localhost:99999", ""}) {
    d.Write("host " + host, "GET /api/v1/twins HTTP/1.1\r\nHost: " + host + "\r\n\r\n");
  }
  d.Write("host twice", "GET /api/v1/twins HTTP/1.1\r\nHost: localhost\r\nHost: evil\r\n\r\n");
  d.Write("host none", "GET /api/v1/twins HTTP/1.1\r\n\r\n");
  d.Write("host none 1.0", "GET /api/v1/twins HTTP/1.0\r\n\r\n");
  d.Write("head static", Request("HEAD", "/index.html"));
  d.Write("head api", Request("HEAD", "/api/v1/twins/a"));
  d.Write("static source file", Request("GET", "/CMakeLists.txt"));
  std::string many;
  for (int i = 0; i < 200; ++i) many += (i ? "&p" : "p") + std::to_string(i) + "=1";
  d.Write("many unknown parameters", Request("GET", "/api/v1/twins?" + many));
  std::printf("http_request: %d seeds\n", d.count());
}

void ClientOpCorpus(const fs::path& root) {
  Dir d(root / "corpus" / "client_op");
  const char* ok_ops[] = {
      R"({"op": "subscribe", "twins": ["a", "b-2"], "hz": 5})",
      R"({"op": "unsubscribe", "twins": ["a"]})",
      R"({"op": "set_rate", "hz": 2.5})",
      R"({"op": "set_rate", "hz": 1, "twins": ["a"]})",
      R"({"op": "resume", "since_seq": 120})",
      R"({"op": "resume", "since_seq": 0, "twin": "a"})",
      R"({"op": "ping"})",
  };
  for (const char* ok : ok_ops) {
    d.Write(std::string("ok ") + ok, ok);
  }
  for (const api::hostile::Input& in : api::hostile::Inputs()) {
    if (in.target == api::hostile::Target::kClientOp) d.Write(in.name, in.text);
  }
  std::printf("client_op: %d seeds\n", d.count());
}

void MeasurementsCorpus(const fs::path& root) {
  Dir d(root / "corpus" / "measurements");
  for (const auto& [type, body] : api::hostile::MeasurementNeighbours()) {
    if (body.size() <= kMaxSeedBytes) d.Write("ok " + type + " " + body.substr(0, 40), body);
  }
  core::TelemetrySample s;
  s.phi_rad = 0.05;
  s.psi_rad = 7.0;
  s.rot_rad_s = -0.01;
  s.delta_rad = 0.1;
  s.u_mps = 7.5;
  s.p_rad_s = 0.02;
  s.fin_force_n = 1.5e4;
  s.fin_angle_rad = 0.1;
  s.lat_rad = 0.9;
  s.lon_rad = -0.02;
  d.Write("ok nmea sentence set", api::NmeaSentenceSet(s, 1'797'496'800'000'000'000));
  const core::TwinConfig config;
  d.Write("ok signalk delta",
          api::signalk::DeltaJson({"demo", "Demo", s, config, 1'797'496'800'250'000'000}));
  d.Write("ok measure op", R"({"op": "measure", "items": [{"t_s": 1, "phi_deg": 2}]})");
  bool large = false;
  for (const api::hostile::MeasurementInput& in : api::hostile::MeasurementInputs()) {
    if (in.text.size() > kMaxSeedBytes) {
      if (large) continue;  // one large row is enough
      large = true;
    }
    d.Write(in.name, in.text);
  }
  std::printf("measurements: %d seeds\n", d.count());
}

api::TwinSpec Spec(const std::string& id, const json& body) {
  json b = body;
  b["id"] = id;
  b["seed"] = 11;
  auto r = api::ParseTwinSpec(b);
  if (!r.ok()) {
    std::fprintf(stderr, "make_corpus: %s\n", api::ProblemJson(r.problem()).c_str());
    std::exit(1);
  }
  api::TwinSpec s = r.value();
  api::ResolveDefaults(s, id, 0);
  return s;
}

void SnapshotCorpus(const fs::path& root) {
  Dir d(root / "corpus" / "snapshot");
  std::vector<std::string> records;
  auto add = [&](const api::TwinSpec& spec, core::Twin& twin, int ticks, const json& extras) {
    for (int i = 0; i < ticks; ++i) twin.Step();
    records.push_back(api::EncodeSnapshotRecord(spec, twin, extras));
  };
  {
    const api::TwinSpec s = Spec("rk4", json::object());
    core::Twin t(s.config);
    add(s, t, 120, nullptr);
  }
  {
    const api::TwinSpec s = Spec("cvode", {{"integrator", "cvode"}, {"control_hz", 20}});
    core::Twin t(s.config);
    add(s, t, 20, nullptr);
  }
  {
    const api::TwinSpec s = Spec("follow", {{"sea", {{"encounter_mode", "follows_heading"}}}});
    core::Twin t(s.config);
    t.SetHeadingSetpoint(0.5);
    add(s, t, 80, {{"events_emitted", 3}});
  }
  {
    const api::TwinSpec s = Spec("paused", {{"controller", {{"mode", "baseline"}}}});
    core::Twin t(s.config);
    add(s, t, 30, nullptr);
    t.SetPaused(true);
    records.back() = api::EncodeSnapshotRecord(s, t);
  }
  {
    const api::TwinSpec s = Spec("faulted", {{"name", "Faulted one"}});
    core::Twin t(s.config);
    for (int i = 0; i < 10; ++i) t.Step();
    t.Fault("non-finite state");
    records.push_back(api::EncodeSnapshotRecord(s, t, {{"events", json::array({"x"})}}));
  }
  {
    const api::TwinSpec s = Spec("bumpless", {{"sea", {{"sea_state", 6}}}});
    core::Twin t(s.config);
    for (int i = 0; i < 50; ++i) t.Step();
    core::ControllerConfig off = t.config().controller;
    off.mode = core::ControllerMode::kOff;
    t.SetController(off);
    add(s, t, 1, nullptr);
  }
  const std::string all = api::EncodeSnapshot(records, 1700000000000000000);
  d.Write("file all", all);
  d.Write("file one", api::EncodeSnapshot(std::vector{records[0]}, 1));
  d.Write("file empty", api::EncodeSnapshot({}, 2));
  std::string damaged = all;
  damaged[api::kSnapshotHeaderBytes + records[0].size() + 40] ^= 0x20;
  d.Write("file damaged record", damaged);
  d.Write("file truncated", all.substr(0, all.size() - 100));
  for (size_t i = 0; i < records.size(); ++i) {
    d.Write("payload " + std::to_string(i), records[i].substr(api::kSnapshotRecordHeaderBytes));
  }
  // Schema 1, for the frozen reader: the first release's golden file and its record payloads.
  std::ifstream in(root / ".." / "fixtures" / "state" / "twins.snapshot", std::ios::binary);
  const std::string v1((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  d.Write("file schema 1", v1);
  for (const api::DecodedRecord& rec : api::DecodeSnapshot(v1).twins) {
    uint32_t len = 0;
    for (size_t i = 0; i < 4; ++i) {
      len |= uint32_t{static_cast<uint8_t>(v1[rec.offset + 4 + i])} << (8 * i);
    }
    d.Write("payload schema 1 " + rec.spec.id,
            v1.substr(rec.offset + api::kSnapshotRecordHeaderBytes, len));
  }
  std::printf("snapshot: %d seeds\n", d.count());
}

std::string DictEntry(std::string_view token) {
  std::string s = "\"";
  for (unsigned char c : token) {
    if (c == '"' || c == '\\' || c < 0x20 || c >= 0x7F) {
      char buf[8];
      std::snprintf(buf, sizeof buf, "\\x%02X", c);
      s += buf;
    } else {
      s.push_back(static_cast<char>(c));
    }
  }
  return s + "\"\n";
}

void Dictionaries(const fs::path& root) {
  std::set<std::string> json_tokens = {"{",   "}",       "[",    "]",      ":",
                                       ",",   "null",    "true", "false",  "1e400",
                                       "NaN", "\\u0000", "-0",   "1e-400", "9007199254740992"};
  auto add_table = [&](std::span<const api::FieldSpec> table) {
    for (const api::FieldSpec& f : table) {
      const std::string_view p = f.pointer;
      json_tokens.insert("\"" + std::string(p.substr(p.rfind('/') + 1)) + "\"");
      for (std::string_view e : f.enum_values) json_tokens.insert("\"" + std::string(e) + "\"");
    }
  };
  add_table(api::TwinConfigFields());
  add_table(api::ForecastFields());
  add_table(api::ForkFields());
  add_table(api::PatchFields());
  std::set<std::string> http = json_tokens;
  for (const api::Route& r : api::Routes()) {
    http.insert(api::ToString(r.method));
    http.insert(std::string(r.path));
    for (const api::FieldSpec& q : r.query) http.insert(std::string(q.pointer) + "=");
  }
  for (const char* t : {" HTTP/1.1\r\n",
                        "\r\n\r\n",
                        "Content-Type: ",
                        "application/json",
                        "application/merge-patch+json",
                        "Accept: text/csv",
                        "X-Twin-Id: ",
                        "/api/v1/twins/a",
                        "/api/v1/twins/f",
                        "%2F",
                        "%2e%2e",
                        "..",
                        "?",
                        "&",
                        "HEAD",
                        " HTTP/1.0\r\n",
                        "Transfer-Encoding: ",
                        "chunked",
                        "gzip",
                        "identity",
                        ", ",
                        ";",
                        "\r\n ",
                        "Content-Length: ",
                        "Host: ",
                        "localhost",
                        "127.0.0.1",
                        "[::1]",
                        ":8080",
                        "[",
                        "]",
                        "@",
                        ".cmake",
                        ".txt",
                        ".js",
                        ".html"}) {
    http.insert(t);
  }
  std::ofstream h(root / "http_request.dict");
  h << "# libFuzzer dictionary for fuzz_http_request (written by make_corpus)\n";
  for (const std::string& t : http) h << DictEntry(t);

  std::set<std::string> ops = {"\"op\"",
                               "\"subscribe\"",
                               "\"unsubscribe\"",
                               "\"set_rate\"",
                               "\"resume\"",
                               "\"ping\"",
                               "\"twins\"",
                               "\"twin\"",
                               "\"hz\"",
                               "\"since_seq\"",
                               "{",
                               "}",
                               "[",
                               "]",
                               "100",
                               "1e400",
                               "-1",
                               "\"a\"",
                               "NaN",
                               "\\ud800"};
  std::ofstream o(root / "client_op.dict");
  o << "# libFuzzer dictionary for fuzz_client_op (written by make_corpus)\n";
  for (const std::string& t : ops) o << DictEntry(t);

  std::set<std::string> measurements = {"\"items\"",
                                        "{",
                                        "}",
                                        "[",
                                        "]",
                                        ",",
                                        "\r\n",
                                        "\n",
                                        "nan",
                                        "inf",
                                        "1e400",
                                        "-0",
                                        "\"updates\"",
                                        "\"values\"",
                                        "\"path\"",
                                        "\"value\"",
                                        "\"timestamp\"",
                                        "\"context\"",
                                        "\"roll\"",
                                        "2026-12-17T08:40:00.250Z",
                                        "$",
                                        "!",
                                        "*",
                                        ",A",
                                        ",V",
                                        ",T",
                                        ",D,ROLL",
                                        ",N",
                                        ",K"};
  for (const api::MeasurementField& f : api::MeasurementFields()) {
    measurements.insert("\"" + f.name + "\"");
    measurements.insert(f.name);
  }
  for (const api::SignalKMeasurementPath& p : api::SignalKMeasurementPaths()) {
    measurements.insert("\"" + std::string(p.path) + "\"");
  }
  for (const char* type : {"HEHDT", "HETHS", "TIROT", "IIRSA", "IIXDR", "IIVHW", "GPRMC"}) {
    measurements.insert(std::string("$") + type + ",");
  }
  std::ofstream m(root / "measurements.dict");
  m << "# libFuzzer dictionary for fuzz_measurements (written by make_corpus)\n";
  for (const std::string& t : measurements) m << DictEntry(t);

  std::ofstream s(root / "snapshot.dict");
  s << "# libFuzzer dictionary for fuzz_snapshot (written by make_corpus)\n";
  s << DictEntry(api::kSnapshotMagic);
  std::string marker(4, '\0');
  for (int i = 0; i < 4; ++i) {
    marker[static_cast<size_t>(i)] =
        static_cast<char>((api::kSnapshotRecordMarker >> (8 * i)) & 0xFF);
  }
  s << DictEntry(marker);
  s << DictEntry(std::string("\x01\x00\x00\x00", 4));
  s << DictEntry(std::string("\x00\x00\x00\x00\x00\x00\xF8\x7F", 8));  // NaN
  s << DictEntry(std::string("\x00\x00\x00\x00\x00\x00\xF0\x7F", 8));  // +inf
  // Schema 2: every member name of a record, and the strings of the non-finite doubles.
  core::Twin twin(core::TwinConfig{});
  api::TwinSpec identity;
  identity.id = "x";
  const std::string record = api::EncodeSnapshotRecord(identity, twin);
  std::set<std::string> names;
  const std::function<void(const json&)> walk = [&](const json& j) {
    for (const auto& [key, value] : j.items()) {
      if (j.is_object()) names.insert("\"" + key + "\":");
      if (value.is_structured()) walk(value);
    }
  };
  walk(json::parse(record.substr(api::kSnapshotRecordHeaderBytes)));
  for (const std::string& t : {"\"nan\"", "\"inf\"", "\"-inf\"", "\"nan:"}) names.insert(t);
  for (const std::string& t : names) s << DictEntry(t);
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: make_corpus <tests/fuzz>\n");
    return 2;
  }
  const fs::path root = argv[1];
  HttpCorpus(root);
  ClientOpCorpus(root);
  MeasurementsCorpus(root);
  SnapshotCorpus(root);
  Dictionaries(root);
  return 0;
}
