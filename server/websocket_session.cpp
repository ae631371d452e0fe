#include "server/websocket_session.h"

#include <algorithm>
#include <optional>
#include <set>
#include <string_view>
#include <unordered_map>
#include <vector>

#include <boost/asio/post.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/websocket.hpp>

#include "api/measurements.h"
#include "api/stream_messages.h"
#include "api/telemetry_binary.h"
#include "api/version.h"
#include "api/views.h"
#include "server/measured.h"
#include "server/ws_session_base.h"

namespace shiptwin::server {

namespace beast = boost::beast;
namespace http = beast::http;
namespace websocket = beast::websocket;
namespace net = boost::asio;
using nlohmann::json;

namespace {

// Replay copies held: per connection and per server (Keep).
constexpr size_t kMaxSessionReplayRecords = 20000;
constexpr uint64_t kMaxServerReplayRecords = 500000;

class WebSocketSession : public WsSessionBase<WebSocketSession> {
 public:
  WebSocketSession(TcpStream&& stream, StreamTarget target, ServerState& state, std::string peer,
                   std::string request_id, api::StreamFormat format)
      : WsSessionBase(std::move(stream), std::move(target), state, std::move(peer),
                      std::move(request_id), format),
        binary_(format == api::StreamFormat::kBinary) {}

 private:
  friend WsSessionBase;

  static constexpr WsSessionLog kLog{.handshake_failed = "websocket handshake failed",
                                     .flood = "websocket message flood: closing 1008",
                                     .stalled = "websocket not keeping up: closing 1008",
                                     .closed = "websocket closed"};

  void OnOpen() {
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
  }

  void LogReadError(beast::error_code ec) {
    if (ec != websocket::error::closed && ec != net::error::operation_aborted &&
        ec != beast::error::timeout && ec != net::error::eof &&
        ec != net::error::connection_reset) {
      state_.log.Debug("websocket read ended",
                       {{"request_id", request_id_}, {"error", ec.message()}});
    }
  }

  void AnswerError(int status, std::string detail) {
    Error(api::MakeProblem(status, std::move(detail)));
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

  // The replay being sent goes before the sink: its gap message, then its records one frame
  // at a time, in the connection's format.
  bool NextQueued(Outgoing& out) {
    if (!active_replay_) return false;
    Replay& r = *active_replay_;
    if (r.gap && !gap_sent_) {
      out.text = Text(api::GapJson(r.twin_id, r.gap->first, r.gap->second));
      gap_sent_ = true;
    } else if (replay_index_ < r.records.size()) {
      const HistoryRecord& rec = r.records[replay_index_++];
      out.text = std::make_shared<const std::string>(
          binary_ ? api::TelemetryFrameBinary(r.twin_id, rec.sample, rec.wall_unix_ns)
                  : api::TelemetryFrameJson(r.twin_id, rec.sample, rec.wall_unix_ns));
      out.binary = binary_;
    }
    if (!r.gap || gap_sent_) {
      if (replay_index_ >= r.records.size()) {
        Release(active_replay_->records.size());
        active_replay_.reset();
      }
    }
    return true;
  }

  // Telemetry goes out in the connection's format (binary messages with shiptwin.bin.v1), the
  // rest as text; a replay marker starts the replay kept for its twin.
  void TakeItem(StreamItem& item, Outgoing& out) {
    switch (item.kind) {
      case StreamItem::Kind::kTelemetry:
        out.text = std::move(item.text);
        out.binary = binary_;
        break;
      case StreamItem::Kind::kControl:
        out.text = std::move(item.text);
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
      case StreamItem::Kind::kNone:
        break;
    }
  }

  bool HoldsUnsent() const { return active_replay_.has_value(); }

  void OnStallClose() { DropReplays(); }

  void OnFinish() {
    for (const std::string& id : twins_) state_.registry.Unsubscribe(id, sink_.get());
    twins_.clear();
    DropReplays();
  }

  bool binary_;  // telemetry as binary messages (shiptwin.bin.v1)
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
};

}  // namespace

void StartWebSocketSession(TcpStream&& stream, http::request<http::string_body>&& request,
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
                                         std::move(peer), std::move(request_id), protocol.format);
  session->Run(std::move(request), api::kMaxStreamMessageBytes, protocol.selected);
}

}  // namespace shiptwin::server
