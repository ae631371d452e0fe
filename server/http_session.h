// One HTTP/1.1 connection: reads a request (header limit 16 KiB, body limit 64 KiB -> 413,
// `Expect: 100-continue` answered), hands it to the router (a pure function), writes the answer,
// and keeps the connection alive until the client closes, a 30 s idle timeout, or shutdown.
// X-Request-Id is accepted (when well-formed) or made, echoed, and logged. A WebSocket upgrade is
// resolved by the router and handed to a WebSocket session. Deferred work (forecasts) runs on the
// blocking pool and its answer is posted back to the connection's strand.
#pragma once

#include "server/net_types.h"
#include "server/server_state.h"

namespace shiptwin::server {

void StartHttpSession(StrandSocket&& socket, ServerState& state);

// A request id from the client's X-Request-Id when it is 1-128 characters of [A-Za-z0-9._:-],
// else a fresh random 32-hex-digit one.
std::string ResolveRequestId(std::string_view client_value);

}  // namespace shiptwin::server
