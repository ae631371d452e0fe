// The server's lifecycle: builds metrics, scheduler, registry, router and the I/O context from a
// ServerConfig; prints the effective configuration and `listening http://HOST:PORT`; creates the
// demo twin unless --no-demo; runs --io-threads I/O threads and --sim-threads workers; and on
// SIGTERM/SIGINT follows docs/api.md: /readyz 503 at once, keep serving --drain-delay-s,
// stop accepting, close WebSockets with 1001, finish in-flight requests, exit 0 within
// --shutdown-timeout-s.
#pragma once

#include <ostream>

#include "server/config.h"

namespace shiptwin::server {

// Runs until shutdown; returns the process exit code. `out` receives the start-up banner.
int RunServer(const ServerConfig& config, std::ostream& out);

// --probe URL: GET it (5 s timeout); 0 when it answers 2xx, else 1 (message on `err`).
int RunProbe(const std::string& url, std::ostream& err);

}  // namespace shiptwin::server
