// The table of every route shiptwin-server serves (docs/api.md "REST", "WebSocket", and the
// probes outside /api/v1). The server's router dispatches from it (by RouteId) and the OpenAPI
// document lists exactly these routes, so the two cannot disagree. The static dashboard at `/`
// is the router's fallback for GET and is not an API route.
#pragma once

#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

#include "api/config_schema.h"
#include "api/problem.h"

namespace shiptwin::api {

// GET /twins/{id}/telemetry pages: frames per answer by default and at most (a page of JSON
// frames is ~0.7 kB a frame, so an answer stays within a few MB whatever the history holds).
inline constexpr size_t kDefaultTelemetryPage = 2000;
inline constexpr size_t kMaxTelemetryPage = 5000;

enum class Method { kGet, kPost, kPut, kPatch, kDelete };
const char* ToString(Method method);  // "GET", ...
std::optional<Method> ParseMethod(std::string_view text);

enum class RouteId {
  kCreateTwin,
  kListTwins,
  kGetTwin,
  kPutTwin,
  kPatchTwin,
  kDeleteTwin,
  kSetHeading,
  kSetSeaState,
  kSetController,
  kPauseTwin,
  kResumeTwin,
  kResetTwin,
  kForkTwin,
  kForecastTwin,
  kPolarTwin,  // POST: starts a polar job (server/jobs.h)
  kListJobs,
  kGetJob,
  kDeleteJob,
  kGetTelemetry,
  kGetEvents,
  kGetTwinMetrics,
  kPostMeasurements,  // a measured twin's measurements (JSON items, CSV, NMEA 0183)
  kStreamTwin,        // WebSocket upgrade
  kStreamFleet,       // WebSocket upgrade
  kNmeaTwin,          // chunked text/plain stream of NMEA 0183 sentences
  kNmeaInfo,          // how this server serves NMEA 0183 (the TCP port, the rates)
  kGetOpenApi,
  kGetVersion,
  kGetSeaStates,
  kLivez,
  kReadyz,
  kPrometheusMetrics,
  // Signal K v1 (docs/api.md "Signal K").
  kSignalKDiscovery,
  kSignalKModel,
  kSignalKVessels,
  kSignalKVessel,
  kSignalKVesselPath,
  kSignalKSelf,
  kSignalKSources,
  kSignalKStream,  // WebSocket upgrade
  kSignalKLogin,
};

struct Route {
  RouteId id;
  Method method;
  std::string_view path;          // template, e.g. "/api/v1/twins/{id}/heading"
  std::string_view operation_id;  // OpenAPI operationId, e.g. "setHeading"
  std::string_view summary;
  std::string_view tag;  // "twins", "control", "measurements", "stream", "meta", "probes", ...
  // Request body: OpenAPI component schema name ("" = no body) and the accepted content types.
  std::string_view request_schema;
  std::vector<std::string_view> request_content_types;
  bool request_body_required = false;
  // Success answer.
  int success_status = 200;
  std::string_view response_schema;        // component name ("" = no body)
  std::string_view response_content_type;  // "application/json", "text/plain", ...
  std::vector<std::string_view> alt_response_content_types;  // e.g. "text/csv" for telemetry
  std::vector<FieldSpec> query;                  // query parameters (pointer = the name)
  std::vector<int> error_statuses;               // problem+json answers the route may give
  bool websocket = false;                        // a GET that upgrades to a WebSocket
  std::vector<int> other_success_statuses = {};  // e.g. PUT /twins/{id}: 200 when identical
};

std::span<const Route> Routes();
const Route& RouteFor(RouteId id);

struct RouteMatch {
  enum class Kind { kFound, kMethodNotAllowed, kNotFound };
  Kind kind = Kind::kNotFound;
  const Route* route = nullptr;  // kFound
  std::string id;                // the {id} (or {vessel}) path segment, as sent (kFound)
  std::string rest;              // what a final {path} matched, as sent (kFound)
  std::vector<Method> allowed;   // kMethodNotAllowed (and kFound): methods of this path
};
// `path` without the query string. A trailing slash does not match (a template that ends in one,
// /signalk/v1/api/, matches only with it). A `{name}` segment matches one non-empty segment (its
// text is the match's `id`); a final `{path}` matches one or more segments (the match's `rest`).
RouteMatch MatchRoute(Method method, std::string_view path);
// "GET, PUT, PATCH, DELETE" for the Allow header.
std::string AllowHeader(std::span<const Method> methods);

// Query parameters of a request (name, value), percent-decoded by the caller, in order.
using QueryParameters = std::vector<std::pair<std::string, std::string>>;
// Validates a request's query against the route's `query` rows, so that queries are checked
// from the same table the OpenAPI document shows: a name the route does not take (unless listed
// in `also_allowed`, e.g. "access_token" on upgrades) or given twice -> 422; text that is not a
// (finite) number where the row wants one -> 400; a number out of range, not integral, or an
// enum miss -> 422 (CheckField); each named "/query/<name>". Returns {name: typed value} of the
// parameters given (numbers as numbers, the rest as strings).
Result<nlohmann::json> ParseRouteQuery(const Route& route, const QueryParameters& params,
                                       std::span<const std::string_view> also_allowed = {});

}  // namespace shiptwin::api
