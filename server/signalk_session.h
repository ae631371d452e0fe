// The Signal K stream, GET /signalk/v1/stream (docs/api.md "Signal K"): the hello, then delta
// messages of the vessels the connection subscribes to (?subscribe=self|all|none, then subscribe
// and unsubscribe messages with context and path patterns, period, minPeriod and policy).
//
// It runs on the machinery it shares with the shiptwin streams (server/ws_session_base.h): one
// strand, one async_write in flight, a bounded StreamSink fed by the simulation workers, the
// stall timeout, keep-alive pings, a token bucket over client messages. Its sink is of format
// kSignalK: each twin serialises its Signal K delta once per frame for every Signal K subscriber
// (twin_entry.h), and a connection whose subscriptions select only some paths filters the shared
// delta. The session's own messages (hello, meta deltas, answers, resends) wait in a bounded
// queue that is written before the sink. Which twins a connection follows is reconciled from its
// subscriptions (in chunks, a scan of the registry each second picks up twins created since; a
// twin's `deleted` event drops it); each newly followed vessel gets a meta delta first.
#pragma once

#include <string>

#include <boost/beast/http/message.hpp>
#include <boost/beast/http/string_body.hpp>

#include "server/net_types.h"
#include "server/router.h"
#include "server/server_state.h"

namespace shiptwin::server {

void StartSignalKSession(TcpStream&& stream,
                         boost::beast::http::request<boost::beast::http::string_body>&& request,
                         StreamTarget target, ServerState& state, std::string peer,
                         std::string request_id);

}  // namespace shiptwin::server
