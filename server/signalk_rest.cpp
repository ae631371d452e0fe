#include "server/signalk_rest.h"

#include <mutex>
#include <unordered_map>
#include <vector>

#include "api/problem.h"
#include "server/twin_entry.h"

namespace shiptwin::server {

using nlohmann::json;
namespace sk = api::signalk;

namespace {

// The model of every twin beyond this many is built on the blocking pool (tens of microseconds
// a twin), not on the I/O thread.
constexpr size_t kInlineModelTwins = 32;

HttpResponse NotFound(std::string detail) {
  return Router::ProblemResponse(api::MakeProblem(404, std::move(detail)));
}

json VesselsOf(TwinRegistry& registry) {
  json vessels = json::object();
  for (const std::string& id : registry.Ids()) {
    if (auto c = CaptureSignalK(registry, id)) {
      vessels[sk::VesselUrn(id)] = sk::VesselModel(SignalKInput(*c));
    }
  }
  return vessels;
}

// Answers `build()` inline for a small fleet, else on the blocking pool.
HttpResponse Answer(TwinRegistry& registry, std::function<json()> build) {
  if (registry.size() <= kInlineModelTwins) return Router::JsonResponse(200, build());
  HttpResponse r;
  r.deferred = [build = std::move(build)] { return Router::JsonResponse(200, build()); };
  return r;
}

}  // namespace

std::string SignalKSelfId(std::string_view configured) {
  return configured.empty() ? std::string("demo") : std::string(configured);
}

std::optional<SignalKCapture> CaptureSignalK(TwinRegistry& registry, std::string_view id) {
  std::optional<SignalKCapture> out;
  registry.WithTwin(id, [&](TwinEntry& e, Shard&) {
    SignalKCapture c;
    c.id = e.identity.id;
    c.name = e.identity.name;
    c.uid = e.uid;
    c.config = e.twin.config();
    if (!e.history.empty()) {
      c.sample = e.history.newest().sample;
      c.wall_unix_ns = e.history.newest().wall_unix_ns;
    } else {
      c.sample = e.twin.Telemetry();
      c.wall_unix_ns = WallNowNs();
    }
    out = std::move(c);
  });
  return out;
}

sk::VesselInput SignalKInput(const SignalKCapture& c) {
  return sk::VesselInput{c.id, c.name, c.sample, c.config, c.wall_unix_ns};
}

std::optional<std::string> TwinForVesselUrn(TwinRegistry& registry, std::string_view urn) {
  // urn -> id for every hosted twin, rebuilt on a miss (a SHA-1 per twin), at most once a second
  // while the number of twins stays the same: unknown keys cannot make every request rescan.
  static std::mutex mutex;
  static std::unordered_map<std::string, std::string> cache;
  static size_t built_size = 0;
  static int64_t built_ns = 0;
  const std::string key(urn);
  std::unique_lock<std::mutex> lock(mutex);
  if (auto it = cache.find(key); it != cache.end()) {
    std::string id = it->second;
    lock.unlock();
    if (registry.WithTwin(id, [](TwinEntry&, Shard&) {})) return id;
    lock.lock();
  }
  const int64_t now = SteadyNowNs();
  if (registry.size() == built_size && now - built_ns < 1'000'000'000) return std::nullopt;
  std::unordered_map<std::string, std::string> fresh;
  std::optional<std::string> found;
  const std::vector<std::string> ids = registry.Ids();
  for (const std::string& id : ids) {
    std::string u = sk::VesselUrn(id);
    if (u == key) found = id;
    fresh.emplace(std::move(u), id);
  }
  cache = std::move(fresh);
  built_size = ids.size();
  built_ns = now;
  return found;
}

bool IsSignalKRoute(api::RouteId id) {
  using api::RouteId;
  switch (id) {
    case RouteId::kSignalKDiscovery:
    case RouteId::kSignalKModel:
    case RouteId::kSignalKVessels:
    case RouteId::kSignalKVessel:
    case RouteId::kSignalKVesselPath:
    case RouteId::kSignalKSelf:
    case RouteId::kSignalKSources:
    case RouteId::kSignalKLogin:
      return true;
    default:
      return false;
  }
}

HttpResponse SignalKHandle(const RouterContext& ctx, api::RouteId route, const std::string& vessel,
                           const std::string& rest, const HttpRequest& request) {
  using api::RouteId;
  TwinRegistry& registry = ctx.registry;
  const std::string self_id = SignalKSelfId(ctx.signalk_self);
  switch (route) {
    case RouteId::kSignalKDiscovery:
      return Router::JsonResponse(
          200, sk::Discovery(request.scheme, request.host.empty() ? "localhost" : request.host,
                             ctx.version));
    case RouteId::kSignalKSelf:
      return Router::JsonResponse(200, sk::VesselContext(self_id));
    case RouteId::kSignalKSources:
      return Router::JsonResponse(200, sk::SourcesModel());
    case RouteId::kSignalKVessels:
      return Answer(registry, [&registry] { return VesselsOf(registry); });
    case RouteId::kSignalKModel:
      return Answer(registry, [&registry, self_id] {
        return json{{"version", std::string(sk::kVersion)},
                    {"self", sk::VesselContext(self_id)},
                    {"vessels", VesselsOf(registry)},
                    {"sources", sk::SourcesModel()}};
      });
    case RouteId::kSignalKVessel:
    case RouteId::kSignalKVesselPath: {
      std::optional<std::string> id;
      if (vessel == "self") {
        id = self_id;
      } else {
        id = TwinForVesselUrn(registry, vessel);
      }
      std::optional<SignalKCapture> c;
      if (id) c = CaptureSignalK(registry, *id);
      if (!c) {
        return NotFound(vessel == "self" ? "no self vessel: no twin '" + self_id + "'"
                                         : "no vessel '" + vessel + "' on this server");
      }
      json model = sk::VesselModel(SignalKInput(*c));
      const json* node = &model;
      std::string_view path = rest;
      while (!path.empty()) {
        const size_t slash = path.find('/');
        const std::string segment(path.substr(0, slash));
        path = slash == std::string_view::npos ? std::string_view{} : path.substr(slash + 1);
        if (!node->is_object()) return NotFound("no data at " + request.target);
        auto it = node->find(segment);
        if (it == node->end()) return NotFound("no data at " + request.target);
        node = &*it;
      }
      return Router::JsonResponse(200, *node);
    }
    case RouteId::kSignalKLogin:
      return Router::ProblemResponse(api::MakeProblem(
          501, "Signal K login is not implemented: send the API key as Authorization: Bearer"));
    default:
      break;
  }
  return Router::ProblemResponse(api::MakeProblem(500, "route without a handler"));
}

}  // namespace shiptwin::server
