// Signal K v1 over HTTP (docs/api.md "Signal K"): discovery, the data model (/signalk/v1/api/...,
// to any depth below a vessel), self, sources, and login (501). The router hands these routes
// here; the stream (/signalk/v1/stream) is server/signalk_session.h. Also what both sides need:
// the self twin's id and a twin's values copied under its shard lock.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <string_view>

#include "api/routes.h"
#include "api/signalk.h"
#include "core/twin.h"
#include "core/twin_config.h"
#include "server/router.h"
#include "server/twin_registry.h"

namespace shiptwin::server {

// The twin that is the Signal K self vessel: --signalk-self, or "demo" when it is empty. Self is
// this id's context whether or not the twin exists (a master server always has a self; the
// vessel appears once a twin of that id does).
std::string SignalKSelfId(std::string_view configured);

// What the Signal K documents need of one twin, copied under its shard lock: the newest
// telemetry frame (or the current state before the first one) and its configuration.
struct SignalKCapture {
  std::string id;
  std::string name;
  uint64_t uid = 0;
  core::TelemetrySample sample;
  core::TwinConfig config;
  int64_t wall_unix_ns = 0;
};
std::optional<SignalKCapture> CaptureSignalK(TwinRegistry& registry, std::string_view id);
api::signalk::VesselInput SignalKInput(const SignalKCapture& capture);

// The twin whose vessel key (urn:mrn:signalk:uuid:...) is `urn`, or nullopt.
std::optional<std::string> TwinForVesselUrn(TwinRegistry& registry, std::string_view urn);

// The Signal K HTTP routes (every kSignalK* route but the stream).
bool IsSignalKRoute(api::RouteId id);
// `vessel` is the {vessel} segment, `rest` what {path} matched.
HttpResponse SignalKHandle(const RouterContext& ctx, api::RouteId route, const std::string& vessel,
                           const std::string& rest, const HttpRequest& request);

}  // namespace shiptwin::server
