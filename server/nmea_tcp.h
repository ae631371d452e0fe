// --nmea-port: a TCP server streaming one twin's NMEA 0183 sentences to every client
// (docs/api.md "NMEA 0183"), as chart plotters, autopilots and Signal K servers expect on port
// 10110. Raw TCP carries no key: when --api-key is set the port binds the loopback address
// unless --nmea-host names another. At most --nmea-max-clients clients; one more is closed at
// once. Each client is a stream of server/nmea_stream.h at --nmea-hz.
#pragma once

#include <atomic>
#include <cstdint>
#include <memory>
#include <string>

#include <boost/asio/io_context.hpp>
#include <boost/asio/ip/tcp.hpp>
#include <boost/asio/steady_timer.hpp>

#include "server/server_state.h"

namespace shiptwin::server {

// The twin --nmea-port streams: --nmea-twin, else --signalk-self, else the demo twin "demo".
std::string NmeaTcpTwin(const ServerConfig& config);
// The address --nmea-port binds: --nmea-host, else 127.0.0.1 when keys are set, else --host.
std::string NmeaTcpHost(const ServerConfig& config);

class NmeaTcpServer : public std::enable_shared_from_this<NmeaTcpServer> {
 public:
  NmeaTcpServer(boost::asio::io_context& ioc, ServerState& state);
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
  boost::asio::steady_timer retry_timer_;
  ServerState& state_;
  std::string host_;
  int port_ = 0;
  std::shared_ptr<std::atomic<int64_t>> open_ = std::make_shared<std::atomic<int64_t>>(0);
};

}  // namespace shiptwin::server
