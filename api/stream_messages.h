// Client -> server WebSocket messages (docs/api.md "WebSocket"): {"op": "subscribe",
// "twins": [...], "hz"?}, {"op": "unsubscribe", "twins": [...]}, {"op": "set_rate", "hz"},
// {"op": "resume", "since_seq", "twin"?}, {"op": "ping"}, and {"op": "measure", "items": [...]}
// (a measured twin's stream). On the fleet stream set_rate may name "twins" (default: all
// subscribed) and resume names its "twin". Strict like every body: a problem names the field.
// The measure op's envelope is checked here; its items are the measurement parser's
// (api/measurements.h ParseMeasurementItems, pointers under /items). Never throws.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include <nlohmann/json.hpp>

#include "api/problem.h"

namespace shiptwin::api {

inline constexpr size_t kMaxStreamMessageBytes = 16 * 1024;
inline constexpr size_t kMaxSubscribeTwins = 1000;
inline constexpr double kMaxStreamHz = 100.0;

enum class ClientOpKind { kSubscribe, kUnsubscribe, kSetRate, kResume, kPing, kMeasure };

struct ClientOp {
  ClientOpKind kind = ClientOpKind::kPing;
  std::vector<std::string> twins;     // subscribe / unsubscribe (ids, validated)
  std::optional<double> hz;           // subscribe (optional), set_rate (required): (0, 100]
  std::optional<uint64_t> since_seq;  // resume (required)
  nlohmann::json items;               // measure: the items array, as sent (pointer "/items")
};

Result<ClientOp> ParseClientOp(std::string_view text);
const char* ToWire(ClientOpKind kind);

}  // namespace shiptwin::api
