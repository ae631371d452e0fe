#include "server/twin_registry.h"

#include <algorithm>
#include <limits>

namespace shiptwin::server {

TwinRegistry::TwinRegistry(Scheduler& scheduler, ServerMetrics& metrics, RegistryOptions options)
    : scheduler_(scheduler), metrics_(metrics), options_(options), rng_(std::random_device{}()) {}

uint64_t TwinRegistry::DrawSeed() {
  std::lock_guard<std::mutex> lock(rng_mutex_);
  return rng_() & api::kMaxSeed;
}

std::string TwinRegistry::MakeId(size_t length) {
  static constexpr char kAlphabet[] = "abcdefghijklmnopqrstuvwxyz0123456789";
  std::string id;
  std::lock_guard<std::mutex> lock(rng_mutex_);
  for (size_t i = 0; i < length; ++i) id += kAlphabet[rng_() % 36];
  return id;
}

namespace {
constexpr size_t kMaxTwinIdLength = 36;  // api::IsValidTwinId's bound
}  // namespace

std::string_view RoutingKey(std::string_view id) {
  const size_t cut = id.find("--");
  return cut == std::string_view::npos ? id : id.substr(0, cut);
}

std::optional<size_t> TwinRegistry::ShardOf(std::string_view id) const {
  std::shared_lock<std::shared_mutex> lock(map_mutex_);
  auto it = shard_of_.find(id);
  if (it == shard_of_.end()) return std::nullopt;
  return it->second;
}

Shard& TwinRegistry::LeastLoadedShard() {
  size_t best = 0;
  size_t best_size = std::numeric_limits<size_t>::max();
  for (size_t i = 0; i < scheduler_.shard_count(); ++i) {
    Shard& s = scheduler_.shard(i);
    auto lock = s.Lock();
    if (s.size() < best_size) {
      best = i;
      best_size = s.size();
    }
  }
  return scheduler_.shard(best);
}

double TwinRegistry::SimLoad(const core::TwinConfig& config) const {
  // A measured twin does not step on the clock: its cost comes with its measurements.
  if (config.source == core::TwinSource::kMeasured) return 0;
  return config.time_scale * config.control_hz * scheduler_.costs().Weight(config.integrator);
}

double TwinRegistry::sim_load() const {
  std::lock_guard<std::mutex> lock(load_mutex_);
  return load_;
}

api::Problem TwinRegistry::SimLoadProblem(double extra, std::string_view pointer) const {
  const double now = sim_load();
  auto num = [](double v) {
    std::string t = std::to_string(v);
    t.erase(t.find_last_not_of('0') + 1);
    if (!t.empty() && t.back() == '.') t.pop_back();
    return t;
  };
  const std::string detail =
      "this server simulates at most " + num(options_.max_sim_load) +
      " RK4 control ticks per second in all (--max-sim-load: the sum of time_scale x control_hz "
      "x the measured cost of the twin's tick in RK4 ticks, " +
      num(scheduler_.costs().Weight(core::IntegratorKind::kCvode)) + " for cvode); " + num(now) +
      " are in use and this needs " + num(extra) +
      " more: lower time_scale or control_hz, use rk4, or delete a twin";
  return api::MakeProblem(429, detail,
                          {{std::string(pointer), "over the server's simulated load limit"}});
}

bool TwinRegistry::TryChangeLoad(double old_load, double new_load) {
  std::lock_guard<std::mutex> lock(load_mutex_);
  const double next = load_ - old_load + new_load;
  if (new_load > old_load && options_.max_sim_load > 0 && next > options_.max_sim_load) {
    return false;
  }
  load_ = std::max(0.0, next);
  return true;
}

api::Result<CreateOutcome> TwinRegistry::InsertLocked(
    api::TwinIdentity identity, core::Twin twin, bool check_limits,
    const std::function<void(TwinEntry&)>& prepare) {
  if (check_limits && static_cast<int64_t>(count_.load()) >= options_.max_twins) {
    return api::MakeProblem(429, "this server hosts at most " + std::to_string(options_.max_twins) +
                                     " twins (--max-twins); delete one first");
  }
  const double load = SimLoad(twin.config());
  bool over = false;
  {
    std::lock_guard<std::mutex> lock(load_mutex_);
    if (check_limits && options_.max_sim_load > 0 && load_ + load > options_.max_sim_load) {
      over = true;
    } else {
      load_ += load;
    }
  }
  if (over) return SimLoadProblem(load, "/time_scale");
  size_t shard_index = 0;
  {
    Shard& s = LeastLoadedShard();
    for (size_t i = 0; i < scheduler_.shard_count(); ++i) {
      if (&scheduler_.shard(i) == &s) shard_index = i;
    }
  }
  Shard& shard = scheduler_.shard(shard_index);
  CreateOutcome out;
  out.status = 201;
  out.id = identity.id;
  {
    auto lock = shard.Lock();
    const size_t capacity = HistoryCapacity(options_.history_s, twin.config().telemetry_hz);
    TwinEntry entry(next_uid_.fetch_add(1), std::move(identity), std::move(twin), capacity);
    entry.charged_load = load;
    Reanchor(entry, SteadyNowNs());
    if (entry.twin.measured()) entry.measured.mut().last_item_steady_ns = SteadyNowNs();
    if (prepare) prepare(entry);
    const core::TwinConfig& config = entry.twin.config();
    if (config.source == core::TwinSource::kMeasured && !config.feed_from.empty()) {
      scheduler_.feeds().Follow(entry.identity.id, config.feed_from, config.sensors, config.seed);
    }
    TwinEntry& placed = shard.Insert(std::move(entry));
    if (check_limits) out.capture = CaptureView(placed);
  }
  shard_of_.emplace(out.id, shard_index);
  count_.fetch_add(1);
  metrics_.twins_created_total.fetch_add(1);
  return out;
}

api::Result<CreateOutcome> TwinRegistry::Create(api::TwinSpec spec, CreateMode mode) {
  std::unique_lock<std::shared_mutex> lock(map_mutex_);
  if (spec.id.empty()) {
    do {
      spec.id = MakeId();
    } while (shard_of_.count(spec.id));
  }
  if (auto it = shard_of_.find(spec.id); it != shard_of_.end()) {
    if (mode == CreateMode::kPost) {
      return api::MakeProblem(409, "a twin with id '" + spec.id + "' exists",
                              {{"/id", "id taken"}});
    }
    // PUT: identical -> 200 with the existing twin, different -> 409.
    Shard& shard = scheduler_.shard(it->second);
    auto shard_lock = shard.Lock();
    TwinEntry* e = shard.Find(spec.id);
    if (!e) return api::MakeProblem(500, "registry out of step for '" + spec.id + "'");
    const api::TwinSpec current{e->identity, e->twin.config()};
    api::TwinSpec wanted = spec;
    if (!wanted.name_given) wanted.name = current.name;
    if (!wanted.seed_given) wanted.config.seed = current.config.seed;
    if (!api::SameConfiguration(wanted, current)) {
      return api::MakeProblem(409,
                              "a twin with id '" + spec.id + "' exists with another configuration",
                              {{"/id", "id taken"}});
    }
    CreateOutcome out;
    out.status = 200;
    out.id = spec.id;
    out.capture = CaptureView(*e);
    return out;
  }
  api::ResolveDefaults(spec, spec.id, spec.seed_given ? spec.config.seed : DrawSeed());
  if (auto refused = CheckFeedLocked(spec)) return *refused;
  core::Twin twin(spec.config);
  return InsertLocked(std::move(spec), std::move(twin), true);
}

api::Result<CreateOutcome> TwinRegistry::Adopt(api::TwinIdentity identity, core::Twin twin,
                                               std::string_view routing_key) {
  std::unique_lock<std::shared_mutex> lock(map_mutex_);
  if (identity.id.empty()) {
    // key + "--" + suffix within the 36 characters of an id, with a suffix of 10 (at least 4)
    // characters; a key too long for that gets a plain random id.
    const size_t room =
        routing_key.size() + 2 < kMaxTwinIdLength ? kMaxTwinIdLength - routing_key.size() - 2 : 0;
    const size_t suffix = std::min<size_t>(room, 10);
    do {
      identity.id = !routing_key.empty() && suffix >= 4
                        ? std::string(routing_key) + "--" + MakeId(suffix)
                        : MakeId();
    } while (shard_of_.count(identity.id));
  } else if (shard_of_.count(identity.id)) {
    return api::MakeProblem(409, "a twin with id '" + identity.id + "' exists",
                            {{"/id", "id taken"}});
  }
  if (identity.name.empty()) identity.name = identity.id;
  return InsertLocked(std::move(identity), std::move(twin), true);
}

std::optional<api::Problem> TwinRegistry::CheckFeedLocked(const api::TwinSpec& spec) {
  const std::string& source = spec.config.feed_from;
  if (spec.config.source != core::TwinSource::kMeasured || source.empty()) return std::nullopt;
  auto refuse = [](std::string detail) {
    return api::MakeProblem(422, "feed_from: " + detail, {{"/feed_from", detail}});
  };
  if (source == spec.id) return refuse("a twin cannot follow itself");
  auto it = shard_of_.find(source);
  if (it == shard_of_.end()) return refuse("no twin '" + source + "' on this server");
  Shard& shard = scheduler_.shard(it->second);
  auto lock = shard.Lock();
  const TwinEntry* e = shard.Find(source);
  if (!e) return refuse("no twin '" + source + "' on this server");
  // A measured twin's frames are estimates of another ship: following one would make a chain
  // (or, through feed_from, a cycle) of estimates of estimates. Only a simulated twin is a ship.
  if (e->twin.measured()) {
    return refuse("twin '" + source + "' is a measured twin; follow a simulated one");
  }
  return std::nullopt;
}

bool TwinRegistry::WithTwin(std::string_view id,
                            const std::function<void(TwinEntry&, Shard&)>& fn) {
  // Hold the map lock shared so a concurrent Delete cannot move the twin between the lookup and
  // the shard lock.
  std::shared_lock<std::shared_mutex> map_lock(map_mutex_);
  auto it = shard_of_.find(id);
  if (it == shard_of_.end()) return false;
  Shard& shard = scheduler_.shard(it->second);
  auto lock = shard.Lock();
  TwinEntry* e = shard.Find(std::string(id));
  if (!e) return false;
  fn(*e, shard);
  return true;
}

TwinRegistry::Page TwinRegistry::List(const std::string& cursor, size_t limit) {
  Page page;
  std::shared_lock<std::shared_mutex> map_lock(map_mutex_);
  auto it = cursor.empty() ? shard_of_.begin() : shard_of_.upper_bound(cursor);
  for (; it != shard_of_.end() && page.items.size() < limit; ++it) {
    Shard& shard = scheduler_.shard(it->second);
    auto lock = shard.Lock();
    if (TwinEntry* e = shard.Find(it->first)) page.items.push_back(CaptureView(*e));
  }
  if (it != shard_of_.end() && !page.items.empty()) {
    page.next_cursor = page.items.back().identity.id;
  }
  return page;
}

std::vector<std::string> TwinRegistry::Ids() const {
  std::shared_lock<std::shared_mutex> lock(map_mutex_);
  std::vector<std::string> ids;
  ids.reserve(shard_of_.size());
  for (const auto& [id, shard] : shard_of_) ids.push_back(id);
  return ids;
}

bool TwinRegistry::Delete(const std::string& id) {
  std::unique_lock<std::shared_mutex> map_lock(map_mutex_);
  auto it = shard_of_.find(id);
  if (it == shard_of_.end()) return false;
  Shard& shard = scheduler_.shard(it->second);
  {
    auto lock = shard.Lock();
    if (TwinEntry* e = shard.Find(id)) {
      EmitEvent(*e, api::EventKind::kDeleted, nlohmann::json::object(), metrics_);
      for (const Subscription& s : e->subscribers) {
        if (s.close_on_delete) s.sink->PushClose(1000);
      }
      TryChangeLoad(e->charged_load, 0);
    }
    shard.Remove(id);
    scheduler_.feeds().Forget(id);
  }
  shard_of_.erase(it);
  count_.fetch_sub(1);
  metrics_.twins_deleted_total.fetch_add(1);
  return true;
}

void TwinRegistry::PrepareReplay(TwinEntry& e, Subscription& sub, uint64_t since_seq,
                                 Replay& replay) {
  const uint64_t current = e.twin.state().seq;
  replay.twin_id = e.identity.id;
  replay.twin_uid = e.uid;
  replay.gap.reset();
  replay.records.clear();
  if (since_seq < current) {
    const uint64_t oldest = e.history.empty() ? current + 1 : e.history.at(0).sample.seq;
    if (since_seq + 1 < oldest) replay.gap = std::make_pair(since_seq + 1, oldest - 1);
    replay.records = e.history.Since(since_seq, StreamStride(e.twin.config().telemetry_hz, sub.hz));
  }
  sub.sink->DiscardTelemetry(e.uid, current);
  sub.min_seq = current + 1;
  sub.sink->PushReplayMarker(e.uid);
}

api::Result<SharedText> TwinRegistry::Subscribe(std::string_view id,
                                                const std::shared_ptr<StreamSink>& sink, double hz,
                                                bool close_on_delete,
                                                std::optional<uint64_t> since_seq, Replay* replay) {
  SharedText hello;
  bool limited = false;
  const bool found = WithTwin(id, [&](TwinEntry& e, Shard&) {
    auto it = std::find_if(e.subscribers.begin(), e.subscribers.end(),
                           [&](const Subscription& s) { return s.sink == sink; });
    if (it == e.subscribers.end()) {
      if (options_.max_subscribers_per_twin > 0 &&
          static_cast<int64_t>(e.subscribers.size()) >= options_.max_subscribers_per_twin) {
        limited = true;
        return;
      }
      e.subscribers.push_back({sink, hz, 0, close_on_delete});
      it = e.subscribers.end() - 1;
    } else {
      it->hz = hz;
    }
    hello = std::make_shared<const std::string>(StreamHello(e));
    // Queued under the lock, so it precedes every frame a worker pushes afterwards.
    sink->PushControl(hello);
    if (since_seq && replay) PrepareReplay(e, *it, *since_seq, *replay);
  });
  if (!found) {
    return api::MakeProblem(404, "no twin '" + std::string(id) + "'");
  }
  if (limited) {
    return api::MakeProblem(429, "twin '" + std::string(id) + "' has " +
                                     std::to_string(options_.max_subscribers_per_twin) +
                                     " subscribers, the most allowed (--max-subscribers-per-twin)");
  }
  return hello;
}

void TwinRegistry::Unsubscribe(std::string_view id, const StreamSink* sink) {
  WithTwin(id, [&](TwinEntry& e, Shard&) {
    std::erase_if(e.subscribers, [&](const Subscription& s) { return s.sink.get() == sink; });
  });
}

bool TwinRegistry::SetRate(std::string_view id, const StreamSink* sink, double hz) {
  bool subscribed = false;
  WithTwin(id, [&](TwinEntry& e, Shard&) {
    for (Subscription& s : e.subscribers) {
      if (s.sink.get() == sink) {
        s.hz = hz;
        subscribed = true;
      }
    }
  });
  return subscribed;
}

api::Result<Replay> TwinRegistry::Resume(std::string_view id,
                                         const std::shared_ptr<StreamSink>& sink,
                                         uint64_t since_seq) {
  Replay replay;
  bool subscribed = false;
  const bool found = WithTwin(id, [&](TwinEntry& e, Shard&) {
    for (Subscription& s : e.subscribers) {
      if (s.sink == sink) {
        subscribed = true;
        PrepareReplay(e, s, since_seq, replay);
      }
    }
  });
  if (!found) return api::MakeProblem(404, "no twin '" + std::string(id) + "'");
  if (!subscribed) {
    return api::MakeProblem(422, "not subscribed to twin '" + std::string(id) + "'",
                            {{"/twin", "subscribe first"}});
  }
  return replay;
}

void TwinRegistry::CopyAll(size_t events_kept,
                           const std::function<void(std::vector<TwinCopy>&)>& batch) {
  // The ids first, then the twins by id a batch at a time: a twin hosted for the whole copy is
  // never missed (entries move inside a shard when another is deleted), one deleted meanwhile
  // is skipped, one created meanwhile waits for the next snapshot.
  std::vector<std::vector<std::string>> ids(scheduler_.shard_count());
  {
    std::shared_lock<std::shared_mutex> map_lock(map_mutex_);
    for (const auto& [id, shard] : shard_of_) ids[shard].push_back(id);
  }
  std::vector<TwinCopy> out;
  for (size_t i = 0; i < ids.size(); ++i) {
    Shard& shard = scheduler_.shard(i);
    for (size_t begin = 0; begin < ids[i].size(); begin += kTwinsPerLock) {
      out.clear();
      const size_t end = std::min(ids[i].size(), begin + kTwinsPerLock);
      {
        auto lock = shard.Lock();
        for (size_t k = begin; k < end; ++k) {
          const TwinEntry* e = shard.Find(ids[i][k]);
          if (!e) continue;
          TwinCopy c;
          c.identity = e->identity;
          c.config = e->twin.config();
          c.state = e->twin.state();
          c.events_emitted = e->events_emitted;
          const size_t n = std::min(events_kept, e->events.size());
          c.events.reserve(n);
          for (size_t j = e->events.size() - n; j < e->events.size(); ++j) {
            c.events.push_back(e->events[j].json);
          }
          out.push_back(std::move(c));
        }
      }
      if (!out.empty()) batch(out);
    }
  }
}

api::Result<CreateOutcome> TwinRegistry::Restore(const api::TwinIdentity& identity, core::Twin twin,
                                                 const nlohmann::json& extras,
                                                 const nlohmann::json& details) {
  std::unique_lock<std::shared_mutex> lock(map_mutex_);
  if (shard_of_.count(identity.id)) {
    return api::MakeProblem(409, "a twin with id '" + identity.id + "' exists",
                            {{"/id", "id taken"}});
  }
  api::TwinIdentity spec = identity;
  if (spec.name.empty()) spec.name = spec.id;
  // The event log as it was: only texts that are JSON objects are taken back (the record's
  // checksum guards against damage, not against a forged file).
  std::vector<SharedText> events;
  uint64_t emitted = 0;
  if (extras.is_object()) {
    if (auto it = extras.find("events"); it != extras.end() && it->is_array()) {
      for (const nlohmann::json& text : *it) {
        if (!text.is_string()) continue;
        nlohmann::json ev = nlohmann::json::parse(text.get<std::string>(), nullptr, false);
        if (ev.is_discarded() || !ev.is_object()) continue;
        events.push_back(std::make_shared<const std::string>(api::JsonText(ev)));
      }
    }
    if (auto it = extras.find("events_emitted"); it != extras.end() && it->is_number_unsigned()) {
      emitted = it->get<uint64_t>();
    }
  }
  while (events.size() > kEventLogCapacity) events.erase(events.begin());
  emitted = std::max<uint64_t>(emitted, events.size());
  return InsertLocked(std::move(spec), std::move(twin), false, [&](TwinEntry& e) {
    uint64_t event_id = emitted - events.size();
    for (SharedText& text : events) e.events.push_back({++event_id, std::move(text)});
    e.events_emitted = emitted;
    EmitEvent(e, api::EventKind::kRestored, details, metrics_);
  });
}

void TwinRegistry::ReanchorAll() {
  for (size_t i = 0; i < scheduler_.shard_count(); ++i) {
    Shard& shard = scheduler_.shard(i);
    auto lock = shard.Lock();
    const int64_t now = SteadyNowNs();
    for (TwinEntry& e : shard.twins()) Reanchor(e, now);
    shard.WakeLocked();
  }
}

ScrapeFigures TwinRegistry::Scrape() {
  ScrapeFigures f;
  double rtf_sum = 0;
  double rtf_min = std::numeric_limits<double>::infinity();
  uint64_t paced = 0;  // running simulated twins
  for (size_t i = 0; i < scheduler_.shard_count(); ++i) {
    Shard& shard = scheduler_.shard(i);
    // kTwinsPerLock entries per lock, like the snapshot's copy: holding a shard's lock over all
    // of its twins (a cold read or two each) kept its worker waiting for milliseconds at every
    // scrape of a large fleet. A twin created or deleted between two chunks may be counted
    // twice or missed by this one scrape.
    for (size_t begin = 0;; begin += kTwinsPerLock) {
      auto lock = shard.Lock();
      const std::vector<TwinEntry>& twins = shard.twins();
      if (begin >= twins.size()) break;
      const size_t end = std::min(twins.size(), begin + kTwinsPerLock);
      for (size_t k = begin; k < end; ++k) {
        const TwinEntry& e = twins[k];
        switch (e.twin.state().status) {
          case core::TwinStatus::kRunning:
            ++f.twins.running;
            // A measured twin has no real-time factor (it moves with its measurements).
            if (!e.twin.measured()) {
              ++paced;
              rtf_sum += e.real_time_factor;
              rtf_min = std::min(rtf_min, e.real_time_factor);
            }
            break;
          case core::TwinStatus::kPaused:
            ++f.twins.paused;
            break;
          case core::TwinStatus::kFaulted:
            ++f.twins.faulted;
            break;
        }
        if (e.twin.measured()) {
          const auto status = static_cast<size_t>(e.twin.state().estimator->status);
          if (status < f.measured_by_tracking.size()) ++f.measured_by_tracking[status];
        }
        f.history_frames += e.history.size();
        f.subscriptions += e.subscribers.size();
        for (const Subscription& sub : e.subscribers) {
          f.stream_queue_depth_max =
              std::max<uint64_t>(f.stream_queue_depth_max, sub.sink->queued());
        }
      }
    }
  }
  f.sim_load = sim_load();
  f.sim_load_limit = options_.max_sim_load;
  f.tick_cost_rk4_s = scheduler_.costs().TickCostNs(core::IntegratorKind::kRk4) * 1e-9;
  f.tick_cost_cvode_s = scheduler_.costs().TickCostNs(core::IntegratorKind::kCvode) * 1e-9;
  if (paced) {
    f.real_time_factor_min = rtf_min;
    f.real_time_factor_mean = rtf_sum / static_cast<double>(paced);
  }
  return f;
}

}  // namespace shiptwin::server
