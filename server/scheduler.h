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
// REST handlers mutate a twin under its shard's lock between ticks (the worker releases the lock
// every kTwinsPerLock twins) and call Shard::WakeLocked() when a deadline may have moved earlier.
#pragma once

#include <condition_variable>
#include <cstdint>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <unordered_map>
#include <vector>

#include "server/prometheus.h"
#include "server/twin_entry.h"

namespace shiptwin::server {

inline constexpr uint64_t kMaxCatchUpTicks = 8;
inline constexpr double kMaxLagS = 1.0;
inline constexpr size_t kTwinsPerLock = 64;

class Shard {
 public:
  explicit Shard(ServerMetrics& metrics) : metrics_(metrics) {}

  std::mutex& mutex() { return mutex_; }
  // The following require mutex() held.
  TwinEntry* Find(const std::string& id);
  TwinEntry& Insert(TwinEntry&& entry);
  // Removes the twin; returns false when absent.
  bool Remove(const std::string& id);
  size_t size() const { return twins_.size(); }
  std::vector<TwinEntry>& twins() { return twins_; }
  // Wakes the worker to recompute its earliest deadline (after Reanchor, resume, insert).
  void WakeLocked();

  // The worker's loop; returns when Stop() is called.
  void Run();
  void Stop();

  ServerMetrics& metrics() { return metrics_; }

 private:
  // Steps the due twins of positions [begin, end); returns the earliest next deadline seen.
  int64_t StepDue(size_t begin, size_t end);
  void StepTwin(TwinEntry& entry, int64_t now_ns);

  ServerMetrics& metrics_;
  std::mutex mutex_;
  std::condition_variable cv_;
  std::vector<TwinEntry> twins_;
  std::unordered_map<std::string, size_t> index_;
  bool stop_ = false;
  bool woken_ = false;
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

 private:
  std::vector<std::unique_ptr<Shard>> shards_;
  std::vector<std::thread> workers_;
};

}  // namespace shiptwin::server
