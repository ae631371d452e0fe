// The twin registry: which twins exist (id -> shard, sorted for paging), their creation and
// deletion, the limits (--max-twins, --max-sim-load = the sum over all twins of time_scale x
// control_hz x the measured cost of a tick of its integrator in RK4 ticks (server/cost_model.h),
// paused ones included since they may resume at any moment, and --max-subscribers-per-twin), the
// stream subscriptions (subscribe, set_rate, resume with replay/gap, unsubscribe), and the snapshot
// side of --state-dir (copying every twin's state for the snapshot writer, hosting twins restored
// from a snapshot). Everything that touches a twin does it under the twin's shard lock through
// WithTwin(), so REST changes land between ticks. Lock order: the id map, then a shard, then the
// load counter.
#pragma once

#include <atomic>
#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <random>
#include <shared_mutex>
#include <string>
#include <string_view>
#include <vector>

#include <nlohmann/json.hpp>

#include "api/problem.h"
#include "api/twin_codec.h"
#include "core/twin.h"
#include "server/prometheus.h"
#include "server/scheduler.h"
#include "server/stream_sink.h"

namespace shiptwin::server {

struct RegistryOptions {
  int64_t max_twins = 10000;
  double history_s = 300;
  double max_sim_load = 0;               // ticks/s; 0 = no limit
  int64_t max_subscribers_per_twin = 0;  // 0 = no limit
};

// What the snapshot writer needs of one twin, copied under its shard lock (about a microsecond)
// so the encoding runs outside it.
struct TwinCopy {
  api::TwinIdentity identity;
  core::TwinConfig config;
  core::TwinState state;
  uint64_t events_emitted = 0;
  std::vector<SharedText> events;  // the newest ones, oldest first
};

struct CreateOutcome {
  int status = 201;  // 201 created, 200 PUT of an identical twin
  std::string id;
  std::optional<ViewCapture> capture;  // for the answer's view (not taken for restored twins)
};

// What a resume or a since_seq subscription sends before live frames continue.
struct Replay {
  std::string twin_id;
  uint64_t twin_uid = 0;                             // matches the sink's replay marker
  std::optional<std::pair<uint64_t, uint64_t>> gap;  // [from_seq, to_seq] no longer held
  std::vector<HistoryRecord> records;                // oldest first, stride applied
};

// The part of a twin id a proxy places the twin by: the id up to its first "--", or all of it.
// Forks made by the server keep their source's key (docker/nginx/shiptwin-http.conf).
std::string_view RoutingKey(std::string_view id);

class TwinRegistry {
 public:
  TwinRegistry(Scheduler& scheduler, ServerMetrics& metrics, RegistryOptions options);

  enum class CreateMode { kPost, kPut };
  // POST: 409 when the id is taken. PUT: 200 when a twin with the same configuration exists,
  // 409 when one with another configuration does. 429 over --max-twins.
  api::Result<CreateOutcome> Create(api::TwinSpec spec, CreateMode mode);
  // Hosts an already-built twin (fork): a copy continuing from another twin's exact state.
  // Without an id it gets `routing_key` + "--" + a random suffix when that fits (ForkId), so a
  // proxy that places twins by routing key (docker/nginx) sends its requests to this replica.
  api::Result<CreateOutcome> Adopt(api::TwinIdentity identity, core::Twin twin,
                                   std::string_view routing_key = {});

  // Runs `fn` with the twin under its shard's lock; false when there is no such twin.
  bool WithTwin(std::string_view id, const std::function<void(TwinEntry&, Shard&)>& fn);

  struct Page {
    std::vector<ViewCapture> items;  // written with AppendTwinView(out, item, false)
    std::optional<std::string> next_cursor;
  };
  // Twin views without state, ordered by id, starting after `cursor` ("" = the first).
  Page List(const std::string& cursor, size_t limit);

  // Sends `deleted` to the twin's streams (per-twin streams then close 1000) and removes it.
  bool Delete(const std::string& id);

  // Load accounting for a time_scale change of an existing twin (PATCH): false (and nothing
  // changed) when the new total would exceed --max-sim-load.
  bool TryChangeLoad(double old_load, double new_load);
  double sim_load() const;
  // A twin's simulated load: control ticks per wall second (time_scale x control_hz) times the
  // cost of one of its ticks in RK4 ticks (CostModel::Weight), as charged when it is admitted.
  double SimLoad(const core::TwinConfig& config) const;
  const CostModel& costs() const { return scheduler_.costs(); }
  FeedHub& feeds() { return scheduler_.feeds(); }
  // The 429 answer for a change that would exceed --max-sim-load by adding `extra` ticks/s.
  api::Problem SimLoadProblem(double extra, std::string_view pointer) const;

  // --state-dir. Copies every twin, kTwinsPerLock at a time under their shard's lock, with at
  // most `events_kept` of the newest events each, and hands each batch to `batch` outside the
  // lock (so encoding never holds up a simulation worker, and at most one batch of copies is
  // held at a time).
  void CopyAll(size_t events_kept, const std::function<void(std::vector<TwinCopy>&)>& batch);
  // Hosts a twin restored from a snapshot record (id and name from it, the engine continuing
  // from its state: same time, seq, RNG; a running twin's schedule starts from now), its event
  // log from the record's extras ({"events_emitted", "events": [event JSON texts]}), then emits
  // `restored` with `details`. Limits do not apply (nothing is lost on restart); 409 when the id
  // is taken.
  api::Result<CreateOutcome> Restore(const api::TwinIdentity& identity, core::Twin twin,
                                     const nlohmann::json& extras, const nlohmann::json& details);

  // Streams. Queues the hello (and, with `since_seq`, a replay marker; the session keeps the
  // replay and sends it where the marker pops) ahead of any frame; returns the hello.
  api::Result<SharedText> Subscribe(std::string_view id, const std::shared_ptr<StreamSink>& sink,
                                    double hz, bool close_on_delete,
                                    std::optional<uint64_t> since_seq, Replay* replay);
  void Unsubscribe(std::string_view id, const StreamSink* sink);
  bool SetRate(std::string_view id, const StreamSink* sink, double hz);
  // Frames after since_seq still held (and a gap for those no longer held); queued live frames
  // up to now are discarded from the sink, a replay marker is queued, and live frames continue
  // after it.
  api::Result<Replay> Resume(std::string_view id, const std::shared_ptr<StreamSink>& sink,
                             uint64_t since_seq);

  ScrapeFigures Scrape();
  // Puts every twin's next tick on its grid from now (after a restore, before the workers
  // start, so restored twins neither burst to catch up nor count skipped ticks).
  void ReanchorAll();
  size_t size() const { return count_.load(); }
  // Every hosted twin's id, sorted (the Signal K stream's scan for twins created since).
  std::vector<std::string> Ids() const;
  const RegistryOptions& options() const { return options_; }

  uint64_t DrawSeed();
  std::string MakeId(size_t length = 10);

 private:
  // `check_limits` false for restored twins, which also take no view capture (nobody reads it).
  // `prepare` runs on the new entry under its shard lock before it is visible to anyone.
  api::Result<CreateOutcome> InsertLocked(api::TwinIdentity identity, core::Twin twin,
                                          bool check_limits,
                                          const std::function<void(TwinEntry&)>& prepare = {});
  // feed_from of a new measured twin (map lock held): the source must be a simulated twin of
  // this server (a measured source, or the twin itself, would make a chain or a cycle): 422.
  std::optional<api::Problem> CheckFeedLocked(const api::TwinSpec& spec);
  Shard& LeastLoadedShard();
  std::optional<size_t> ShardOf(std::string_view id) const;
  // Fills `replay` for a subscription of `entry` (lock held) and moves its resume point.
  void PrepareReplay(TwinEntry& entry, Subscription& sub, uint64_t since_seq, Replay& replay);

  Scheduler& scheduler_;
  ServerMetrics& metrics_;
  RegistryOptions options_;
  mutable std::shared_mutex map_mutex_;
  std::map<std::string, size_t, std::less<>> shard_of_;  // id -> shard
  std::atomic<size_t> count_{0};
  mutable std::mutex load_mutex_;
  double load_ = 0;  // sum of SimLoad over hosted twins
  std::atomic<uint64_t> next_uid_{1};
  std::mutex rng_mutex_;
  std::mt19937_64 rng_;
};

}  // namespace shiptwin::server
