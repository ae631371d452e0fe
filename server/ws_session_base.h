// What the two WebSocket streams share: the twin and fleet streams (server/websocket_session.h)
// and the Signal K stream (server/signalk_session.h) are each a WsSessionBase<Session> (CRTP),
// which runs the connection; the session says what a client message means and what goes out.
//
// Roles, as in Beast's chat-multi example but with a bounded queue: all socket work runs on the
// connection's strand with exactly one async_write in flight; producers (simulation workers,
// REST handlers) never touch the socket — they push shared, once-serialised frames into the
// connection's StreamSink (bounded, newest telemetry wins, drops counted) and the sink wakes the
// strand through a preallocated handler (wake.h). Client messages are read continuously, one at
// a time, under a token bucket (kMessagesPerSecond, bursts of kMessageBurst; beyond, a message is
// answered with a 429 error at most once a second and dropped; kMaxDroppedMessages dropped in a
// row close the connection with 1008). Pings: Beast's idle timeout with keep-alive pings closes
// connections whose peer went silent. A client that does not keep up is closed with 1008 (the
// stall timeout, ArmStallTimer); server shutdown closes with 1001; a peer that cannot take the
// close frame loses its socket after kCloseGrace.
//
// The session (Derived) befriends its base and provides:
//   static constexpr WsSessionLog kLog;   the log lines of the shared machinery
//   void OnOpen();                        after the handshake: hello, first subscriptions
//   bool Handle(const std::string& text); a client text message within the rate; false when its
//                                         work goes on later (the session calls DoRead then)
//   void AnswerError(int status, std::string detail);  an error answer to the client
//   void LogReadError(beast::error_code); the read ended (the session is finished next)
//   bool NextQueued(Outgoing& out);       what the session sends before the sink (a replay, its
//                                         own queue); true when it took this turn (out may stay
//                                         empty), false when the sink's next item is due
//   void TakeItem(StreamItem& item, Outgoing& out);  a sink item other than kClose
//   bool HoldsUnsent() const;             something besides the sink waits to be sent
//   void OnStallClose();                  drop what it holds to send (closing 1008, stalled)
//   void OnFinish();                      unsubscribe, release what it holds, cancel its timers
// and may hide these (no-ops here): AfterMessage() (after each client message, before the next
// read), OnWritten() (after each completed write, before the next), OnShutdownClose() (before
// the 1001 close frame is queued).
#pragma once

#include <algorithm>
#include <chrono>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>
#include <string_view>
#include <utility>

#include <boost/asio/dispatch.hpp>
#include <boost/asio/io_context.hpp>
#include <boost/asio/post.hpp>
#include <boost/asio/steady_timer.hpp>
#include <boost/asio/strand.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/http/message.hpp>
#include <boost/beast/http/string_body.hpp>
#include <boost/beast/websocket.hpp>

#include "api/telemetry_binary.h"
#include "server/http_policy.h"
#include "server/net_types.h"
#include "server/router.h"
#include "server/server_state.h"
#include "server/stream_sink.h"
#include "server/twin_entry.h"
#include "server/wake.h"

namespace shiptwin::server {

// The log lines the shared machinery writes; each stream names itself in them.
struct WsSessionLog {
  const char* handshake_failed;
  const char* flood;    // closing 1008 after kMaxDroppedMessages
  const char* stalled;  // closing 1008 after the stall timeout
  const char* closed;
};

template <class Derived>
class WsSessionBase : public std::enable_shared_from_this<Derived>, public Closable {
 public:
  using Request = boost::beast::http::request<boost::beast::http::string_body>;
  using ErrorCode = boost::beast::error_code;

  // One message to write: telemetry in the connection's binary format goes as a binary message,
  // everything else as text.
  struct Outgoing {
    SharedText text;
    bool binary = false;
  };

  // Takes the upgrade request: the 101 carries `subprotocol` when it is not empty (it must
  // outlive the session: a token constant), and client messages are at most `read_message_max`
  // bytes.
  void Run(Request request, std::size_t read_message_max, std::string_view subprotocol) {
    namespace beast = boost::beast;
    namespace http = beast::http;
    namespace websocket = beast::websocket;
    can_write_ = MayWrite(state_, request);
    // The sink wakes this session from producer threads: post one preallocated handler to the
    // io_context, then hop onto the strand from an I/O thread (whose handler memory is recycled).
    sink_->SetWaker([weak = this->weak_from_this()] {
      if (auto self = weak.lock()) self->Wake();
    });
    tracker_id_ = state_.connections.Add(this->weak_from_this());
    // A fixed kernel send buffer: a peer that stops reading holds at most this much in the
    // kernel, and our bounded queue (newest wins) takes over from there.
    ErrorCode ec;
    beast::get_lowest_layer(ws_).socket().set_option(
        boost::asio::socket_base::send_buffer_size(kSendBuffer), ec);
    beast::get_lowest_layer(ws_).expires_never();
    websocket::stream_base::timeout timeouts =
        websocket::stream_base::timeout::suggested(beast::role_type::server);
    timeouts.idle_timeout = kIdleTimeout;
    timeouts.keep_alive_pings = true;
    ws_.set_option(timeouts);
    // The negotiated subprotocol goes on the 101 only (the decorator also sees refusals).
    ws_.set_option(websocket::stream_base::decorator([subprotocol](websocket::response_type& res) {
      res.set(http::field::server, "shiptwin-server");
      if (!subprotocol.empty() && res.result() == http::status::switching_protocols) {
        res.set(http::field::sec_websocket_protocol,
                beast::string_view(subprotocol.data(), subprotocol.size()));
      }
    }));
    ws_.read_message_max(read_message_max);
    ws_.async_accept(request,
                     beast::bind_front_handler(&WsSessionBase::OnAccept, this->shared_from_this()));
  }

  void Shutdown() override {
    boost::asio::dispatch(ws_.get_executor(),
                          [self = this->shared_from_this()] { self->BeginShutdown(); });
  }

 protected:
  // `format`: what the sink's telemetry frames are (the negotiated subprotocol, or Signal K).
  WsSessionBase(TcpStream&& stream, StreamTarget target, ServerState& state, std::string peer,
                std::string request_id, api::StreamFormat format)
      : ws_(std::move(stream)),
        state_(state),
        target_(std::move(target)),
        peer_(std::move(peer)),
        request_id_(std::move(request_id)),
        sink_(std::make_shared<StreamSink>(&state.metrics.frames_dropped_total, format)),
        io_executor_(ws_.get_executor().get_inner_executor()),
        close_timer_(ws_.get_executor()),
        stall_timer_(ws_.get_executor()) {
    state_.metrics.websocket_connections.fetch_add(1);
    state_.metrics.websocket_connections_total.fetch_add(1);
  }

  ~WsSessionBase() override { state_.metrics.websocket_connections.fetch_sub(1); }

  static SharedText Text(std::string text) {
    return std::make_shared<const std::string>(std::move(text));
  }

  void DoRead() {
    ws_.async_read(read_buffer_, boost::beast::bind_front_handler(&WsSessionBase::OnRead,
                                                                  this->shared_from_this()));
  }

  // Picks the next message: the session's own turn first (NextQueued), else the sink's next
  // item; an empty sink marks the connection caught up (the next push wakes it).
  void DoWrite() {
    if (writing_ || finished_ || !accepted_ || closing_) return;
    Outgoing next;
    while (!next.text) {
      if (Self().NextQueued(next)) continue;
      StreamItem item;
      if (!sink_->Pop(item)) {  // idle: the next push wakes us
        caught_up_ns_ = SteadyNowNs();
        return;
      }
      if (item.kind == StreamItem::Kind::kClose) return StartClose(item.close_code);
      Self().TakeItem(item, next);
    }
    writing_ = true;
    in_flight_ = std::move(next.text);
    ws_.binary(next.binary);
    // The write's socket operation lives in write_slot_ (wake.h): one write is in flight at a
    // time, so a delivered frame allocates no operation memory.
    ws_.async_write(
        boost::asio::buffer(*in_flight_),
        SlotHandler(&write_slot_, boost::beast::bind_front_handler(&WsSessionBase::OnWrite,
                                                                   this->shared_from_this())));
  }

  // The optional hooks (see the file comment); a session hides the ones it needs.
  void AfterMessage() {}
  void OnWritten() {}
  void OnShutdownClose() {}

  boost::beast::websocket::stream<TcpStream> ws_;
  ServerState& state_;
  StreamTarget target_;
  std::string peer_;
  std::string request_id_;
  std::shared_ptr<StreamSink> sink_;
  int64_t read_ns_ = 0;     // steady clock when the message being handled was read
  bool can_write_ = false;  // opened with the API key (or no keys are set): writes allowed
  bool writing_ = false;
  bool closing_ = false;
  bool finished_ = false;
  bool stalled_ = false;  // closing 1008 (not keeping up, or a message flood)

 private:
  static constexpr auto kIdleTimeout = std::chrono::seconds(20);
  static constexpr auto kCloseGrace = std::chrono::seconds(2);
  static constexpr int kSendBuffer = 128 * 1024;
  // Client messages: kMessagesPerSecond on average, bursts of kMessageBurst; beyond, a message
  // is answered with an error (at most one a second) and dropped; kMaxDroppedMessages dropped in
  // a row close the connection with 1008.
  static constexpr double kMessagesPerSecond = 20;
  static constexpr double kMessageBurst = 50;
  static constexpr int kMaxDroppedMessages = 500;

  Derived& Self() { return static_cast<Derived&>(*this); }

  static bool MayWrite(const ServerState& state, const Request& request) {
    const boost::beast::string_view auth = request[boost::beast::http::field::authorization];
    const boost::beast::string_view target = request.target();
    return UpgradeMayWrite(state.security, {auth.data(), auth.size()},
                           {target.data(), target.size()});
  }

  void Wake() {
    boost::asio::post(io_executor_, SlotHandler(&wake_slot_, [self = this->shared_from_this()] {
                        boost::asio::dispatch(self->ws_.get_executor(),
                                              [self] { self->DoWrite(); });
                      }));
  }

  void OnAccept(ErrorCode ec) {
    if (ec) {
      state_.log.Debug(Derived::kLog.handshake_failed,
                       {{"request_id", request_id_}, {"peer", peer_}, {"error", ec.message()}});
      return Finish();
    }
    accepted_ = true;
    caught_up_ns_ = SteadyNowNs();
    msg_last_ns_ = caught_up_ns_;
    ArmStallTimer();
    Self().OnOpen();
    if (state_.connections.shutting_down()) BeginShutdown();
    DoRead();
    DoWrite();
  }

  void OnRead(ErrorCode ec, std::size_t) {
    if (ec) {
      Self().LogReadError(ec);
      return Finish();
    }
    read_ns_ = SteadyNowNs();  // the message's arrival: the measurement latency starts here
    const std::string text = boost::beast::buffers_to_string(read_buffer_.data());
    read_buffer_.consume(read_buffer_.size());
    if (!AllowMessage()) {
      if (dropped_messages_ >= kMaxDroppedMessages && !closing_ && !stalled_) {
        stalled_ = true;
        close_reason_ = "message flood";
        state_.log.Info(Derived::kLog.flood, {{"request_id", request_id_}, {"peer", peer_}});
        sink_->PushClose(boost::beast::websocket::close_code::policy_error, true);
        ArmCloseTimer();
        if (!writing_) DoWrite();
      }
    } else if (!ws_.got_text()) {
      Self().AnswerError(400, "client messages are JSON text, not binary");
    } else if (!Self().Handle(text)) {
      return;  // its work goes on (a long subscribe); the session reads on when it is done
    }
    Self().AfterMessage();
    if (!finished_) DoRead();
  }

  // Token bucket over client messages.
  bool AllowMessage() {
    const int64_t now = SteadyNowNs();
    msg_tokens_ = std::min(kMessageBurst, msg_tokens_ + static_cast<double>(now - msg_last_ns_) *
                                                            1e-9 * kMessagesPerSecond);
    msg_last_ns_ = now;
    if (msg_tokens_ >= 1) {
      msg_tokens_ -= 1;
      dropped_messages_ = 0;
      return true;
    }
    ++dropped_messages_;
    if (now - last_flood_error_ns_ > 1'000'000'000) {
      last_flood_error_ns_ = now;
      Self().AnswerError(429, "more than " + std::to_string(int(kMessagesPerSecond)) +
                                  " messages per second: this one was dropped");
    }
    return false;
  }

  void OnWrite(ErrorCode ec, std::size_t) {
    writing_ = false;
    in_flight_.reset();
    if (ec) return Finish();
    state_.metrics.frames_sent_total.fetch_add(1, std::memory_order_relaxed);
    // Keeping up = a write completed and nothing was dropped since the previous one (a busy
    // fleet stream may never find its queue empty, yet lose nothing).
    const uint64_t dropped = sink_->dropped();
    if (dropped == dropped_at_last_write_) caught_up_ns_ = SteadyNowNs();
    dropped_at_last_write_ = dropped;
    Self().OnWritten();
    DoWrite();
  }

  // A client that has not kept up for --stall-timeout-s is closed with 1008. Keeping up means:
  // its queue was found empty, or a write completed without a frame dropped since the previous
  // one. A stalled socket (no write completes) and a slow reader (every write sees new drops)
  // both stop counting as keeping up. On close, its queued telemetry is dropped, the close frame
  // goes out as soon as the socket takes it, and the socket is closed after a grace in any case.
  void ArmStallTimer() {
    const double period_s = std::clamp(state_.config.stall_timeout_s / 4, 0.05, 1.0);
    stall_timer_.expires_after(std::chrono::duration_cast<std::chrono::steady_clock::duration>(
        std::chrono::duration<double>(period_s)));
    stall_timer_.async_wait([self = this->shared_from_this()](ErrorCode ec) {
      if (ec || self->finished_ || self->closing_) return;
      const int64_t now = SteadyNowNs();
      // Nothing to send is not falling behind (a paused twin, a quiet fleet stream).
      if (!self->writing_ && !self->HoldsUnsent() && self->sink_->queued() == 0) {
        self->caught_up_ns_ = now;
      }
      const double behind_s = static_cast<double>(now - self->caught_up_ns_) * 1e-9;
      if (behind_s > self->state_.config.stall_timeout_s) return self->CloseStalled(behind_s);
      self->ArmStallTimer();
    });
  }

  void CloseStalled(double behind_s) {
    if (stalled_) return;
    stalled_ = true;
    state_.metrics.stream_stall_closes_total.fetch_add(1, std::memory_order_relaxed);
    state_.log.Info(Derived::kLog.stalled, {{"request_id", request_id_},
                                            {"peer", peer_},
                                            {"behind_s", behind_s},
                                            {"dropped", sink_->dropped()}});
    Self().OnStallClose();
    close_reason_ = "not keeping up: no progress for " +
                    std::to_string(static_cast<int>(state_.config.stall_timeout_s)) + " s";
    sink_->PushClose(boost::beast::websocket::close_code::policy_error, true);
    ArmCloseTimer();
    if (!writing_) DoWrite();
  }

  void StartClose(uint16_t code) {
    closing_ = true;
    ArmCloseTimer();
    boost::beast::websocket::close_reason reason(code);
    if (!close_reason_.empty()) reason.reason = close_reason_;
    ws_.async_close(reason, boost::beast::bind_front_handler(&WsSessionBase::OnClose,
                                                             this->shared_from_this()));
  }

  void OnClose(ErrorCode) { Finish(); }

  void BeginShutdown() {
    if (finished_) return;
    if (!accepted_) {
      boost::beast::get_lowest_layer(ws_).close();
      return;
    }
    Self().OnShutdownClose();
    sink_->PushClose(1001, true);
    ArmCloseTimer();
    if (!writing_) DoWrite();
  }

  // A peer that stops reading cannot receive the close frame: drop the socket after a grace.
  void ArmCloseTimer() {
    if (close_timer_armed_) return;
    close_timer_armed_ = true;
    close_timer_.expires_after(kCloseGrace);
    close_timer_.async_wait([self = this->shared_from_this()](ErrorCode ec) {
      if (!ec && !self->finished_) boost::beast::get_lowest_layer(self->ws_).close();
    });
  }

  void Finish() {
    if (finished_) return;
    finished_ = true;
    Self().OnFinish();
    sink_->Detach();
    close_timer_.cancel();
    stall_timer_.cancel();
    state_.connections.Remove(tracker_id_);
    if (accepted_) {
      state_.log.Info(
          Derived::kLog.closed,
          {{"request_id", request_id_}, {"peer", peer_}, {"dropped", sink_->dropped()}});
    }
  }

  boost::asio::io_context::executor_type io_executor_;  // wakes land here, then hop onto the strand
  boost::asio::steady_timer close_timer_;
  boost::asio::steady_timer stall_timer_;
  WakeSlot wake_slot_;
  WriteSlot write_slot_;
  boost::beast::flat_buffer read_buffer_;
  SharedText in_flight_;
  uint64_t tracker_id_ = 0;
  bool accepted_ = false;
  bool close_timer_armed_ = false;
  int64_t caught_up_ns_ = 0;  // the last time the queue was empty or a write lost nothing
  uint64_t dropped_at_last_write_ = 0;
  std::string close_reason_;
  double msg_tokens_ = kMessageBurst;
  int64_t msg_last_ns_ = 0;
  int64_t last_flood_error_ns_ = 0;
  int dropped_messages_ = 0;
};

}  // namespace shiptwin::server
