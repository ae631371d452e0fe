// A WebSocket connection (docs/api.md "WebSocket"): the per-twin stream
// (/api/v1/twins/{id}/stream) or the multiplexed fleet stream (/api/v1/stream).
//
// Roles, as in Beast's chat-multi example but with a bounded queue: all socket work runs on the
// connection's strand with exactly one async_write in flight; producers (simulation workers,
// REST handlers) never touch the socket — they push shared, once-serialised frames into the
// connection's StreamSink (bounded, newest telemetry wins, drops counted) and the sink wakes the
// strand through a preallocated handler (wake.h). Client messages (set_rate, resume, ping,
// subscribe, unsubscribe) are read continuously; answers (pong, error) go through the same queue.
// Pings: Beast's idle timeout with keep-alive pings closes connections whose peer went silent.
// Subprotocol: a client offering `shiptwin.bin.v1` gets its telemetry as binary messages
// (api/telemetry_binary.h) and every other message as JSON text; `shiptwin.json.v1` or none of
// ours is JSON throughout (docs/api.md "WebSocket").
#pragma once

#include <memory>
#include <string>

#include <boost/beast/core/tcp_stream.hpp>
#include <boost/beast/http/message.hpp>
#include <boost/beast/http/string_body.hpp>

#include "server/router.h"
#include "server/server_state.h"

namespace shiptwin::server {

// Takes over an upgraded HTTP connection and runs the stream until it closes.
void StartWebSocketSession(boost::beast::tcp_stream&& stream,
                           boost::beast::http::request<boost::beast::http::string_body>&& request,
                           StreamTarget target, ServerState& state, std::string peer,
                           std::string request_id);

}  // namespace shiptwin::server
