// Accepts TCP connections and starts an HTTP session for each, every connection on its own
// strand of the I/O context. Over --max-connections open connections, a new one is answered
// `503` (problem+json, Retry-After: 1) without reading its request and closed; beyond 64 such
// answers in flight, further ones are closed at once. Stop() closes the acceptor (shutdown:
// stop accepting).
#pragma once

#include <atomic>
#include <memory>
#include <string>

#include <boost/asio/io_context.hpp>
#include <boost/asio/ip/tcp.hpp>
#include <boost/asio/steady_timer.hpp>

#include "server/server_state.h"

namespace shiptwin::server {

class Listener : public std::enable_shared_from_this<Listener> {
 public:
  Listener(boost::asio::io_context& ioc, ServerState& state);
  // Binds and listens; returns an error message or "" on success.
  std::string Open(const std::string& host, int port);
  void Start();
  void Stop();  // closes the acceptor (safe from any thread)
  int port() const { return port_; }
  std::string host() const { return host_; }

 private:
  void DoAccept();

  boost::asio::io_context& ioc_;
  boost::asio::ip::tcp::acceptor acceptor_;
  boost::asio::steady_timer retry_timer_;  // after an accept error (e.g. out of descriptors)
  ServerState& state_;
  std::string host_;
  int port_ = 0;
  // 503 answers in flight (shared with them: they may outlive the listener at shutdown)
  std::shared_ptr<std::atomic<int>> rejecting_ = std::make_shared<std::atomic<int>>(0);
};

}  // namespace shiptwin::server
