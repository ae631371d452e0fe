#include "server/scheduler.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <exception>
#include <limits>
#include <string>
#include <thread>

#include "server/thread_name.h"

#ifdef SHIPTWIN_FAULT_INJECTION
#include "server/fault_injection.h"
#endif

namespace shiptwin::server {

namespace {
constexpr int64_t kNever = kNeverNs;
constexpr int64_t kTimingWindowNs = 1'000'000'000;
// How long a worker lets announced lockers go first before it continues (they normally take the
// lock within microseconds; the bound only matters if one is descheduled meanwhile).
constexpr int64_t kHandOffWaitNs = 2'000'000;

std::string Figure(double v, int digits) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.*g", digits, v);
  return buf;
}
}  // namespace

std::unique_lock<std::mutex> Shard::Lock() {
  waiting_.fetch_add(1, std::memory_order_acq_rel);
  std::unique_lock<std::mutex> lock(mutex_);
  waiting_.fetch_sub(1, std::memory_order_acq_rel);
  return lock;
}

void Shard::HandOff(std::unique_lock<std::mutex>& lock) {
  if (waiting_.load(std::memory_order_acquire) == 0) return;
  lock.unlock();
  const int64_t until = SteadyNowNs() + kHandOffWaitNs;
  while (waiting_.load(std::memory_order_acquire) > 0 && SteadyNowNs() < until) {
    std::this_thread::yield();
  }
  lock.lock();
}

TwinEntry* Shard::Find(const std::string& id) {
  auto it = index_.find(id);
  return it == index_.end() ? nullptr : &twins_[it->second];
}

int64_t Shard::DueOf(const TwinEntry& e) { return e.Runnable() ? e.next_deadline_ns : kNever; }

TwinEntry& Shard::Insert(TwinEntry&& entry) {
  const std::string id = entry.identity.id;
  twins_.push_back(std::move(entry));
  due_.push_back(DueOf(twins_.back()));
  index_[id] = twins_.size() - 1;
  woken_ = true;
  cv_.notify_one();
  return twins_.back();
}

bool Shard::Remove(const std::string& id) {
  auto it = index_.find(id);
  if (it == index_.end()) return false;
  const size_t pos = it->second;
  index_.erase(it);
  if (pos != twins_.size() - 1) {
    twins_[pos] = std::move(twins_.back());
    due_[pos] = due_.back();
    index_[twins_[pos].identity.id] = pos;
  }
  twins_.pop_back();
  due_.pop_back();
  // A worker between two chunks of a pass (scheduler.h) may have passed `pos` already and so
  // miss the twin moved there: make it run another pass at once instead of sleeping until its
  // earliest deadline seen.
  woken_ = true;
  return true;
}

void Shard::Refresh(const TwinEntry& entry) {
  const auto pos = static_cast<size_t>(&entry - twins_.data());
  if (pos < twins_.size()) {
    due_[pos] = DueOf(entry);
  } else {
    resync_ = true;  // not one of ours (cannot happen through the registry): re-read them all
  }
  woken_ = true;
  cv_.notify_one();
}

void Shard::WakeLocked() {
  resync_ = true;
  woken_ = true;
  cv_.notify_one();
}

void Shard::FlushCounters() {
  metrics_.tick_lateness.Add(lateness_);
  if (ticks_ != 0) metrics_.ticks_total.fetch_add(ticks_, std::memory_order_relaxed);
  ticks_ = 0;
}

void Shard::Stop() {
  std::lock_guard<std::mutex> lock(mutex_);
  stop_ = true;
  cv_.notify_one();
}

void Shard::CheckOverload(TwinEntry& e) {
  // The window's cheapest tick is what one tick costs this twin; its configuration asks for
  // 1e9 / period_ns of them per second.
  const double tick_ns = e.window_min_tick_ns;
  e.window_min_tick_ns = 0;
  if (!(tick_ns > 0)) return;
  if (costs_) costs_->Observe(e.twin.config().integrator, tick_ns);
  const double ticks_per_s = 1e9 / e.period_ns;
  const double cores = tick_ns * 1e-9 * ticks_per_s;
  if (cores <= kMaxTwinCores) {
    e.overload_windows = 0;
    return;
  }
  if (++e.overload_windows < kOverloadWindows) return;
  e.overload_windows = 0;
  metrics_.twin_overloads_total.fetch_add(1, std::memory_order_relaxed);
  e.twin.Fault("overloaded: a tick costs " + Figure(tick_ns * 1e-3, 3) + " us and " +
               Figure(ticks_per_s, 4) + " ticks/s (time_scale x control_hz) need " +
               Figure(cores, 3) + " of a core, more than the " + Figure(kMaxTwinCores, 2) +
               " one twin may use; lower time_scale or control_hz (or use rk4), then reset");
  metrics_.twin_faults_total.fetch_add(1, std::memory_order_relaxed);
  EmitEvent(e, api::EventKind::kFaulted, {{"reason", e.twin.state().fault_reason}}, metrics_);
}

void Shard::CheckMeasured(TwinEntry& e, int64_t now) {
  CheckMeasuredTwin(e, feeds_, now, metrics_);
  e.next_deadline_ns = now + kMeasuredCheckNs;
}

void Shard::StepTwin(TwinEntry& e, int64_t now) {
  if (!e.Runnable()) return;
  if (e.twin.measured()) return CheckMeasured(e, now);
  uint64_t n = 0;
  while (e.next_deadline_ns <= now && n < kMaxCatchUpTicks) {
    const int64_t tick_start = now;
    const double late_s = static_cast<double>(now - e.next_deadline_ns) * 1e-9;
    lateness_.Observe(late_s);
    e.lateness_window_max_s = std::max(e.lateness_window_max_s, late_s);
    core::StepResult r;
    try {
#ifdef SHIPTWIN_FAULT_INJECTION
      faults::BeforeTick(e);
#endif
      r = e.twin.Step();
    } catch (const std::exception& ex) {
      // The engine reports its faults in the status; an exception (out of memory, a bug) must
      // still cost only this twin, never the worker and the rest of its shard.
      e.twin.Fault(std::string("engine error: ") + ex.what());
      r.advanced = true;
      r.faulted = true;
    } catch (...) {
      e.twin.Fault("engine error: unknown exception");
      r.advanced = true;
      r.faulted = true;
    }
    ++n;
    if (!r.advanced && !r.faulted) return;  // paused or faulted before the tick
    ++ticks_;
    ++e.ticks_since_anchor;
    e.next_deadline_ns =
        DeadlineNs(e.anchor_ns, static_cast<double>(e.ticks_since_anchor), e.period_ns);
    if (r.faulted) {
      metrics_.twin_faults_total.fetch_add(1, std::memory_order_relaxed);
      EmitEvent(e, api::EventKind::kFaulted, {{"reason", e.twin.state().fault_reason}}, metrics_);
      return;
    }
    if (r.telemetry_due) {
      e.last_tick_wall_unix_ns = WallNowNs();
      const core::TelemetrySample sample = PublishTelemetry(e, e.last_tick_wall_unix_ns, metrics_);
      if (feeds_ && feeds_->any()) feeds_->Offer(e.identity.id, sample);
    }
    now = SteadyNowNs();
    const double tick_ns = static_cast<double>(now - tick_start);
    if (e.window_min_tick_ns == 0 || tick_ns < e.window_min_tick_ns) e.window_min_tick_ns = tick_ns;
  }
  if (e.next_deadline_ns <= now) {
    metrics_.tick_overruns_total.fetch_add(1, std::memory_order_relaxed);
    const double behind_ns = static_cast<double>(now - e.next_deadline_ns);
    if (behind_ns > kMaxLagS * 1e9) {
      // Too far behind to catch up: give the missed ticks up and start a fresh schedule, keeping
      // the timing window so the real-time factor shows the loss.
      metrics_.ticks_skipped_total.fetch_add(static_cast<uint64_t>(behind_ns / e.period_ns),
                                             std::memory_order_relaxed);
      const int64_t mark_ns = e.rtf_mark_ns;
      const double mark_t = e.rtf_mark_t_s;
      const double late_max = e.lateness_window_max_s;
      const double min_tick = e.window_min_tick_ns;
      const int overloads = e.overload_windows;
      Reanchor(e, now);
      e.rtf_mark_ns = mark_ns;
      e.rtf_mark_t_s = mark_t;
      e.lateness_window_max_s = late_max;
      e.window_min_tick_ns = min_tick;
      e.overload_windows = overloads;
    }
  }
  if (now - e.rtf_mark_ns >= kTimingWindowNs) {
    const double wall_s = static_cast<double>(now - e.rtf_mark_ns) * 1e-9;
    e.real_time_factor = (e.twin.state().t_s - e.rtf_mark_t_s) / wall_s;
    e.tick_lateness_max_s = e.lateness_window_max_s;
    e.rtf_mark_ns = now;
    e.rtf_mark_t_s = e.twin.state().t_s;
    e.lateness_window_max_s = 0;
    CheckOverload(e);
  }
}

bool Shard::Pass(std::unique_lock<std::mutex>& lock, int64_t& next) {
  next = kNever;
  int64_t now = SteadyNowNs();
  if (resync_ || now - last_resync_ns_ >= kTimingWindowNs) {
    // After WakeLocked(), and once a second as a backstop: every deadline read from its entry.
    for (size_t i = 0; i < twins_.size(); ++i) due_[i] = DueOf(twins_[i]);
    resync_ = false;
    last_resync_ns_ = now;
  }
  size_t stepped = 0;
  int64_t chunk_start = now;
  size_t ahead = 0;  // the next twin due after i, whose memory is prefetched while i steps
  for (size_t i = 0; i < twins_.size(); ++i) {
    if (due_[i] <= now) {
      TwinEntry& e = twins_[i];
      // Entries are ~23 KB apart, so each twin's first reads miss the cache; asking for the next
      // one's now overlaps those misses with this tick's arithmetic (docs/performance.md).
      if (ahead <= i) {
        ahead = i + 1;
        while (ahead < twins_.size() && due_[ahead] > now) ++ahead;
        if (ahead < twins_.size()) PrefetchForStep(twins_[ahead]);
      }
      StepTwin(e, now);
      due_[i] = DueOf(e);
      now = SteadyNowNs();
      if (++stepped % kTwinsPerLock == 0 || now - chunk_start >= kChunkNs) {
        // Let REST handlers in between; entries may move meanwhile (a missed one is still due at
        // the next pass, which starts at once: a handler's change wakes the worker, and a due
        // deadline is in the past).
        FlushCounters();
        if (waiting_.load(std::memory_order_acquire) > 0) {
          HandOff(lock);
          if (stop_) return false;
          now = SteadyNowNs();
          if (i >= twins_.size()) break;
        }
        chunk_start = now;
      }
    }
    next = std::min(next, due_[i]);
  }
  FlushCounters();
  return true;
}

void Shard::Run() {
  std::unique_lock<std::mutex> lock(mutex_);
  while (!stop_) {
    woken_ = false;
    int64_t next = kNever;
    if (!Pass(lock, next)) return;
    // A shard that is always behind never sleeps: it still hands the lock over between passes.
    HandOff(lock);
    if (stop_) return;
    if (woken_) continue;
    // Wake at the earliest deadline, and at least once a second for the deadline re-read.
    const int64_t backstop = last_resync_ns_ + kTimingWindowNs;
    if (next == kNever && twins_.empty()) {
      cv_.wait(lock, [&] { return stop_ || woken_; });
    } else if (const int64_t wake = std::min(next, backstop); wake > SteadyNowNs()) {
      const auto deadline = std::chrono::steady_clock::time_point(std::chrono::nanoseconds(wake));
      cv_.wait_until(lock, deadline, [&] { return stop_ || woken_; });
    }
  }
}

Scheduler::Scheduler(int threads, ServerMetrics& metrics) {
  const int n = std::max(1, threads);
  for (int i = 0; i < n; ++i) {
    shards_.push_back(std::make_unique<Shard>(metrics, &costs_, &feeds_));
  }
}

Scheduler::~Scheduler() { Stop(); }

void Scheduler::Start() {
  if (!workers_.empty()) return;
  for (size_t i = 0; i < shards_.size(); ++i) {
    workers_.emplace_back([s = shards_[i].get(), i] {
      NameThisThread("sim-" + std::to_string(i));
      s->Run();
    });
  }
}

void Scheduler::Stop() {
  for (auto& shard : shards_) shard->Stop();
  for (auto& w : workers_) {
    if (w.joinable()) w.join();
  }
  workers_.clear();
}

}  // namespace shiptwin::server
