// The Signal K v1 interface's wire side (docs/api.md "Signal K"): the vessel identity of a twin
// (a name-based UUID), the path table every message derives from, the delta, meta, full-model,
// hello and discovery documents, and the parsing of the stream's client messages (subscribe,
// unsubscribe, keepalive). The server side (sockets, subscriptions) is server/signalk_*.h.
//
// Specification: the Signal K specification v1 (github.com/SignalK/specification, mdbook/src:
// rest_api.md, streaming_api.md, subscription_protocol.md, data_model.md,
// data_model_metadata.md, request_response.md; the keys of schemas/groups/navigation.json and
// steering.json). Values are SI with the specification's signs; positions are in degrees, as
// the specification's position object says.
#pragma once

#include <array>
#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include <nlohmann/json.hpp>

#include "core/twin.h"
#include "core/twin_config.h"

namespace shiptwin::api::signalk {

// The version of the Signal K specification served (hello `version`, discovery
// `endpoints.v1.version`, the full model's `version`).
inline constexpr std::string_view kVersion = "1.7.0";
// Discovery `server.id` and the hello's `name`.
inline constexpr std::string_view kServerId = "shiptwin";

// SHA-1 (FIPS 180-4) of `data`.
std::array<uint8_t, 20> Sha1(std::string_view data);
// A name-based UUID, version 5 (SHA-1), RFC 4122 §4.3 / RFC 9562 §5.5: the first 16 bytes of
// SHA-1(namespace || name), version nibble 5, variant bits 10; lower-case 8-4-4-4-12 text.
std::string UuidV5(const std::array<uint8_t, 16>& name_space, std::string_view name);
// shiptwin's namespace for twin ids (a fixed random UUID: a1f0c4d2-5e3b-4c7a-9b1d-2f6e8a0c3d57).
extern const std::array<uint8_t, 16> kTwinNamespace;
// "urn:mrn:signalk:uuid:" + UuidV5(kTwinNamespace, twin_id): the twin's key under `vessels`.
std::string VesselUrn(std::string_view twin_id);
// "vessels." + VesselUrn(twin_id): the twin's delta context.
std::string VesselContext(std::string_view twin_id);

// RFC 3339 UTC with milliseconds, e.g. 2026-12-17T08:40:00.123Z.
std::string Timestamp(int64_t unix_ns);

// One exported leaf of a vessel: its Signal K path, its unit (as the specification's `units`
// strings: "rad", "rad/s", "m/s", "m", "s", "N", "ratio", "deg" inside the position object,
// "" for none) and a description saying the sign. The table is the one place paths are named.
struct PathInfo {
  std::string_view path;
  std::string_view units;
  std::string_view description;
};
std::span<const PathInfo> Paths();
// Index of `path` in Paths(), or nullopt.
std::optional<size_t> PathIndex(std::string_view path);

// What a vessel's values are computed from.
struct VesselInput {
  std::string_view twin_id;
  std::string_view name;
  const core::TelemetrySample& sample;
  const core::TwinConfig& config;
  int64_t wall_unix_ns = 0;  // when the sample was taken (the tick's wall time)
};
// The value of Paths()[index] for `in`, as JSON.
nlohmann::json PathValue(size_t index, const VesselInput& in);

// Which paths a message carries (by Paths() index); empty = all.
using PathMask = std::vector<bool>;

// The delta of one sample: {context, updates: [{source, timestamp, values: [{path, value}]}]},
// the values of the paths in `mask` (all when empty). An empty selection gives "".
std::string DeltaJson(const VesselInput& in, const PathMask& mask = {});
// The meta delta sent when a vessel is first subscribed: {context, updates: [{source, timestamp,
// values: [{path: "", value: {name, uuid}}], meta: [{path, value: {units, description}}]}]}.
std::string MetaDeltaJson(const VesselInput& in, const PathMask& mask = {});
// The vessel's subtree of the full model: {uuid, name, navigation: {...}, steering: {...},
// shiptwin: {...}}, each leaf {value, $source, timestamp, meta}.
nlohmann::json VesselModel(const VesselInput& in);
// The source every update names, and the `sources` branch of the full model.
nlohmann::json Source();
nlohmann::json SourcesModel();

// The hello message: {name, version, timestamp, self, roles: ["master", "main"]}.
std::string HelloJson(std::string_view self_twin_id, int64_t wall_unix_ns);
// GET /signalk: endpoints.v1 {version, signalk-http, signalk-ws} for `scheme` ("http"/"https")
// and `host` (as the client addressed the server), server {id, version}.
nlohmann::json Discovery(std::string_view scheme, std::string_view host,
                         std::string_view server_version);

// Glob match where `*` matches any run of characters (dots included), as signalk-server
// matches subscription paths and contexts. Bounded: O(|pattern| x |text|) at worst.
bool GlobMatch(std::string_view pattern, std::string_view text);
// The mask of Paths() a path pattern selects.
PathMask MaskFor(std::string_view path_pattern);

// Client messages on the stream.
enum class Policy { kInstant, kIdeal, kFixed };
struct PathSubscription {
  std::string path = "*";
  std::optional<double> period_ms;      // default 1000 (the specification's)
  std::optional<double> min_period_ms;  // 0 = none
  Policy policy = Policy::kIdeal;
};
struct ClientMessage {
  enum class Kind { kKeepalive, kSubscribe, kUnsubscribe };
  Kind kind = Kind::kKeepalive;
  std::string context;  // "vessels.self" when absent
  std::vector<PathSubscription> paths;
};
// An answer in the request/response shape (request_response.md): {requestId?, state:
// "COMPLETED", statusCode, message}.
struct ClientError {
  int status = 400;  // 400 malformed, 405 unsupported request or option, 413 too large
  std::string message;
  std::string request_id;  // echoed when the message had a string requestId
};
std::string ErrorJson(const ClientError& error);

// Limits on one message (checked before any work proportional to its content).
inline constexpr size_t kMaxMessageBytes = 16 * 1024;
inline constexpr size_t kMaxPathsPerMessage = 64;
inline constexpr size_t kMaxPatternBytes = 256;
// Periods accepted, ms: [kMinPeriodMs, kMaxPeriodMs].
inline constexpr double kMinPeriodMs = 10;
inline constexpr double kMaxPeriodMs = 3600e3;

struct ParsedMessage {
  std::optional<ClientMessage> message;
  std::optional<ClientError> error;
};
// Parses one client text message. `{}` (and any object with neither subscribe nor unsubscribe,
// requestId nor a request member) is a keepalive. Request/response messages (get, put, list,
// login, accessRequest) and format "full" are answered 405; malformed ones 400.
ParsedMessage ParseClientMessage(std::string_view text);

}  // namespace shiptwin::api::signalk
