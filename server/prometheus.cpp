#include "server/prometheus.h"

#include <algorithm>
#include <cmath>

#include "api/measurements.h"
#include "api/views.h"
#include "core/estimator.h"
#include "server/measured.h"

namespace shiptwin::server {

namespace {
size_t BucketOf(double& seconds) {
  if (!(seconds >= 0)) seconds = 0;  // also catches NaN
  size_t i = 0;
  while (i < DurationHistogram::kBoundsS.size() && seconds > DurationHistogram::kBoundsS[i]) ++i;
  return i;
}
uint64_t Nanoseconds(double seconds) {
  return static_cast<uint64_t>(std::llround(std::min(seconds, 1e6) * 1e9));
}
}  // namespace

void DurationHistogram::Observe(double seconds) {
  const size_t i = BucketOf(seconds);
  counts_[i].fetch_add(1, std::memory_order_relaxed);
  sum_ns_.fetch_add(Nanoseconds(seconds), std::memory_order_relaxed);
}

void DurationHistogram::Local::Observe(double seconds) {
  const size_t i = BucketOf(seconds);
  ++counts_[i];
  sum_ns_ += Nanoseconds(seconds);
  ++count_;
}

void DurationHistogram::Add(Local& local) {
  if (local.count_ == 0) return;
  for (size_t i = 0; i < counts_.size(); ++i) {
    if (local.counts_[i] != 0) counts_[i].fetch_add(local.counts_[i], std::memory_order_relaxed);
  }
  sum_ns_.fetch_add(local.sum_ns_, std::memory_order_relaxed);
  local = Local{};
}

DurationHistogram::Snapshot DurationHistogram::Read() const {
  Snapshot s;
  for (size_t i = 0; i < counts_.size(); ++i) {
    s.counts[i] = counts_[i].load(std::memory_order_relaxed);
    s.count += s.counts[i];
  }
  s.sum_s = static_cast<double>(sum_ns_.load(std::memory_order_relaxed)) * 1e-9;
  return s;
}

double HistogramQuantile(const DurationHistogram::Snapshot& s, double q) {
  if (s.count == 0) return 0;
  const double rank = std::clamp(q, 0.0, 1.0) * static_cast<double>(s.count);
  double below = 0;
  for (size_t i = 0; i < s.counts.size(); ++i) {
    const double in = static_cast<double>(s.counts[i]);
    if (below + in >= rank && in > 0) {
      const double lo = i == 0 ? 0.0 : DurationHistogram::kBoundsS[i - 1];
      // The +Inf bucket has no upper edge: report its lower edge, as Prometheus does.
      if (i == DurationHistogram::kBoundsS.size()) return lo;
      const double hi = DurationHistogram::kBoundsS[i];
      return lo + (hi - lo) * (rank - below) / in;
    }
    below += in;
  }
  return DurationHistogram::kBoundsS.back();
}

std::string PrometheusLabelValue(std::string_view text) {
  std::string out;
  for (char ch : text) {
    if (ch == '\\') {
      out += "\\\\";
    } else if (ch == '"') {
      out += "\\\"";
    } else if (ch == '\n') {
      out += "\\n";
    } else {
      out += ch;
    }
  }
  return out;
}

namespace {
std::string_view KnownMethod(std::string_view method) {
  for (std::string_view m : {"GET", "HEAD", "POST", "PUT", "PATCH", "DELETE", "OPTIONS"}) {
    if (method == m) return m;
  }
  return "other";
}
}  // namespace

void ServerMetrics::CountRequest(std::string_view method, std::string_view route, int status) {
  std::string key(KnownMethod(method));
  key += ' ';
  key += route;
  std::lock_guard<std::mutex> lock(requests_mutex_);
  ++requests_[{std::move(key), status}];
}

uint64_t ServerMetrics::RequestCount(std::string_view method, std::string_view route,
                                     int status) const {
  std::string key(KnownMethod(method));
  key += ' ';
  key += route;
  std::lock_guard<std::mutex> lock(requests_mutex_);
  auto it = requests_.find({key, status});
  return it == requests_.end() ? 0 : it->second;
}

MeasurementCounters::MeasurementCounters() {
  for (std::string_view r : api::MeasurementRejectReasonNames()) reasons_.emplace_back(r);
  for (std::string_view r : core::kMeasureRejectNames) {
    if (r != "none") reasons_.emplace_back(r);
  }
  // Whole batches refused by the route (counted per item) and the catch-all.
  for (std::string_view r : {"not_measured", "paused", "other"}) reasons_.emplace_back(r);
  std::sort(reasons_.begin(), reasons_.end());
  reasons_.erase(std::unique(reasons_.begin(), reasons_.end()), reasons_.end());
  rejected_ = std::make_unique<std::atomic<uint64_t>[]>(reasons_.size());
}

void MeasurementCounters::Rejected(std::string_view reason, uint64_t n) {
  auto it = std::lower_bound(reasons_.begin(), reasons_.end(), reason);
  if (it == reasons_.end() || *it != reason) {
    it = std::lower_bound(reasons_.begin(), reasons_.end(), std::string_view("other"));
  }
  rejected_[static_cast<size_t>(it - reasons_.begin())].fetch_add(n, std::memory_order_relaxed);
}

uint64_t MeasurementCounters::rejected(std::string_view reason) const {
  auto it = std::lower_bound(reasons_.begin(), reasons_.end(), reason);
  if (it == reasons_.end() || *it != reason) return 0;
  return rejected_[static_cast<size_t>(it - reasons_.begin())].load();
}

namespace {

void Header(std::string& out, std::string_view name, std::string_view type, std::string_view help) {
  out += "# HELP ";
  out += name;
  out += ' ';
  out += help;
  out += "\n# TYPE ";
  out += name;
  out += ' ';
  out += type;
  out += '\n';
}

void Sample(std::string& out, std::string_view name, std::string_view labels, double value) {
  out += name;
  if (!labels.empty()) {
    out += '{';
    out += labels;
    out += '}';
  }
  out += ' ';
  if (std::isfinite(value)) {
    api::AppendShortestDouble(out, value);
  } else {
    out += std::isnan(value) ? "NaN" : (value > 0 ? "+Inf" : "-Inf");
  }
  out += '\n';
}

void Counter(std::string& out, std::string_view name, std::string_view help, uint64_t value) {
  Header(out, name, "counter", help);
  Sample(out, name, "", static_cast<double>(value));
}

void Gauge(std::string& out, std::string_view name, std::string_view help, double value) {
  Header(out, name, "gauge", help);
  Sample(out, name, "", value);
}

void Histogram(std::string& out, std::string_view name, std::string_view help,
               const DurationHistogram::Snapshot& s) {
  Header(out, name, "histogram", help);
  uint64_t cumulative = 0;
  const std::string bucket = std::string(name) + "_bucket";
  for (size_t i = 0; i < DurationHistogram::kBoundsS.size(); ++i) {
    cumulative += s.counts[i];
    std::string le = "le=\"";
    api::AppendShortestDouble(le, DurationHistogram::kBoundsS[i]);
    le += '"';
    Sample(out, bucket, le, static_cast<double>(cumulative));
  }
  Sample(out, bucket, "le=\"+Inf\"", static_cast<double>(s.count));
  Sample(out, std::string(name) + "_sum", "", s.sum_s);
  Sample(out, std::string(name) + "_count", "", static_cast<double>(s.count));
}

}  // namespace

std::string ServerMetrics::Render(const ScrapeFigures& f, bool ready,
                                  std::string_view version) const {
  std::string out;
  out.reserve(8192);
  Header(out, "shiptwin_build_info", "gauge", "Build of the running server (always 1).");
  Sample(out, "shiptwin_build_info", "version=\"" + PrometheusLabelValue(version) + "\"", 1);
  Gauge(out, "shiptwin_ready", "1 when /readyz answers 200, 0 while starting or draining.",
        ready ? 1 : 0);

  Header(out, "shiptwin_twins", "gauge", "Twins hosted, by status.");
  Sample(out, "shiptwin_twins", "status=\"running\"", static_cast<double>(f.twins.running));
  Sample(out, "shiptwin_twins", "status=\"paused\"", static_cast<double>(f.twins.paused));
  Sample(out, "shiptwin_twins", "status=\"faulted\"", static_cast<double>(f.twins.faulted));
  Counter(out, "shiptwin_twins_created_total", "Twins created (POST, PUT, fork, demo).",
          twins_created_total.load());
  Counter(out, "shiptwin_twins_deleted_total", "Twins deleted.", twins_deleted_total.load());
  Counter(out, "shiptwin_twin_faults_total",
          "Twins that faulted (non-finite state, integrator, overload).", twin_faults_total.load());
  Counter(out, "shiptwin_twin_overloads_total",
          "Twins faulted for asking more CPU than one twin may use (kMaxTwinCores).",
          twin_overloads_total.load());

  Header(out, "shiptwin_connections", "gauge", "Open client connections, by kind.");
  Sample(out, "shiptwin_connections", "kind=\"http\"",
         static_cast<double>(http_connections.load()));
  Sample(out, "shiptwin_connections", "kind=\"websocket\"",
         static_cast<double>(websocket_connections.load()));
  Header(out, "shiptwin_connections_total", "counter", "Client connections accepted, by kind.");
  Sample(out, "shiptwin_connections_total", "kind=\"http\"",
         static_cast<double>(http_connections_total.load()));
  Sample(out, "shiptwin_connections_total", "kind=\"websocket\"",
         static_cast<double>(websocket_connections_total.load()));
  Gauge(out, "shiptwin_stream_subscriptions", "Twin subscriptions over all stream connections.",
        static_cast<double>(f.subscriptions));

  Counter(out, "shiptwin_ticks_total", "Control ticks stepped, all twins.", ticks_total.load());
  Histogram(out, "shiptwin_tick_lateness_seconds",
            "How late each control tick ran after its absolute deadline.", tick_lateness.Read());
  Counter(out, "shiptwin_tick_overruns_total",
          "Times a twin was still behind its deadlines after the bounded catch-up.",
          tick_overruns_total.load());
  Counter(out, "shiptwin_ticks_skipped_total",
          "Control ticks given up because a twin fell too far behind real time.",
          ticks_skipped_total.load());
  Gauge(out, "shiptwin_real_time_factor_min",
        "Smallest measured simulated-seconds-per-wall-second over running twins.",
        f.real_time_factor_min);
  Gauge(out, "shiptwin_real_time_factor_mean",
        "Mean measured simulated-seconds-per-wall-second over running twins.",
        f.real_time_factor_mean);
  Counter(out, "shiptwin_telemetry_frames_total", "Telemetry frames produced, all twins.",
          telemetry_frames_total.load());
  Gauge(out, "shiptwin_history_frames", "Telemetry frames held in the history rings.",
        static_cast<double>(f.history_frames));
  Counter(out, "shiptwin_stream_frames_sent_total", "WebSocket messages written to clients.",
          frames_sent_total.load());
  Counter(out, "shiptwin_stream_frames_dropped_total",
          "Stream messages dropped because a client's bounded queue was full (newest wins).",
          frames_dropped_total.load());
  Counter(out, "shiptwin_events_total", "Twin events (setpoint, sea, controller, ...).",
          events_total.load());
  Counter(out, "shiptwin_forecasts_total", "Forecasts computed.", forecasts_total.load());
  Gauge(out, "shiptwin_forecasts_in_flight", "Forecasts queued or running.",
        static_cast<double>(forecasts_in_flight.load()));
  Counter(out, "shiptwin_jobs_total", "Polar jobs accepted.", jobs_total.load());
  Gauge(out, "shiptwin_jobs_active", "Polar jobs queued or running.",
        static_cast<double>(jobs_active.load()));
  Counter(out, "shiptwin_job_cells_total", "Polar cells computed.", job_cells_total.load());
  Header(out, "shiptwin_job_simulated_seconds_total", "counter",
         "Simulated seconds run by polar jobs (settling and statistics).");
  Sample(out, "shiptwin_job_simulated_seconds_total", "",
         static_cast<double>(job_simulated_ms_total.load()) * 1e-3);

  Gauge(out, "shiptwin_stream_queue_depth_max",
        "Messages queued for the slowest stream subscription right now (cap 64 per twin).",
        static_cast<double>(f.stream_queue_depth_max));
  Counter(out, "shiptwin_stream_stall_closes_total",
          "WebSocket connections closed with 1008 for not keeping up (--stall-timeout-s).",
          stream_stall_closes_total.load());
  Gauge(out, "shiptwin_sim_load",
        "Simulated load: sum of time_scale x control_hz x tick weight, RK4 ticks/s.", f.sim_load);
  Gauge(out, "shiptwin_sim_load_limit", "--max-sim-load, RK4 ticks/s (0 = none).",
        f.sim_load_limit);
  Header(out, "shiptwin_tick_cost_seconds", "gauge",
         "Measured cost of one control tick, by integrator (admission weights).");
  Sample(out, "shiptwin_tick_cost_seconds", "integrator=\"rk4\"", f.tick_cost_rk4_s);
  Sample(out, "shiptwin_tick_cost_seconds", "integrator=\"cvode\"", f.tick_cost_cvode_s);
  Gauge(out, "shiptwin_forecast_cpu_in_flight_seconds",
        "Estimated CPU seconds of the forecasts admitted and not yet answered.",
        static_cast<double>(forecast_cpu_in_flight_us.load()) * 1e-6);
  Gauge(out, "shiptwin_stream_replay_records",
        "History records copied for stream replays and not yet sent (bounded).",
        static_cast<double>(replay_records_held.load()));
  Counter(out, "shiptwin_stream_replay_records_refused_total",
          "Records a resume asked for beyond the replay budget, reported in its gap instead.",
          replay_records_refused_total.load());
  Counter(out, "shiptwin_forecasts_cancelled_total",
          "Forecasts stopped: client gone, or over the CPU budget.",
          forecasts_cancelled_total.load());
  Counter(out, "shiptwin_connections_rejected_total",
          "Connections answered 503 and closed because --max-connections were open.",
          connections_rejected_total.load());
  Counter(out, "shiptwin_rate_limited_total",
          "Requests answered 429 by the per-client rate limit (--rate-limit-rps).",
          rate_limited_total.load());
  Counter(out, "shiptwin_auth_refused_total",
          "Requests refused 401/403 for a missing or wrong key.", auth_refused_total.load());
  Counter(out, "shiptwin_origin_refused_total",
          "Requests refused 403 for an Origin that is not allowed.", origin_refused_total.load());
  Counter(out, "shiptwin_host_refused_total",
          "Requests refused 421 for a Host that is not on --allowed-hosts.",
          host_refused_total.load());
  Counter(out, "shiptwin_http_framing_refused_total",
          "Requests refused 400/501 and closed for their Transfer-Encoding (or Host count).",
          framing_refused_total.load());
  Gauge(out, "shiptwin_http_answer_bytes_queued",
        "Bytes of HTTP answers built and not yet written to their clients, all connections.",
        static_cast<double>(http_answer_bytes_queued.load()));
  Gauge(out, "shiptwin_http_answer_bytes_queued_connection_max",
        "The most bytes of one connection's unwritten answer seen since start.",
        static_cast<double>(http_answer_bytes_queued_max.load()));
  Gauge(out, "shiptwin_http_answer_bytes_budget",
        "--max-answer-bytes: answers beyond it while others are unwritten get 503.",
        static_cast<double>(http_answer_bytes_budget.load()));
  Counter(out, "shiptwin_http_answers_refused_total",
          "Answers replaced by 503 because the unwritten answers would exceed "
          "--max-answer-bytes.",
          http_answers_refused_total.load());
  Counter(out, "shiptwin_snapshots_total", "Snapshots written to --state-dir.",
          snapshots_total.load());
  Counter(out, "shiptwin_snapshot_failures_total", "Snapshots that could not be written.",
          snapshot_failures_total.load());
  Gauge(out, "shiptwin_snapshot_consecutive_failures",
        "Snapshots that failed in a row since the last good one (/readyz is 503 from 3).",
        static_cast<double>(snapshot_consecutive_failures.load()));
  Gauge(out, "shiptwin_snapshot_last_success_unix_seconds",
        "When the last good snapshot was taken (0 = none yet).",
        static_cast<double>(snapshot_last_unix_ns.load()) * 1e-9);
  Gauge(out, "shiptwin_snapshot_last_duration_seconds",
        "Time to copy, encode and write the last snapshot.", snapshot_last_duration_s.load());
  Gauge(out, "shiptwin_snapshot_last_bytes", "Size of the last snapshot file.",
        static_cast<double>(snapshot_last_bytes.load()));
  Gauge(out, "shiptwin_snapshot_last_twins", "Twins in the last snapshot.",
        static_cast<double>(snapshot_last_twins.load()));
  Counter(out, "shiptwin_twins_restored_total", "Twins restored from a snapshot at start.",
          twins_restored_total.load());
  Counter(out, "shiptwin_snapshot_restore_problems_total",
          "Snapshot records (or headers) reported and skipped at start.",
          snapshot_restore_problems_total.load());

  Header(out, "shiptwin_measurements_accepted_total", "counter",
         "Measurement items applied to measured twins, by the path they came by.");
  for (size_t i = 0; i < MeasurementCounters::kPaths; ++i) {
    Sample(out, "shiptwin_measurements_accepted_total",
           "path=\"" + std::string(kMeasurePathNames[i]) + "\"",
           static_cast<double>(measurements.accepted(i)));
  }
  Header(out, "shiptwin_measurements_rejected_total", "counter",
         "Measurement items (NMEA lines, Signal K updates) not applied, by reason.");
  for (const std::string& reason : measurements.reasons()) {
    Sample(out, "shiptwin_measurements_rejected_total",
           "reason=\"" + PrometheusLabelValue(reason) + "\"",
           static_cast<double>(measurements.rejected(reason)));
  }
  Histogram(out, "shiptwin_estimator_update_seconds",
            "CPU time of one estimator update (Twin::Measure: predict, update, advice).",
            estimator_update.Read());
  Histogram(out, "shiptwin_measurement_latency_seconds",
            "From a measurement batch's arrival at the server to each of its items applied.",
            measurement_latency.Read());
  Counter(out, "shiptwin_feed_dropped_total",
          "feed_from measurements dropped because a follower's inbox was full.",
          feed_dropped_total.load());
  Header(out, "shiptwin_measured_twins", "gauge", "Measured twins, by tracking status.");
  for (size_t i = 1; i < f.measured_by_tracking.size(); ++i) {
    Sample(out, "shiptwin_measured_twins",
           "tracking=\"" + std::string(core::kTrackingStatusNames[i]) + "\"",
           static_cast<double>(f.measured_by_tracking[i]));
  }

  Header(out, "shiptwin_http_requests_total", "counter",
         "HTTP requests, by method, route and code.");
  {
    std::lock_guard<std::mutex> lock(requests_mutex_);
    for (const auto& [key, count] : requests_) {
      const auto space = key.first.find(' ');
      std::string labels = "method=\"" + PrometheusLabelValue(key.first.substr(0, space)) +
                           "\",route=\"" + PrometheusLabelValue(key.first.substr(space + 1)) +
                           "\",code=\"" + std::to_string(key.second) + "\"";
      Sample(out, "shiptwin_http_requests_total", labels, static_cast<double>(count));
    }
  }
  Histogram(out, "shiptwin_http_request_duration_seconds",
            "Time from a complete request to its answer being handed to the socket.",
            http_request_duration.Read());
  return out;
}

}  // namespace shiptwin::server
