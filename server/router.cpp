#include "server/router.h"

#include <algorithm>
#include <cctype>
#include <charconv>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <ctime>
#include <memory>

#include "api/json_body.h"
#include "api/measurements.h"
#include "api/nmea.h"
#include "api/openapi.h"
#include "api/requests.h"
#include "api/sea_states.h"
#include "api/stream_messages.h"
#include "api/twin_codec.h"
#include "api/units.h"
#include "api/version.h"
#include "api/views.h"
#include "server/signalk_rest.h"
#include "server/snapshotter.h"

namespace shiptwin::server {

using nlohmann::json;

namespace {

std::string Lower(std::string_view s) {
  std::string out(s);
  for (char& c : out) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return out;
}

// The media type without parameters, lower case: "application/json; charset=utf-8" ->
// "application/json".
std::string MediaType(std::string_view content_type) {
  const auto semi = content_type.find(';');
  std::string_view t = content_type.substr(0, semi);
  while (!t.empty() && t.back() == ' ') t.remove_suffix(1);
  while (!t.empty() && t.front() == ' ') t.remove_prefix(1);
  return Lower(t);
}

api::Problem QueryProblem(const std::string& name, const std::string& detail) {
  return api::MakeProblem(422, "query parameter " + name + ": " + detail,
                          {{"/query/" + name, detail}});
}

std::string Figure(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.3g", v);
  return buf;
}

// CPU time of the calling thread, s.
double ThreadCpuSeconds() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) + static_cast<double>(ts.tv_nsec) * 1e-9;
}

api::Problem NoTwin(const std::string& id) { return api::MakeProblem(404, "no twin '" + id + "'"); }

std::string TwinLocation(const std::string& id) { return "/api/v1/twins/" + id; }

// Accepts text/csv when the Accept header names it before (or instead of) JSON.
bool WantsCsv(const HttpRequest& request, const json& query) {
  if (auto f = query.find("format"); f != query.end()) return f->get<std::string>() == "csv";
  const std::string accept = Lower(request.accept);
  const auto csv = accept.find("text/csv");
  if (csv == std::string::npos) return false;
  const auto js = accept.find("application/json");
  return js == std::string::npos || csv < js;
}

// GET /twins/{id}/nmea when the session does not stream it (HEAD, tests): what the stream would
// start with. 404 without the twin, 429 at its subscriber limit (the stream is a subscription),
// else 200 text/plain with an empty body; the HTTP session streams a GET's 200 itself
// (server/nmea_stream.h).
HttpResponse NmeaRouteAnswer(TwinRegistry& registry, const std::string& id) {
  size_t subscribers = 0;
  const bool exists =
      registry.WithTwin(id, [&](TwinEntry& e, Shard&) { subscribers = e.subscribers.size(); });
  if (!exists) return Router::ProblemResponse(NoTwin(id));
  const int64_t most = registry.options().max_subscribers_per_twin;
  if (most > 0 && static_cast<int64_t>(subscribers) >= most) {
    HttpResponse r = Router::ProblemResponse(
        api::MakeProblem(429, "twin '" + id + "' has " + std::to_string(most) +
                                  " subscribers, the most allowed (--max-subscribers-per-twin)"));
    r.headers.emplace_back("Retry-After", "5");
    return r;
  }
  HttpResponse r;
  r.content_type = std::string(api::kNmeaContentType);
  r.headers.emplace_back("Cache-Control", "no-cache, no-transform");
  r.headers.emplace_back("X-Accel-Buffering", "no");
  return r;
}

}  // namespace

std::optional<QueryParams> ParseQuery(std::string_view query) {
  QueryParams out;
  while (!query.empty()) {
    const auto amp = query.find('&');
    std::string_view pair = query.substr(0, amp);
    query = amp == std::string_view::npos ? std::string_view{} : query.substr(amp + 1);
    if (pair.empty()) continue;
    const auto eq = pair.find('=');
    auto key = PercentDecode(pair.substr(0, eq), true);
    auto value = PercentDecode(eq == std::string_view::npos ? "" : pair.substr(eq + 1), true);
    if (!key || !value) return std::nullopt;
    out.emplace_back(std::move(*key), std::move(*value));
  }
  return out;
}

std::optional<std::string> QueryValue(const QueryParams& params, std::string_view name) {
  for (const auto& [k, v] : params) {
    if (k == name) return v;
  }
  return std::nullopt;
}

api::Result<json> ValidateQuery(const api::Route& route, const QueryParams& query) {
  // The WebSocket key travels as ?access_token= on upgrades (checked before the router).
  static constexpr std::string_view kUpgradeExtras[] = {"access_token"};
  if (route.websocket) return api::ParseRouteQuery(route, query, kUpgradeExtras);
  return api::ParseRouteQuery(route, query);
}

api::Result<json> ReadJsonBody(const HttpRequest& request,
                               const std::vector<std::string_view>& allowed, bool required) {
  if (request.body.empty()) {
    if (required) return api::MakeProblem(400, "a JSON body is required", {{"", "missing body"}});
    return json::object();
  }
  const std::string type = MediaType(request.content_type);
  const bool ok =
      std::any_of(allowed.begin(), allowed.end(), [&](std::string_view a) { return type == a; });
  if (!ok) {
    std::string names;
    for (auto a : allowed) names += (names.empty() ? "" : ", ") + std::string(a);
    return api::MakeProblem(
        415, "Content-Type '" + request.content_type + "' is not accepted here; send " + names);
  }
  return api::ParseJsonBody(request.body);
}

Router::Router(RouterContext context) : ctx_(std::move(context)) {}

HttpResponse Router::ProblemResponse(const api::Problem& problem) {
  auto cut = [](const std::string& text, size_t most) {
    return text.size() <= most ? text : text.substr(0, most) + "...";
  };
  api::Problem bounded;
  bounded.status = problem.status;
  bounded.type = problem.type;
  bounded.title = problem.title;
  bounded.detail = cut(problem.detail, kMaxProblemDetail);
  size_t pointer_bytes = 0;
  for (const api::FieldProblem& e : problem.errors) {
    if (bounded.errors.size() == kMaxProblemErrors) break;
    pointer_bytes += e.pointer.size();
    if (!bounded.errors.empty() && pointer_bytes > kMaxProblemPointerBytes) break;
    bounded.errors.push_back({e.pointer, cut(e.detail, kMaxProblemText)});
  }
  const size_t omitted = problem.errors.size() - bounded.errors.size();
  HttpResponse r;
  r.status = problem.status;
  r.content_type = std::string(api::kProblemContentType);
  if (omitted == 0) {
    r.body = api::ProblemJson(bounded);
  } else {
    bounded.detail += " (" + std::to_string(omitted) + " more errors not listed)";
    try {
      json j = api::ProblemToJson(bounded);
      j["errors_omitted"] = omitted;
      r.body = api::JsonText(j);
    } catch (...) {
      r.body = api::ProblemJson(bounded);
    }
  }
  r.body += '\n';  // curl users see the next prompt on its own line
  return r;
}

HttpResponse Router::JsonResponse(int status, const json& body) {
  HttpResponse r;
  r.status = status;
  r.content_type = "application/json";
  r.body = api::JsonText(body);
  r.body += '\n';
  return r;
}

HttpResponse Router::JsonTextResponse(int status, std::string body) {
  HttpResponse r;
  r.status = status;
  r.content_type = "application/json";
  r.body = std::move(body);
  r.body += '\n';
  return r;
}

HttpResponse Router::Handle(const HttpRequest& request) const {
  const std::string_view target = request.target;
  const auto qpos = target.find('?');
  const std::string_view path = target.substr(0, qpos);
  const std::string_view query_text =
      qpos == std::string_view::npos ? std::string_view{} : target.substr(qpos + 1);

  const auto method = api::ParseMethod(request.method);
  api::RouteMatch match;
  if (method) {
    match = api::MatchRoute(*method, path);
  } else {
    // An unknown method on a known path is a 405 listing the ones that are.
    match = api::MatchRoute(api::Method::kGet, path);
    if (match.kind == api::RouteMatch::Kind::kFound) {
      match.kind = api::RouteMatch::Kind::kMethodNotAllowed;
    }
  }
  if (match.kind == api::RouteMatch::Kind::kMethodNotAllowed) {
    HttpResponse r = ProblemResponse(api::MakeProblem(
        405, "method " + request.method + " is not allowed on " + std::string(path)));
    r.headers.emplace_back("Allow", api::AllowHeader(match.allowed));
    return r;
  }
  if (match.kind == api::RouteMatch::Kind::kNotFound) {
    const bool api_path =
        path == "/api" || path.rfind("/api/", 0) == 0 || path.rfind("/signalk/", 0) == 0;
    if (!api_path) {
      if (method == api::Method::kGet) return Static(request, path);
      HttpResponse r = ProblemResponse(api::MakeProblem(
          405, "method " + request.method + " is not allowed on " + std::string(path)));
      r.headers.emplace_back("Allow", "GET");
      r.route = "static";
      return r;
    }
    return ProblemResponse(api::MakeProblem(404, "no route " + std::string(path)));
  }
  auto query = ParseQuery(query_text);
  HttpResponse response;
  if (!query) {
    response = ProblemResponse(api::MakeProblem(400, "malformed query string"));
  } else if (auto checked = ValidateQuery(*match.route, *query); !checked) {
    response = ProblemResponse(checked.problem());
  } else {
    response = IsSignalKRoute(match.route->id)
                   ? SignalKHandle(ctx_, match.route->id, match.id, match.rest, request)
                   : Dispatch(*match.route, match.id, *checked, request);
  }
  response.route = std::string(match.route->path);
  return response;
}

HttpResponse Router::Dispatch(const api::Route& route, const std::string& id, const json& query,
                              const HttpRequest& request) const {
  using api::RouteId;
  switch (route.id) {
    case RouteId::kCreateTwin:
      return CreateTwin(request);
    case RouteId::kListTwins:
      return ListTwins(query);
    case RouteId::kGetTwin:
      return GetTwin(id);
    case RouteId::kPutTwin:
      return PutTwin(id, request);
    case RouteId::kPatchTwin:
      return PatchTwin(id, request);
    case RouteId::kDeleteTwin:
      return DeleteTwin(id);
    case RouteId::kSetHeading:
    case RouteId::kSetSeaState:
    case RouteId::kSetController:
      return Change(id, request, route.id);
    case RouteId::kPauseTwin:
    case RouteId::kResumeTwin:
    case RouteId::kResetTwin:
      return PauseResumeReset(id, route.id);
    case RouteId::kForkTwin:
      return ForkTwin(id, request);
    case RouteId::kForecastTwin:
      return ForecastTwin(id, request);
    case RouteId::kPolarTwin:
      return StartPolar(id, request);
    case RouteId::kListJobs:
    case RouteId::kGetJob:
    case RouteId::kDeleteJob:
      return JobRoute(route.id, id);
    case RouteId::kPostMeasurements:
      return Measurements(id, request);
    case RouteId::kGetTelemetry:
      return Telemetry(id, query, request);
    case RouteId::kGetEvents:
      return Events(id, query);
    case RouteId::kGetTwinMetrics:
      return TwinMetrics(id);
    case RouteId::kStreamTwin:
    case RouteId::kStreamFleet:
    case RouteId::kSignalKStream: {
      HttpResponse r = ProblemResponse(api::MakeProblem(
          426, "this is a WebSocket endpoint: send an Upgrade: websocket request"));
      r.headers.emplace_back("Upgrade", "websocket");
      return r;
    }
    case RouteId::kNmeaTwin:
      return NmeaRouteAnswer(ctx_.registry, id);
    case RouteId::kGetOpenApi: {
      HttpResponse r;
      r.content_type = "application/json";
      r.body = api::OpenApiJson();
      return r;
    }
    case RouteId::kGetVersion:
      return JsonResponse(200, api::VersionJson());
    case RouteId::kGetSeaStates:
      return JsonResponse(200, api::SeaStatesJson());
    case RouteId::kNmeaInfo: {
      nlohmann::json tcp = nullptr;
      if (ctx_.nmea_tcp_port > 0) {
        tcp = {{"host", ctx_.nmea_tcp_host},
               {"port", ctx_.nmea_tcp_port},
               {"twin", ctx_.nmea_tcp_twin},
               {"hz", ctx_.nmea_tcp_hz}};
      }
      return JsonResponse(200, {{"tcp", tcp},
                                {"default_hz", api::kNmeaDefaultHz},
                                {"min_hz", api::kNmeaMinHz},
                                {"max_hz", api::kNmeaMaxHz}});
    }
    case RouteId::kLivez:
      return JsonResponse(200, {{"status", "live"}});
    case RouteId::kReadyz: {
      if (!ctx_.ready.load()) {
        return ProblemResponse(api::MakeProblem(503, "not ready: starting or draining"));
      }
      const std::string snapshots =
          SnapshotUnreadyReason(ctx_.metrics, std::chrono::steady_clock::now());
      if (!snapshots.empty())
        return ProblemResponse(api::MakeProblem(503, "not ready: " + snapshots));
      return JsonResponse(200, {{"status", "ready"}});
    }
    case RouteId::kPrometheusMetrics: {
      HttpResponse r;
      r.content_type = "text/plain; version=0.0.4; charset=utf-8";
      r.body = ctx_.metrics.Render(ctx_.registry.Scrape(), ctx_.ready.load(), ctx_.version);
      return r;
    }
    case RouteId::kSignalKDiscovery:
    case RouteId::kSignalKModel:
    case RouteId::kSignalKVessels:
    case RouteId::kSignalKVessel:
    case RouteId::kSignalKVesselPath:
    case RouteId::kSignalKSelf:
    case RouteId::kSignalKSources:
    case RouteId::kSignalKLogin:
      return SignalKHandle(ctx_, route.id, id, {}, request);
  }
  return ProblemResponse(api::MakeProblem(500, "route without a handler"));
}

HttpResponse Router::CreateTwin(const HttpRequest& request) const {
  const api::Route& route = api::RouteFor(api::RouteId::kCreateTwin);
  auto body = ReadJsonBody(request, route.request_content_types, route.request_body_required);
  if (!body) return ProblemResponse(body.problem());
  auto spec = api::ParseTwinSpec(*body);
  if (!spec) return ProblemResponse(spec.problem());
  if (!request.twin_id_header.empty()) {
    if (!api::IsValidTwinId(request.twin_id_header)) {
      return ProblemResponse(api::MakeProblem(
          422, "X-Twin-Id header: '" + request.twin_id_header + "' is not a valid id",
          {{"/id", "must match ^[a-z0-9][a-z0-9-]{0,35}$ (from the X-Twin-Id header)"}}));
    }
    if (spec->id_given && spec->id != request.twin_id_header) {
      return ProblemResponse(
          api::MakeProblem(422, "the body's id differs from the X-Twin-Id header",
                           {{"/id", "differs from X-Twin-Id '" + request.twin_id_header + "'"}}));
    }
    spec->id = request.twin_id_header;
    spec->id_given = true;
  }
  auto created = ctx_.registry.Create(std::move(*spec), TwinRegistry::CreateMode::kPost);
  if (!created) return ProblemResponse(created.problem());
  HttpResponse r = JsonTextResponse(created->status, TwinViewText(*created->capture, true));
  r.headers.emplace_back("Location", TwinLocation(created->id));
  return r;
}

HttpResponse Router::PutTwin(const std::string& id, const HttpRequest& request) const {
  const api::Route& route = api::RouteFor(api::RouteId::kPutTwin);
  if (!api::IsValidTwinId(id)) {
    return ProblemResponse(api::MakeProblem(422, "'" + id + "' is not a valid twin id",
                                            {{"/id", "must match ^[a-z0-9][a-z0-9-]{0,35}$"}}));
  }
  auto body = ReadJsonBody(request, route.request_content_types, route.request_body_required);
  if (!body) return ProblemResponse(body.problem());
  auto spec = api::ParseTwinSpec(*body);
  if (!spec) return ProblemResponse(spec.problem());
  if (spec->id_given && spec->id != id) {
    return ProblemResponse(api::MakeProblem(422, "the body's id differs from the path's",
                                            {{"/id", "differs from the path id '" + id + "'"}}));
  }
  spec->id = id;
  spec->id_given = true;
  auto created = ctx_.registry.Create(std::move(*spec), TwinRegistry::CreateMode::kPut);
  if (!created) return ProblemResponse(created.problem());
  HttpResponse r = JsonTextResponse(created->status, TwinViewText(*created->capture, true));
  if (created->status == 201) r.headers.emplace_back("Location", TwinLocation(created->id));
  return r;
}

HttpResponse Router::ListTwins(const json& query) const {
  size_t limit = 100;  // types and ranges were checked against the routes table
  if (auto l = query.find("limit"); l != query.end()) {
    limit = static_cast<size_t>(l->get<double>());
  }
  std::string cursor;
  if (auto c = query.find("cursor"); c != query.end()) {
    const std::string text = c->get<std::string>();
    if (!text.empty() && !api::IsValidTwinId(text)) {
      return ProblemResponse(QueryProblem("cursor", "not a cursor this server made"));
    }
    cursor = text;
  }
  TwinRegistry::Page page = ctx_.registry.List(cursor, limit);
  // Written as text in the document's key order: items, next_cursor, scope ("replica": this
  // server's twins only; behind a proxy each replica lists its own, docs/api.md).
  std::string body = "{\"items\":[";
  body.reserve(page.items.size() * 3000 + 64);
  for (size_t i = 0; i < page.items.size(); ++i) {
    if (i) body += ',';
    AppendTwinView(body, page.items[i], false);
  }
  body += "],\"next_cursor\":";
  if (page.next_cursor) {
    api::AppendJsonString(body, *page.next_cursor);
  } else {
    body += "null";
  }
  body += ",\"scope\":\"replica\"}";
  return JsonTextResponse(200, std::move(body));
}

HttpResponse Router::GetTwin(const std::string& id) const {
  std::optional<ViewCapture> capture;
  if (!ctx_.registry.WithTwin(id, [&](TwinEntry& e, Shard&) { capture = CaptureView(e); })) {
    return ProblemResponse(NoTwin(id));
  }
  return JsonTextResponse(200, TwinViewText(*capture, true));
}

HttpResponse Router::PatchTwin(const std::string& id, const HttpRequest& request) const {
  const api::Route& route = api::RouteFor(api::RouteId::kPatchTwin);
  auto body = ReadJsonBody(request, route.request_content_types, route.request_body_required);
  if (!body) return ProblemResponse(body.problem());
  std::optional<api::Problem> problem;
  std::optional<ViewCapture> capture;
  const bool found = ctx_.registry.WithTwin(id, [&](TwinEntry& e, Shard& shard) {
    auto patch = api::ParseTwinPatch(*body, e.twin.config());
    if (!patch) {
      problem = patch.problem();
      return;
    }
    const double old_scale = e.twin.config().time_scale;
    const double old_hz = e.twin.config().telemetry_hz;
    if (patch->time_scale && *patch->time_scale != old_scale) {
      core::TwinConfig next = e.twin.config();
      next.time_scale = *patch->time_scale;
      const double next_load = ctx_.registry.SimLoad(next);
      if (!ctx_.registry.TryChangeLoad(e.charged_load, next_load)) {
        problem = ctx_.registry.SimLoadProblem(next_load - e.charged_load, "/time_scale");
        return;
      }
      e.charged_load = next_load;
    }
    api::ApplyPatch(e.identity, e.twin, *patch);
    if (e.twin.measured() && !e.twin.config().feed_from.empty()) {
      ctx_.registry.feeds().SetSensors(id, e.twin.config().sensors);
    }
    if (e.twin.config().telemetry_hz != old_hz) {
      e.history.Resize(HistoryCapacity(ctx_.history_s, e.twin.config().telemetry_hz));
    }
    if (e.twin.config().time_scale != old_scale) {
      Reanchor(e, SteadyNowNs());
      shard.Refresh(e);
    }
    capture = CaptureView(e);
  });
  if (!found) return ProblemResponse(NoTwin(id));
  if (problem) return ProblemResponse(*problem);
  return JsonTextResponse(200, TwinViewText(*capture, true));
}

HttpResponse Router::DeleteTwin(const std::string& id) const {
  if (!ctx_.registry.Delete(id)) return ProblemResponse(NoTwin(id));
  HttpResponse r;
  r.status = 204;
  return r;
}

HttpResponse Router::Change(const std::string& id, const HttpRequest& request,
                            api::RouteId kind) const {
  const api::Route& route = api::RouteFor(kind);
  auto body = ReadJsonBody(request, route.request_content_types, route.request_body_required);
  if (!body) return ProblemResponse(body.problem());
  std::optional<api::Problem> problem;
  std::optional<ViewCapture> capture;
  const bool found = ctx_.registry.WithTwin(id, [&](TwinEntry& e, Shard&) {
    const core::TwinConfig before = e.twin.config();
    api::Result<api::RuntimeChange> change =
        kind == api::RouteId::kSetHeading    ? api::ParseHeadingBody(*body, before)
        : kind == api::RouteId::kSetSeaState ? api::ParseSeaBody(*body, before)
                                             : api::ParseControllerBody(*body, before);
    if (!change) {
      problem = change.problem();
      return;
    }
    api::ApplyChange(e.twin, *change);
    const core::TwinConfig& after = e.twin.config();
    if (kind == api::RouteId::kSetHeading) {
      std::string details = "{\"previous_deg\":";
      api::AppendJsonNumber(details, api::WireDegrees(before.heading_setpoint_rad));
      details += ",\"setpoint_deg\":";
      api::AppendJsonNumber(details, api::WireDegrees(after.heading_setpoint_rad));
      details.push_back('}');
      EmitEventText(e, api::EventKind::kSetpointChanged, details, ctx_.metrics);
    } else if (kind == api::RouteId::kSetSeaState) {
      EmitEvent(e, api::EventKind::kSeaChanged,
                {{"sea", api::SeaJson(after.sea)}, {"previous", api::SeaJson(before.sea)}},
                ctx_.metrics);
    } else {
      EmitEvent(e, api::EventKind::kControllerChanged,
                {{"controller", api::ControllerJson(after.controller)},
                 {"previous", api::ControllerJson(before.controller)}},
                ctx_.metrics);
    }
    capture = CaptureView(e);
  });
  if (!found) return ProblemResponse(NoTwin(id));
  if (problem) return ProblemResponse(*problem);
  return JsonTextResponse(200, TwinViewText(*capture, true));
}

HttpResponse Router::PauseResumeReset(const std::string& id, api::RouteId kind) const {
  std::optional<api::Problem> problem;
  std::optional<ViewCapture> capture;
  const bool found = ctx_.registry.WithTwin(id, [&](TwinEntry& e, Shard& shard) {
    const core::TwinStatus status = e.twin.state().status;
    if (kind == api::RouteId::kResetTwin) {
      e.twin.Reset();
      if (status == core::TwinStatus::kPaused) e.twin.SetPaused(true);  // stays paused, at t 0
      // A measured twin starts again without an origin; its quiet time counts from now.
      if (e.twin.measured()) {
        e.measured.mut().stale = false;
        e.measured.mut().last_item_steady_ns = SteadyNowNs();
      }
      Reanchor(e, SteadyNowNs());
      shard.Refresh(e);
      EmitEvent(e, api::EventKind::kReset, json::object(), ctx_.metrics);
    } else if (status == core::TwinStatus::kFaulted) {
      problem = api::MakeProblem(409, "twin '" + id + "' is faulted (" +
                                          e.twin.state().fault_reason + "); reset it first");
      return;
    } else if (kind == api::RouteId::kPauseTwin && status == core::TwinStatus::kRunning) {
      e.twin.SetPaused(true);
      ctx_.registry.feeds().SourceStopped(id);
      EmitEvent(e, api::EventKind::kPaused, json::object(), ctx_.metrics);
    } else if (kind == api::RouteId::kResumeTwin && status == core::TwinStatus::kPaused) {
      e.twin.SetPaused(false);
      if (e.twin.measured()) e.measured.mut().last_item_steady_ns = SteadyNowNs();
      Reanchor(e, SteadyNowNs());
      shard.Refresh(e);
      EmitEvent(e, api::EventKind::kResumed, json::object(), ctx_.metrics);
    }
    capture = CaptureView(e);
  });
  if (!found) return ProblemResponse(NoTwin(id));
  if (problem) return ProblemResponse(*problem);
  return JsonTextResponse(200, TwinViewText(*capture, true));
}

HttpResponse Router::ForkTwin(const std::string& id, const HttpRequest& request) const {
  const api::Route& route = api::RouteFor(api::RouteId::kForkTwin);
  auto body = ReadJsonBody(request, route.request_content_types, route.request_body_required);
  if (!body) return ProblemResponse(body.problem());
  std::optional<api::Problem> problem;
  std::optional<core::Twin> copy;
  api::TwinIdentity identity;
  const bool found = ctx_.registry.WithTwin(id, [&](TwinEntry& e, Shard&) {
    auto fork = api::ParseForkBody(*body, e.twin.config());
    if (!fork) {
      problem = fork.problem();
      return;
    }
    // Copying a twin forks it: same state, RNG included. A measured twin forks into a simulated
    // twin continuing from its estimate.
    if (e.twin.measured()) {
      copy.emplace(e.twin.ForkSimulated(e.twin.config().seed));
    } else {
      copy.emplace(e.twin);
    }
    api::ApplyChange(*copy, fork->changes);
    identity.id = fork->id.value_or("");
    identity.id_given = fork->id.has_value();
    identity.name = fork->name.value_or("");
    identity.name_given = fork->name.has_value();
    identity.seed_given = true;
  });
  if (!found) return ProblemResponse(NoTwin(id));
  if (problem) return ProblemResponse(*problem);
  // A fork lives where its source does: its server-made id keeps the source's routing key.
  auto created = ctx_.registry.Adopt(std::move(identity), std::move(*copy), RoutingKey(id));
  if (!created) return ProblemResponse(created.problem());
  std::string source;
  api::AppendJsonString(source, id);
  const api::JsonMember forked_from[] = {{"forked_from", source}};
  HttpResponse r = JsonTextResponse(201, TwinViewText(*created->capture, true, forked_from));
  r.headers.emplace_back("Location", TwinLocation(created->id));
  return r;
}

HttpResponse Router::ForecastTwin(const std::string& id, const HttpRequest& request) const {
  const api::Route& route = api::RouteFor(api::RouteId::kForecastTwin);
  auto body = ReadJsonBody(request, route.request_content_types, route.request_body_required);
  if (!body) return ProblemResponse(body.problem());
  std::optional<api::Problem> problem;
  std::shared_ptr<core::Twin> copy;
  api::ForecastRequest forecast;
  const bool found = ctx_.registry.WithTwin(id, [&](TwinEntry& e, Shard&) {
    if (e.twin.state().status == core::TwinStatus::kFaulted) {
      problem = api::MakeProblem(409, "twin '" + id + "' is faulted; reset it first");
      return;
    }
    auto parsed = api::ParseForecastBody(*body, e.twin.config());
    if (!parsed) {
      problem = parsed.problem();
      return;
    }
    forecast = std::move(*parsed);
    // A measured twin's forecast runs simulated twins from its estimate (api::RunEnsemble forks
    // them from this copy, whose estimator holds the posterior the members are drawn from).
    copy = std::make_shared<core::Twin>(e.twin);
  });
  if (!found) return ProblemResponse(NoTwin(id));
  if (problem) return ProblemResponse(*problem);
  // Admission by cost: the estimated CPU of this forecast (its ticks at the measured cost of its
  // integrator's tick), alone against the per-forecast budget, and with the others in flight
  // against the total.
  const CostModel& costs = ctx_.registry.costs();
  const core::IntegratorKind integrator = copy->config().integrator;
  // An ensemble runs its members' ticks: ticks x N.
  const double cpu_s = costs.CpuSeconds(integrator, static_cast<double>(forecast.horizon_ticks) *
                                                        static_cast<double>(forecast.ensemble));
  const auto figure = Figure;
  if (cpu_s > ctx_.forecast_cpu_budget_s) {
    const bool members = forecast.ensemble > 1;
    std::vector<api::FieldProblem> pointers = {{"/horizon_s", "over the forecast CPU budget"}};
    if (members) pointers.push_back({"/ensemble", "over the forecast CPU budget"});
    return ProblemResponse(api::MakeProblem(
        422,
        "this forecast would take about " + figure(cpu_s) + " s of CPU (" +
            std::to_string(forecast.horizon_ticks) + " ticks" +
            (members ? " x " + std::to_string(forecast.ensemble) + " members" : std::string()) +
            " of " + (integrator == core::IntegratorKind::kCvode ? "cvode" : "rk4") + " at " +
            figure(costs.TickCostNs(integrator) * 1e-3) +
            " us), more than one forecast may use (--forecast-cpu-budget-s " +
            figure(ctx_.forecast_cpu_budget_s) +
            (members ? "): shorten horizon_s or lower ensemble" : "): shorten horizon_s"),
        std::move(pointers)));
  }
  auto too_busy = [&](std::string detail) {
    HttpResponse r = ProblemResponse(api::MakeProblem(429, std::move(detail)));
    r.headers.emplace_back("Retry-After", "1");
    return r;
  };
  if (ctx_.metrics.forecasts_in_flight.fetch_add(1) >= ctx_.max_forecasts_in_flight) {
    ctx_.metrics.forecasts_in_flight.fetch_sub(1);
    return too_busy("too many forecasts in progress (" +
                    std::to_string(ctx_.max_forecasts_in_flight) + "); retry shortly");
  }
  {
    const std::int64_t cost_us = std::llround(cpu_s * 1e6);
    const auto budget_us = static_cast<std::int64_t>(ctx_.max_forecast_cpu_s * 1e6);
    std::int64_t before = ctx_.metrics.forecast_cpu_in_flight_us.load();
    bool over = false;
    while (true) {
      // A forecast alone is always admitted (it is within its budget); others must fit beside it.
      if (before > 0 && before + cost_us > budget_us) {
        over = true;
        break;
      }
      if (ctx_.metrics.forecast_cpu_in_flight_us.compare_exchange_weak(before, before + cost_us)) {
        break;
      }
    }
    if (over) {
      ctx_.metrics.forecasts_in_flight.fetch_sub(1);
      return too_busy("the forecasts in progress need about " +
                      figure(static_cast<double>(before) * 1e-6) + " s of CPU and this one " +
                      figure(cpu_s) + " more, over --max-forecast-cpu-s " +
                      figure(ctx_.max_forecast_cpu_s) + "; retry shortly");
    }
  }
  // The in-flight count and cost drop when the last holder goes: the job, then the answer
  // until its bytes are written (an unread answer keeps counting).
  struct InFlight {
    ServerMetrics* metrics;
    std::int64_t cost_us;
    ~InFlight() {
      metrics->forecasts_in_flight.fetch_sub(1);
      metrics->forecast_cpu_in_flight_us.fetch_sub(cost_us);
    }
  };
  std::shared_ptr<InFlight> in_flight(new InFlight{&ctx_.metrics, std::llround(cpu_s * 1e6)});
  HttpResponse r;
  r.cancel = std::make_shared<std::atomic<bool>>(false);
  ServerMetrics* metrics = &ctx_.metrics;
  const std::atomic<bool>* stopping = ctx_.stopping;
  // The job's own CPU budget: the estimate can be wrong (a stiff sea for CVODE); a run past
  // twice the per-forecast budget is stopped.
  const double cpu_limit_s = 2 * ctx_.forecast_cpu_budget_s;
  r.deferred = [copy, forecast, metrics, id, in_flight, cancel = r.cancel, stopping,
                cpu_limit_s]() {
    const double from_t_s = copy->state().t_s;
    const uint64_t from_seq = copy->state().seq;
    const double cpu_start = ThreadCpuSeconds();
    bool over_budget = false;
    auto keep_going = [&] {
      if (cancel->load(std::memory_order_relaxed)) return false;
      if (stopping && stopping->load(std::memory_order_relaxed)) return false;
      if (ThreadCpuSeconds() - cpu_start > cpu_limit_s) {
        over_budget = true;
        return false;
      }
      return true;
    };
    api::EnsembleOutcome ensemble = api::RunEnsemble(*copy, forecast, keep_going);
    const api::ForecastOutcome& out = ensemble.plain;
    if (ensemble.stopped) {
      metrics->forecasts_cancelled_total.fetch_add(1);
      HttpResponse stopped = ProblemResponse(api::MakeProblem(
          503, over_budget ? "the forecast used more than its CPU budget of " +
                                 Figure(cpu_limit_s) + " s and was stopped"
                           : "the forecast was stopped (client gone or server stopping)"));
      stopped.headers.emplace_back("Retry-After", "1");
      return stopped;
    }
    std::string twin, from_t, from_s;
    api::AppendJsonString(twin, id);
    api::AppendJsonNumber(from_t, from_t_s);
    api::AppendJsonInteger(from_s, from_seq);
    std::vector<api::JsonMember> extra = {
        {"twin", twin}, {"from_t_s", from_t}, {"from_seq", from_s}};
    std::string horizon, members;
    if (forecast.ensemble_answer) {
      api::AppendMetricsBlockJson(horizon, ensemble.members.front());
      api::AppendEnsembleJson(members, ensemble.seeds, ensemble.members);
      extra.push_back({"horizon", horizon});
      extra.push_back({"ensemble", members});
    }
    std::string answer;
    api::AppendForecastJson(answer, forecast.horizon_s, out.twin, out.trajectory,
                            forecast.include_trajectory, extra);
    metrics->forecasts_total.fetch_add(1);
    HttpResponse done = JsonTextResponse(200, std::move(answer));
    done.hold = in_flight;
    return done;
  };
  return r;
}

HttpResponse Router::StartPolar(const std::string& id, const HttpRequest& request) const {
  const api::Route& route = api::RouteFor(api::RouteId::kPolarTwin);
  auto body = ReadJsonBody(request, route.request_content_types, route.request_body_required);
  if (!body) return ProblemResponse(body.problem());
  std::optional<api::Problem> problem;
  std::optional<core::Twin> start;
  api::PolarRequest polar;
  const bool found = ctx_.registry.WithTwin(id, [&](TwinEntry& e, Shard&) {
    if (e.twin.state().status == core::TwinStatus::kFaulted) {
      problem = api::MakeProblem(409, "twin '" + id + "' is faulted; reset it first");
      return;
    }
    auto parsed = api::ParsePolarBody(*body, e.twin.config());
    if (!parsed) {
      problem = parsed.problem();
      return;
    }
    polar = std::move(*parsed);
    // A measured twin's polar runs simulated twins from its estimate, like its forecasts.
    start.emplace(e.twin.measured() ? e.twin.ForkSimulated(e.twin.config().seed) : e.twin);
  });
  if (!found) return ProblemResponse(NoTwin(id));
  if (problem) return ProblemResponse(*problem);
  if (!ctx_.jobs) {
    return ProblemResponse(api::MakeProblem(503, "this server runs no job threads"));
  }
  // Its CPU: every realisation's statistics plus a typical settling time (api/polar.h), at the
  // measured cost of the twin's integrator tick.
  const double hz = start->config().control_hz;
  const double ticks = static_cast<double>(polar.cells()) * polar.seeds *
                       (static_cast<double>(polar.horizon_ticks) + api::kTypicalSettleS * hz);
  const double cpu_s = ctx_.registry.costs().CpuSeconds(start->config().integrator, ticks);
  auto submitted = ctx_.jobs->SubmitPolar(id, std::move(*start), std::move(polar), cpu_s);
  if (!submitted) {
    HttpResponse r = ProblemResponse(submitted.problem());
    if (submitted.problem().status == 429) r.headers.emplace_back("Retry-After", "5");
    return r;
  }
  HttpResponse r = JsonTextResponse(202, std::move(submitted->view));
  r.headers.emplace_back("Location", "/api/v1/jobs/" + submitted->id);
  return r;
}

HttpResponse Router::JobRoute(api::RouteId kind, const std::string& job) const {
  if (!ctx_.jobs) {
    if (kind == api::RouteId::kListJobs) return JsonTextResponse(200, "{\"items\":[]}");
    return ProblemResponse(api::MakeProblem(404, "no job '" + job + "'"));
  }
  if (kind == api::RouteId::kListJobs) return JsonTextResponse(200, ctx_.jobs->List());
  if (kind == api::RouteId::kGetJob) {
    std::optional<std::string> view = ctx_.jobs->View(job);
    if (!view) return ProblemResponse(api::MakeProblem(404, "no job '" + job + "'"));
    return JsonTextResponse(200, std::move(*view));
  }
  auto [outcome, view] = ctx_.jobs->Cancel(job);
  switch (outcome) {
    case JobManager::CancelOutcome::kUnknown:
      return ProblemResponse(api::MakeProblem(404, "no job '" + job + "'"));
    case JobManager::CancelOutcome::kForgotten: {
      HttpResponse r;
      r.status = 204;
      return r;
    }
    case JobManager::CancelOutcome::kCancelled:
      break;
  }
  return JsonTextResponse(200, std::move(view));
}

HttpResponse Router::Measurements(const std::string& id, const HttpRequest& request) const {
  const int64_t arrival_ns = SteadyNowNs();
  const std::string type = MediaType(request.content_type);
  enum class Form { kJson, kCsv, kNmea } form;
  if (type == "application/json") {
    form = Form::kJson;
  } else if (type == "text/csv") {
    form = Form::kCsv;
  } else if (type == "text/plain") {
    form = Form::kNmea;
  } else {
    return ProblemResponse(api::MakeProblem(
        415, "Content-Type '" + request.content_type +
                 "' is not accepted here; send application/json, text/csv or text/plain (NMEA)"));
  }
  // Refusals of the whole batch: not a measured twin, paused or faulted (the reason labels the
  // items' count in shiptwin_measurements_rejected_total).
  std::string_view refused_reason;
  auto refusal = [&](const TwinEntry& e) -> std::optional<api::Problem> {
    if (!e.twin.measured()) {
      refused_reason = "not_measured";
      return api::MakeProblem(409, "twin '" + id + "' is not a measured twin (source " +
                                       "\"simulated\"): it takes no measurements");
    }
    refused_reason = "paused";
    switch (e.twin.state().status) {
      case core::TwinStatus::kPaused:
        return api::MakeProblem(409, "twin '" + id + "' is paused: resume it first");
      case core::TwinStatus::kFaulted:
        return api::MakeProblem(409, "twin '" + id + "' is faulted (" +
                                         e.twin.state().fault_reason + "); reset it first");
      case core::TwinStatus::kRunning:
        break;
    }
    return std::nullopt;
  };
  std::optional<api::Problem> problem;
  // NMEA lines carry no sample time: stamped with the twin's clock offset, read first.
  double stamp_t_s = 0;
  if (form == Form::kNmea) {
    if (!ctx_.registry.WithTwin(id, [&](TwinEntry& e, Shard&) {
          problem = refusal(e);
          if (!problem) {
            stamp_t_s = StampShipTime(e.measured, e.twin.config().sensors, WallNowNs());
          }
        })) {
      return ProblemResponse(NoTwin(id));
    }
    if (problem) {
      ctx_.metrics.measurements.Rejected(refused_reason, 1);  // one body is one sample
      return ProblemResponse(*problem);
    }
  }
  auto parsed = form == Form::kJson  ? api::ParseMeasurementsJson(request.body)
                : form == Form::kCsv ? api::ParseMeasurementsCsv(request.body)
                                     : api::ParseMeasurementsNmea(request.body, stamp_t_s);
  if (!parsed) return ProblemResponse(parsed.problem());
  MeasureOutcome outcome;
  outcome.rejected = std::move(parsed->rejected);
  outcome.ignored = parsed->ignored;
  const size_t items = parsed->items.size();
  const bool found = ctx_.registry.WithTwin(id, [&](TwinEntry& e, Shard&) {
    problem = refusal(e);
    if (problem) return;
    ApplyMeasurements(e, parsed->items, MeasurePath::kRest,
                      form == Form::kNmea ? stamp_t_s : kAllTimed, arrival_ns, ctx_.metrics,
                      outcome);
  });
  if (!found) return ProblemResponse(NoTwin(id));
  if (problem) {
    // Counted by item, under the refusal's reason (the parser's rejects under theirs).
    CountRejections(outcome.rejected, ctx_.metrics);
    ctx_.metrics.measurements.Rejected(refused_reason, items);
    return ProblemResponse(*problem);
  }
  return JsonTextResponse(202, MeasureAckBody(outcome));
}

HttpResponse Router::Telemetry(const std::string& id, const json& query,
                               const HttpRequest& request) const {
  // last_s beyond --history-s is clamped (the answer says what it covers), so a client asking for
  // a longer window than this server keeps gets what there is rather than an error. An answer
  // holds at most `limit` frames; next_cursor (the seq of its last frame) continues after it.
  double last_s = ctx_.history_s;  // ranges and the format enum checked against the routes table
  if (auto l = query.find("last_s"); l != query.end()) {
    last_s = std::min(l->get<double>(), ctx_.history_s);
  }
  size_t limit = api::kDefaultTelemetryPage;
  if (auto l = query.find("limit"); l != query.end()) limit = l->get<size_t>();
  std::optional<uint64_t> after;
  if (auto c = query.find("cursor"); c != query.end()) {
    const std::string text = c->get<std::string>();
    uint64_t seq = 0;
    const auto [end, ec] = std::from_chars(text.data(), text.data() + text.size(), seq);
    if (text.empty() || ec != std::errc() || end != text.data() + text.size() ||
        seq > 9007199254740991ULL) {
      return ProblemResponse(QueryProblem("cursor", "not a cursor this server gave"));
    }
    after = seq;
  }
  std::vector<HistoryRecord> records;
  bool more = false;
  double telemetry_hz = 0;
  if (!ctx_.registry.WithTwin(id, [&](TwinEntry& e, Shard&) {
        records = e.history.Page(after, last_s, limit, more);
        telemetry_hz = e.twin.config().telemetry_hz;
      })) {
    return ProblemResponse(NoTwin(id));
  }
  std::optional<std::string> next;
  if (more && !records.empty()) next = std::to_string(records.back().sample.seq);
  HttpResponse r;
  if (WantsCsv(request, query)) {
    r.content_type = "text/csv; charset=utf-8; header=present";
    r.body = api::TelemetryCsvHeader();
    r.body.reserve(r.body.size() + records.size() * 320);
    for (const HistoryRecord& rec : records) {
      api::AppendTelemetryCsvRow(r.body, id, rec.sample, rec.wall_unix_ns);
    }
    if (next) r.headers.emplace_back("X-Next-Cursor", *next);
    return r;
  }
  r.content_type = "application/json";
  r.body.reserve(128 + records.size() * 560);
  r.body = "{\"twin\":";
  api::AppendJsonString(r.body, id);
  r.body += ",\"telemetry_hz\":";
  api::AppendJsonNumber(r.body, telemetry_hz);
  r.body += ",\"last_s\":";
  api::AppendJsonNumber(r.body, last_s);
  r.body += ",\"history_s\":";
  api::AppendJsonNumber(r.body, ctx_.history_s);
  r.body += ",\"items\":[";
  for (size_t i = 0; i < records.size(); ++i) {
    if (i) r.body += ',';
    api::AppendTelemetryFrameJson(r.body, id, records[i].sample, records[i].wall_unix_ns);
  }
  r.body += "],\"next_cursor\":";
  if (next) {
    api::AppendJsonString(r.body, *next);
  } else {
    r.body += "null";
  }
  r.body += "}\n";
  return r;
}

HttpResponse Router::Events(const std::string& id, const json&) const {
  std::vector<SharedText> events;
  if (!ctx_.registry.WithTwin(id, [&](TwinEntry& e, Shard&) {
        for (const EventRecord& ev : e.events) events.push_back(ev.json);
      })) {
    return ProblemResponse(NoTwin(id));
  }
  HttpResponse r;
  r.content_type = "application/json";
  r.body = "{\"twin\":";
  api::AppendJsonString(r.body, id);
  r.body += ",\"items\":[";
  for (size_t i = 0; i < events.size(); ++i) {
    if (i) r.body += ',';
    r.body += *events[i];
  }
  r.body += "],\"next_cursor\":null}\n";
  return r;
}

HttpResponse Router::TwinMetrics(const std::string& id) const {
  std::string body, twin, t_s, window_s;
  api::AppendJsonString(twin, id);
  if (!ctx_.registry.WithTwin(id, [&](TwinEntry& e, Shard&) {
        api::AppendJsonNumber(t_s, e.twin.state().t_s);
        api::AppendJsonNumber(window_s, e.twin.config().metrics_window_s);
        const api::JsonMember at[] = {{"twin", twin}, {"t_s", t_s}, {"metrics_window_s", window_s}};
        api::AppendMetricsJson(body, e.twin.Metrics(), at);
      })) {
    return ProblemResponse(NoTwin(id));
  }
  return JsonTextResponse(200, std::move(body));
}

HttpResponse Router::Static(const HttpRequest&, std::string_view path) const {
  StaticLookup found = ctx_.static_files.Lookup(path);
  HttpResponse r;
  if (!found.file) {
    r = ProblemResponse(api::MakeProblem(found.status == 400 ? 400 : 404, found.detail));
  } else {
    r.content_type = std::move(found.file->content_type);
    r.body = std::move(found.file->body);
    r.headers.emplace_back("Cache-Control", "no-cache");
  }
  r.route = "static";
  return r;
}

std::variant<StreamTarget, HttpResponse> Router::ResolveStream(const HttpRequest& request) const {
  const std::string_view target = request.target;
  const auto qpos = target.find('?');
  const std::string_view path = target.substr(0, qpos);
  const std::string_view query_text =
      qpos == std::string_view::npos ? std::string_view{} : target.substr(qpos + 1);
  auto label = [](HttpResponse r, std::string_view route) {
    r.route = std::string(route);
    return r;
  };
  if (request.method != "GET") {
    HttpResponse r = ProblemResponse(api::MakeProblem(405, "a WebSocket upgrade is a GET"));
    r.headers.emplace_back("Allow", "GET");
    return r;
  }
  const api::RouteMatch match = api::MatchRoute(api::Method::kGet, path);
  if (match.kind != api::RouteMatch::Kind::kFound || !match.route->websocket) {
    return ProblemResponse(api::MakeProblem(404, "no WebSocket endpoint at " + std::string(path)));
  }
  auto query = ParseQuery(query_text);
  if (!query) {
    return label(ProblemResponse(api::MakeProblem(400, "malformed query string")),
                 match.route->path);
  }
  auto checked = ValidateQuery(*match.route, *query);
  if (!checked) return label(ProblemResponse(checked.problem()), match.route->path);
  StreamTarget t;
  t.route = match.route->id;
  t.twin_id = match.id;
  if (checked->contains("hz")) t.hz = (*checked)["hz"].get<double>();
  if (checked->contains("since_seq")) t.since_seq = (*checked)["since_seq"].get<uint64_t>();
  if (t.route == api::RouteId::kSignalKStream) {
    if (checked->contains("startTime") || checked->contains("playbackRate")) {
      return label(ProblemResponse(api::MakeProblem(
                       501, "history playback (startTime, playbackRate) is not supported")),
                   match.route->path);
    }
    if (checked->contains("subscribe")) {
      t.signalk_subscribe = (*checked)["subscribe"].get<std::string>();
    }
    if (checked->contains("sendCachedValues")) {
      t.signalk_cached_values = (*checked)["sendCachedValues"].get<std::string>() == "true";
    }
  }
  if (t.route == api::RouteId::kStreamTwin) {
    size_t subscribers = 0;
    bool exists = ctx_.registry.WithTwin(
        t.twin_id, [&](TwinEntry& e, Shard&) { subscribers = e.subscribers.size(); });
    if (!exists) return label(ProblemResponse(NoTwin(t.twin_id)), match.route->path);
    const int64_t most = ctx_.registry.options().max_subscribers_per_twin;
    if (most > 0 && static_cast<int64_t>(subscribers) >= most) {
      HttpResponse r = ProblemResponse(
          api::MakeProblem(429, "twin '" + t.twin_id + "' has " + std::to_string(most) +
                                    " subscribers, the most allowed (--max-subscribers-per-twin)"));
      r.headers.emplace_back("Retry-After", "5");
      return label(std::move(r), match.route->path);
    }
  }
  return t;
}

}  // namespace shiptwin::server
