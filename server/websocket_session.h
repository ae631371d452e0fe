// A WebSocket connection (docs/api.md "WebSocket"): the per-twin stream
// (/api/v1/twins/{id}/stream) or the multiplexed fleet stream (/api/v1/stream).
//
// It runs on the machinery it shares with the Signal K stream (server/ws_session_base.h): one
// strand, one async_write in flight, a bounded StreamSink (newest telemetry wins, drops counted)
// fed by producers that never touch the socket, keep-alive pings, a token bucket over client
// messages, the stall timeout. Client messages (set_rate, resume, ping, subscribe, unsubscribe,
// measure) are read continuously; answers (pong, error, measure_ack) go through the same queue,
// and a replay (resume, since_seq) is sent where its marker pops.
// Subprotocol: a client offering `shiptwin.bin.v1` gets its telemetry as binary messages
// (api/telemetry_binary.h) and every other message as JSON text; `shiptwin.json.v1` or none of
// ours is JSON throughout (docs/api.md "WebSocket").
#pragma once

#include <memory>
#include <string>

#include <boost/beast/http/message.hpp>
#include <boost/beast/http/string_body.hpp>

#include "server/net_types.h"
#include "server/router.h"
#include "server/server_state.h"

namespace shiptwin::server {

// Takes over an upgraded HTTP connection and runs the stream until it closes.
void StartWebSocketSession(TcpStream&& stream,
                           boost::beast::http::request<boost::beast::http::string_body>&& request,
                           StreamTarget target, ServerState& state, std::string peer,
                           std::string request_id);

}  // namespace shiptwin::server
