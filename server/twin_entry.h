// A hosted twin as the server holds it: the core engine's Twin (a copyable value), its identity,
// its pacing against absolute wall-clock deadlines, its telemetry history ring, its bounded event
// log and the stream subscriptions that receive its frames. Entries live contiguously in their
// shard (scheduler.h) and are touched only under that shard's lock.
//
// Pacing: tick n of a twin is due at anchor + n * period, period = 1 / (control_hz * time_scale)
// seconds of wall time (absolute deadlines, so rounding never accumulates into drift). The anchor
// is placed on one of kPacingPhases grids of that period, offset by (uid mod kPacingPhases) /
// kPacingPhases of a period: twins of one phase wake their worker together whenever they were
// created, and the phases spread a large fleet's ticks over the period instead of stepping every
// twin back to back at one instant (the last of N twins would be N x tick cost late).
#pragma once

#include <cstdint>
#include <limits>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "api/json_text.h"
#include "api/twin_codec.h"
#include "api/views.h"
#include "core/lazy_box.h"
#include "core/twin.h"
#include "server/history_ring.h"
#include "server/measured.h"
#include "server/prometheus.h"
#include "server/stream_sink.h"

namespace shiptwin::server {

inline constexpr size_t kEventLogCapacity = 1000;
// 20 phases: 1 ms apart at the default 50 Hz control rate.
inline constexpr uint64_t kPacingPhases = 20;

struct Subscription {
  std::shared_ptr<StreamSink> sink;
  double hz = 0;                 // requested rate; 0 = the twin's telemetry_hz
  uint64_t min_seq = 0;          // frames below it are not offered (after a resume replay)
  bool close_on_delete = false;  // the per-twin stream closes with 1000 after `deleted`
};

// Frames per delivered frame for a subscriber asking `hz` of a twin producing `telemetry_hz`:
// round(telemetry_hz / hz), at least 1 (a client at a lower rate sees regular strides).
uint64_t StreamStride(double telemetry_hz, double hz);

struct EventRecord {
  uint64_t event_id = 0;  // per twin, from 1
  SharedText json;        // the event message as streamed
};

// A twin's newest events, at most kEventLogCapacity (push_back drops the oldest), oldest first.
// A ring in a vector that grows with the log: a std::deque allocates ~600 bytes for its first
// element, and most twins hold one or two events (docs/performance.md, memory per twin).
class EventLog {
 public:
  size_t size() const { return size_; }
  bool empty() const { return size_ == 0; }
  const EventRecord& operator[](size_t i) const { return slots_[Slot(i)]; }
  const EventRecord& front() const { return (*this)[0]; }
  const EventRecord& back() const { return (*this)[size_ - 1]; }
  void push_back(EventRecord record);

  class const_iterator {
   public:
    using value_type = EventRecord;
    using difference_type = std::ptrdiff_t;
    const_iterator() = default;
    const_iterator(const EventLog* log, size_t i) : log_(log), i_(i) {}
    const EventRecord& operator*() const { return (*log_)[i_]; }
    const EventRecord* operator->() const { return &(*log_)[i_]; }
    const_iterator& operator++() {
      ++i_;
      return *this;
    }
    const_iterator operator++(int) {
      const_iterator before = *this;
      ++i_;
      return before;
    }
    bool operator==(const const_iterator& o) const { return i_ == o.i_; }

   private:
    const EventLog* log_ = nullptr;
    size_t i_ = 0;
  };
  const_iterator begin() const { return {this, 0}; }
  const_iterator end() const { return {this, size_}; }

 private:
  size_t Slot(size_t i) const {
    const size_t j = head_ + i;
    return j < slots_.size() ? j : j - slots_.size();
  }
  std::vector<EventRecord> slots_;
  size_t head_ = 0;  // the oldest record's slot
  size_t size_ = 0;
};

struct TwinEntry {
  TwinEntry(uint64_t uid, api::TwinIdentity identity, core::Twin twin, size_t history_capacity);

  uint64_t uid;
  api::TwinIdentity identity;  // id and name (the live configuration is twin.config())
  core::Twin twin;
  HistoryRing history;
  EventLog events;
  uint64_t events_emitted = 0;
  std::vector<Subscription> subscribers;

  // Pacing (steady clock, ns).
  int64_t anchor_ns = 0;
  uint64_t ticks_since_anchor = 0;
  double period_ns = 2e7;
  int64_t next_deadline_ns = 0;

  // Measured timing.
  int64_t rtf_mark_ns = 0;  // start of the current measurement window
  double rtf_mark_t_s = 0;
  double real_time_factor = 0;       // simulated s per wall s over the last completed window
  double lateness_window_max_s = 0;  // max tick lateness in the current window
  double tick_lateness_max_s = 0;    // ... in the last completed window
  double window_min_tick_ns = 0;     // the cheapest tick of the current window (0 = none yet)
  int overload_windows = 0;          // consecutive windows asking for more than its share
  double charged_load = 0;           // what the registry counts for it against --max-sim-load
  int64_t last_tick_wall_unix_ns = 0;

  // A measured twin's server-side state (clock offset, staleness), on the heap once written:
  // simulated twins never write it.
  core::LazyBox<MeasuredLink> measured;

  bool Runnable() const { return twin.state().status == core::TwinStatus::kRunning; }
};

// Hints the CPU to load what the entry's next tick reads first (no effect on results).
void PrefetchForStep(const TwinEntry& entry);

// Places the next tick on the twin's phase grid at or after `now_ns` for its current period
// and restarts the timing window. Call after creation, resume, reset or a time_scale change.
void Reanchor(TwinEntry& entry, int64_t now_ns);
// The wall-clock period of one control tick, ns.
double TickPeriodNs(const core::TwinConfig& config);
// anchor + ticks x period, saturated to [0, kNeverNs] (a period too long for the clock's range
// yields kNeverNs, never an overflow).
inline constexpr int64_t kNeverNs = std::numeric_limits<int64_t>::max();
int64_t DeadlineNs(int64_t anchor_ns, double ticks, double period_ns);

// Records a telemetry frame: history ring, and (only when someone listens) one serialisation
// per format its accepting subscribers want (JSON, binary: the sink's format), each shared by
// every subscriber in that format whose stride and resume point accept this seq. A twin without
// binary subscribers never encodes a binary frame, and vice versa.
// Returns the sample. `record` false: streams only, not the history (a status change without a
// new frame, whose seq the history already holds).
core::TelemetrySample PublishTelemetry(TwinEntry& entry, int64_t wall_unix_ns,
                                       ServerMetrics& metrics, bool record = true);

// Appends an event (kind + details) to the bounded log and sends it to every subscriber.
void EmitEvent(TwinEntry& entry, api::EventKind kind, const nlohmann::json& details,
               ServerMetrics& metrics);
// The same with the details object given as JSON text (the hot REST changes write it directly).
void EmitEventText(TwinEntry& entry, api::EventKind kind, std::string_view details_json,
                   ServerMetrics& metrics);

// What a twin view needs, copied from the entry under its shard lock (a core::Twin copy is
// ~0.1 us; the view itself costs tens of us), so the view is built after the lock is released
// and the simulation worker is not kept waiting by REST reads.
struct ViewCapture {
  api::TwinIdentity identity;
  core::Twin twin;
  double real_time_factor = 0;  // 0 unless running
  double tick_lateness_max_s = 0;
  // Measured twins: the server's clock offset estimate (NaN until a timed item came) and the age
  // of the last applied item (NaN when none has been applied since this server started).
  double clock_offset_s = std::numeric_limits<double>::quiet_NaN();
  double last_item_age_s = std::numeric_limits<double>::quiet_NaN();
};
ViewCapture CaptureView(const TwinEntry& entry);

// The twin view (api::AppendTwinViewJson) plus the server's measured timing, real_time_factor
// and tick_lateness_max_s, then the `extra` members (e.g. forked_from): GET /twins/{id}'s view.
void AppendTwinView(std::string& out, const ViewCapture& capture, bool include_state,
                    std::span<const api::JsonMember> extra = {});
std::string TwinViewText(const ViewCapture& capture, bool include_state,
                         std::span<const api::JsonMember> extra = {});
// The stream's hello for the twin: its view as GET answers it, without state. Built under the
// shard lock and queued there, so it precedes every frame a worker pushes afterwards.
std::string StreamHello(const TwinEntry& entry);

// Unix time now, ns, and the steady clock, ns.
int64_t WallNowNs();
int64_t SteadyNowNs();

}  // namespace shiptwin::server
