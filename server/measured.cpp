#include "server/measured.h"

#include <algorithm>
#include <cmath>
#include <exception>

#include "api/json_text.h"
#include "api/views.h"
#include "server/prometheus.h"
#include "server/twin_entry.h"

namespace shiptwin::server {

namespace {
constexpr double kBucketS = kClockOffsetWindowS / ClockOffset::kBuckets;

void SortByIndex(std::vector<api::MeasurementRejection>& rejected) {
  std::stable_sort(rejected.begin(), rejected.end(),
                   [](const auto& a, const auto& b) { return a.index < b.index; });
}

std::string_view RejectName(core::MeasureReject r) {
  return core::kMeasureRejectNames[static_cast<size_t>(r)];
}
}  // namespace

void ClockOffset::Observe(double arrival_unix_s, double ship_t_s) {
  const double d = arrival_unix_s - ship_t_s;
  if (!std::isfinite(d) || !std::isfinite(arrival_unix_s)) return;
  const auto index = static_cast<int64_t>(std::floor(arrival_unix_s / kBucketS));
  Bucket& b = buckets_[static_cast<size_t>(((index % kBuckets) + kBuckets) % kBuckets)];
  if (b.index != index) b = Bucket{index, d};
  b.min = std::min(b.min, d);
  newest_ = std::max(newest_, index);
  known_ = true;
}

double ClockOffset::offset_s() const {
  if (!known_) return 0;
  double best = std::numeric_limits<double>::infinity();
  for (const Bucket& b : buckets_) {
    if (b.index > newest_ - kBuckets) best = std::min(best, b.min);
  }
  return std::isfinite(best) ? best : 0;
}

double StampShipTime(const MeasuredLink& link, const core::SensorConfig& sensors,
                     int64_t arrival_unix_ns) {
  return static_cast<double>(arrival_unix_ns) * 1e-9 - link.clock.offset_s() -
         sensors.nmea_latency_s;
}

void CountRejections(std::span<const api::MeasurementRejection> rejected, ServerMetrics& metrics) {
  for (const api::MeasurementRejection& r : rejected) metrics.measurements.Rejected(r.reason);
}

void ApplyMeasurements(TwinEntry& e, std::span<const api::MeasurementItem> items, MeasurePath path,
                       double stamp_t_s, int64_t arrival_steady_ns, ServerMetrics& metrics,
                       MeasureOutcome& out) {
  CountRejections(out.rejected, metrics);
  const int64_t arrival_unix_ns = WallNowNs() - (SteadyNowNs() - arrival_steady_ns);
  uint64_t accepted = 0;
  for (const api::MeasurementItem& item : items) {
    const int64_t start = SteadyNowNs();
    core::MeasureResult r;
    try {
      r = e.twin.Measure(item.m);
    } catch (const std::exception& ex) {
      // As for a tick (server/scheduler.cpp): an engine exception costs this twin only.
      e.twin.Fault(std::string("engine error: ") + ex.what());
      metrics.twin_faults_total.fetch_add(1, std::memory_order_relaxed);
      EmitEvent(e, api::EventKind::kFaulted, {{"reason", e.twin.state().fault_reason}}, metrics);
      out.rejected.push_back({item.index, item.pointer, "other", "engine error"});
      metrics.measurements.Rejected("other");
      break;
    }
    const int64_t end = SteadyNowNs();
    if (!r.applied) {
      // Out of order, duplicate; or the twin stopped applying (faulted by an earlier item).
      const bool ordering = r.reject != core::MeasureReject::kNone;
      const std::string_view reason = ordering ? RejectName(r.reject) : "paused";
      out.rejected.push_back({item.index, item.pointer, std::string(reason),
                              r.reject == core::MeasureReject::kDuplicate
                                  ? "t_s equals the last applied item's time"
                              : ordering ? "t_s is before the last applied item's time"
                                         : "the twin is not running"});
      metrics.measurements.Rejected(reason);
      continue;
    }
    ++accepted;
    metrics.estimator_update.Observe(static_cast<double>(end - start) * 1e-9);
    metrics.measurement_latency.Observe(static_cast<double>(end - arrival_steady_ns) * 1e-9);
    if (item.m.t_s != stamp_t_s)
      e.measured.mut().clock.Observe(static_cast<double>(arrival_unix_ns) * 1e-9, item.m.t_s);
    if (e.measured->stale) {
      e.measured.mut().stale = false;
      e.twin.SetStale(false);
    }
    if (r.telemetry_due) {
      e.last_tick_wall_unix_ns = WallNowNs();
      PublishTelemetry(e, e.last_tick_wall_unix_ns, metrics);
    }
  }
  if (accepted) {
    MeasuredLink& link = e.measured.mut();
    link.last_item_steady_ns = SteadyNowNs();
    link.last_item_unix_ns = WallNowNs();
    metrics.measurements.Accepted(static_cast<size_t>(path), accepted);
  }
  out.accepted += accepted;
  out.t_s = e.twin.state().t_s;
  out.tracking = e.twin.state().estimator->status;
  SortByIndex(out.rejected);
}

namespace {
// The status turns stale without a new sample: the frame that says so goes to the streams with
// the current seq and is not recorded again in the history (which holds each seq once).
void MarkStale(TwinEntry& e, ServerMetrics& metrics) {
  e.measured.mut().stale = true;
  e.twin.SetStale(true);
  PublishTelemetry(e, WallNowNs(), metrics, false);
}
}  // namespace

void CheckMeasuredTwin(TwinEntry& e, FeedHub* feeds, int64_t now, ServerMetrics& metrics) {
  if (feeds && feeds->any() && !e.twin.config().feed_from.empty()) {
    FeedHub::Inbox inbox;
    if (feeds->Drain(e.identity.id, inbox)) {
      if (inbox.dropped) metrics.feed_dropped_total.fetch_add(inbox.dropped);
      if (!inbox.items.empty()) {
        std::vector<api::MeasurementItem> items;
        items.reserve(inbox.items.size());
        for (size_t i = 0; i < inbox.items.size(); ++i) {
          items.push_back({inbox.items[i], i, "/feed/" + std::to_string(i)});
        }
        // Their arrival is the source's frame: the latency counts the wait for this check.
        MeasureOutcome ignored;
        ApplyMeasurements(e, items, MeasurePath::kFeed, kAllTimed, inbox.oldest_steady_ns, metrics,
                          ignored);
      }
      if (inbox.source_stopped && !e.measured->stale) return MarkStale(e, metrics);
    }
  }
  if (e.measured->stale) return;
  const double quiet_s = static_cast<double>(now - e.measured->last_item_steady_ns) * 1e-9;
  if (quiet_s > e.twin.config().sensors.stale_after_s) MarkStale(e, metrics);
}

std::string MeasureAckBody(const MeasureOutcome& o) {
  std::string out;
  api::AppendMeasureAckJson(out, o.accepted, o.rejected, o.ignored, o.t_s, o.tracking, false);
  return out;
}

std::string MeasureAckMessage(const MeasureOutcome& o) {
  std::string out;
  api::AppendMeasureAckJson(out, o.accepted, o.rejected, o.ignored, o.t_s, o.tracking, true);
  return out;
}

core::Measurement FeedMeasurement(const core::TelemetrySample& s, const core::SensorConfig& sensors,
                                  std::mt19937_64& rng) {
  std::normal_distribution<double> unit(0.0, 1.0);
  core::Measurement m;
  m.t_s = s.t_s;
  // One draw per channel in a fixed order, so a seed gives one noise sequence.
  m.phi_rad = s.phi_rad + sensors.phi_sigma_rad * unit(rng);
  m.p_rad_s = s.p_rad_s + sensors.p_sigma_rad_s * unit(rng);
  m.r_rad_s = s.r_rad_s + sensors.r_sigma_rad_s * unit(rng);
  m.psi_rad = s.psi_rad + sensors.psi_sigma_rad * unit(rng);
  m.delta_rad = s.delta_rad + sensors.delta_sigma_rad * unit(rng);
  m.fin_force_n = s.fin_force_n + sensors.fin_force_sigma_n * unit(rng);
  m.speed_mps = std::max(0.0, s.u_mps + sensors.speed_sigma_mps * unit(rng));
  return m;
}

void FeedHub::Follow(const std::string& follower, const std::string& source,
                     const core::SensorConfig& sensors, uint64_t seed) {
  std::lock_guard<std::mutex> lock(mutex_);
  auto [it, fresh] = by_follower_.try_emplace(follower);
  if (!fresh) {
    auto& list = by_source_[it->second.source];
    std::erase(list, follower);
  } else {
    followers_.fetch_add(1, std::memory_order_relaxed);
  }
  it->second.source = source;
  it->second.sensors = sensors;
  it->second.rng.seed(seed);
  it->second.inbox.clear();
  it->second.source_stopped = false;
  by_source_[source].push_back(follower);
}

void FeedHub::Forget(const std::string& id) {
  std::lock_guard<std::mutex> lock(mutex_);
  if (auto it = by_follower_.find(id); it != by_follower_.end()) {
    auto s = by_source_.find(it->second.source);
    if (s != by_source_.end()) {
      std::erase(s->second, id);
      if (s->second.empty()) by_source_.erase(s);
    }
    by_follower_.erase(it);
    followers_.fetch_sub(1, std::memory_order_relaxed);
  }
  if (auto s = by_source_.find(id); s != by_source_.end()) {
    for (const std::string& f : s->second) {
      if (auto it = by_follower_.find(f); it != by_follower_.end()) {
        it->second.source_stopped = true;
      }
    }
  }
}

void FeedHub::SourceStopped(const std::string& source) {
  std::lock_guard<std::mutex> lock(mutex_);
  if (auto s = by_source_.find(source); s != by_source_.end()) {
    for (const std::string& f : s->second) {
      if (auto it = by_follower_.find(f); it != by_follower_.end()) {
        it->second.source_stopped = true;
      }
    }
  }
}

void FeedHub::SetSensors(const std::string& follower, const core::SensorConfig& sensors) {
  std::lock_guard<std::mutex> lock(mutex_);
  if (auto it = by_follower_.find(follower); it != by_follower_.end()) {
    it->second.sensors = sensors;
  }
}

void FeedHub::Offer(const std::string& source, const core::TelemetrySample& sample) {
  std::lock_guard<std::mutex> lock(mutex_);
  auto s = by_source_.find(source);
  if (s == by_source_.end()) return;
  for (const std::string& f : s->second) {
    auto it = by_follower_.find(f);
    if (it == by_follower_.end()) continue;
    Follower& follower = it->second;
    // A source that was reset starts its time again: the follower's ship clock goes on from
    // where it was (one telemetry period on), so its items stay in order.
    if (sample.t_s + follower.t_base_s <= follower.last_t_s) {
      follower.t_base_s = follower.last_t_s - sample.t_s + follower.last_step_s;
    }
    core::Measurement m = FeedMeasurement(sample, follower.sensors, follower.rng);
    m.t_s += follower.t_base_s;
    if (follower.last_t_s > -1e300 && m.t_s > follower.last_t_s) {
      follower.last_step_s = m.t_s - follower.last_t_s;
    }
    follower.last_t_s = m.t_s;
    if (follower.inbox.empty()) follower.oldest_steady_ns = SteadyNowNs();
    follower.inbox.push_back(m);
    follower.source_stopped = false;
    while (follower.inbox.size() > kInboxCapacity) {
      follower.inbox.pop_front();
      ++follower.dropped;
    }
  }
}

bool FeedHub::Drain(const std::string& follower, Inbox& out) {
  std::lock_guard<std::mutex> lock(mutex_);
  auto it = by_follower_.find(follower);
  if (it == by_follower_.end()) return false;
  Follower& f = it->second;
  out.items.assign(f.inbox.begin(), f.inbox.end());
  out.oldest_steady_ns = f.oldest_steady_ns;
  f.inbox.clear();
  out.source_stopped = f.source_stopped;
  f.source_stopped = false;
  out.dropped = f.dropped;
  f.dropped = 0;
  return true;
}

}  // namespace shiptwin::server
