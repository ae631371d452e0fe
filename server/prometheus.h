// Server-wide counters and the Prometheus text exposition of GET /metrics (Prometheus
// "Exposition formats", text format 0.0.4: # HELP / # TYPE lines, cumulative `le` buckets with
// +Inf, _sum and _count). No per-twin labels: twins appear only as counts by status.
// Counters are relaxed atomics so simulation workers and I/O threads update them without locks;
// HTTP requests by (route, code) sit in a small mutex-guarded map (requests are rare next to
// ticks).
#pragma once

#include <array>
#include <atomic>
#include <cstdint>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

namespace shiptwin::server {

// A fixed-bucket histogram of durations in seconds; Observe() is lock-free.
class DurationHistogram {
 public:
  static constexpr std::array<double, 16> kBoundsS = {1e-5, 2.5e-5, 5e-5, 1e-4, 2.5e-4, 5e-4,
                                                      1e-3, 2.5e-3, 5e-3, 1e-2, 2.5e-2, 5e-2,
                                                      0.1,  0.25,   0.5,  1.0};
  struct Snapshot {
    std::array<uint64_t, kBoundsS.size() + 1> counts{};  // per bucket (not cumulative); last = +Inf
    uint64_t count = 0;
    double sum_s = 0;
  };
  // A plain (single-thread) accumulator a simulation worker fills per tick and adds to the
  // shared histogram once per pass, so ticks do not contend on the shared counters' cache lines.
  class Local {
   public:
    void Observe(double seconds);
    bool empty() const { return count_ == 0; }

   private:
    friend class DurationHistogram;
    std::array<uint64_t, kBoundsS.size() + 1> counts_{};
    uint64_t sum_ns_ = 0;
    uint64_t count_ = 0;
  };
  void Observe(double seconds);
  // Adds `local` and clears it.
  void Add(Local& local);
  Snapshot Read() const;

 private:
  std::array<std::atomic<uint64_t>, kBoundsS.size() + 1> counts_{};
  std::atomic<uint64_t> sum_ns_{0};
};

// Quantile q in [0, 1] of a histogram snapshot, linearly interpolated inside the bucket (as
// Prometheus' histogram_quantile does); 0 when empty.
double HistogramQuantile(const DurationHistogram::Snapshot& snapshot, double q);

struct TwinCounts {
  uint64_t running = 0, paused = 0, faulted = 0;
};

// Figures the registry computes at scrape time.
struct ScrapeFigures {
  TwinCounts twins;
  double real_time_factor_min = 0;  // over running twins (0 when none)
  double real_time_factor_mean = 0;
  uint64_t history_frames = 0;          // telemetry frames held in all history rings
  uint64_t subscriptions = 0;           // stream subscriptions over all twins
  uint64_t stream_queue_depth_max = 0;  // the fullest outgoing queue of any subscription
  double sim_load = 0;                  // sum of time_scale x control_hz x weight, ticks/s
  double sim_load_limit = 0;            // --max-sim-load (0 = none)
  double tick_cost_rk4_s = 0;           // CostModel's current estimates
  double tick_cost_cvode_s = 0;
  // Measured twins by tracking status (core::kTrackingStatusNames, "none" unused).
  std::array<uint64_t, 5> measured_by_tracking{};
};

// Measurement counters (docs/api.md "Measured twins"): accepted by path, rejected by reason. Every
// label value is registered up front (the parsers' reasons, then the twin's and the route's), so
// a scrape lists them all from the start and the label set is bounded.
class MeasurementCounters {
 public:
  MeasurementCounters();
  static constexpr size_t kPaths = 4;  // server/measured.h kMeasurePathNames
  void Accepted(size_t path, uint64_t n) {
    accepted_[path].fetch_add(n, std::memory_order_relaxed);
  }
  // An unknown reason counts as "other" (never a new label).
  void Rejected(std::string_view reason, uint64_t n = 1);
  uint64_t accepted(size_t path) const { return accepted_[path].load(); }
  uint64_t rejected(std::string_view reason) const;
  const std::vector<std::string>& reasons() const { return reasons_; }

 private:
  std::array<std::atomic<uint64_t>, kPaths> accepted_{};
  std::vector<std::string> reasons_;  // sorted, fixed after construction
  std::unique_ptr<std::atomic<uint64_t>[]> rejected_;
};

class ServerMetrics {
 public:
  std::atomic<uint64_t> ticks_total{0};
  std::atomic<uint64_t> tick_overruns_total{0};  // a twin still behind after the catch-up bound
  std::atomic<uint64_t> ticks_skipped_total{0};  // ticks given up when too far behind
  std::atomic<uint64_t> telemetry_frames_total{0};
  std::atomic<uint64_t> frames_sent_total{0};
  std::atomic<uint64_t> frames_dropped_total{0};
  std::atomic<uint64_t> events_total{0};
  std::atomic<int64_t> http_connections{0};
  std::atomic<int64_t> websocket_connections{0};
  std::atomic<uint64_t> http_connections_total{0};
  std::atomic<uint64_t> websocket_connections_total{0};
  std::atomic<uint64_t> forecasts_total{0};
  std::atomic<int64_t> forecasts_in_flight{0};
  std::atomic<uint64_t> twins_created_total{0};
  std::atomic<uint64_t> twins_deleted_total{0};
  std::atomic<uint64_t> twin_faults_total{0};
  std::atomic<uint64_t> twin_overloads_total{0};  // of those: faulted for asking too much CPU
  // Estimated CPU of the admitted forecasts, in whole microseconds: an integer sum returns to
  // exactly 0 when the last one ends (a double sum keeps rounding residue like 1e-16).
  std::atomic<std::int64_t> forecast_cpu_in_flight_us{0};
  std::atomic<uint64_t> forecasts_cancelled_total{0};
  // Polar jobs (server/jobs.h): accepted, queued or running now, cells and simulated time done.
  std::atomic<uint64_t> jobs_total{0};
  std::atomic<int64_t> jobs_active{0};
  std::atomic<uint64_t> job_cells_total{0};
  std::atomic<uint64_t> job_simulated_ms_total{0};
  std::atomic<uint64_t> replay_records_held{0};           // stream replays waiting to be sent
  std::atomic<uint64_t> replay_records_refused_total{0};  // reported as gaps: over the budget
  // Refusals at the server's edge (keys, origins, limits).
  std::atomic<uint64_t> connections_rejected_total{0};  // over --max-connections
  std::atomic<uint64_t> rate_limited_total{0};          // 429 from --rate-limit-rps
  std::atomic<uint64_t> auth_refused_total{0};          // 401 / 403
  std::atomic<uint64_t> origin_refused_total{0};        // 403 for an Origin not allowed
  std::atomic<uint64_t> stream_stall_closes_total{0};   // WebSocket closed 1008 (not reading)
  std::atomic<uint64_t> host_refused_total{0};          // 421 for a Host not on --allowed-hosts
  std::atomic<uint64_t> framing_refused_total{0};       // 400/501 for a Transfer-Encoding
  // HTTP answers built and not yet written (bounded by --max-answer-bytes).
  std::atomic<int64_t> http_answer_bytes_queued{0};
  std::atomic<int64_t> http_answer_bytes_queued_max{0};  // the largest of one connection so far
  std::atomic<int64_t> http_answer_bytes_budget{0};      // --max-answer-bytes
  std::atomic<uint64_t> http_answers_refused_total{0};   // 503 because of that budget
  // --state-dir.
  std::atomic<uint64_t> snapshots_total{0};
  std::atomic<uint64_t> snapshot_failures_total{0};
  std::atomic<int64_t> snapshot_last_unix_ns{0};  // of the last good one
  std::atomic<uint64_t> snapshot_last_bytes{0};
  std::atomic<uint64_t> snapshot_last_twins{0};
  std::atomic<double> snapshot_last_duration_s{0};
  // Snapshot health, for /readyz (server/snapshotter.h, SnapshotUnreadyReason).
  std::atomic<uint64_t> snapshot_consecutive_failures{0};  // 0 after every good one
  std::atomic<int> snapshot_last_errno{0};                 // of the last failure
  std::atomic<double> snapshot_stale_after_s{0};           // 0 = no periodic snapshots running
  std::atomic<int64_t> snapshot_good_steady_ns{0};  // last good snapshot, or the periodic start
  std::atomic<uint64_t> twins_restored_total{0};
  std::atomic<uint64_t> snapshot_restore_problems_total{0};
  DurationHistogram tick_lateness;
  DurationHistogram http_request_duration;
  // Measured twins: one Twin::Measure each, and from a batch's arrival at the server (the request
  // read, the stream message read, the source's frame) to each of its items applied.
  MeasurementCounters measurements;
  DurationHistogram estimator_update;
  DurationHistogram measurement_latency;
  std::atomic<uint64_t> feed_dropped_total{0};

  // route = the route's path template ("/api/v1/twins/{id}") or "static" / "unmatched";
  // a method outside GET HEAD POST PUT PATCH DELETE OPTIONS counts as "other" (the label set
  // stays bounded whatever clients send).
  void CountRequest(std::string_view method, std::string_view route, int status);
  uint64_t RequestCount(std::string_view method, std::string_view route, int status) const;

  std::string Render(const ScrapeFigures& figures, bool ready, std::string_view version) const;

 private:
  mutable std::mutex requests_mutex_;
  std::map<std::pair<std::string, int>, uint64_t> requests_;  // ("GET /path", status)
};

// Escapes a Prometheus label value (backslash, quote, newline).
std::string PrometheusLabelValue(std::string_view text);

}  // namespace shiptwin::server
