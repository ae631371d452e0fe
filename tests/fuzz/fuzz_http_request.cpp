// libFuzzer target: the HTTP request path, parser -> router -> validation.
//
// The input is a raw HTTP/1.1 request: a request line, headers, an empty line, the body (the
// rest of the input; Content-Length is not needed). It goes to server::Router::Handle (and
// ResolveStream for stream paths), a pure function over an in-memory registry that holds a
// running twin "a" (with telemetry history) and a faulted twin "f". Byte-level framing is the
// Beast parser's job; the edge's head checks that decide framing and the Host rules
// (server/http_policy.h CheckTransferEncoding, HostPolicy) run on the parsed header values.
//
// Checks, each a crash when broken: no 500; a problem+json answer is a complete problem
// document with the answer's status; every JSON answer parses; a refused request (4xx) leaves
// twin "a" exactly as it was (configuration, whole state, event log, history); the query also
// passes through api::ParseRouteQuery, whose problems must be well-formed too; a problem answer
// lists at most Router::kMaxProblemErrors errors; a static file is served only when its type is
// on the allow-list; Transfer-Encoding passes only when it is exactly one `chunked` in an
// HTTP/1.1 request without Content-Length (400 / 501 otherwise); the Host rules answer 400 for a
// missing (HTTP/1.1) or repeated Host, and pass a name only when it is on the list, in canonical
// form (canonicalising twice changes nothing).
#include <atomic>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <memory>
#include <string>
#include <string_view>

#include <unistd.h>

#include <nlohmann/json.hpp>

#include "api/json_body.h"
#include "api/routes.h"
#include "api/snapshot.h"
#include "api/twin_codec.h"
#include "server/http_policy.h"
#include "server/router.h"
#include "server/scheduler.h"
#include "server/twin_registry.h"

namespace {

using nlohmann::json;
using shiptwin::server::HttpRequest;
using shiptwin::server::HttpResponse;

[[noreturn]] void Fail(const char* what, const std::string& detail) {
  std::fprintf(stderr, "fuzz_http_request: %s\n%s\n", what, detail.substr(0, 2000).c_str());
  std::abort();
}

const shiptwin::server::StaticFiles& Static() {
  static const shiptwin::server::StaticFiles files = [] {
    namespace fs = std::filesystem;
    const fs::path root =
        fs::temp_directory_path() / ("shiptwin-fuzz-static-" + std::to_string(::getpid()));
    fs::create_directories(root / "js");
    std::ofstream(root / "index.html") << "<!doctype html><title>fuzz</title>";
    std::ofstream(root / "js" / "app.js") << "1";
    return shiptwin::server::StaticFiles(root.string());
  }();
  return files;
}

struct World {
  shiptwin::server::ServerMetrics metrics;
  shiptwin::server::Scheduler scheduler{1, metrics};  // workers never started: no threads
  shiptwin::server::TwinRegistry registry{scheduler, metrics, {6, 30.0}};
  std::atomic<bool> ready{true};
  shiptwin::server::Router router{
      shiptwin::server::RouterContext{registry, metrics, Static(), ready, 30.0, 2, "fuzz"}};

  World() {
    for (const char* id : {"a", "f"}) {
      shiptwin::api::TwinSpec spec;
      spec.id = id;
      spec.id_given = true;
      spec.config.seed = 7;
      spec.seed_given = true;
      shiptwin::api::ResolveDefaults(spec, id, 7);
      if (!registry.Create(spec, shiptwin::server::TwinRegistry::CreateMode::kPost).ok()) {
        Fail("setup", id);
      }
    }
    registry.WithTwin("a", [&](shiptwin::server::TwinEntry& e, shiptwin::server::Shard&) {
      for (int i = 0; i < 12; ++i) {
        if (e.twin.Step().telemetry_due) PublishTelemetry(e, 1000 + i, metrics);
      }
    });
    registry.WithTwin("f", [](shiptwin::server::TwinEntry& e, shiptwin::server::Shard&) {
      e.twin.Fault("fuzz: injected");
    });
  }
};

// Everything observable about twin "a" ("" once it was deleted).
std::string Fingerprint(World& w) {
  std::string out;
  w.registry.WithTwin("a", [&](shiptwin::server::TwinEntry& e, shiptwin::server::Shard&) {
    out = shiptwin::api::EncodeSnapshotRecord(e.identity, e.twin);
    out += "|" + std::to_string(e.events.size()) + "|" + std::to_string(e.events_emitted) + "|" +
           std::to_string(e.history.Last(1e9).size());
  });
  return out;
}

std::string Lower(std::string_view s) {
  std::string out(s);
  for (char& c : out) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return out;
}

// What the edge checks on a request's head besides what the router sees.
struct Head {
  unsigned version = 11;
  std::vector<std::string> transfer_encoding;  // each header line's value
  std::vector<std::string> hosts;
  bool content_length = false;
};

std::string_view TrimOws(std::string_view s) {
  while (!s.empty() && (s.front() == ' ' || s.front() == '\t')) s.remove_prefix(1);
  while (!s.empty() && (s.back() == ' ' || s.back() == '\t')) s.remove_suffix(1);
  return s;
}

// Splits the input into a request; false when there is no request line.
bool ParseRequest(std::string_view in, HttpRequest& req, Head& head) {
  auto next_line = [&](std::string_view& line) {
    const size_t nl = in.find('\n');
    if (nl == std::string_view::npos) return false;
    line = in.substr(0, nl);
    if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
    in.remove_prefix(nl + 1);
    return true;
  };
  std::string_view line;
  if (!next_line(line)) return false;
  const size_t sp1 = line.find(' ');
  if (sp1 == std::string_view::npos || sp1 == 0) return false;
  const size_t sp2 = line.find(' ', sp1 + 1);
  req.method = std::string(line.substr(0, sp1));
  req.target =
      std::string(line.substr(sp1 + 1, sp2 == std::string_view::npos ? line.npos : sp2 - sp1 - 1));
  if (req.target.empty() || req.target.size() > 8192) return false;
  if (sp2 != std::string_view::npos && line.substr(sp2 + 1) == "HTTP/1.0") head.version = 10;
  while (next_line(line) && !line.empty()) {
    const size_t colon = line.find(':');
    if (colon == std::string_view::npos) continue;
    const std::string name = Lower(line.substr(0, colon));
    std::string_view value = line.substr(colon + 1);
    while (!value.empty() && value.front() == ' ') value.remove_prefix(1);
    if (name == "content-type") req.content_type = std::string(value);
    if (name == "accept") req.accept = std::string(value);
    if (name == "x-twin-id") req.twin_id_header = std::string(value);
    if (name == "transfer-encoding") head.transfer_encoding.emplace_back(TrimOws(value));
    if (name == "host") head.hosts.emplace_back(TrimOws(value));
    if (name == "content-length") head.content_length = true;
  }
  req.body = std::string(in);
  return true;
}

void CheckProblemDocument(const std::string& body, int status, const std::string& context,
                          bool bounded = true) {
  const json doc = json::parse(body, nullptr, false);
  if (doc.is_discarded() || !doc.is_object()) Fail("problem body is not a JSON object", context);
  if (bounded && doc.contains("errors") && doc["errors"].is_array() &&
      doc["errors"].size() > shiptwin::server::Router::kMaxProblemErrors) {
    Fail("a problem answer lists more errors than the bound", context);
  }
  if (!doc.contains("status") || doc["status"] != status) Fail("problem status differs", context);
  for (const char* k : {"type", "title", "detail"}) {
    if (!doc.contains(k) || !doc[k].is_string()) Fail("problem member missing", context);
  }
  if (doc.contains("errors")) {
    if (!doc["errors"].is_array()) Fail("errors is not an array", context);
    for (const json& e : doc["errors"]) {
      if (!e.is_object() || !e.contains("pointer") || !e["pointer"].is_string() ||
          !e.contains("detail") || !e["detail"].is_string()) {
        Fail("malformed errors[] entry", context);
      }
      const std::string p = e["pointer"];
      if (!p.empty() && p[0] != '/') Fail("errors[].pointer is not a JSON Pointer", context);
    }
  }
}

void CheckResponse(const HttpResponse& r, const std::string& context) {
  if (r.status < 100 || r.status > 599) Fail("status out of range", context);
  if (r.status == 500) Fail("500 answer", context + "\n" + r.body);
  if (r.content_type == shiptwin::api::kProblemContentType) {
    CheckProblemDocument(r.body, r.status, context + "\n" + r.body);
    if (r.status < 400) Fail("problem document with a success status", context);
  } else if (r.content_type.rfind("application/json", 0) == 0) {
    if (!json::accept(r.body)) Fail("JSON answer does not parse", context + "\n" + r.body);
  }
}

// The head checks against their rules, computed here the plain way.
void CheckHead(const Head& head, const std::string& context) {
  using shiptwin::server::EdgeVerdict;
  std::vector<std::string_view> te(head.transfer_encoding.begin(), head.transfer_encoding.end());
  const EdgeVerdict framing =
      shiptwin::server::CheckTransferEncoding(head.version, te, head.content_length);
  const bool exactly_chunked = te.size() == 1 && Lower(TrimOws(te.front())) == "chunked";
  const bool may_pass =
      te.empty() || (head.version == 11 && !head.content_length && exactly_chunked);
  if ((framing.status == 0) != may_pass) Fail("Transfer-Encoding verdict breaks the rule", context);
  if (framing.status != 0 && framing.status != 400 && framing.status != 501) {
    Fail("Transfer-Encoding refused with another status", context);
  }
  if (framing.status != 0 && framing.detail.empty()) Fail("a refusal without a detail", context);

  static const shiptwin::server::HostPolicy local("", "127.0.0.1");
  static const shiptwin::server::HostPolicy any("*", "127.0.0.1");
  std::vector<std::string_view> hosts(head.hosts.begin(), head.hosts.end());
  const EdgeVerdict h = local.Check(head.version, hosts);
  const EdgeVerdict a = any.Check(head.version, hosts);
  if (h.status != 0 && h.status != 400 && h.status != 421) Fail("Host status", context);
  if (a.status == 421) Fail("`*` refused a host", context);
  if ((h.status == 400) != (a.status == 400)) Fail("Host form depends on the list", context);
  if (hosts.size() > 1 && h.status != 400) Fail("two Host headers passed", context);
  if (hosts.empty() && head.version == 11 && h.status != 400) Fail("no Host passed", context);
  if (hosts.size() == 1) {
    const auto name = shiptwin::server::HostName(hosts.front());
    if (name) {
      if (shiptwin::server::HostName(*name) != name) Fail("HostName is not idempotent", context);
      const bool listed = *name == "localhost" || *name == "127.0.0.1" || *name == "[::1]";
      if ((h.status == 0) != listed) Fail("the default list decided wrongly", context);
    } else if (!TrimOws(hosts.front()).empty() && h.status != 400) {
      Fail("a malformed Host passed", context);
    }
  }
}

// Forecasts run on a pool in the server; here only short ones, to keep executions fast.
bool ShortForecast(const HttpRequest& req) {
  auto body = shiptwin::api::ParseJsonBody(req.body);
  if (!body.ok() || !body->is_object()) return false;
  auto h = body->find("horizon_s");
  return h != body->end() && h->is_number() && h->get<double>() <= 2.0;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string_view in(reinterpret_cast<const char*>(data), size);
  HttpRequest req;
  Head head;
  if (!ParseRequest(in, req, head)) return 0;
  World world;
  const std::string context = req.method + " " + req.target.substr(0, 300);
  // Every World starts the same (twin "a" has a fixed seed and steps), so twin "a"'s fingerprint
  // before any request is computed once.
  static const std::string before = Fingerprint(world);

  CheckHead(head, context);
  HttpResponse r = world.router.Handle(req);
  CheckResponse(r, context);
  if (r.route == "static" && r.status == 200) {
    const std::string_view t = req.target;
    const std::string_view p = t.substr(0, t.find('?'));
    if (!p.empty() && !shiptwin::server::ServedType(p) && p.back() != '/') {
      Fail("a static file of a type not on the allow-list was served", context);
    }
  }
  if (r.deferred && ShortForecast(req)) {
    HttpResponse done = r.deferred();
    CheckResponse(done, context + " (forecast)");
  }
  if (r.status >= 400 && Fingerprint(world) != before) {
    Fail("a refused request changed twin a", context + " -> " + std::to_string(r.status));
  }

  const std::string_view target = req.target;
  const std::string_view path = target.substr(0, target.find('?'));
  if (path.size() >= 7 && path.substr(path.size() - 7) == "/stream") {
    auto stream = world.router.ResolveStream(req);
    if (auto* refused = std::get_if<HttpResponse>(&stream)) CheckResponse(*refused, context);
  }

  // The query through api's table-driven validator.
  if (auto method = shiptwin::api::ParseMethod(req.method)) {
    const shiptwin::api::RouteMatch match = shiptwin::api::MatchRoute(*method, path);
    const size_t q = target.find('?');
    if (match.kind == shiptwin::api::RouteMatch::Kind::kFound && q != std::string_view::npos) {
      if (auto params = shiptwin::server::ParseQuery(target.substr(q + 1))) {
        auto parsed = shiptwin::api::ParseRouteQuery(*match.route, *params);
        if (!parsed.ok()) {
          const auto& p = parsed.problem();
          if ((p.status != 400 && p.status != 422) || p.errors.empty()) {
            Fail("query problem is not a 400 or 422 naming a parameter", context);
          }
          CheckProblemDocument(shiptwin::api::ProblemJson(p), p.status, context, false);
        }
      }
    }
  }
  return 0;
}
