// The HTTP router: a pure function from a request to a response, testable without sockets.
// It dispatches from api/routes.h's table (MatchRoute), so the routes it serves are exactly the
// OpenAPI document's; paths outside the table fall back to the static dashboard for GET.
// Work that would block an I/O thread (forecasts) comes back as a deferred job that the HTTP
// session runs on the forecast pool; calling it directly (tests) gives the same answer.
#pragma once

#include <atomic>
#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <utility>
#include <variant>
#include <vector>

#include "api/problem.h"
#include "api/routes.h"
#include "server/config.h"
#include "server/jobs.h"
#include "server/prometheus.h"
#include "server/static_files.h"
#include "server/twin_registry.h"

namespace shiptwin::server {

struct HttpRequest {
  std::string method;  // as sent: "GET", "POST", ...
  std::string target;  // path and query, as sent
  std::string body;
  std::string content_type;
  std::string accept;
  std::string twin_id_header;  // X-Twin-Id
  // As the client addressed the server (Signal K discovery URLs): the Host header, and the
  // scheme (https when a trusted proxy says so in X-Forwarded-Proto).
  std::string host{};
  std::string scheme = "http";
};

struct HttpResponse {
  int status = 200;
  std::string content_type;
  std::string body;
  std::vector<std::pair<std::string, std::string>> headers;  // Location, Allow, Retry-After...
  std::string route = "unmatched";  // metrics label: the route template, "static", "unmatched"
  // Run off the I/O thread; its answer replaces this one (route label kept).
  std::function<HttpResponse()> deferred;
  // Set by the session when the client goes away while `deferred` runs (the job stops early).
  std::shared_ptr<std::atomic<bool>> cancel;
  // Kept alive until the answer has been written to the socket (or the connection is gone):
  // what an answer counts against (forecasts in flight) lasts as long as its bytes are held.
  std::shared_ptr<const void> hold;
};

// Server state the router reads; all owned elsewhere.
struct RouterContext {
  TwinRegistry& registry;
  ServerMetrics& metrics;
  const StaticFiles& static_files;
  const std::atomic<bool>& ready;  // false while starting and draining
  double history_s = 300;
  int64_t max_forecasts_in_flight = 8;
  std::string version = "0.0.0";
  // Forecast admission by cost (server/cost_model.h): one forecast's estimated CPU, and the sum
  // over those in flight (admitted and not yet written to their client).
  double forecast_cpu_budget_s = 10;
  double max_forecast_cpu_s = 20;
  // True once the server is stopping: running forecasts give up.
  const std::atomic<bool>* stopping = nullptr;
  // --signalk-self: the twin that is the Signal K self vessel ("" = "demo").
  std::string signalk_self{};
  // --nmea-port's TCP source for GET /api/v1/nmea (port 0 = none).
  std::string nmea_tcp_host{};
  int nmea_tcp_port = 0;
  std::string nmea_tcp_twin{};
  double nmea_tcp_hz = 0;
  // Polar jobs (server/jobs.h); null: the job routes answer 503 / 404 (unit tests without one).
  JobManager* jobs = nullptr;
};

// A WebSocket upgrade the router accepted: which stream, for which twin, and its options from
// the query string (`hz`, `since_seq`).
struct StreamTarget {
  api::RouteId route = api::RouteId::kStreamTwin;
  std::string twin_id;  // kStreamTwin
  double hz = 0;        // 0 = the twin's telemetry rate
  std::optional<uint64_t> since_seq;
  std::string signalk_subscribe = "self";  // kSignalKStream: ?subscribe= (self, all, none)
  bool signalk_cached_values = true;       // kSignalKStream: ?sendCachedValues=
};

// Query string parameters, percent-decoded, in order.
using QueryParams = std::vector<std::pair<std::string, std::string>>;
std::optional<QueryParams> ParseQuery(std::string_view query);
std::optional<std::string> QueryValue(const QueryParams& params, std::string_view name);

class Router {
 public:
  explicit Router(RouterContext context);

  HttpResponse Handle(const HttpRequest& request) const;
  // For an upgrade request: the stream it opens, or the HTTP answer refusing it (404 twin,
  // 422 query, 405 method).
  std::variant<StreamTarget, HttpResponse> ResolveStream(const HttpRequest& request) const;

  // The problem+json answer, bounded whatever the request held: the first kMaxProblemErrors
  // entries of `errors` at most, and of those only while their pointers add up to
  // kMaxProblemPointerBytes (the first entry is always listed: a pointer is never cut, so it
  // still names its field); `errors_omitted` and the detail say how many more there were. Each
  // entry's detail is cut to kMaxProblemText bytes, the problem's detail to kMaxProblemDetail.
  static constexpr size_t kMaxProblemErrors = 20;
  static constexpr size_t kMaxProblemPointerBytes = 16 * 1024;
  static constexpr size_t kMaxProblemText = 256;
  static constexpr size_t kMaxProblemDetail = 1024;
  static HttpResponse ProblemResponse(const api::Problem& problem);
  static HttpResponse JsonResponse(int status, const nlohmann::json& body);
  // A body already written as JSON text (the twin views: server/twin_entry.h TwinViewText).
  static HttpResponse JsonTextResponse(int status, std::string body);

 private:
  // `query` holds the validated query parameters by name, typed (api::ParseRouteQuery).
  HttpResponse Dispatch(const api::Route& route, const std::string& id, const nlohmann::json& query,
                        const HttpRequest& request) const;
  HttpResponse CreateTwin(const HttpRequest& request) const;
  HttpResponse PutTwin(const std::string& id, const HttpRequest& request) const;
  HttpResponse ListTwins(const nlohmann::json& query) const;
  HttpResponse GetTwin(const std::string& id) const;
  HttpResponse PatchTwin(const std::string& id, const HttpRequest& request) const;
  HttpResponse DeleteTwin(const std::string& id) const;
  HttpResponse Change(const std::string& id, const HttpRequest& request, api::RouteId kind) const;
  HttpResponse PauseResumeReset(const std::string& id, api::RouteId kind) const;
  HttpResponse ForkTwin(const std::string& id, const HttpRequest& request) const;
  HttpResponse ForecastTwin(const std::string& id, const HttpRequest& request) const;
  HttpResponse StartPolar(const std::string& id, const HttpRequest& request) const;
  HttpResponse JobRoute(api::RouteId kind, const std::string& job) const;
  // POST /twins/{id}/measurements (docs/api.md "Measured twins"): JSON, CSV or NMEA batches
  // parsed off the lock (NMEA stamped on arrival), applied as one change under the twin's shard
  // lock; 202 with the ack.
  HttpResponse Measurements(const std::string& id, const HttpRequest& request) const;
  HttpResponse Telemetry(const std::string& id, const nlohmann::json& query,
                         const HttpRequest& request) const;
  HttpResponse Events(const std::string& id, const nlohmann::json& query) const;
  HttpResponse TwinMetrics(const std::string& id) const;
  HttpResponse Static(const HttpRequest& request, std::string_view path) const;

  RouterContext ctx_;
};

// Checks the query parameters against the route's rows in api/routes.h's table
// (api::ParseRouteQuery: types and ranges, so the OpenAPI document and the router cannot
// disagree); problems name `/query/<name>`. A parameter the route does not declare, or one given
// twice, is a 422 (unknown fields are refused, as in bodies), except `access_token` on the stream
// upgrades, which carries the key. Returns the valid values by name, typed.
api::Result<nlohmann::json> ValidateQuery(const api::Route& route, const QueryParams& query);

// Body checks shared by the handlers: the content type must be one of `allowed` when a body is
// present (415 otherwise); an empty body is `{}` unless `required` (then 400).
api::Result<nlohmann::json> ReadJsonBody(const HttpRequest& request,
                                         const std::vector<std::string_view>& allowed,
                                         bool required);

}  // namespace shiptwin::server
