#include "server/signalk_session.h"

#include <algorithm>
#include <chrono>
#include <deque>
#include <map>
#include <optional>
#include <string>
#include <unordered_map>
#include <vector>

#include <boost/asio/post.hpp>
#include <boost/asio/steady_timer.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/websocket.hpp>

#include "api/json_text.h"
#include "api/measurements.h"
#include "api/signalk.h"
#include "server/measured.h"
#include "server/scheduler.h"
#include "server/signalk_rest.h"
#include "server/twin_entry.h"
#include "server/ws_session_base.h"

namespace shiptwin::server {

namespace beast = boost::beast;
namespace http = beast::http;
namespace websocket = beast::websocket;
namespace net = boost::asio;
namespace sk = api::signalk;
using nlohmann::json;

namespace {

constexpr auto kHousekeeping = std::chrono::milliseconds(100);
constexpr int kScanEvery = 10;  // housekeeping ticks between registry scans (1 s)
// Subscriptions one connection holds (each subscribe entry is one).
constexpr size_t kMaxSubscriptions = 256;
// The session's own queue: a scan waits while it holds this many (meta deltas), and answers
// beyond kMaxOwnQueued are dropped (a client that sends but does not read).
constexpr size_t kScanBackpressure = 64;
constexpr size_t kMaxOwnQueued = 1024;
constexpr std::string_view kDeletedEventPrefix = R"({"type":"event","kind":"deleted")";

struct Subscription {
  std::string context;  // pattern
  std::string path;     // pattern
  sk::PathMask mask;
  sk::Policy policy = sk::Policy::kInstant;
  double period_ms = 1000;
  double min_period_ms = 0;
};

// What a connection wants of one twin: its subscriptions that match the twin's context
// combined (the fastest rate, the union of paths, the shortest resend period).
struct Plan {
  bool any = false;
  double hz = 0;  // 0 = every frame of the twin
  sk::PathMask mask;
  double resend_ms = 0;  // 0 = none (instant)
};

struct Followed {
  uint64_t uid = 0;
  double hz = 0;
  sk::PathMask mask;
  bool all = true;  // every path: the shared delta goes out as is
  double resend_ms = 0;
  SharedText last;  // the last delta sent (resent by ideal/fixed after resend_ms of silence)
  int64_t last_sent_ns = 0;
};

bool AllSet(const sk::PathMask& m) {
  return std::all_of(m.begin(), m.end(), [](bool b) { return b; });
}

// The shared delta with only the values in `mask`; "" when none is left or it is not a delta.
std::string FilterDelta(const std::string& text, const sk::PathMask& mask) {
  json delta = json::parse(text, nullptr, false);
  if (delta.is_discarded() || !delta.contains("updates")) return {};
  bool any = false;
  for (json& update : delta["updates"]) {
    json kept = json::array();
    for (json& v : update["values"]) {
      const auto index = sk::PathIndex(v.value("path", ""));
      if (index && *index < mask.size() && mask[*index]) kept.push_back(std::move(v));
    }
    any = any || !kept.empty();
    update["values"] = std::move(kept);
  }
  return any ? api::JsonText(delta) : std::string();
}

class SignalKSession : public WsSessionBase<SignalKSession> {
 public:
  SignalKSession(TcpStream&& stream, StreamTarget target, ServerState& state, std::string peer,
                 std::string request_id)
      : WsSessionBase(std::move(stream), std::move(target), state, std::move(peer),
                      std::move(request_id), api::StreamFormat::kSignalK),
        housekeeping_timer_(ws_.get_executor()),
        self_id_(SignalKSelfId(state.config.signalk_self)) {}

 private:
  friend WsSessionBase;

  static constexpr WsSessionLog kLog{.handshake_failed = "signalk handshake failed",
                                     .flood = "signalk message flood: closing 1008",
                                     .stalled = "signalk stream not keeping up: closing 1008",
                                     .closed = "signalk stream closed"};

  void OnOpen() {
    ArmHousekeeping();
    state_.log.Info("signalk stream open", {{"request_id", request_id_},
                                            {"peer", peer_},
                                            {"subscribe", target_.signalk_subscribe},
                                            {"self", self_id_}});
    PushOwn(Text(sk::HelloJson(self_id_, WallNowNs())));
    if (target_.signalk_subscribe != "none") {
      Subscription all;
      all.context = target_.signalk_subscribe == "all" ? "*" : "vessels.self";
      all.mask = sk::MaskFor("*");
      all.policy = sk::Policy::kInstant;
      subs_.push_back(std::move(all));
      StartScan();
    }
  }

  // --- subscriptions -> followed twins -----------------------------------------------------

  bool ContextMatches(const std::string& pattern, const std::string& id,
                      const std::string& context) const {
    if (pattern == "vessels.self") return id == self_id_;
    return sk::GlobMatch(pattern, context);
  }

  const std::string& ContextOf(const std::string& id) {
    auto it = contexts_.find(id);
    if (it == contexts_.end()) it = contexts_.emplace(id, sk::VesselContext(id)).first;
    return it->second;
  }

  Plan PlanFor(const std::string& id) {
    Plan plan;
    const std::string& context = ContextOf(id);
    bool full_rate = false;
    for (const Subscription& s : subs_) {
      if (!ContextMatches(s.context, id, context)) continue;
      if (!plan.any) plan.mask.assign(s.mask.size(), false);
      plan.any = true;
      for (size_t i = 0; i < s.mask.size(); ++i) plan.mask[i] = plan.mask[i] || s.mask[i];
      // instant and ideal: every change, no faster than minPeriod; fixed: every period.
      const double rate_ms = s.policy == sk::Policy::kFixed ? s.period_ms : s.min_period_ms;
      if (rate_ms <= 0) {
        full_rate = true;
      } else {
        plan.hz = std::max(plan.hz, 1000.0 / rate_ms);
      }
      if (s.policy != sk::Policy::kInstant) {
        plan.resend_ms = plan.resend_ms > 0 ? std::min(plan.resend_ms, s.period_ms) : s.period_ms;
      }
    }
    if (full_rate) plan.hz = 0;
    return plan;
  }

  // A full reconcile of the registry's twins against the subscriptions, in chunks.
  void StartScan() {
    if (scanning_) {
      rescan_ = true;
      return;
    }
    scanning_ = true;
    rescan_ = false;
    scan_ids_ = state_.registry.Ids();
    scan_index_ = 0;
    // Twins gone from the registry (a deleted event may still be queued) are forgotten, and so
    // are their cached contexts (the cache holds at most the twins alive at the last scan).
    auto gone = [&](const std::string& id) {
      return !std::binary_search(scan_ids_.begin(), scan_ids_.end(), id);
    };
    for (auto it = followed_.begin(); it != followed_.end();) {
      if (gone(it->first)) {
        by_uid_.erase(it->second.uid);
        it = followed_.erase(it);
      } else {
        ++it;
      }
    }
    std::erase_if(contexts_, [&](const auto& entry) { return gone(entry.first); });
    ContinueScan();
  }

  void ContinueScan() {
    if (finished_ || !scanning_) return;
    scan_waiting_ = false;
    const size_t end = std::min(scan_ids_.size(), scan_index_ + kTwinsPerLock);
    for (; scan_index_ < end; ++scan_index_) {
      if (own_.size() >= kScanBackpressure) {
        scan_waiting_ = true;  // OnWrite continues once the client has taken them
        return;
      }
      Reconcile(scan_ids_[scan_index_]);
    }
    if (scan_index_ < scan_ids_.size()) {
      net::post(ws_.get_executor(), [self = shared_from_this()] { self->ContinueScan(); });
      return;
    }
    scanning_ = false;
    scan_ids_.clear();
    if (rescan_) StartScan();
  }

  void Reconcile(const std::string& id) {
    const Plan plan = PlanFor(id);
    auto it = followed_.find(id);
    if (!plan.any) {
      if (it != followed_.end()) {
        state_.registry.Unsubscribe(id, sink_.get());
        by_uid_.erase(it->second.uid);
        followed_.erase(it);
      }
      return;
    }
    if (it != followed_.end()) {
      Followed& f = it->second;
      if (f.hz != plan.hz) {
        state_.registry.SetRate(id, sink_.get(), plan.hz);
        f.hz = plan.hz;
      }
      sk::PathMask added(plan.mask.size(), false);
      bool any_added = false;
      for (size_t i = 0; i < plan.mask.size(); ++i) {
        added[i] = plan.mask[i] && !(i < f.mask.size() && f.mask[i]);
        any_added = any_added || added[i];
      }
      if (any_added || plan.mask != f.mask) {
        if (auto c = CaptureSignalK(state_.registry, id)) {
          if (any_added) PushOwn(Text(sk::MetaDeltaJson(SignalKInput(*c), added)));
          f.last = LastValues(*c, plan.mask);
        }
      }
      f.mask = plan.mask;
      f.all = AllSet(plan.mask);
      f.resend_ms = plan.resend_ms;
      return;
    }
    auto hello = state_.registry.Subscribe(id, sink_, plan.hz, false, std::nullopt, nullptr);
    if (!hello) return;  // gone meanwhile, or its subscriber limit: the next scan tries again
    auto c = CaptureSignalK(state_.registry, id);
    if (!c) {
      state_.registry.Unsubscribe(id, sink_.get());
      return;
    }
    // Queued before any of the twin's frames can be written: the own queue goes first. Then
    // the values it has now (sendCachedValues, default true); they are also what ideal and
    // fixed resend while the twin is silent.
    PushOwn(Text(sk::MetaDeltaJson(SignalKInput(*c), plan.mask)));
    Followed f;
    f.last = LastValues(*c, plan.mask);
    f.last_sent_ns = SteadyNowNs();
    if (target_.signalk_cached_values && f.last) PushOwn(f.last);
    f.uid = c->uid;
    f.hz = plan.hz;
    f.mask = plan.mask;
    f.all = AllSet(plan.mask);
    f.resend_ms = plan.resend_ms;
    by_uid_[f.uid] = id;
    followed_.emplace(id, std::move(f));
    const size_t n = followed_.size();
    sink_->SetCapacity(StreamSink::kCapacity + 2 * n, StreamSink::kCapacity + 2 * n);
  }

  static SharedText LastValues(const SignalKCapture& c, const sk::PathMask& mask) {
    std::string delta = sk::DeltaJson(SignalKInput(c), mask);
    return delta.empty() ? nullptr : Text(std::move(delta));
  }

  void OnDeletedEvent(const std::string& text) {
    const json event = json::parse(text, nullptr, false);
    if (event.is_discarded() || !event.contains("twin") || !event["twin"].is_string()) return;
    const std::string id = event["twin"].get<std::string>();
    if (auto it = followed_.find(id); it != followed_.end()) {
      by_uid_.erase(it->second.uid);
      followed_.erase(it);
    }
    contexts_.erase(id);
  }

  // Every 100 ms: resends for ideal/fixed subscriptions whose twin has been silent (paused) for
  // their period; every second a scan for twins created since (when anything is subscribed).
  void ArmHousekeeping() {
    housekeeping_timer_.expires_after(kHousekeeping);
    housekeeping_timer_.async_wait([self = shared_from_this()](beast::error_code ec) {
      if (ec || self->finished_ || self->closing_ || self->stalled_) return;
      self->Housekeeping();
      self->ArmHousekeeping();
    });
  }

  void Housekeeping() {
    const int64_t now = SteadyNowNs();
    for (auto& [id, f] : followed_) {
      if (f.resend_ms <= 0 || !f.last || own_.size() >= kScanBackpressure) continue;
      if (static_cast<double>(now - f.last_sent_ns) >= f.resend_ms * 1e6) {
        f.last_sent_ns = now;
        PushOwn(f.last);
      }
    }
    if (++housekeeping_ticks_ % kScanEvery == 0 && !subs_.empty()) StartScan();
    if (!writing_) DoWrite();
  }

  // --- client messages -----------------------------------------------------------------------

  void Answer(const sk::ClientError& error) { PushOwn(Text(sk::ErrorJson(error))); }

  void AnswerError(int status, std::string message) { Answer({status, std::move(message), {}}); }

  void LogReadError(beast::error_code ec) {
    if (ec == websocket::error::message_too_big) {
      state_.log.Debug("signalk message too big", {{"request_id", request_id_}});
    }
  }

  // Answers, meta deltas and the scan's work wait in the own queue: write them now.
  void AfterMessage() {
    if (!writing_) DoWrite();
  }

  bool Handle(const std::string& text) {
    HandleMessage(text);
    return true;
  }

  void HandleMessage(const std::string& text) {
    {
      // A delta from the client (an object with `updates`): measurements for a measured twin.
      json delta = json::parse(text, nullptr, false);
      if (delta.is_object() && delta.contains("updates")) return HandleDelta(delta);
    }
    sk::ParsedMessage parsed = sk::ParseClientMessage(text);
    if (parsed.error) return Answer(*parsed.error);
    const sk::ClientMessage& msg = *parsed.message;
    switch (msg.kind) {
      case sk::ClientMessage::Kind::kKeepalive:
        return;
      case sk::ClientMessage::Kind::kSubscribe: {
        if (subs_.size() + msg.paths.size() > kMaxSubscriptions) {
          return Answer({400,
                         "a connection holds at most " + std::to_string(kMaxSubscriptions) +
                             " subscriptions: unsubscribe first",
                         {}});
        }
        for (const sk::PathSubscription& p : msg.paths) {
          Subscription s;
          s.context = msg.context;
          s.path = p.path;
          s.mask = sk::MaskFor(p.path);
          s.policy = p.policy;
          s.period_ms = p.period_ms.value_or(1000);
          s.min_period_ms = p.min_period_ms.value_or(0);
          subs_.push_back(std::move(s));
        }
        return StartScan();
      }
      case sk::ClientMessage::Kind::kUnsubscribe: {
        for (const sk::PathSubscription& p : msg.paths) {
          std::erase_if(subs_, [&](const Subscription& s) {
            return (msg.context == "*" || s.context == msg.context) &&
                   (p.path == "*" || s.path == p.path);
          });
        }
        return StartScan();
      }
    }
  }

  // The twin a client delta's context names: vessels.self (or none) is the self vessel, else
  // vessels.<urn> of a hosted twin ("" when none).
  std::string TwinOfContext(const json& delta) {
    std::string context = "vessels.self";
    if (auto c = delta.find("context"); c != delta.end()) {
      if (!c->is_string()) return {};
      context = c->get<std::string>();
    }
    if (context == "vessels.self" || context == "self") return self_id_;
    auto hit = twin_of_context_.find(context);
    if (hit == twin_of_context_.end()) {
      // Learn the contexts of the twins hosted now (a new twin is found on the next miss).
      twin_of_context_.clear();
      for (const std::string& id : state_.registry.Ids()) {
        twin_of_context_.emplace(ContextOf(id), id);
      }
      hit = twin_of_context_.find(context);
      if (hit == twin_of_context_.end()) return {};
    }
    return hit->second;
  }

  // One update is one measurement item (api/measurements.h ParseSignalKMeasurements): updates
  // without a timestamp are stamped on arrival with the twin's clock offset. Nothing is answered
  // when every update was applied; otherwise one error message lists the rejections.
  void HandleDelta(const json& delta) {
    const int64_t arrival_ns = read_ns_;
    if (!can_write_) {
      return Answer(
          {403, "deltas need the API key (this stream was opened with the read key)", {}});
    }
    const std::string id = TwinOfContext(delta);
    if (id.empty()) return Answer({404, "no vessel of this server has the delta's context", {}});
    std::optional<std::string> refused;
    std::string_view reason;
    double stamp_t_s = 0;
    auto check = [&](const TwinEntry& e) {
      if (!e.twin.measured()) {
        reason = "not_measured";
        refused = "vessel '" + id + "' is not a measured twin: it takes no deltas";
      } else if (e.twin.state().status != core::TwinStatus::kRunning) {
        reason = "paused";
        refused = "vessel '" + id + "' is paused or faulted";
      }
    };
    if (!state_.registry.WithTwin(id, [&](TwinEntry& e, Shard&) {
          check(e);
          if (!refused) stamp_t_s = StampShipTime(e.measured, e.twin.config().sensors, WallNowNs());
        })) {
      return Answer({404, "no vessel '" + id + "'", {}});
    }
    auto parsed = api::ParseSignalKMeasurements(delta, stamp_t_s);
    if (!parsed) return Answer({400, parsed.problem().detail, {}});
    MeasureOutcome outcome;
    outcome.rejected = std::move(parsed->rejected);
    outcome.ignored = parsed->ignored;
    const size_t n = parsed->items.size();
    if (!refused) {
      const bool found = state_.registry.WithTwin(id, [&](TwinEntry& e, Shard&) {
        check(e);
        if (refused) return;
        ApplyMeasurements(e, parsed->items, MeasurePath::kSignalK, stamp_t_s, arrival_ns,
                          state_.metrics, outcome);
      });
      if (!found) return Answer({404, "no vessel '" + id + "'", {}});
    }
    if (refused) {
      CountRejections(outcome.rejected, state_.metrics);
      state_.metrics.measurements.Rejected(reason, std::max<size_t>(n, 1));
      return Answer({409, *refused, {}});
    }
    if (outcome.rejected.empty()) return;
    std::string detail = std::to_string(outcome.rejected.size()) + " of " +
                         std::to_string(outcome.accepted + outcome.rejected.size()) +
                         " updates rejected:";
    for (size_t i = 0; i < outcome.rejected.size() && i < 10; ++i) {
      const api::MeasurementRejection& r = outcome.rejected[i];
      detail += " " + r.pointer + " " + r.reason + " (" + r.detail + ");";
    }
    Answer({400, detail, {}});
  }

  // --- writing -------------------------------------------------------------------------------

  void PushOwn(SharedText text) {
    if (own_.size() >= kMaxOwnQueued) {
      state_.metrics.frames_dropped_total.fetch_add(1, std::memory_order_relaxed);
      return;
    }
    own_.push_back(std::move(text));
  }

  // The own queue goes before the sink.
  bool NextQueued(Outgoing& out) {
    if (own_.empty()) return false;
    out.text = std::move(own_.front());
    own_.pop_front();
    return true;
  }

  void TakeItem(StreamItem& item, Outgoing& out) {
    switch (item.kind) {
      case StreamItem::Kind::kTelemetry: {
        auto id = by_uid_.find(item.twin_uid);
        if (id == by_uid_.end()) break;
        Followed& f = followed_.at(id->second);
        if (f.all) {
          out.text = std::move(item.text);
        } else {
          std::string filtered = FilterDelta(*item.text, f.mask);
          if (!filtered.empty()) out.text = Text(std::move(filtered));
        }
        if (out.text) {
          f.last = out.text;
          f.last_sent_ns = SteadyNowNs();
        }
        break;
      }
      case StreamItem::Kind::kControl:
        // The twins' hellos and events are shiptwin messages: only `deleted` matters here.
        if (item.text && item.text->starts_with(kDeletedEventPrefix)) OnDeletedEvent(*item.text);
        break;
      case StreamItem::Kind::kClose:
      case StreamItem::Kind::kReplay:
      case StreamItem::Kind::kNone:
        break;
    }
  }

  void OnWritten() {
    if (scan_waiting_ && own_.size() < kScanBackpressure / 2) ContinueScan();
  }

  // --- stall, close, shutdown (the rest is server/ws_session_base.h) -----------------------

  bool HoldsUnsent() const { return !own_.empty(); }

  void OnStallClose() { own_.clear(); }

  void OnShutdownClose() { own_.clear(); }

  void OnFinish() {
    for (const auto& [id, f] : followed_) state_.registry.Unsubscribe(id, sink_.get());
    followed_.clear();
    by_uid_.clear();
    own_.clear();
    scan_ids_.clear();
    housekeeping_timer_.cancel();
  }

  net::steady_timer housekeeping_timer_;
  std::string self_id_;
  std::deque<SharedText> own_;  // hello, meta deltas, answers, resends: written before the sink
  std::vector<Subscription> subs_;
  std::map<std::string, Followed> followed_;               // by twin id
  std::unordered_map<uint64_t, std::string> by_uid_;       // twin uid -> id (the sink's frames)
  std::unordered_map<std::string, std::string> contexts_;  // twin id -> its context
  std::unordered_map<std::string, std::string> twin_of_context_;  // context -> twin id (deltas)
  std::vector<std::string> scan_ids_;
  size_t scan_index_ = 0;
  bool scanning_ = false;
  bool rescan_ = false;
  bool scan_waiting_ = false;  // held back by the own queue (kScanBackpressure)
  int housekeeping_ticks_ = 0;
};

}  // namespace

void StartSignalKSession(TcpStream&& stream, http::request<http::string_body>&& request,
                         StreamTarget target, ServerState& state, std::string peer,
                         std::string request_id) {
  auto session = std::make_shared<SignalKSession>(std::move(stream), std::move(target), state,
                                                  std::move(peer), std::move(request_id));
  session->Run(std::move(request), sk::kMaxMessageBytes, {});
}

}  // namespace shiptwin::server
