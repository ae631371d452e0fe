#include "server/nmea_stream.h"

#include <algorithm>
#include <array>
#include <chrono>
#include <memory>

#include <boost/asio/dispatch.hpp>
#include <boost/asio/io_context.hpp>
#include <boost/asio/post.hpp>
#include <boost/asio/steady_timer.hpp>
#include <boost/asio/write.hpp>

#include "api/problem.h"
#include "api/routes.h"
#include "server/twin_entry.h"
#include "server/wake.h"

namespace shiptwin::server {

namespace net = boost::asio;
using tcp = net::ip::tcp;

namespace {

constexpr auto kCloseGrace = std::chrono::seconds(2);
constexpr int kSendBuffer = 128 * 1024;
constexpr size_t kReadBuffer = 1024;
constexpr size_t kMaxWriteBytes = 64 * 1024;  // sets coalesced into one write

std::string ReasonPhrase(int status) {
  switch (status) {
    case 200:
      return "OK";
    case 404:
      return "Not Found";
    case 429:
      return "Too Many Requests";
    case 503:
      return "Service Unavailable";
    default:
      return "Error";
  }
}

void AppendChunk(std::string& out, std::string_view data) {
  static constexpr char kHex[] = "0123456789abcdef";
  char size[16];
  int n = 0;
  for (size_t v = data.size(); v > 0 || n == 0; v >>= 4) size[n++] = kHex[v & 0xf];
  while (n > 0) out += size[--n];
  out += "\r\n";
  out += data;
  out += "\r\n";
}

class NmeaSession : public std::enable_shared_from_this<NmeaSession>, public Closable {
 public:
  NmeaSession(tcp::socket&& socket, NmeaStreamOptions options, ServerState& state)
      : socket_(std::move(socket)),
        io_executor_(static_cast<net::io_context&>(
                         net::query(socket_.get_executor(), net::execution::context))
                         .get_executor()),
        stall_timer_(socket_.get_executor()),
        close_timer_(socket_.get_executor()),
        options_(std::move(options)),
        state_(state),
        sink_(std::make_shared<StreamSink>(&state.metrics.frames_dropped_total,
                                           api::StreamFormat::kNmea)) {
    if (options_.http) state_.metrics.http_connections.fetch_add(1);
  }
  ~NmeaSession() override {
    if (options_.http) state_.metrics.http_connections.fetch_sub(1);
    if (options_.open_count) options_.open_count->fetch_sub(1);
  }

  void Run() {
    sink_->SetWaker([weak = weak_from_this()] {
      if (auto self = weak.lock()) self->Wake();
    });
    tracker_id_ = state_.connections.Add(weak_from_this());
    boost::system::error_code ec;
    socket_.set_option(net::socket_base::send_buffer_size(kSendBuffer), ec);
    socket_.set_option(tcp::no_delay(true), ec);
    net::dispatch(socket_.get_executor(), [self = shared_from_this()] { self->Open(); });
  }

  void Shutdown() override {
    net::dispatch(socket_.get_executor(), [self = shared_from_this()] {
      if (self->finished_) return;
      self->sink_->PushClose(1001, true);
      self->ArmCloseTimer();
      self->DoWrite();
    });
  }

 private:
  void Open() {
    auto hello = state_.registry.Subscribe(options_.twin_id, sink_, options_.hz, true, std::nullopt,
                                           nullptr);
    if (!hello) return Refuse(hello.problem());
    subscribed_ = true;
    state_.log.Info("nmea stream open", {{"request_id", options_.request_id},
                                         {"peer", options_.peer},
                                         {"transport", options_.http ? "http" : "tcp"},
                                         {"twin", options_.twin_id},
                                         {"hz", options_.hz}});
    if (options_.http) {
      pending_ = options_.http_version + " 200 OK\r\n" + options_.common_headers +
                 "Content-Type: " + std::string(api::kNmeaContentType) +
                 "\r\nCache-Control: no-cache, no-transform\r\nX-Accel-Buffering: no\r\n" +
                 (options_.chunked ? "Transfer-Encoding: chunked\r\n" : "") +
                 "Connection: close\r\n\r\n";
    }
    caught_up_ns_ = SteadyNowNs();
    ArmStallTimer();
    if (state_.connections.shutting_down()) sink_->PushClose(1001, true);
    DoRead();
    DoWrite();
  }

  // HTTP: the problem as the answer, then close; TCP: close (raw NMEA has no way to say why).
  void Refuse(const api::Problem& problem) {
    state_.log.Info("nmea stream refused", {{"request_id", options_.request_id},
                                            {"peer", options_.peer},
                                            {"twin", options_.twin_id},
                                            {"status", problem.status},
                                            {"detail", problem.detail}});
    if (!options_.http) return Finish();
    const HttpResponse r = Router::ProblemResponse(problem);
    pending_ = options_.http_version + " " + std::to_string(problem.status) + " " +
               ReasonPhrase(problem.status) + "\r\n" + options_.common_headers +
               "Content-Type: " + r.content_type +
               "\r\nContent-Length: " + std::to_string(r.body.size()) +
               (problem.status == 429 ? "\r\nRetry-After: 5" : "") +
               "\r\nConnection: close\r\n\r\n" + r.body;
    closing_ = true;
    ArmCloseTimer();
    WritePending();
  }

  void Wake() {
    net::post(io_executor_, SlotHandler(&wake_slot_, [self = shared_from_this()] {
                net::dispatch(self->socket_.get_executor(), [self] { self->DoWrite(); });
              }));
  }

  // Keeping up: the queue was found empty, or a write completed without a set dropped since
  // the previous one (as a WebSocket stream, docs/api.md "WebSocket").
  void ArmStallTimer() {
    const double period_s = std::clamp(state_.config.stall_timeout_s / 4, 0.05, 1.0);
    stall_timer_.expires_after(std::chrono::duration_cast<std::chrono::steady_clock::duration>(
        std::chrono::duration<double>(period_s)));
    stall_timer_.async_wait([self = shared_from_this()](boost::system::error_code ec) {
      if (ec || self->finished_) return;
      const int64_t now = SteadyNowNs();
      if (!self->writing_ && self->sink_->queued() == 0) self->caught_up_ns_ = now;
      const double behind_s = static_cast<double>(now - self->caught_up_ns_) * 1e-9;
      if (behind_s > self->state_.config.stall_timeout_s) {
        self->state_.metrics.stream_stall_closes_total.fetch_add(1, std::memory_order_relaxed);
        self->state_.log.Info("nmea stream not keeping up: closing",
                              {{"request_id", self->options_.request_id},
                               {"peer", self->options_.peer},
                               {"behind_s", behind_s},
                               {"dropped", self->sink_->dropped()}});
        return self->Finish();
      }
      self->ArmStallTimer();
    });
  }

  // Client bytes are read and dropped; the end of its sending side is not the end of the
  // stream (a client may shut its half and keep reading), an error is.
  void DoRead() {
    socket_.async_read_some(net::buffer(read_buffer_),
                            [self = shared_from_this()](boost::system::error_code ec, size_t) {
                              if (self->finished_) return;
                              if (ec == net::error::eof) return;
                              if (ec) return self->Finish();
                              self->DoRead();
                            });
  }

  void DoWrite() {
    if (writing_ || finished_) return;
    if (closing_) return WritePending();
    StreamItem item;
    bool close = false;
    while (pending_.size() < kMaxWriteBytes && sink_->Pop(item)) {
      if (item.kind == StreamItem::Kind::kTelemetry && item.text) {
        if (options_.chunked) {
          AppendChunk(pending_, *item.text);
        } else {
          pending_ += *item.text;
        }
        ++sets_;
      } else if (item.kind == StreamItem::Kind::kClose) {
        close = true;
        break;
      }
      // hello and events (JSON control items) are not part of an NMEA stream.
    }
    if (close) {
      closing_ = true;
      if (options_.chunked) pending_ += "0\r\n\r\n";
      ArmCloseTimer();
    }
    if (pending_.empty()) {
      if (closing_) return Finish();
      caught_up_ns_ = SteadyNowNs();
      return;
    }
    WritePending();
  }

  void WritePending() {
    if (writing_ || finished_) return;
    if (pending_.empty()) return Finish();
    writing_ = true;
    in_flight_.swap(pending_);
    pending_.clear();
    net::async_write(socket_, net::buffer(in_flight_),
                     [self = shared_from_this()](boost::system::error_code ec, size_t) {
                       self->writing_ = false;
                       self->in_flight_.clear();
                       if (ec) return self->Finish();
                       const uint64_t dropped = self->sink_->dropped();
                       if (dropped == self->dropped_at_last_write_) {
                         self->caught_up_ns_ = SteadyNowNs();
                       }
                       self->dropped_at_last_write_ = dropped;
                       if (self->closing_ && self->pending_.empty()) return self->Finish();
                       self->DoWrite();
                     });
  }

  // A peer that stops reading cannot take the last bytes: drop the socket after a grace.
  void ArmCloseTimer() {
    if (close_timer_armed_) return;
    close_timer_armed_ = true;
    close_timer_.expires_after(kCloseGrace);
    close_timer_.async_wait([self = shared_from_this()](boost::system::error_code ec) {
      if (!ec) self->Finish();
    });
  }

  void Finish() {
    if (finished_) return;
    finished_ = true;
    if (subscribed_) state_.registry.Unsubscribe(options_.twin_id, sink_.get());
    sink_->Detach();
    stall_timer_.cancel();
    close_timer_.cancel();
    boost::system::error_code ec;
    socket_.shutdown(tcp::socket::shutdown_both, ec);
    socket_.close(ec);
    state_.connections.Remove(tracker_id_);
    if (subscribed_) {
      state_.log.Info("nmea stream closed", {{"request_id", options_.request_id},
                                             {"peer", options_.peer},
                                             {"sets", sets_},
                                             {"dropped", sink_->dropped()}});
    }
  }

  tcp::socket socket_;
  net::io_context::executor_type io_executor_;  // wakes land here, then hop onto the strand
  net::steady_timer stall_timer_;
  net::steady_timer close_timer_;
  NmeaStreamOptions options_;
  ServerState& state_;
  std::shared_ptr<StreamSink> sink_;
  WakeSlot wake_slot_;
  std::array<char, kReadBuffer> read_buffer_{};
  std::string pending_;    // bytes to write next
  std::string in_flight_;  // bytes being written
  uint64_t tracker_id_ = 0;
  uint64_t sets_ = 0;
  uint64_t dropped_at_last_write_ = 0;
  int64_t caught_up_ns_ = 0;
  bool subscribed_ = false;
  bool writing_ = false;
  bool closing_ = false;  // the last bytes are queued: finish once written
  bool finished_ = false;
  bool close_timer_armed_ = false;
};

}  // namespace

void StartNmeaStream(tcp::socket&& socket, NmeaStreamOptions options, ServerState& state) {
  std::make_shared<NmeaSession>(std::move(socket), std::move(options), state)->Run();
}

NmeaStreamOptions NmeaHttpOptions(const HttpRequest& request, unsigned version,
                                  std::string_view origin, std::string request_id, std::string peer,
                                  const ServerState& state) {
  NmeaStreamOptions o;
  const std::string_view target = request.target;
  const auto qpos = target.find('?');
  const api::RouteMatch match = api::MatchRoute(api::Method::kGet, target.substr(0, qpos));
  o.twin_id = match.id;
  if (qpos != std::string_view::npos) {
    if (auto query = ParseQuery(target.substr(qpos + 1))) {
      if (auto checked = ValidateQuery(api::RouteFor(api::RouteId::kNmeaTwin), *query);
          checked && checked->contains("hz")) {
        o.hz = (*checked)["hz"].get<double>();
      }
    }
  }
  o.http = true;
  o.chunked = version >= 11;
  o.http_version = version >= 11 ? "HTTP/1.1" : "HTTP/1.0";
  o.common_headers = "Server: shiptwin-server\r\nX-Request-Id: " + request_id +
                     "\r\nX-Content-Type-Options: nosniff\r\n";
  if (!origin.empty()) {
    for (const auto& [name, value] : state.security.CorsHeaders(origin)) {
      o.common_headers += name + ": " + value + "\r\n";
    }
  }
  o.request_id = std::move(request_id);
  o.peer = std::move(peer);
  return o;
}

}  // namespace shiptwin::server
