// What every connection needs from the server, gathered once (no Beast here): configuration,
// logger, metrics, registry, router, the pool that runs blocking work (forecasts) off the I/O
// threads, the readiness/draining flags, the tracker through which shutdown reaches every
// open connection, and the edge policy (keys, origins, rate limit).
#pragma once

#include <atomic>
#include <cstdint>
#include <functional>
#include <memory>
#include <mutex>
#include <unordered_map>
#include <vector>

#include "server/config.h"
#include "server/http_policy.h"
#include "server/logging.h"
#include "server/prometheus.h"
#include "server/router.h"
#include "server/twin_registry.h"

namespace shiptwin::server {

// A connection shutdown can reach: HTTP sessions finish the request in flight and close,
// WebSocket sessions close with 1001.
class Closable {
 public:
  virtual ~Closable() = default;
  virtual void Shutdown() = 0;
};

class ConnectionTracker {
 public:
  uint64_t Add(std::weak_ptr<Closable> connection);
  void Remove(uint64_t id);
  // Calls Shutdown() on every live connection (outside the lock); later Add()s are shut at once.
  void ShutdownAll();
  bool shutting_down() const { return shutting_down_.load(); }
  size_t size() const;

 private:
  mutable std::mutex mutex_;
  std::unordered_map<uint64_t, std::weak_ptr<Closable>> connections_;
  uint64_t next_id_ = 1;
  std::atomic<bool> shutting_down_{false};
};

struct ServerState {
  const ServerConfig& config;
  Logger& log;
  ServerMetrics& metrics;
  TwinRegistry& registry;
  const Router& router;
  std::function<void(std::function<void()>)> run_blocking;
  ConnectionTracker& connections;
  const std::atomic<bool>& ready;
  const std::atomic<bool>& draining;  // answers close their connection; no new keep-alive
  // Edge: keys, origins, CORS; the per-client rate limit; proxies whose X-Forwarded-For is
  // believed; false until the snapshot is restored (API requests answer 503 meanwhile).
  const SecurityPolicy& security;
  RateLimiter& rate_limiter;
  const std::vector<std::string>& trusted_proxies;
  const std::atomic<bool>& started;
};

}  // namespace shiptwin::server
