#include "server/nmea_tcp.h"

#include <chrono>

#include <boost/asio/dispatch.hpp>
#include <boost/asio/strand.hpp>

#include "server/http_session.h"
#include "server/nmea_stream.h"

namespace shiptwin::server {

namespace net = boost::asio;
using tcp = net::ip::tcp;

std::string NmeaTcpTwin(const ServerConfig& config) {
  if (!config.nmea_twin.empty()) return config.nmea_twin;
  if (!config.signalk_self.empty()) return config.signalk_self;
  return "demo";
}

std::string NmeaTcpHost(const ServerConfig& config) {
  if (!config.nmea_host.empty()) return config.nmea_host;
  if (!config.api_key.empty() || !config.read_key.empty()) return "127.0.0.1";
  return config.host;
}

NmeaTcpServer::NmeaTcpServer(net::io_context& ioc, ServerState& state)
    : ioc_(ioc),
      acceptor_(net::make_strand(ioc)),
      retry_timer_(acceptor_.get_executor()),
      state_(state) {}

std::string NmeaTcpServer::Open(const std::string& host, int port) {
  boost::system::error_code ec;
  tcp::resolver resolver(ioc_);
  auto results = resolver.resolve(host, std::to_string(port),
                                  tcp::resolver::passive | tcp::resolver::numeric_service, ec);
  if (ec || results.empty()) return "cannot resolve --nmea-host " + host + ": " + ec.message();
  const tcp::endpoint endpoint = results.begin()->endpoint();
  acceptor_.open(endpoint.protocol(), ec);
  if (ec) return "nmea open: " + ec.message();
  acceptor_.set_option(net::socket_base::reuse_address(true), ec);
  if (ec) return "nmea reuse_address: " + ec.message();
  acceptor_.bind(endpoint, ec);
  if (ec) {
    return "cannot listen for NMEA on " + host + ":" + std::to_string(port) + ": " + ec.message();
  }
  acceptor_.listen(net::socket_base::max_listen_connections, ec);
  if (ec) return "nmea listen: " + ec.message();
  const tcp::endpoint bound = acceptor_.local_endpoint(ec);
  host_ = bound.address().is_v6() ? "[" + bound.address().to_string() + "]"
                                  : bound.address().to_string();
  port_ = bound.port();
  return {};
}

void NmeaTcpServer::Start() {
  net::dispatch(acceptor_.get_executor(), [self = shared_from_this()] { self->DoAccept(); });
}

void NmeaTcpServer::Stop() {
  net::dispatch(acceptor_.get_executor(), [self = shared_from_this()] {
    boost::system::error_code ec;
    self->acceptor_.close(ec);
    self->retry_timer_.cancel();
  });
}

void NmeaTcpServer::DoAccept() {
  acceptor_.async_accept(
      net::make_strand(ioc_),
      [self = shared_from_this()](boost::system::error_code ec, tcp::socket socket) {
        if (ec == net::error::operation_aborted || !self->acceptor_.is_open()) return;
        if (ec) {
          self->state_.log.Warn("nmea accept failed", {{"error", ec.message()}});
          self->retry_timer_.expires_after(std::chrono::milliseconds(100));
          self->retry_timer_.async_wait([self](boost::system::error_code wait_ec) {
            if (!wait_ec) self->DoAccept();
          });
          return;
        }
        boost::system::error_code peer_ec;
        const auto ep = socket.remote_endpoint(peer_ec);
        const std::string peer =
            peer_ec ? std::string("?") : ep.address().to_string() + ":" + std::to_string(ep.port());
        const bool full = self->open_->load() >= self->state_.config.nmea_max_clients;
        if (full || self->state_.connections.shutting_down()) {
          self->state_.log.Info(full ? "nmea client refused: --nmea-max-clients reached"
                                     : "nmea client refused: shutting down",
                                {{"peer", peer}, {"max", self->state_.config.nmea_max_clients}});
          boost::system::error_code ignored;
          socket.close(ignored);
        } else {
          self->open_->fetch_add(1);
          NmeaStreamOptions options;
          options.twin_id = NmeaTcpTwin(self->state_.config);
          options.hz = self->state_.config.nmea_hz;
          options.peer = peer;
          options.request_id = ResolveRequestId("");  // pairs the client's log lines
          options.open_count = self->open_;
          StartNmeaStream(std::move(socket), std::move(options), self->state_);
        }
        self->DoAccept();
      });
}

}  // namespace shiptwin::server
