#include "server/listener.h"

#include <chrono>

#include <boost/asio/dispatch.hpp>
#include <boost/asio/strand.hpp>

#include "server/http_session.h"

namespace shiptwin::server {

namespace net = boost::asio;
using tcp = net::ip::tcp;

Listener::Listener(net::io_context& ioc, ServerState& state)
    : ioc_(ioc),
      acceptor_(net::make_strand(ioc)),
      retry_timer_(acceptor_.get_executor()),
      state_(state) {}

std::string Listener::Open(const std::string& host, int port) {
  boost::system::error_code ec;
  tcp::resolver resolver(ioc_);
  auto results = resolver.resolve(host, std::to_string(port),
                                  tcp::resolver::passive | tcp::resolver::numeric_service, ec);
  if (ec || results.empty()) return "cannot resolve --host " + host + ": " + ec.message();
  const tcp::endpoint endpoint = results.begin()->endpoint();
  acceptor_.open(endpoint.protocol(), ec);
  if (ec) return "open: " + ec.message();
  acceptor_.set_option(net::socket_base::reuse_address(true), ec);
  if (ec) return "reuse_address: " + ec.message();
  acceptor_.bind(endpoint, ec);
  if (ec) return "cannot listen on " + host + ":" + std::to_string(port) + ": " + ec.message();
  acceptor_.listen(net::socket_base::max_listen_connections, ec);
  if (ec) return "listen: " + ec.message();
  const tcp::endpoint bound = acceptor_.local_endpoint(ec);
  host_ = bound.address().is_v6() ? "[" + bound.address().to_string() + "]"
                                  : bound.address().to_string();
  port_ = bound.port();
  return {};
}

void Listener::Start() {
  net::dispatch(acceptor_.get_executor(), [self = shared_from_this()] { self->DoAccept(); });
}

void Listener::Stop() {
  net::dispatch(acceptor_.get_executor(), [self = shared_from_this()] {
    boost::system::error_code ec;
    self->acceptor_.close(ec);
    self->retry_timer_.cancel();
  });
}

void Listener::DoAccept() {
  acceptor_.async_accept(
      net::make_strand(ioc_),
      [self = shared_from_this()](boost::system::error_code ec, tcp::socket socket) {
        if (ec == net::error::operation_aborted || !self->acceptor_.is_open()) return;
        if (ec) {
          // Out of descriptors and similar: log, and retry after a pause instead of spinning.
          self->state_.log.Warn("accept failed", {{"error", ec.message()}});
          self->retry_timer_.expires_after(std::chrono::milliseconds(100));
          self->retry_timer_.async_wait([self](boost::system::error_code wait_ec) {
            if (!wait_ec) self->DoAccept();
          });
          return;
        }
        StartHttpSession(std::move(socket), self->state_);
        self->DoAccept();
      });
}

}  // namespace shiptwin::server
