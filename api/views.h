// Response and stream views (docs/api.md "REST", "WebSocket", "Twin view"): telemetry
// frames (JSON and CSV), metrics blocks, the twin view, events, hello, gap, error and pong
// messages, forecast answers. One writer per view, straight to JSON text (json_text.h: one
// number format, one string escaper). The telemetry and metric fields are derived from the
// core field lists (core::TelemetrySample::Visit, core::MetricsBlock::Visit) by the unit rule of
// docs/api.md "Conventions": a field whose SI unit is rad or rad/s goes on the wire in degrees,
// its name's `_rad` / `_rad_s` suffix becoming `_deg` / `_deg_s`.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <span>
#include <string>
#include <string_view>
#include <type_traits>

#include "api/json_text.h"
#include "api/problem.h"
#include "api/twin_codec.h"
#include "core/metrics.h"
#include "core/twin.h"

namespace shiptwin::api {

inline constexpr std::string_view kSchemaVersion = "1";

// One field of a core list as the wire has it.
struct WireField {
  std::string name;  // the wire name (degrees: _deg, _deg_s)
  std::string key;   // ,"name": as written after another member
  std::string_view description;
  std::string_view unit;  // the wire unit: "deg", "deg/s" where the SI unit is rad, rad/s
  bool degrees = false;
};
// TelemetrySample's fields (seq, t_s, phi_deg, ..., status) and MetricsBlock's, in list order.
std::span<const WireField> TelemetrySampleFields();
std::span<const WireField> MetricFields();

// The telemetry field names of a frame, in order (after "type"): twin, then the sample's fields,
// then tick_wall_unix_ns. CSV columns are the same names.
std::span<const std::string_view> TelemetryFieldNames();
// The numeric (double) telemetry fields, in frame order, and one sample's values of them in wire
// units (degrees in _deg fields; NaN/inf kept as they are).
inline constexpr size_t kTelemetryNumericFieldCount = [] {
  core::TelemetrySample s;
  size_t n = 0;
  core::TelemetrySample::Visit(s, [&n](auto& m, const core::FieldInfo&) {
    n += std::is_same_v<std::remove_cvref_t<decltype(m)>, double>;
  });
  return n;
}();
std::span<const std::string_view> TelemetryNumericFieldNames();
std::array<double, kTelemetryNumericFieldCount> TelemetryNumericValues(
    const core::TelemetrySample& sample);

// {"type":"telemetry","twin":..., ...every telemetry field...}. tick_wall_unix_ns: the wall
// time of the tick that produced the frame.
std::string TelemetryFrameJson(std::string_view twin_id, const core::TelemetrySample& sample,
                               int64_t tick_wall_unix_ns);
void AppendTelemetryFrameJson(std::string& out, std::string_view twin_id,
                              const core::TelemetrySample& sample, int64_t tick_wall_unix_ns);
// The sample's fields as an object (the twin view's `state`: no type, twin or wall time).
void AppendTelemetryStateJson(std::string& out, const core::TelemetrySample& sample);

// "twin,seq,t_s,...\n" and one row per sample (RFC 4180; numbers in the shortest round-trip
// form, nan / inf as std::to_chars writes them). The server's CSV and shiptwin-sim's.
std::string TelemetryCsvHeader();
void AppendTelemetryCsvRow(std::string& out, std::string_view twin_id,
                           const core::TelemetrySample& sample, int64_t tick_wall_unix_ns);

// The contract's metric names, in order.
std::span<const std::string_view> MetricNames();
// {"since_reset": {...}, "window": {...}, ...extra}
void AppendMetricsJson(std::string& out, const core::MetricsReport& report,
                       std::span<const JsonMember> extra = {});

// {"id","name","status","fault_reason","t_s","seq","config","state"?,"metrics","limits",
//  "sea_effective", ...extra}: `config` is the twin's current effective configuration with the
// identity's id and name; `limits` the effective actuator limits in wire units; `sea_effective`
// the sea in use. `extra` members (each value JSON text, keys not the view's) come last.
void AppendTwinViewJson(std::string& out, const TwinSpec& identity, const core::Twin& twin,
                        bool include_state, std::span<const JsonMember> extra = {});
std::string TwinViewText(const TwinSpec& identity, const core::Twin& twin, bool include_state,
                         std::span<const JsonMember> extra = {});
const char* StatusWire(core::TwinStatus status);  // "running" | "paused" | "faulted"

enum class EventKind {
  kSetpointChanged,
  kSeaChanged,
  kControllerChanged,
  kPaused,
  kResumed,
  kReset,
  kFaulted,
  kDeleted,
  kRestored,
};
const char* ToWire(EventKind kind);
std::span<const EventKind> AllEventKinds();
// {"type":"event","kind","twin","t_s","seq","details","event_id","wall_unix_ns"};
// `details_json` is the details object as JSON text.
void AppendEventJson(std::string& out, EventKind kind, std::string_view twin_id, double t_s,
                     uint64_t seq, std::string_view details_json, uint64_t event_id,
                     int64_t wall_unix_ns);

// Stream messages. hello: {"type","schema_version","server_time_unix_ns","twin"?} with the twin
// view (JSON text) of GET /twins/{id} without state; the fleet stream's first hello has none.
std::string HelloJson(int64_t server_time_unix_ns, std::string_view twin_view_json = {});
// {"type":"gap","twin","from_seq","to_seq"}
std::string GapJson(std::string_view twin_id, uint64_t from_seq, uint64_t to_seq);
// {"type":"error","problem":{...problem details...}} (nested: the problem has its own "type").
std::string ErrorMessageJson(const Problem& problem);
std::string PongJson(int64_t server_time_unix_ns);

// Forecast answer: {"horizon_s", "t_s", "seq", "status", "fault_reason", "config", "metrics",
// "state", "trajectory"?: [state objects], ...extra}.
void AppendForecastJson(std::string& out, double horizon_s, const core::Twin& predicted,
                        std::span<const core::TelemetrySample> trajectory, bool include_trajectory,
                        std::span<const JsonMember> extra = {});

}  // namespace shiptwin::api
