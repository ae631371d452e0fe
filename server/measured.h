// The server's side of measured twins (docs/api.md "Measured twins"): applying a batch of
// parsed measurements to a twin under its shard lock (one event, items in order, twin-level
// rejects collected with the item's index and pointer), the ship-to-server clock offset that
// stamps untimed items (NMEA lines, Signal K updates without a timestamp), staleness, and the
// demo feed (`feed_from`: a measured twin following another twin's telemetry with sensor noise).
//
// Clock offset: offset = min over the last kClockOffsetWindowS of server time of (arrival Unix
// time - item ship time) over timed items (the minimum is the least-delayed item: network and
// queueing delays only add to the difference); 0 until a timed item has been seen. An untimed
// item arriving at Unix time a is stamped ship_t = a - offset - sensors.nmea_latency_s.
//
// Locks: FeedHub's mutex is always taken last (under a shard lock or none) and nothing else is
// taken while it is held.
#pragma once

#include <array>
#include <atomic>
#include <cstdint>
#include <deque>
#include <limits>
#include <mutex>
#include <random>
#include <span>
#include <string>
#include <string_view>
#include <unordered_map>
#include <vector>

#include "api/measurements.h"
#include "core/measurement.h"
#include "core/twin.h"

namespace shiptwin::server {

struct TwinEntry;
class ServerMetrics;

// How measurements reached a twin (the Prometheus `path` label).
enum class MeasurePath { kRest, kWs, kSignalK, kFeed };
inline constexpr std::string_view kMeasurePathNames[] = {"rest", "ws", "signalk", "feed"};

// Items one batch may hold on every path (the JSON body limit of the route, the WebSocket op).
inline constexpr size_t kMaxMeasurementBatch = 10000;
// How often a worker looks at a measured twin (staleness, its feed inbox).
inline constexpr int64_t kMeasuredCheckNs = 50'000'000;
inline constexpr double kClockOffsetWindowS = 60.0;

// The window minimum of (arrival - ship time) in kBuckets buckets of equal length:
// constant memory, the minimum over the last window (to one bucket's length).
class ClockOffset {
 public:
  static constexpr int kBuckets = 6;
  void Observe(double arrival_unix_s, double ship_t_s);
  bool known() const { return known_; }
  // The estimate (0 when no timed item has been seen).
  double offset_s() const;
  void Clear() { *this = ClockOffset{}; }

 private:
  struct Bucket {
    int64_t index = std::numeric_limits<int64_t>::min();
    double min = std::numeric_limits<double>::infinity();
  };
  std::array<Bucket, kBuckets> buckets_{};
  int64_t newest_ = std::numeric_limits<int64_t>::min();
  bool known_ = false;
};

// What the server keeps of a measured twin beside its core::Twin (in its TwinEntry).
struct MeasuredLink {
  ClockOffset clock;
  int64_t last_item_steady_ns = 0;  // the last applied item, or the twin's creation / restore
  int64_t last_item_unix_ns = 0;    // 0 = none applied since this server started
  bool stale = false;               // SetStale(true) was called and no item has come since
};

// One batch's outcome: the 202 / measure_ack body's figures.
struct MeasureOutcome {
  size_t accepted = 0;
  std::vector<api::MeasurementRejection> rejected;  // parser's and twin-level, by index
  size_t ignored = 0;  // the parser's: NMEA sentences and Signal K paths with no channel
  double t_s = 0;      // twin time after the batch
  core::TrackingStatus tracking = core::TrackingStatus::kNone;
};

// The ship time an untimed item arriving now is stamped with.
double StampShipTime(const MeasuredLink& link, const core::SensorConfig& sensors,
                     int64_t arrival_unix_ns);

// Applies `items` in order to the measured twin of `entry` (its shard lock held): each through
// Twin::Measure, a rejected one (out_of_order, duplicate) added to `out.rejected` with its index
// and pointer and counted; telemetry published when due, staleness cleared, the clock offset fed
// with the timed items (those whose t_s is not `stamp_t_s`, the time untimed items of this batch
// were stamped with; NaN: all are timed), the arrival -> applied latency and the estimator's
// update time observed. `out.rejected` should hold the parser's rejections already: they are
// counted here too and the list is sorted by index.
void ApplyMeasurements(TwinEntry& entry, std::span<const api::MeasurementItem> items,
                       MeasurePath path, double stamp_t_s, int64_t arrival_steady_ns,
                       ServerMetrics& metrics, MeasureOutcome& out);
inline constexpr double kAllTimed = std::numeric_limits<double>::quiet_NaN();

// Counts parser rejections of a batch that was refused as a whole (409) or that reached no twin.
void CountRejections(std::span<const api::MeasurementRejection> rejected, ServerMetrics& metrics);

// A measured twin's periodic check on its worker: applies its feed inbox and marks it stale after
// sensors.stale_after_s without an item (publishing a frame so clients see it).
class FeedHub;
void CheckMeasuredTwin(TwinEntry& entry, FeedHub* feeds, int64_t now_steady_ns,
                       ServerMetrics& metrics);

// The 202 answer and the stream's measure_ack.
std::string MeasureAckBody(const MeasureOutcome& outcome);
std::string MeasureAckMessage(const MeasureOutcome& outcome);

// feed_from: followers by source. A source's telemetry frame becomes one Measurement per
// follower (phi, p, r, psi, delta, fin force and speed of the source's state, ship time = the
// source's t_s) with white noise of the follower's sensor sigmas from a generator seeded by the
// follower's seed, queued in the follower's inbox (bounded: when the follower's worker falls that
// far behind, the oldest go first and are counted in shiptwin_feed_dropped_total).
class FeedHub {
 public:
  static constexpr size_t kInboxCapacity = 1000;
  // Registers `follower` (a measured twin) to follow `source`.
  void Follow(const std::string& follower, const std::string& source,
              const core::SensorConfig& sensors, uint64_t seed);
  // The twin is gone: as a follower it stops, as a source its followers go stale.
  void Forget(const std::string& id);
  // The source stopped producing frames (paused, faulted): its followers go stale.
  void SourceStopped(const std::string& source);
  void SetSensors(const std::string& follower, const core::SensorConfig& sensors);
  bool any() const { return followers_.load(std::memory_order_relaxed) > 0; }
  // A telemetry frame of `source` (its shard lock held).
  void Offer(const std::string& source, const core::TelemetrySample& sample);
  // The follower's queued measurements (moved out) and whether its source has stopped since.
  struct Inbox {
    std::vector<core::Measurement> items;
    int64_t oldest_steady_ns = 0;  // when the first of them was offered
    bool source_stopped = false;
    uint64_t dropped = 0;
  };
  bool Drain(const std::string& follower, Inbox& out);

 private:
  struct Follower {
    std::string source;
    core::SensorConfig sensors;
    std::mt19937_64 rng;
    std::deque<core::Measurement> inbox;
    int64_t oldest_steady_ns = 0;
    bool source_stopped = false;
    uint64_t dropped = 0;
    double t_base_s = 0;       // added to the source's t_s (grows when the source is reset)
    double last_t_s = -1e308;  // the last ship time offered
    double last_step_s = 0.1;  // between the last two
  };
  std::mutex mutex_;
  std::unordered_map<std::string, Follower> by_follower_;
  std::unordered_map<std::string, std::vector<std::string>> by_source_;
  std::atomic<size_t> followers_{0};
};

// The measurement of a source frame as a follower sees it (noise from `rng`).
core::Measurement FeedMeasurement(const core::TelemetrySample& sample,
                                  const core::SensorConfig& sensors, std::mt19937_64& rng);

}  // namespace shiptwin::server
