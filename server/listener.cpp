#include "server/listener.h"

#include <array>
#include <atomic>
#include <chrono>
#include <string>

#include <boost/asio/dispatch.hpp>
#include <boost/asio/strand.hpp>
#include <boost/asio/write.hpp>

#include "api/problem.h"

#include "server/http_session.h"

namespace shiptwin::server {

namespace net = boost::asio;
using tcp = net::ip::tcp;

Listener::Listener(net::io_context& ioc, ServerState& state)
    : ioc_(ioc),
      acceptor_(net::make_strand(ioc)),
      retry_timer_(acceptor_.get_executor()),
      state_(state) {
  state_.metrics.http_answer_bytes_budget.store(state_.config.max_answer_bytes);
}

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

namespace {

// Answers a connection over --max-connections with a 503 problem and closes it gracefully: the
// answer is written without reading the request, the sending side is shut, and what the client
// sent is read and discarded for a moment so the close does not reset the connection before the
// answer arrives (a close with unread data sends RST).
class Rejector : public std::enable_shared_from_this<Rejector> {
 public:
  static constexpr int kMaxInFlight = 64;

  Rejector(tcp::socket&& socket, std::shared_ptr<std::atomic<int>> in_flight)
      : socket_(std::move(socket)),
        timer_(socket_.get_executor()),
        in_flight_(std::move(in_flight)) {
    in_flight_->fetch_add(1);
  }
  ~Rejector() { in_flight_->fetch_sub(1); }

  void Run(const std::string& answer) {
    answer_ = answer;
    timer_.expires_after(std::chrono::seconds(2));
    timer_.async_wait([self = shared_from_this()](boost::system::error_code ec) {
      if (!ec) self->Close();
    });
    net::async_write(socket_, net::buffer(answer_),
                     [self = shared_from_this()](boost::system::error_code ec, std::size_t) {
                       if (ec) return self->Close();
                       boost::system::error_code ignored;
                       self->socket_.shutdown(tcp::socket::shutdown_send, ignored);
                       self->Drain();
                     });
  }

 private:
  void Drain() {
    socket_.async_read_some(net::buffer(sink_),
                            [self = shared_from_this()](boost::system::error_code ec, std::size_t) {
                              if (ec) return self->Close();
                              self->Drain();
                            });
  }
  void Close() {
    boost::system::error_code ignored;
    timer_.cancel();
    socket_.close(ignored);
  }

  tcp::socket socket_;
  net::steady_timer timer_;
  std::shared_ptr<std::atomic<int>> in_flight_;
  std::string answer_;
  std::array<char, 1024> sink_{};
};

std::string RejectAnswer(int64_t limit) {
  const std::string body =
      api::ProblemJson(api::MakeProblem(
          503, "this server has " + std::to_string(limit) +
                   " connections open, the most it takes (--max-connections); retry shortly")) +
      "\n";
  return "HTTP/1.1 503 Service Unavailable\r\nServer: shiptwin-server\r\n"
         "Content-Type: application/problem+json\r\nRetry-After: 1\r\nConnection: close\r\n"
         "Content-Length: " +
         std::to_string(body.size()) + "\r\n\r\n" + body;
}

}  // namespace

void Listener::DoAccept() {
  acceptor_.async_accept(
      net::make_strand(ioc_),
      [self = shared_from_this()](boost::system::error_code ec, StrandSocket socket) {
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
        const int64_t open = self->state_.metrics.http_connections.load() +
                             self->state_.metrics.websocket_connections.load();
        if (open >= self->state_.config.max_connections) {
          self->state_.metrics.connections_rejected_total.fetch_add(1);
          if (self->rejecting_->load() < Rejector::kMaxInFlight) {
            std::make_shared<Rejector>(std::move(socket), self->rejecting_)
                ->Run(RejectAnswer(self->state_.config.max_connections));
          } else {
            boost::system::error_code ignored;
            socket.close(ignored);  // a flood: no answer, just the descriptor back
          }
        } else {
          StartHttpSession(std::move(socket), self->state_);
        }
        self->DoAccept();
      });
}

}  // namespace shiptwin::server
