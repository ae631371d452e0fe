#include "server/websocket_session.h"

#include <algorithm>
#include <chrono>
#include <optional>
#include <set>
#include <string_view>
#include <unordered_map>
#include <vector>

#include <boost/asio/dispatch.hpp>
#include <boost/asio/io_context.hpp>
#include <boost/asio/post.hpp>
#include <boost/asio/steady_timer.hpp>
#include <boost/asio/strand.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/websocket.hpp>

#include "api/measurements.h"
#include "api/stream_messages.h"
#include "api/telemetry_binary.h"
#include "api/version.h"
#include "api/views.h"
#include "server/measured.h"
#include "server/wake.h"

namespace shiptwin::server {

namespace beast = boost::beast;
namespace http = beast::http;
namespace websocket = beast::websocket;
namespace net = boost::asio;
using nlohmann::json;

namespace {

bool MayWrite(const ServerState& state, const http::request<http::string_body>& request) {
  const beast::string_view auth = request[http::field::authorization];
  const beast::string_view target = request.target();
  return UpgradeMayWrite(state.security, {auth.data(), auth.size()},
                         {target.data(), target.size()});
}

constexpr auto kIdleTimeout = std::chrono::seconds(20);
constexpr auto kCloseGrace = std::chrono::seconds(2);
constexpr int kSendBuffer = 128 * 1024;
// Client messages: kMessagesPerSecond on average, bursts of kMessageBurst; beyond, a message is
// answered with an error (at most one a second) and dropped; kMaxDroppedMessages dropped in a
// row close the connection with 1008.
constexpr double kMessagesPerSecond = 20;
constexpr double kMessageBurst = 50;
constexpr int kMaxDroppedMessages = 500;
// Replay copies held: per connection and per server (Keep).
constexpr size_t kMaxSessionReplayRecords = 20000;
constexpr uint64_t kMaxServerReplayRecords = 500000;

SharedText Text(std::string text) { return std::make_shared<const std::string>(std::move(text)); }

class WebSocketSession : public std::enable_shared_from_this<WebSocketSession>, public Closable {
 public:
  WebSocketSession(beast::tcp_stream&& stream, StreamTarget target, ServerState& state,
                   std::string peer, std::string request_id, api::StreamProtocolChoice protocol)
      : ws_(std::move(stream)),
        io_executor_(
            static_cast<net::io_context&>(net::query(ws_.get_executor(), net::execution::context))
                .get_executor()),
        close_timer_(ws_.get_executor()),
        stall_timer_(ws_.get_executor()),
        state_(state),
        target_(std::move(target)),
        peer_(std::move(peer)),
        request_id_(std::move(request_id)),
        protocol_(protocol),
        binary_(protocol.format == api::StreamFormat::kBinary),
        sink_(std::make_shared<StreamSink>(&state.metrics.frames_dropped_total, protocol.format)) {
    state_.metrics.websocket_connections.fetch_add(1);
    state_.metrics.websocket_connections_total.fetch_add(1);
  }

  ~WebSocketSession() override { state_.metrics.websocket_connections.fetch_sub(1); }

  void Run(http::request<http::string_body> request) {
    can_write_ = MayWrite(state_, request);
    // The sink wakes this session from producer threads: post one preallocated handler to the
    // io_context, then hop onto the strand from an I/O thread (whose handler memory is recycled).
    sink_->SetWaker([weak = weak_from_this()] {
      if (auto self = weak.lock()) self->Wake();
    });
    tracker_id_ = state_.connections.Add(weak_from_this());
    // A fixed kernel send buffer: a peer that stops reading holds at most this much in the
    // kernel, and our bounded queue (newest wins) takes over from there.
    beast::error_code ec;
    beast::get_lowest_layer(ws_).socket().set_option(
        net::socket_base::send_buffer_size(kSendBuffer), ec);
    beast::get_lowest_layer(ws_).expires_never();
    websocket::stream_base::timeout timeouts =
        websocket::stream_base::timeout::suggested(beast::role_type::server);
    timeouts.idle_timeout = kIdleTimeout;
    timeouts.keep_alive_pings = true;
    ws_.set_option(timeouts);
    // The negotiated subprotocol goes on the 101 only (the decorator also sees refusals).
    ws_.set_option(websocket::stream_base::decorator(
        [selected = protocol_.selected](websocket::response_type& res) {
          res.set(http::field::server, "shiptwin-server");
          if (!selected.empty() && res.result() == http::status::switching_protocols) {
            res.set(http::field::sec_websocket_protocol,
                    beast::string_view(selected.data(), selected.size()));
          }
        }));
    ws_.read_message_max(api::kMaxStreamMessageBytes);
    ws_.async_accept(request,
                     beast::bind_front_handler(&WebSocketSession::OnAccept, shared_from_this()));
  }

  void Shutdown() override {
    net::dispatch(ws_.get_executor(), [self = shared_from_this()] { self->BeginShutdown(); });
  }

 private:
  // A client that has not kept up for --stall-timeout-s is closed with 1008. Keeping up means:
  // its queue was found empty, or a write completed without a frame dropped since the previous
  // one. A stalled socket (no write completes) and a slow reader (every write sees new drops)
  // both stop counting as keeping up. On close, its queued telemetry is dropped, the close frame
  // goes out as soon as the socket takes it, and the socket is closed after a grace in any case.
  void ArmStallTimer() {
    const double period_s = std::clamp(state_.config.stall_timeout_s / 4, 0.05, 1.0);
    stall_timer_.expires_after(std::chrono::duration_cast<std::chrono::steady_clock::duration>(
        std::chrono::duration<double>(period_s)));
    stall_timer_.async_wait([self = shared_from_this()](beast::error_code ec) {
      if (ec || self->finished_ || self->closing_) return;
      const int64_t now = SteadyNowNs();
      // Nothing to send is not falling behind (a paused twin, a quiet fleet stream).
      if (!self->writing_ && !self->active_replay_ && self->sink_->queued() == 0) {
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
    state_.log.Info("websocket not keeping up: closing 1008", {{"request_id", request_id_},
                                                               {"peer", peer_},
                                                               {"behind_s", behind_s},
                                                               {"dropped", sink_->dropped()}});
    DropReplays();
    close_reason_ = "not keeping up: no progress for " +
                    std::to_string(static_cast<int>(state_.config.stall_timeout_s)) + " s";
    sink_->PushClose(websocket::close_code::policy_error, true);
    ArmCloseTimer();
    if (!writing_) DoWrite();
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
      Error(api::MakeProblem(429, "more than " + std::to_string(int(kMessagesPerSecond)) +
                                      " messages per second: this one was dropped"));
    }
    return false;
  }

  void Wake() {
    net::post(io_executor_, SlotHandler(&wake_slot_, [self = shared_from_this()] {
                net::dispatch(self->ws_.get_executor(), [self] { self->DoWrite(); });
              }));
  }

  void OnAccept(beast::error_code ec) {
    if (ec) {
      state_.log.Debug("websocket handshake failed",
                       {{"request_id", request_id_}, {"peer", peer_}, {"error", ec.message()}});
      return Finish();
    }
    accepted_ = true;
    caught_up_ns_ = SteadyNowNs();
    msg_last_ns_ = caught_up_ns_;
    ArmStallTimer();
    state_.log.Info("websocket open",
                    {{"request_id", request_id_},
                     {"peer", peer_},
                     {"stream", target_.route == api::RouteId::kStreamTwin ? "twin" : "fleet"},
                     {"twin", target_.twin_id},
                     {"telemetry", binary_ ? "binary" : "json"}});
    hz_ = target_.hz;
    if (target_.route == api::RouteId::kStreamTwin) {
      Replay replay;
      auto hello =
          state_.registry.Subscribe(target_.twin_id, sink_, hz_, true, target_.since_seq, &replay);
      if (!hello) {
        // 404: deleted since the upgrade was resolved; 429: the twin's subscriber limit was
        // reached meanwhile (1013 = try again later).
        sink_->PushControl(Text(api::ErrorMessageJson(hello.problem())));
        sink_->PushClose(hello.problem().status == 429 ? websocket::close_code::try_again_later
                                                       : websocket::close_code::normal);
      } else {
        twins_.insert(target_.twin_id);
        if (target_.since_seq) Keep(std::move(replay));
      }
    } else {
      sink_->PushControl(Text(api::HelloJson(WallNowNs())));
    }
    if (state_.connections.shutting_down()) BeginShutdown();
    DoRead();
    DoWrite();
  }

  void DoRead() {
    ws_.async_read(read_buffer_,
                   beast::bind_front_handler(&WebSocketSession::OnRead, shared_from_this()));
  }

  void OnRead(beast::error_code ec, std::size_t) {
    if (ec) {
      if (ec != websocket::error::closed && ec != net::error::operation_aborted &&
          ec != beast::error::timeout && ec != net::error::eof &&
          ec != net::error::connection_reset) {
        state_.log.Debug("websocket read ended",
                         {{"request_id", request_id_}, {"error", ec.message()}});
      }
      return Finish();
    }
    read_ns_ = SteadyNowNs();  // the message's arrival: the measurement latency starts here
    const std::string text = beast::buffers_to_string(read_buffer_.data());
    read_buffer_.consume(read_buffer_.size());
    if (!AllowMessage()) {
      if (dropped_messages_ >= kMaxDroppedMessages && !closing_ && !stalled_) {
        stalled_ = true;
        close_reason_ = "message flood";
        state_.log.Info("websocket message flood: closing 1008",
                        {{"request_id", request_id_}, {"peer", peer_}});
        sink_->PushClose(websocket::close_code::policy_error, true);
        ArmCloseTimer();
        if (!writing_) DoWrite();
      }
    } else if (!ws_.got_text()) {
      Error(api::MakeProblem(400, "client messages are JSON text, not binary"));
    } else if (!Handle(text)) {
      return;  // a long subscribe goes on in chunks and reads the next message when done
    }
    if (!finished_) DoRead();
  }

  void Error(const api::Problem& problem) {
    sink_->PushControl(Text(api::ErrorMessageJson(problem)));
  }

  // Subscribes the ids of pending_subscribe_ from pending_index_ on, kTwinsPerLock at a time:
  // each twin's hello costs tens of microseconds, so a subscription to thousands of twins would
  // hold the I/O thread for a good fraction of a second. Between chunks the thread serves
  // everyone else (a posted continuation); this client's next message is read when it is done.
  void ContinueSubscribe() {
    if (finished_) return;
    const size_t end = std::min(pending_subscribe_.size(), pending_index_ + kTwinsPerLock);
    for (; pending_index_ < end; ++pending_index_) {
      const std::string& id = pending_subscribe_[pending_index_];
      auto hello = state_.registry.Subscribe(id, sink_, hz_, false, std::nullopt, nullptr);
      if (!hello) {
        api::Problem p = hello.problem();
        p.errors.push_back(
            {api::JsonPointerAppend("/twins", pending_index_),
             p.status == 429 ? "the twin's subscriber limit is reached" : "no twin '" + id + "'"});
        Error(p);
        continue;
      }
      twins_.insert(id);
    }
    if (pending_index_ < pending_subscribe_.size()) {
      net::post(ws_.get_executor(), [self = shared_from_this()] { self->ContinueSubscribe(); });
      return;
    }
    pending_subscribe_.clear();
    pending_index_ = 0;
    if (subscribe_deferred_) {
      subscribe_deferred_ = false;
      DoRead();
    }
  }

  // Returns false when the message's work continues later (ContinueSubscribe reads on).
  bool Handle(const std::string& text) {
    HandleOp(text);
    if (pending_subscribe_.empty()) return true;
    ContinueSubscribe();
    if (pending_subscribe_.empty()) return true;
    subscribe_deferred_ = true;
    return false;
  }

  void HandleOp(const std::string& text) {
    auto op = api::ParseClientOp(text);
    if (!op) return Error(op.problem());
    const bool fleet = target_.route == api::RouteId::kStreamFleet;
    switch (op->kind) {
      case api::ClientOpKind::kPing:
        sink_->PushControl(Text(api::PongJson(WallNowNs())));
        return;
      case api::ClientOpKind::kSetRate:
        if (op->twins.empty()) {
          hz_ = op->hz.value_or(0);
          for (const std::string& id : twins_) state_.registry.SetRate(id, sink_.get(), hz_);
        } else {
          for (const std::string& id : op->twins) {
            if (!state_.registry.SetRate(id, sink_.get(), op->hz.value_or(0))) {
              Error(api::MakeProblem(422, "not subscribed to twin '" + id + "'",
                                     {{"/twins", "subscribe first"}}));
            }
          }
        }
        return;
      case api::ClientOpKind::kSubscribe: {
        if (!fleet) {
          return Error(api::MakeProblem(422, "subscribe is for the fleet stream /api/v1/stream",
                                        {{"/op", "this stream follows one twin"}}));
        }
        if (op->hz) hz_ = *op->hz;
        const size_t n = twins_.size() + op->twins.size();
        sink_->SetCapacity(StreamSink::kCapacity + 2 * n, StreamSink::kCapacity + 2 * n);
        pending_subscribe_ = std::move(op->twins);
        pending_index_ = 0;
        return;
      }
      case api::ClientOpKind::kUnsubscribe:
        if (!fleet) {
          return Error(api::MakeProblem(422, "unsubscribe is for the fleet stream /api/v1/stream",
                                        {{"/op", "this stream follows one twin"}}));
        }
        for (const std::string& id : op->twins) {
          state_.registry.Unsubscribe(id, sink_.get());
          twins_.erase(id);
        }
        return;
      case api::ClientOpKind::kMeasure:
        if (fleet) {
          return Error(api::MakeProblem(422,
                                        "measure is for a twin's stream /api/v1/twins/{id}/stream",
                                        {{"/op", "the fleet stream takes no measurements"}}));
        }
        return Measure(op->items);
      case api::ClientOpKind::kResume: {
        std::vector<std::string> ids;
        if (fleet) {
          ids = op->twins;
          if (ids.empty()) {
            return Error(api::MakeProblem(422, "resume on the fleet stream names its twin",
                                          {{"/twin", "required on /api/v1/stream"}}));
          }
        } else {
          ids.push_back(target_.twin_id);
        }
        for (const std::string& id : ids) {
          auto replay = state_.registry.Resume(id, sink_, op->since_seq.value_or(0));
          if (!replay) {
            Error(replay.problem());
            continue;
          }
          Keep(std::move(*replay));
        }
        return;
      }
    }
  }

  // {"op": "measure", "items": [...]}: parsed here, applied as one change under the twin's shard
  // lock, answered with measure_ack (or an error, nothing applied).
  void Measure(const json& items) {
    const int64_t arrival_ns = read_ns_;
    if (!can_write_) {
      return Error(api::MakeProblem(
          403, "measure needs the API key (this stream was opened with the read key)",
          {{"/op", "needs the API key"}}));
    }
    auto parsed = api::ParseMeasurementItems(items, "/items");
    if (!parsed) return Error(parsed.problem());
    MeasureOutcome outcome;
    outcome.rejected = std::move(parsed->rejected);
    outcome.ignored = parsed->ignored;
    std::optional<api::Problem> problem;
    const size_t n = parsed->items.size();
    std::string_view reason;
    const bool found = state_.registry.WithTwin(target_.twin_id, [&](TwinEntry& e, Shard&) {
      if (!e.twin.measured()) {
        reason = "not_measured";
        problem = api::MakeProblem(409, "twin '" + target_.twin_id + "' is not a measured twin");
        return;
      }
      if (e.twin.state().status != core::TwinStatus::kRunning) {
        reason = "paused";
        problem = api::MakeProblem(
            409, "twin '" + target_.twin_id + "' is " +
                     std::string(e.twin.state().status == core::TwinStatus::kPaused ? "paused"
                                                                                    : "faulted"));
        return;
      }
      ApplyMeasurements(e, parsed->items, MeasurePath::kWs, kAllTimed, arrival_ns, state_.metrics,
                        outcome);
    });
    if (!found) return Error(api::MakeProblem(404, "no twin '" + target_.twin_id + "'"));
    if (problem) {
      CountRejections(outcome.rejected, state_.metrics);
      state_.metrics.measurements.Rejected(reason, n);
      return Error(*problem);
    }
    sink_->PushControl(Text(MeasureAckMessage(outcome)));
  }

  // Replays wait here as copies of history records (~0.2 kB each) until their marker pops and
  // they are sent one frame at a time. What they hold is bounded per connection
  // (kMaxSessionReplayRecords) and per server (kMaxServerReplayRecords): a resume that would go
  // beyond keeps the newest records that fit and reports the older ones as part of its gap (they
  // are still in GET /telemetry's pages while the history holds them).
  void Keep(Replay&& replay) {
    if (auto old = replays_.find(replay.twin_uid); old != replays_.end()) {
      Release(old->second.records.size());
      replays_.erase(old);
    }
    const uint64_t server_held = state_.metrics.replay_records_held.load();
    const size_t room_session =
        held_records_ < kMaxSessionReplayRecords ? kMaxSessionReplayRecords - held_records_ : 0;
    const size_t room_server = server_held < kMaxServerReplayRecords
                                   ? static_cast<size_t>(kMaxServerReplayRecords - server_held)
                                   : 0;
    const size_t room = std::min(room_session, room_server);
    std::vector<HistoryRecord>& records = replay.records;
    if (records.size() > room) {
      const size_t cut = records.size() - room;
      const uint64_t from = replay.gap ? replay.gap->first : records.front().sample.seq;
      replay.gap = std::make_pair(from, records[cut - 1].sample.seq);
      records.erase(records.begin(), records.begin() + static_cast<std::ptrdiff_t>(cut));
      state_.metrics.replay_records_refused_total.fetch_add(cut, std::memory_order_relaxed);
    }
    held_records_ += records.size();
    state_.metrics.replay_records_held.fetch_add(records.size(), std::memory_order_relaxed);
    const uint64_t uid = replay.twin_uid;
    replays_[uid] = std::move(replay);
  }

  void Release(size_t records) {
    const size_t n = std::min(held_records_, records);
    held_records_ -= n;
    state_.metrics.replay_records_held.fetch_sub(n, std::memory_order_relaxed);
  }

  void DropReplays() {
    for (const auto& [uid, r] : replays_) Release(r.records.size());
    replays_.clear();
    if (active_replay_) Release(active_replay_->records.size());
    active_replay_.reset();
  }

  // Picks the next message: the replay being sent, else the sink's next item. Telemetry goes
  // out in the connection's format (binary messages with shiptwin.bin.v1), the rest as text.
  void DoWrite() {
    if (writing_ || finished_ || !accepted_ || closing_) return;
    SharedText next;
    bool telemetry = false;
    while (!next) {
      if (active_replay_) {
        Replay& r = *active_replay_;
        if (r.gap && !gap_sent_) {
          next = Text(api::GapJson(r.twin_id, r.gap->first, r.gap->second));
          gap_sent_ = true;
        } else if (replay_index_ < r.records.size()) {
          const HistoryRecord& rec = r.records[replay_index_++];
          next = std::make_shared<const std::string>(
              binary_ ? api::TelemetryFrameBinary(r.twin_id, rec.sample, rec.wall_unix_ns)
                      : api::TelemetryFrameJson(r.twin_id, rec.sample, rec.wall_unix_ns));
          telemetry = true;
        }
        if (!r.gap || gap_sent_) {
          if (replay_index_ >= r.records.size()) {
            Release(active_replay_->records.size());
            active_replay_.reset();
          }
        }
        continue;
      }
      StreamItem item;
      if (!sink_->Pop(item)) {  // idle: the next push wakes us
        caught_up_ns_ = SteadyNowNs();
        return;
      }
      switch (item.kind) {
        case StreamItem::Kind::kTelemetry:
          next = std::move(item.text);
          telemetry = true;
          break;
        case StreamItem::Kind::kControl:
          next = std::move(item.text);
          break;
        case StreamItem::Kind::kReplay: {
          auto it = replays_.find(item.twin_uid);
          if (it != replays_.end()) {
            active_replay_ = std::move(it->second);
            replays_.erase(it);
            replay_index_ = 0;
            gap_sent_ = false;
          }
          break;
        }
        case StreamItem::Kind::kClose:
          return StartClose(item.close_code);
        case StreamItem::Kind::kNone:
          break;
      }
    }
    writing_ = true;
    in_flight_ = std::move(next);
    ws_.binary(telemetry && binary_);
    ws_.async_write(net::buffer(*in_flight_),
                    beast::bind_front_handler(&WebSocketSession::OnWrite, shared_from_this()));
  }

  void OnWrite(beast::error_code ec, std::size_t) {
    writing_ = false;
    in_flight_.reset();
    if (ec) return Finish();
    state_.metrics.frames_sent_total.fetch_add(1, std::memory_order_relaxed);
    // Keeping up = a write completed and nothing was dropped since the previous one (a busy
    // fleet stream may never find its queue empty, yet lose nothing).
    const uint64_t dropped = sink_->dropped();
    if (dropped == dropped_at_last_write_) caught_up_ns_ = SteadyNowNs();
    dropped_at_last_write_ = dropped;
    DoWrite();
  }

  void StartClose(uint16_t code) {
    closing_ = true;
    ArmCloseTimer();
    websocket::close_reason reason(code);
    if (!close_reason_.empty()) reason.reason = close_reason_;
    ws_.async_close(reason,
                    beast::bind_front_handler(&WebSocketSession::OnClose, shared_from_this()));
  }

  void OnClose(beast::error_code) { Finish(); }

  void BeginShutdown() {
    if (finished_) return;
    if (!accepted_) {
      beast::get_lowest_layer(ws_).close();
      return;
    }
    sink_->PushClose(1001, true);
    ArmCloseTimer();
    if (!writing_) DoWrite();
  }

  // A peer that stops reading cannot receive the close frame: drop the socket after a grace.
  void ArmCloseTimer() {
    if (close_timer_armed_) return;
    close_timer_armed_ = true;
    close_timer_.expires_after(kCloseGrace);
    close_timer_.async_wait([self = shared_from_this()](beast::error_code ec) {
      if (!ec && !self->finished_) beast::get_lowest_layer(self->ws_).close();
    });
  }

  void Finish() {
    if (finished_) return;
    finished_ = true;
    for (const std::string& id : twins_) state_.registry.Unsubscribe(id, sink_.get());
    twins_.clear();
    sink_->Detach();
    DropReplays();
    close_timer_.cancel();
    stall_timer_.cancel();
    state_.connections.Remove(tracker_id_);
    if (accepted_) {
      state_.log.Info(
          "websocket closed",
          {{"request_id", request_id_}, {"peer", peer_}, {"dropped", sink_->dropped()}});
    }
  }

  websocket::stream<beast::tcp_stream> ws_;
  net::io_context::executor_type io_executor_;  // wakes land here, then hop onto the strand
  net::steady_timer close_timer_;
  net::steady_timer stall_timer_;
  ServerState& state_;
  StreamTarget target_;
  std::string peer_;
  std::string request_id_;
  api::StreamProtocolChoice protocol_;
  bool binary_;  // telemetry as binary messages (shiptwin.bin.v1)
  std::shared_ptr<StreamSink> sink_;
  WakeSlot wake_slot_;
  beast::flat_buffer read_buffer_;
  SharedText in_flight_;
  std::set<std::string> twins_;
  std::vector<std::string> pending_subscribe_;  // a subscribe in progress (ContinueSubscribe)
  size_t pending_index_ = 0;
  bool subscribe_deferred_ = false;               // OnRead returned without reading on
  std::unordered_map<uint64_t, Replay> replays_;  // by twin uid, sent where the marker pops
  std::optional<Replay> active_replay_;
  size_t held_records_ = 0;  // records in replays_ and active_replay_ (Keep, Release)
  size_t replay_index_ = 0;
  bool gap_sent_ = false;
  double hz_ = 0;
  int64_t read_ns_ = 0;     // steady clock when the message being handled was read
  bool can_write_ = false;  // opened with the API key (or no keys are set): measure allowed
  uint64_t tracker_id_ = 0;
  bool accepted_ = false;
  bool writing_ = false;
  bool closing_ = false;
  bool finished_ = false;
  bool close_timer_armed_ = false;
  bool stalled_ = false;
  int64_t caught_up_ns_ = 0;  // the last time the queue was empty or a write lost nothing
  uint64_t dropped_at_last_write_ = 0;
  std::string close_reason_;
  double msg_tokens_ = kMessageBurst;
  int64_t msg_last_ns_ = 0;
  int64_t last_flood_error_ns_ = 0;
  int dropped_messages_ = 0;
};

}  // namespace

void StartWebSocketSession(beast::tcp_stream&& stream, http::request<http::string_body>&& request,
                           StreamTarget target, ServerState& state, std::string peer,
                           std::string request_id) {
  // Sec-WebSocket-Protocol may come as several header lines, each a token list.
  std::vector<std::string_view> offered;
  for (auto [it, end] = request.equal_range(http::field::sec_websocket_protocol); it != end; ++it) {
    offered.emplace_back(it->value().data(), it->value().size());
  }
  const api::StreamProtocolChoice protocol = api::NegotiateStreamProtocol(offered);
  auto session =
      std::make_shared<WebSocketSession>(std::move(stream), std::move(target), state,
                                         std::move(peer), std::move(request_id), protocol);
  session->Run(std::move(request));
}

}  // namespace shiptwin::server
