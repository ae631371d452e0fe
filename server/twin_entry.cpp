#include "server/twin_entry.h"

#include <algorithm>
#include <chrono>
#include <cmath>

#include "api/nmea.h"
#include "api/signalk.h"
#include "api/telemetry_binary.h"
#include "server/frame_pool.h"

namespace shiptwin::server {

int64_t WallNowNs() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(
             std::chrono::system_clock::now().time_since_epoch())
      .count();
}

int64_t SteadyNowNs() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(
             std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

uint64_t StreamStride(double telemetry_hz, double hz) {
  if (!(hz > 0) || hz >= telemetry_hz) return 1;
  const double s = std::round(telemetry_hz / hz);
  return s < 1 ? 1 : static_cast<uint64_t>(s);
}

void EventLog::push_back(EventRecord record) {
  if (size_ < slots_.size()) {
    slots_[Slot(size_++)] = std::move(record);
    return;
  }
  if (size_ == kEventLogCapacity) {  // full: the newest replaces the oldest
    slots_[head_] = std::move(record);
    head_ = head_ + 1 == slots_.size() ? 0 : head_ + 1;
    return;
  }
  // Grow (1, 2, 4, ... up to the capacity), the oldest first in the new storage.
  std::vector<EventRecord> grown(std::min(kEventLogCapacity, std::max<size_t>(1, 2 * size_)));
  for (size_t i = 0; i < size_; ++i) grown[i] = std::move(slots_[Slot(i)]);
  grown[size_] = std::move(record);
  slots_ = std::move(grown);
  head_ = 0;
  ++size_;
}

TwinEntry::TwinEntry(uint64_t uid_in, api::TwinIdentity identity_in, core::Twin twin_in,
                     size_t history_capacity)
    : uid(uid_in),
      identity(std::move(identity_in)),
      twin(std::move(twin_in)),
      history(history_capacity) {}

double TickPeriodNs(const core::TwinConfig& config) {
  return 1e9 / (config.control_hz * config.time_scale);
}

int64_t DeadlineNs(int64_t anchor_ns, double ticks, double period_ns) {
  // In double: 9.2e18 ns is beyond any product the API admits, but a bad value must saturate,
  // not wrap (an int64 overflow would put the deadline in the past and the worker would spin).
  const double t = static_cast<double>(anchor_ns) + ticks * period_ns;
  if (!(t < 9.0e18)) return kNeverNs;  // also NaN
  if (t <= 0) return 0;
  return static_cast<int64_t>(std::llround(t));
}

void PrefetchForStep(const TwinEntry& e) {
  __builtin_prefetch(&e.anchor_ns, 0, 3);  // the pacing fields (one line)
  __builtin_prefetch(&e.rtf_mark_ns, 0, 3);
  __builtin_prefetch(&e.history, 0, 3);  // the ring's indices and chunk table pointer
  e.twin.PrefetchForStep();
}

void Reanchor(TwinEntry& entry, int64_t now_ns) {
  entry.period_ns = TickPeriodNs(entry.twin.config());
  // The grid is (k + phase / kPacingPhases) * period from the steady clock's epoch; the first
  // tick is the next grid point.
  const double offset = static_cast<double>(entry.uid % kPacingPhases) /
                        static_cast<double>(kPacingPhases) * entry.period_ns;
  const double k = std::ceil((static_cast<double>(now_ns) - offset) / entry.period_ns);
  entry.anchor_ns = DeadlineNs(0, 1.0, k * entry.period_ns + offset);
  if (entry.anchor_ns < now_ns) entry.anchor_ns = now_ns;
  entry.ticks_since_anchor = 0;
  entry.next_deadline_ns = entry.anchor_ns;
  entry.rtf_mark_ns = now_ns;
  entry.rtf_mark_t_s = entry.twin.state().t_s;
  entry.lateness_window_max_s = 0;
  entry.window_min_tick_ns = 0;
  entry.overload_windows = 0;
}

core::TelemetrySample PublishTelemetry(TwinEntry& entry, int64_t wall_unix_ns,
                                       ServerMetrics& metrics, bool record) {
  const core::TelemetrySample sample = entry.twin.Telemetry();
  if (record) {
    entry.history.Push(sample, wall_unix_ns);
    metrics.telemetry_frames_total.fetch_add(1, std::memory_order_relaxed);
  }
  if (entry.subscribers.empty()) return sample;
  const double telemetry_hz = entry.twin.config().telemetry_hz;
  // At most one serialisation per format, made when the first subscriber wanting it is found.
  SharedText json_frame, binary_frame, signalk_frame, nmea_frame;
  for (const Subscription& s : entry.subscribers) {
    if (sample.seq < s.min_seq) continue;
    if (sample.seq % StreamStride(telemetry_hz, s.hz) != 0) continue;
    const api::StreamFormat format = s.sink->format();
    SharedText& frame = format == api::StreamFormat::kBinary    ? binary_frame
                        : format == api::StreamFormat::kSignalK ? signalk_frame
                        : format == api::StreamFormat::kNmea    ? nmea_frame
                                                                : json_frame;
    if (!frame) {  // in a recycled buffer (server/frame_pool.h)
      frame = FramePool::Shared().Make([&](std::string& out) {
        switch (format) {
          case api::StreamFormat::kBinary:
            api::AppendTelemetryFrameBinary(out, entry.identity.id, sample, wall_unix_ns);
            break;
          case api::StreamFormat::kSignalK:
            out = api::signalk::DeltaJson({entry.identity.id, entry.identity.name, sample,
                                           entry.twin.config(), wall_unix_ns});
            break;
          case api::StreamFormat::kNmea:
            out = api::NmeaSentenceSet(sample, wall_unix_ns);
            break;
          case api::StreamFormat::kJson:
            api::AppendTelemetryFrameJson(out, entry.identity.id, sample, wall_unix_ns);
            break;
        }
      });
    }
    s.sink->PushTelemetry(frame, entry.uid, sample.seq);
  }
  return sample;
}

void EmitEvent(TwinEntry& entry, api::EventKind kind, const nlohmann::json& details,
               ServerMetrics& metrics) {
  EmitEventText(entry, kind, details.is_object() ? api::JsonText(details) : std::string("{}"),
                metrics);
}

void EmitEventText(TwinEntry& entry, api::EventKind kind, std::string_view details_json,
                   ServerMetrics& metrics) {
  const core::TwinState& st = entry.twin.state();
  std::string text;
  text.reserve(160 + details_json.size());
  api::AppendEventJson(text, kind, entry.identity.id, st.t_s, st.seq, details_json,
                       ++entry.events_emitted, WallNowNs());
  auto shared = std::make_shared<const std::string>(std::move(text));
  entry.events.push_back({entry.events_emitted, shared});
  metrics.events_total.fetch_add(1, std::memory_order_relaxed);
  for (const Subscription& s : entry.subscribers) s.sink->PushControl(shared);
}

ViewCapture CaptureView(const TwinEntry& entry) {
  ViewCapture c{entry.identity, entry.twin, entry.Runnable() ? entry.real_time_factor : 0.0,
                entry.tick_lateness_max_s};
  if (entry.twin.measured()) {
    const MeasuredLink& link = entry.measured;
    if (link.clock.known()) c.clock_offset_s = link.clock.offset_s();
    if (link.last_item_unix_ns != 0) {
      c.last_item_age_s =
          std::max(0.0, static_cast<double>(WallNowNs() - link.last_item_unix_ns) * 1e-9);
    }
  }
  return c;
}

void AppendTwinView(std::string& out, const ViewCapture& capture, bool include_state,
                    std::span<const api::JsonMember> extra) {
  std::string rtf, lateness;
  api::AppendJsonNumber(rtf, capture.real_time_factor);
  api::AppendJsonNumber(lateness, capture.tick_lateness_max_s);
  std::vector<api::JsonMember> members{{"real_time_factor", rtf},
                                       {"tick_lateness_max_s", lateness}};
  // A measured twin's estimate comes with what the server knows of its feed (its clock):
  // AppendTwinViewJson writes it once.
  members.insert(members.end(), extra.begin(), extra.end());
  const api::EstimateClock clock{capture.clock_offset_s, capture.last_item_age_s};
  api::AppendTwinViewJson(out, capture.identity, capture.twin, include_state, members, &clock);
}

std::string TwinViewText(const ViewCapture& capture, bool include_state,
                         std::span<const api::JsonMember> extra) {
  std::string out;
  out.reserve(4096);
  AppendTwinView(out, capture, include_state, extra);
  return out;
}

std::string StreamHello(const TwinEntry& entry) {
  return api::HelloJson(WallNowNs(), TwinViewText(CaptureView(entry), false));
}

}  // namespace shiptwin::server
