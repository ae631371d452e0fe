// Response and stream views (docs/api.md "REST", "WebSocket", "Twin view"): telemetry
// frames (JSON and CSV), metrics blocks, the twin view, events, hello, gap and error messages.
// Degrees where field names say _deg. Telemetry frames are the hot path: a hand-written writer
// with std::to_chars shortest round-trip doubles (non-finite values as null), no nlohmann.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <span>
#include <string>
#include <string_view>

#include <nlohmann/json.hpp>

#include "api/json_text.h"
#include "api/problem.h"
#include "api/twin_codec.h"
#include "core/metrics.h"
#include "core/twin.h"

namespace shiptwin::api {

inline constexpr std::string_view kSchemaVersion = "1";

// The telemetry field names of a frame, in order (after "type"): twin, seq, t_s, phi_deg, ...,
// status, tick_wall_unix_ns. CSV columns are the same names.
std::span<const std::string_view> TelemetryFieldNames();
// The numeric telemetry fields (every field but twin, seq, status and tick_wall_unix_ns), in
// frame order, and one sample's values of them in wire units (degrees in _deg fields; NaN/inf
// kept as they are): the JSON frame's numbers and the binary frame's float64 values
// (telemetry_binary.h).
inline constexpr size_t kTelemetryNumericFieldCount = 20;
std::span<const std::string_view> TelemetryNumericFieldNames();
std::array<double, kTelemetryNumericFieldCount> TelemetryNumericValues(
    const core::TelemetrySample& sample);

// {"type":"telemetry","twin":..., ...every telemetry field...}. tick_wall_unix_ns: the wall
// time of the tick that produced the frame.
std::string TelemetryFrameJson(std::string_view twin_id, const core::TelemetrySample& sample,
                               int64_t tick_wall_unix_ns);
void AppendTelemetryFrameJson(std::string& out, std::string_view twin_id,
                              const core::TelemetrySample& sample, int64_t tick_wall_unix_ns);
// The latest telemetry fields as an object (the twin view's `state`: no type, twin or wall time).
nlohmann::json TelemetryStateJson(const core::TelemetrySample& sample);

// "twin,seq,t_s,...\n" and one row per sample (RFC 4180, numbers in shortest round-trip form).
std::string TelemetryCsvHeader();
void AppendTelemetryCsvRow(std::string& out, std::string_view twin_id,
                           const core::TelemetrySample& sample, int64_t tick_wall_unix_ns);

// Shortest round-trip decimal of a double (std::to_chars); "null" for NaN/inf in JSON writers.
void AppendDouble(std::string& out, double value);

// The contract's metric names, in order.
std::span<const std::string_view> MetricNames();
nlohmann::json MetricsBlockJson(const core::MetricsBlock& block);
// {"since_reset": {...}, "window": {...}}
nlohmann::json MetricsJson(const core::MetricsReport& report);

// Effective actuator limits in wire units (dashboard request): rudder_max_deg,
// rudder_rate_deg_s, fin_force_max_n, fin_force_rate_n_s (the fin limits scale with speed).
nlohmann::json LimitsJson(const core::Twin& twin);

// {"id","name","status","fault_reason","t_s","seq","config","state"?,"metrics","limits",
//  "sea_effective": {hs_m, t1_s, omega0_rad_s, wave_rudder_sigma_deg, wave_fin_sigma_n, note}}.
// `config` is the twin's current effective configuration with the identity's id and name.
nlohmann::json TwinViewJson(const TwinSpec& identity, const core::Twin& twin, bool include_state);
// TwinViewJson(identity, twin, include_state) with the `extra` members set on it, written as
// text: the bytes dump(-1, ' ', false, error_handler_t::replace) prints for that document
// (members in key order, the extra ones merged in; an extra with a view member's key replaces
// it, the last of equal keys counts), without building it. Each extra value is JSON text, e.g.
// from AppendJsonNumber (json_text.h) for a double.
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
// {"type":"event","kind","twin","t_s","seq","details":{...}}
nlohmann::json EventJson(EventKind kind, std::string_view twin_id, double t_s, uint64_t seq,
                         const nlohmann::json& details = nlohmann::json::object());
// EventJson(kind, twin_id, t_s, seq, details) with the log's "event_id" and "wall_unix_ns"
// members set, written as text (json_text.h) without building it; `details_json` is the details
// object as JSON text.
void AppendEventJson(std::string& out, EventKind kind, std::string_view twin_id, double t_s,
                     uint64_t seq, std::string_view details_json, uint64_t event_id,
                     int64_t wall_unix_ns);

// Stream messages: hello (twin view without state), gap, error (a problem body), pong.
nlohmann::json HelloJson(const TwinSpec& identity, const core::Twin& twin,
                         int64_t server_time_unix_ns);
// {"type":"hello","schema_version","server_time_unix_ns"} for the fleet stream.
nlohmann::json FleetHelloJson(int64_t server_time_unix_ns);
// {"type":"gap","twin","from_seq","to_seq"}
nlohmann::json GapJson(std::string_view twin_id, uint64_t from_seq, uint64_t to_seq);
// {"type":"error","problem":{...problem details...}} (nested: the problem has its own "type").
nlohmann::json ErrorMessageJson(const Problem& problem);
nlohmann::json PongJson(int64_t server_time_unix_ns);

// Forecast answer: {"horizon_s", "t_s", "seq", "status", "fault_reason", "metrics", "state",
// "trajectory"?: [state objects]}.
nlohmann::json ForecastJson(double horizon_s, const core::Twin& predicted,
                            std::span<const core::TelemetrySample> trajectory,
                            bool include_trajectory);

}  // namespace shiptwin::api
