// The real-time scheduler: --sim-threads workers, each owning one shard of twins stored
// contiguously. A worker sleeps until the earliest deadline of its shard, steps every due twin
// (at most kMaxCatchUpTicks per twin per pass, so one late twin cannot starve the rest), records
// each tick's lateness, and hands telemetry to the history ring and the stream fan-out without
// blocking. A twin still behind after the bound counts an overrun; one more than kMaxLagS behind
// gives up the missed ticks (counted) and is re-anchored, so its real-time factor shows it.
// A Step() that faults stops that twin with its reason (event `faulted`); the others carry on.
// So does a Step() that throws (the reason says "engine error: ..."). Test binaries built with
// SHIPTWIN_FAULT_INJECTION call server/fault_injection.h's hook before every tick.
//
// Twins of one period are spread over kPacingPhases phases of it (twin_entry.h, Reanchor), so a
// worker wakes once per phase and steps about N / (shards x phases) twins back to back: tick
// lateness is that batch's cost, independent of N while the CPU lasts. The worker finds the due
// twins in a compact array of next deadlines (8 bytes per twin, parallel to the entries) rather
// than by reading every ~13 KB entry at every wake, and adds its tick counts and lateness
// observations to the shared metrics once per pass.
//
// Nobody waits on a busy worker. REST handlers, streams and the snapshotter take a shard through
// Shard::Lock(), which announces them: the worker steps its twins in chunks (kTwinsPerLock twins
// or kChunkNs of work, whichever comes first) and, at the end of every chunk and every pass, hands
// the lock to whoever announced themselves before it takes it back (std::mutex alone is not fair:
// a worker that is always behind would re-take it at once, forever). So a caller waits at most
// about one chunk, however far behind the shard is.
//
// A twin that costs more than its share sheds its own load: every timing window (1 s) the worker
// takes the twin's cheapest tick of the window (its cost, unaffected by preemption) times the
// ticks per second its time_scale x control_hz asks for; a twin asking for more than
// kMaxTwinCores of a core for kOverloadWindows windows in a row is faulted with the figures in its
// reason (event `faulted`; reset it after lowering time_scale or control_hz), so it can never
// starve the other twins of its shard. The cheapest ticks also feed the CostModel (admission).
//
// A measured twin (server/measured.h) is not stepped: its turn comes every kMeasuredCheckNs and
// applies its feed inbox (feed_from) and marks it stale when no item came for
// sensors.stale_after_s. Its measurements are applied by whoever brings them (REST, streams)
// under the shard lock, like any other change.
//
// REST handlers mutate a twin under its shard's lock between ticks and call Shard::Refresh(entry)
// after changing its schedule or status (Reanchor, resume, reset); Shard::WakeLocked() re-reads
// every twin's deadline.
#pragma once

#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <unordered_map>
#include <vector>

#include "server/cost_model.h"
#include "server/measured.h"
#include "server/prometheus.h"
#include "server/twin_entry.h"

namespace shiptwin::server {

inline constexpr uint64_t kMaxCatchUpTicks = 8;
inline constexpr double kMaxLagS = 1.0;
inline constexpr size_t kTwinsPerLock = 64;
inline constexpr int64_t kChunkNs = 500'000;   // a worker hands its lock on at least this often
inline constexpr double kMaxTwinCores = 0.25;  // of one core, what a single twin may ask for
inline constexpr int kOverloadWindows = 2;     // consecutive windows over it before the fault

class Shard {
 public:
  explicit Shard(ServerMetrics& metrics, CostModel* costs = nullptr, FeedHub* feeds = nullptr)
      : metrics_(metrics), costs_(costs), feeds_(feeds) {}

  // The shard's lock for anyone but its worker: the worker hands it over at its next chunk
  // boundary (see above), so the wait is bounded by one chunk.
  std::unique_lock<std::mutex> Lock();
  std::mutex& mutex() { return mutex_; }
  // The following require mutex() held.
  TwinEntry* Find(const std::string& id);
  TwinEntry& Insert(TwinEntry&& entry);
  // Removes the twin; returns false when absent.
  bool Remove(const std::string& id);
  size_t size() const { return twins_.size(); }
  std::vector<TwinEntry>& twins() { return twins_; }
  // Takes `entry`'s (a twin of this shard) new deadline and status and wakes the worker to
  // recompute its earliest deadline. Call after Reanchor, resume or reset.
  void Refresh(const TwinEntry& entry);
  // Re-reads every twin's deadline and wakes the worker.
  void WakeLocked();

  // The worker's loop; returns when Stop() is called.
  void Run();
  void Stop();

  ServerMetrics& metrics() { return metrics_; }

 private:
  // One pass: steps every due twin (releasing the lock every kTwinsPerLock of them); returns the
  // earliest next deadline, or false when stopped meanwhile.
  bool Pass(std::unique_lock<std::mutex>& lock, int64_t& next);
  void StepTwin(TwinEntry& entry, int64_t now_ns);
  static int64_t DueOf(const TwinEntry& entry);
  void FlushCounters();
  // Lets every thread waiting in Lock() have the shard before the worker continues.
  void HandOff(std::unique_lock<std::mutex>& lock);
  // At the end of a timing window: feeds the cost model and faults a twin over its share.
  void CheckOverload(TwinEntry& entry);

  // A measured twin's turn: its feed inbox and staleness (server/measured.h), every
  // kMeasuredCheckNs; it never steps on the clock.
  void CheckMeasured(TwinEntry& entry, int64_t now_ns);

  ServerMetrics& metrics_;
  CostModel* costs_;
  FeedHub* feeds_;
  std::mutex mutex_;
  std::atomic<int> waiting_{0};
  std::condition_variable cv_;
  std::vector<TwinEntry> twins_;
  std::vector<int64_t> due_;  // due_[i]: twins_[i]'s next deadline, or never when not running
  std::unordered_map<std::string, size_t> index_;
  bool stop_ = false;
  bool woken_ = false;
  bool resync_ = false;
  int64_t last_resync_ns_ = 0;
  // Per-pass accumulators, added to metrics_ by FlushCounters().
  DurationHistogram::Local lateness_;
  uint64_t ticks_ = 0;
};

class Scheduler {
 public:
  Scheduler(int threads, ServerMetrics& metrics);
  ~Scheduler();
  Scheduler(const Scheduler&) = delete;
  Scheduler& operator=(const Scheduler&) = delete;

  void Start();
  void Stop();  // joins the workers
  size_t shard_count() const { return shards_.size(); }
  Shard& shard(size_t i) { return *shards_[i]; }
  CostModel& costs() { return costs_; }
  const CostModel& costs() const { return costs_; }
  FeedHub& feeds() { return feeds_; }

 private:
  CostModel costs_;
  FeedHub feeds_;
  std::vector<std::unique_ptr<Shard>> shards_;
  std::vector<std::thread> workers_;
};

}  // namespace shiptwin::server
