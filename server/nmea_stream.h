// A connection streaming one twin's NMEA 0183 sentences (docs/api.md "NMEA 0183"): the HTTP
// answer of GET /api/v1/twins/{id}/nmea (chunked text/plain) and each client of --nmea-port
// (raw TCP). Both are subscriptions of the twin like a WebSocket stream: counted in
// --max-subscribers-per-twin, fed by the simulation workers through a bounded StreamSink whose
// format is kNmea (the twin serialises each sentence set once for all its NMEA subscribers,
// server/twin_entry.h PublishTelemetry), at every round(telemetry_hz / hz)-th frame.
//
// One write in flight on the connection's strand; a write takes every set queued. Limits, as
// on a WebSocket stream: a fixed 128 KiB kernel send buffer, then the sink's 64 sets (newest
// wins, drops counted); a client that has not kept up for --stall-timeout-s is dropped; the
// request timeouts do not apply. What a client sends is read into a fixed 1 KiB buffer and
// discarded. The stream ends when the twin is deleted (HTTP: the last chunk) or the server
// shuts down, with a 2 s grace for the last bytes to go out.
#pragma once

#include <atomic>
#include <cstdint>
#include <memory>
#include <string>
#include <string_view>

#include <boost/asio/ip/tcp.hpp>

#include "api/nmea.h"
#include "server/router.h"
#include "server/server_state.h"

namespace shiptwin::server {

struct NmeaStreamOptions {
  std::string twin_id;
  double hz = api::kNmeaDefaultHz;
  // HTTP: the answer's head is written first and the sets go as chunks (`chunked`; an HTTP/1.0
  // client gets them close-delimited). TCP: the bare sentences.
  bool http = false;
  bool chunked = false;
  std::string http_version = "HTTP/1.1";
  std::string common_headers;  // "Name: value\r\n" lines every answer carries (Server, CORS...)
  std::string peer;
  std::string request_id;
  // TCP: the server's count of open clients, decremented when this one ends.
  std::shared_ptr<std::atomic<int64_t>> open_count;
};

// Subscribes to the twin and streams until the twin is deleted, the client goes or shutdown. A
// subscription refused (the twin is gone, the subscriber limit) is answered with the problem
// (HTTP) or closes the connection (TCP).
void StartNmeaStream(boost::asio::ip::tcp::socket&& socket, NmeaStreamOptions options,
                     ServerState& state);

// GET /api/v1/twins/{id}/nmea after the router accepted it (200): the twin and `hz` of its
// target, the answer's head for `version`, with the headers every answer carries and the CORS
// headers for `origin`.
NmeaStreamOptions NmeaHttpOptions(const HttpRequest& request, unsigned version,
                                  std::string_view origin, std::string request_id, std::string peer,
                                  const ServerState& state);

}  // namespace shiptwin::server
