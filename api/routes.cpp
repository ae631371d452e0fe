#include "api/routes.h"

#include <charconv>
#include <cmath>
#include <cstdint>

#include <string>

#include "api/nmea.h"

namespace shiptwin::api {

const char* ToString(Method method) {
  switch (method) {
    case Method::kGet:
      return "GET";
    case Method::kPost:
      return "POST";
    case Method::kPut:
      return "PUT";
    case Method::kPatch:
      return "PATCH";
    case Method::kDelete:
      return "DELETE";
  }
  return "GET";
}

std::optional<Method> ParseMethod(std::string_view text) {
  if (text == "GET") return Method::kGet;
  if (text == "POST") return Method::kPost;
  if (text == "PUT") return Method::kPut;
  if (text == "PATCH") return Method::kPatch;
  if (text == "DELETE") return Method::kDelete;
  return std::nullopt;
}

namespace {

FieldSpec Query(std::string_view name, FieldType type, std::string_view description) {
  FieldSpec f;
  f.pointer = name;
  f.type = type;
  f.description = description;
  return f;
}

std::vector<FieldSpec> ListQuery() {
  FieldSpec limit = Query("limit", FieldType::kInteger, "Page size");
  limit.min = 1;
  limit.max = 500;
  limit.default_json = "100";
  FieldSpec cursor =
      Query("cursor", FieldType::kString, "Opaque cursor from the previous page's next_cursor");
  return {limit, cursor};
}

FieldSpec StreamHz(std::string_view description) {
  FieldSpec hz = Query("hz", FieldType::kNumber, description);
  hz.unit = "Hz";
  hz.min = 0;
  hz.min_exclusive = true;
  hz.max = 100;
  hz.default_note = "the twin's telemetry_hz";
  return hz;
}

std::vector<FieldSpec> TwinStreamQuery() {
  FieldSpec since = Query("since_seq", FieldType::kInteger,
                          "Start with a replay of the held frames after this seq (a gap message "
                          "for those no longer held), then live frames");
  since.min = 0;
  since.max = 9007199254740991.0;  // 2^53 - 1: exact as a JSON number
  return {StreamHz("Frame rate for this client (regular strides of the twin's frames)"), since};
}

std::vector<FieldSpec> NmeaQuery() {
  FieldSpec hz = Query("hz", FieldType::kNumber,
                       "Sentence sets per second (every round(telemetry_hz / hz)-th frame of the "
                       "twin, so at most its telemetry_hz)");
  hz.unit = "Hz";
  hz.min = kNmeaMinHz;
  hz.max = kNmeaMaxHz;
  hz.default_json = "10";  // kNmeaDefaultHz (a string_view: a literal)
  static_assert(kNmeaDefaultHz == 10);
  return {hz};
}

std::vector<FieldSpec> TelemetryQuery() {
  FieldSpec last = Query("last_s", FieldType::kNumber,
                         "Seconds of simulated history to return, from the newest frame back "
                         "(at most --history-s)");
  last.unit = "s";
  last.min = 0;
  last.min_exclusive = true;
  last.default_note = "the whole ring buffer";
  FieldSpec format =
      Query("format", FieldType::kEnum, "json (frames) or csv (same as Accept: text/csv)");
  format.enum_values = {"json", "csv"};
  format.default_json = "\"json\"";
  FieldSpec limit = Query("limit", FieldType::kInteger,
                          "Most frames in this page (oldest first); next_cursor (JSON) or the "
                          "X-Next-Cursor header (CSV) continues after it");
  limit.min = 1;
  limit.max = static_cast<double>(kMaxTelemetryPage);
  limit.default_json = "2000";  // kDefaultTelemetryPage (a string_view: a literal)
  static_assert(kDefaultTelemetryPage == 2000);
  FieldSpec cursor = Query("cursor", FieldType::kString,
                           "next_cursor of the previous page: continue after its last frame "
                           "(last_s is then not applied)");
  return {last, format, limit, cursor};
}

std::vector<FieldSpec> SignalKStreamQuery() {
  FieldSpec subscribe = Query("subscribe", FieldType::kEnum,
                              "What the stream starts with: self (the self vessel), all (every "
                              "twin, including those created later) or none (until a subscribe "
                              "message)");
  subscribe.enum_values = {"self", "all", "none"};
  subscribe.default_json = "\"self\"";
  FieldSpec cached = Query("sendCachedValues", FieldType::kEnum,
                           "true: each vessel's current values follow its meta delta at once; "
                           "false: its values start with the twin's next telemetry frame");
  cached.enum_values = {"true", "false"};
  cached.default_json = "\"true\"";
  FieldSpec meta = Query("sendMeta", FieldType::kEnum,
                         "all: a meta delta precedes each vessel's values (always sent)");
  meta.enum_values = {"all"};
  FieldSpec start = Query("startTime", FieldType::kString,
                          "History playback: not supported (501 Not Implemented)");
  FieldSpec rate = Query("playbackRate", FieldType::kString,
                         "History playback: not supported (501 Not Implemented)");
  return {subscribe, cached, meta, start, rate};
}

// One row of the route table: what every route has, then what only some have (a JSON body,
// the answer, the query, the problem statuses, a WebSocket upgrade).
struct RouteRow {
  Route r;
  RouteRow& Body(std::string_view schema, bool required,
                 std::vector<std::string_view> types = {"application/json"}) {
    r.request_schema = schema;
    r.request_body_required = required;
    r.request_content_types = std::move(types);
    return *this;
  }
  RouteRow& Answer(int status, std::string_view schema, std::string_view type = {}) {
    r.success_status = status;
    r.response_schema = schema;
    r.response_content_type = !type.empty() || schema.empty() ? type : "application/json";
    return *this;
  }
  RouteRow& AlsoAs(std::vector<std::string_view> types) {
    r.alt_response_content_types = std::move(types);
    return *this;
  }
  RouteRow& Query(std::vector<FieldSpec> query) {
    r.query = std::move(query);
    return *this;
  }
  RouteRow& Errors(std::vector<int> statuses) {
    r.error_statuses = std::move(statuses);
    return *this;
  }
  RouteRow& WebSocket() {
    r.websocket = true;
    return *this;
  }
  RouteRow& AlsoAnswers(std::vector<int> statuses) {
    r.other_success_statuses = std::move(statuses);
    return *this;
  }
  operator Route() const { return r; }  // NOLINT
};
RouteRow R(RouteId id, Method method, std::string_view path, std::string_view operation_id,
           std::string_view tag, std::string_view summary) {
  RouteRow row;
  row.r.id = id;
  row.r.method = method;
  row.r.path = path;
  row.r.operation_id = operation_id;
  row.r.summary = summary;
  row.r.tag = tag;
  return row;
}

const std::vector<Route>& BuildRoutes() {
  using M = Method;
  const std::vector<int> body_errors = {400, 404, 413, 415, 422};
  static const std::vector<Route> routes = {
      R(RouteId::kCreateTwin, M::kPost, "/api/v1/twins", "createTwin", "twins",
        "Create a twin (id from X-Twin-Id or made by the server)")
          .Body("TwinConfig", false)
          .Answer(201, "TwinView")
          .Errors({400, 409, 413, 415, 422, 429}),
      R(RouteId::kListTwins, M::kGet, "/api/v1/twins", "listTwins", "twins",
        "List twins (views without state), paged")
          .Answer(200, "TwinList")
          .Query(ListQuery())
          .Errors({400, 422}),
      R(RouteId::kGetTwin, M::kGet, "/api/v1/twins/{id}", "getTwin", "twins", "Get a twin's view")
          .Answer(200, "TwinView")
          .Errors({404}),
      R(RouteId::kPutTwin, M::kPut, "/api/v1/twins/{id}", "putTwin", "twins",
        "Create a twin with this id (201), or confirm an identical one (200); 409 if it exists "
        "with another configuration")
          .Body("TwinConfig", true)
          .Answer(201, "TwinView")
          .Errors({400, 409, 413, 415, 422, 429})
          .AlsoAnswers({200}),
      R(RouteId::kPatchTwin, M::kPatch, "/api/v1/twins/{id}", "patchTwin", "twins",
        "Merge patch (RFC 7386) over name, speed_mps, time_scale, telemetry_hz and a measured "
        "twin's sensors")
          .Body("TwinPatch", true, {"application/merge-patch+json", "application/json"})
          .Answer(200, "TwinView")
          .Errors(body_errors),
      R(RouteId::kDeleteTwin, M::kDelete, "/api/v1/twins/{id}", "deleteTwin", "twins",
        "Delete a twin; its streams get a deleted event and close with 1000")
          .Answer(204, "")
          .Errors({404}),
      R(RouteId::kSetHeading, M::kPut, "/api/v1/twins/{id}/heading", "setHeading", "control",
        "Set the heading setpoint")
          .Body("HeadingRequest", true)
          .Answer(200, "TwinView")
          .Errors(body_errors),
      R(RouteId::kSetSeaState, M::kPut, "/api/v1/twins/{id}/sea-state", "setSeaState", "control",
        "Change the sea (preset or hs_m + t1_s, encounter angle and mode); merges onto the "
        "current sea")
          .Body("SeaStateRequest", true)
          .Answer(200, "TwinView")
          .Errors(body_errors),
      R(RouteId::kSetController, M::kPut, "/api/v1/twins/{id}/controller", "setController",
        "control",
        "Change controller mode and gains (bumpless: the command slews from the actual position "
        "at the rate limits)")
          .Body("ControllerRequest", true)
          .Answer(200, "TwinView")
          .Errors(body_errors),
      R(RouteId::kPauseTwin, M::kPost, "/api/v1/twins/{id}/pause", "pauseTwin", "control",
        "Pause a twin")
          .Answer(200, "TwinView")
          .Errors({404, 409}),
      R(RouteId::kResumeTwin, M::kPost, "/api/v1/twins/{id}/resume", "resumeTwin", "control",
        "Resume a paused twin")
          .Answer(200, "TwinView")
          .Errors({404, 409}),
      R(RouteId::kResetTwin, M::kPost, "/api/v1/twins/{id}/reset", "resetTwin", "control",
        "Reset: t = 0, same seed, metrics and fault cleared (seq keeps counting)")
          .Answer(200, "TwinView")
          .Errors({404}),
      R(RouteId::kForkTwin, M::kPost, "/api/v1/twins/{id}/fork", "forkTwin", "twins",
        "Fork: a new twin continuing from this one's exact state, with optional changes")
          .Body("ForkRequest", false)
          .Answer(201, "TwinView")
          .Errors({400, 404, 409, 413, 415, 422, 429}),
      R(RouteId::kForecastTwin, M::kPost, "/api/v1/twins/{id}/forecast", "forecastTwin", "twins",
        "Predict metrics (and optionally the trajectory) over a horizon on a copy; with no "
        "changes it equals the live twin at t + horizon, bit for bit")
          .Body("ForecastRequest", true)
          .Answer(200, "ForecastResult")
          .Errors({400, 404, 409, 413, 415, 422, 429, 503}),
      R(RouteId::kPolarTwin, M::kPost, "/api/v1/twins/{id}/polar", "startPolar", "jobs",
        "Start a roll-polar job: every course and speed of a grid forecast from the twin's state "
        "now over several wave realisations; 202 with the job's Location")
          .Body("PolarRequest", true)
          .Answer(202, "Job")
          .Errors({400, 404, 409, 413, 415, 422, 429}),
      R(RouteId::kListJobs, M::kGet, "/api/v1/jobs", "listJobs", "jobs",
        "The jobs queued, running and recently finished (newest first; not persisted)")
          .Answer(200, "JobList"),
      R(RouteId::kGetJob, M::kGet, "/api/v1/jobs/{job}", "getJob", "jobs",
        "A job's status and progress, and its result once done")
          .Answer(200, "Job")
          .Errors({404}),
      R(RouteId::kDeleteJob, M::kDelete, "/api/v1/jobs/{job}", "deleteJob", "jobs",
        "Cancel a queued or running job (200, its view), or forget a finished one (204)")
          .Answer(200, "Job")
          .Errors({404})
          .AlsoAnswers({204}),
      R(RouteId::kGetTelemetry, M::kGet, "/api/v1/twins/{id}/telemetry", "getTelemetry", "twins",
        "Telemetry history from the ring buffer, as JSON frames or CSV")
          .Answer(200, "TelemetryHistory")
          .AlsoAs({"text/csv"})
          .Query(TelemetryQuery())
          .Errors({400, 404, 422}),
      R(RouteId::kGetEvents, M::kGet, "/api/v1/twins/{id}/events", "getEvents", "twins",
        "The twin's event log")
          .Answer(200, "EventList")
          .Errors({404}),
      R(RouteId::kGetTwinMetrics, M::kGet, "/api/v1/twins/{id}/metrics", "getTwinMetrics", "twins",
        "Metrics since reset and over the sliding window")
          .Answer(200, "Metrics")
          .Errors({404}),
      R(RouteId::kPostMeasurements, M::kPost, "/api/v1/twins/{id}/measurements", "postMeasurements",
        "measurements",
        "Feed a measured twin: a batch of measurement items (JSON), CSV rows with a header, or "
        "NMEA 0183 lines (one sample, stamped on arrival); each item is applied or rejected on "
        "its own")
          .Body("MeasurementBatch", true, {"application/json", "text/csv", "text/plain"})
          .Answer(202, "MeasurementAck")
          .Errors({400, 404, 409, 413, 415, 422, 429}),
      R(RouteId::kStreamTwin, M::kGet, "/api/v1/twins/{id}/stream", "streamTwin", "stream",
        "WebSocket: hello, then telemetry frames and events of one twin")
          .Answer(101, "")
          .Query(TwinStreamQuery())
          .Errors({400, 403, 404, 422, 426, 429})
          .WebSocket(),
      R(RouteId::kStreamFleet, M::kGet, "/api/v1/stream", "streamFleet", "stream",
        "WebSocket: subscribe to many twins ({\"op\":\"subscribe\",\"twins\":[...],\"hz\"})")
          .Answer(101, "")
          .Query({StreamHz("Default rate of later subscribes")})
          .Errors({400, 403, 422, 426, 429})
          .WebSocket(),
      R(RouteId::kNmeaTwin, M::kGet, "/api/v1/twins/{id}/nmea", "streamTwinNmea", "stream",
        "NMEA 0183 sentences of one twin (RMC, GGA, VTG, HDT, THS, ROT, RSA, XDR roll, VHW), one "
        "set per period, as a chunked text/plain stream until the twin is deleted")
          .Answer(200, "", "text/plain; charset=us-ascii")
          .Query(NmeaQuery())
          .Errors({400, 404, 422, 429}),
      R(RouteId::kNmeaInfo, M::kGet, "/api/v1/nmea", "getNmeaInfo", "meta",
        "How this server serves NMEA 0183: the --nmea-port TCP source (address, port, twin, "
        "rate) or null, and the HTTP stream's rates")
          .Answer(200, "NmeaInfo"),
      R(RouteId::kGetOpenApi, M::kGet, "/api/v1/openapi.json", "getOpenApi", "meta",
        "This OpenAPI 3 document")
          .Answer(200, "OpenApiDocument"),
      R(RouteId::kGetVersion, M::kGet, "/api/v1/version", "getVersion", "meta",
        "Version, build and schema version")
          .Answer(200, "Version"),
      R(RouteId::kGetSeaStates, M::kGet, "/api/v1/sea-states", "getSeaStates", "meta",
        "The sea-state presets: significant wave height and mean period of each sea_state")
          .Answer(200, "SeaStateList"),
      R(RouteId::kLivez, M::kGet, "/livez", "livez", "probes", "Liveness probe")
          .Answer(200, "Probe"),
      R(RouteId::kReadyz, M::kGet, "/readyz", "readyz", "probes",
        "Readiness probe: 503 until restore is done, while draining and while snapshots keep "
        "failing")
          .Answer(200, "Probe")
          .Errors({503}),
      R(RouteId::kPrometheusMetrics, M::kGet, "/metrics", "getPrometheusMetrics", "probes",
        "Prometheus text exposition (no per-twin labels)")
          .Answer(200, "", "text/plain; version=0.0.4"),
      R(RouteId::kSignalKDiscovery, M::kGet, "/signalk", "signalkDiscovery", "signalk",
        "Signal K discovery: the v1 endpoints (REST and stream URLs for the scheme and host the "
        "request used) and the server")
          .Answer(200, "SignalKDiscovery"),
      R(RouteId::kSignalKModel, M::kGet, "/signalk/v1/api/", "signalkModel", "signalk",
        "Signal K full model: version, self, every twin of this replica under vessels, sources")
          .Answer(200, "SignalKModel")
          .Errors({401, 403}),
      R(RouteId::kSignalKVessels, M::kGet, "/signalk/v1/api/vessels", "signalkVessels", "signalk",
        "Signal K vessels: every twin of this replica by its urn:mrn:signalk:uuid key")
          .Answer(200, "SignalKVessels")
          .Errors({401, 403}),
      R(RouteId::kSignalKVessel, M::kGet, "/signalk/v1/api/vessels/{vessel}", "signalkVessel",
        "signalk", "Signal K vessel: one twin's subtree (key, or self)")
          .Answer(200, "SignalKVessel")
          .Errors({401, 403, 404}),
      R(RouteId::kSignalKVesselPath, M::kGet, "/signalk/v1/api/vessels/{vessel}/{path}",
        "signalkVesselPath", "signalk",
        "Signal K data below a vessel, to any depth (navigation/headingTrue, "
        "navigation/headingTrue/value, ...)")
          .Answer(200, "SignalKValue")
          .Errors({401, 403, 404}),
      R(RouteId::kSignalKSelf, M::kGet, "/signalk/v1/api/self", "signalkSelf", "signalk",
        "Signal K self: the self vessel's context (vessels.urn:mrn:signalk:uuid:...)")
          .Answer(200, "SignalKSelf")
          .Errors({401, 403}),
      R(RouteId::kSignalKSources, M::kGet, "/signalk/v1/api/sources", "signalkSources", "signalk",
        "Signal K sources: the one source every value names")
          .Answer(200, "SignalKSources")
          .Errors({401, 403}),
      R(RouteId::kSignalKStream, M::kGet, "/signalk/v1/stream", "signalkStream", "signalk",
        "WebSocket: Signal K hello, then delta messages; subscribe/unsubscribe messages")
          .Answer(101, "")
          .Query(SignalKStreamQuery())
          .Errors({400, 401, 403, 422, 426, 501})
          .WebSocket(),
      R(RouteId::kSignalKLogin, M::kPost, "/signalk/v1/auth/login", "signalkLogin", "signalk",
        "Signal K login: not implemented (501); send the API key as Authorization: Bearer")
          .Answer(501, "")
          .Errors({501}),
  };
  return routes;
}

// Segment-wise match of `path` against `tmpl`; a {name} segment matches one non-empty segment,
// a final {path} the rest (one or more non-empty segments).
bool MatchTemplate(std::string_view tmpl, std::string_view path, std::string_view* id,
                   std::string_view* rest) {
  while (true) {
    if (tmpl.empty() || path.empty()) return tmpl.empty() && path.empty();
    if (tmpl[0] != '/' || path[0] != '/') return false;
    tmpl.remove_prefix(1);
    path.remove_prefix(1);
    if (tmpl == "{path}") {
      if (path.empty() || path.back() == '/' || path.find("//") != std::string_view::npos) {
        return false;
      }
      *rest = path;
      return true;
    }
    const size_t te = tmpl.find('/'), pe = path.find('/');
    const std::string_view tseg = tmpl.substr(0, te), pseg = path.substr(0, pe);
    if (tseg.size() > 2 && tseg.front() == '{' && tseg.back() == '}') {
      if (pseg.empty()) return false;
      *id = pseg;
    } else if (tseg != pseg) {
      return false;
    }
    tmpl = te == std::string_view::npos ? std::string_view{} : tmpl.substr(te);
    path = pe == std::string_view::npos ? std::string_view{} : path.substr(pe);
  }
}

}  // namespace

std::span<const Route> Routes() { return BuildRoutes(); }

const Route& RouteFor(RouteId id) {
  for (const Route& r : Routes()) {
    if (r.id == id) return r;
  }
  return Routes().front();  // unreachable: every RouteId has a row (unit-tested)
}

RouteMatch MatchRoute(Method method, std::string_view path) {
  RouteMatch m;
  m.allowed.reserve(8);
  for (const Route& r : Routes()) {
    std::string_view id, rest;
    if (!MatchTemplate(r.path, path, &id, &rest)) continue;
    m.allowed.push_back(r.method);
    if (r.method == method && m.route == nullptr) {
      m.route = &r;
      m.id = std::string(id);
      m.rest = std::string(rest);
    }
  }
  if (m.route != nullptr) {
    m.kind = RouteMatch::Kind::kFound;
  } else if (!m.allowed.empty()) {
    m.kind = RouteMatch::Kind::kMethodNotAllowed;
  }
  return m;
}

Result<nlohmann::json> ParseRouteQuery(const Route& route, const QueryParameters& params,
                                       std::span<const std::string_view> also_allowed) {
  try {
    ProblemCollector problems;
    nlohmann::json out = nlohmann::json::object();
    for (size_t i = 0; i < params.size(); ++i) {
      const std::string& name = params[i].first;
      const std::string& text = params[i].second;
      const std::string at = JsonPointerAppend("/query", name);
      bool repeated = false;
      for (size_t k = 0; k < i; ++k) repeated = repeated || params[k].first == name;
      if (repeated) {
        problems.ValueError(at, "given more than once");
        continue;
      }
      const FieldSpec* spec = nullptr;
      for (const FieldSpec& q : route.query) {
        if (q.pointer == name) spec = &q;
      }
      if (spec == nullptr) {
        bool allowed = false;
        for (std::string_view a : also_allowed) allowed = allowed || a == name;
        if (!allowed) problems.ValueError(at, "unknown query parameter");
        continue;
      }
      // Text -> a JSON value of the row's type. Text that is no number at all (or not a finite
      // one) is a wrong type, 400; a number that is out of range or not integral is for
      // CheckField to judge, 422.
      nlohmann::json value;
      if (spec->type == FieldType::kNumber || spec->type == FieldType::kInteger) {
        const char* begin = text.data();
        const char* end = begin + text.size();
        // The whole text as a value of v's type.
        const auto whole = [&](auto& v) {
          const auto [p, ec] = std::from_chars(begin, end, v);
          return !text.empty() && ec == std::errc() && p == end;
        };
        uint64_t u = 0;
        int64_t i64 = 0;
        double d = 0;
        const bool integer = spec->type == FieldType::kInteger;
        if (integer && whole(u)) {
          value = u;
        } else if (integer && whole(i64)) {
          value = i64;
        } else if (whole(d) && std::isfinite(d)) {
          value = d;
        } else {
          problems.TypeError(
              at, std::string("must be ") +
                      (spec->type == FieldType::kInteger ? "an integer" : "a finite number") +
                      ", got '" + text + "'");
          continue;
        }
      } else {
        value = text;
      }
      if (CheckField(*spec, value, at, problems)) out[name] = std::move(value);
    }
    if (!problems.empty()) return problems.Build();
    return out;
  } catch (const std::exception& e) {
    return MakeProblem(400, std::string("invalid query: ") + e.what());
  }
}

std::string AllowHeader(std::span<const Method> methods) {
  std::string out;
  for (Method m : methods) {
    if (!out.empty()) out += ", ";
    out += ToString(m);
  }
  return out;
}

}  // namespace shiptwin::api
