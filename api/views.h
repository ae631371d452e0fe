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
#include <limits>
#include <span>
#include <string>
#include <string_view>
#include <type_traits>

#include "api/json_text.h"
#include "api/problem.h"
#include "api/twin_codec.h"
#include "core/estimator.h"
#include "core/metrics.h"
#include "core/twin.h"
#include "core/waves.h"

namespace shiptwin::api {

inline constexpr std::string_view kSchemaVersion = "1";

// One field of a core list as the wire has it.
struct WireField {
  std::string name;  // the wire name (degrees: _deg, _deg_s)
  std::string key;   // ,"name": as written after another member
  std::string_view description;
  std::string_view unit;  // the wire unit: "deg", "deg/s" where the SI unit is rad, rad/s
  bool degrees = false;
  bool integer = false;                          // an integer member (seq, nis_dof)
  std::span<const std::string_view> enum_names;  // an enum member (status, tracking)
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
// A measured twin's view adds "estimate" (AppendEstimateJson) after sea_effective, with the
// server's `clock`.
struct EstimateClock;
void AppendTwinViewJson(std::string& out, const TwinIdentity& identity, const core::Twin& twin,
                        bool include_state, std::span<const JsonMember> extra = {},
                        const EstimateClock* clock = nullptr);
std::string TwinViewText(const TwinIdentity& identity, const core::Twin& twin, bool include_state,
                         std::span<const JsonMember> extra = {},
                         const EstimateClock* clock = nullptr);
const char* StatusWire(core::TwinStatus status);  // "running" | "paused" | "faulted"

// What the server knows of a measured twin's feed and core does not (it has no clock).
struct EstimateClock {
  // Server arrival Unix time minus the item's ship time, the minimum over recent items (null
  // until a timed item arrived).
  double clock_offset_s = std::numeric_limits<double>::quiet_NaN();
  // Server seconds since the last applied item (null before the first).
  double last_item_age_s = std::numeric_limits<double>::quiet_NaN();
};
// The standard deviations of the estimate in `estimate.sd`, in wire units: the plant (v_mps,
// p_deg_s, r_deg_s, phi_deg, psi_deg), the actuators (delta_deg, fin_force_n) and the wave
// inputs (w_rudder_deg, w_fin_n; the fin force's residual where the fin force is not measured).
std::span<const std::string_view> EstimateSdNames();
// A measured twin's `estimate` object: {"tracking", "nis", "nis_dof", "nis_inside", "updates",
// "gated", "resets", "origin_s" (ship time of t_s = 0; null before the first item),
// "clock_offset_s", "last_item_age_s", "sd": {...}} (sd members null before the first item).
// `waves` is the assumed sea's filter (its gains turn the wave states into wave inputs).
// `sea`, when not empty, is the "sea" member's JSON (AppendEstimateSeaJson).
void AppendEstimateJson(std::string& out, const core::EstimatorState& estimate, double origin_s,
                        const core::WaveFilterParams& waves, const EstimateClock& clock,
                        std::string_view sea = {});
// A measured twin's `estimate.sea` when its sea is estimated (nothing otherwise; docs/api.md
// "Sea estimation"): the wave filter's omega0 and gains with standard deviations, whether the
// rudder channel's gain is observable (core::kObservableSdFraction), the roll mode, the prior,
// and the sea as Hs and T1 with every branch of core::InvertSea and the chosen one.
void AppendEstimateSeaJson(std::string& out, const core::Twin& twin);
// The numbers of `estimate.sea`, listed once for the writer above and the OpenAPI document's
// SeaEstimate (api/openapi.cpp): the top level's (before `rudder_observable`), `roll_mode`'s
// (after `estimated`) and `steady`'s, each with its name, description and value (NaN prints
// null: before the first item every estimate is null).
struct SeaEstimateInput {
  const core::SeaReading& reading;
  bool known = false;           // the estimate has started (an item arrived)
  bool roll_estimated = false;  // sea_estimation.roll_mode
  core::RollMode mode;          // of the reading's scales
};
struct SeaEstimateNumber {
  std::string_view name;
  std::string_view description;
  double (*value)(const SeaEstimateInput& in);
};
std::span<const SeaEstimateNumber> SeaEstimateNumbers();
std::span<const SeaEstimateNumber> SeaEstimateRollNumbers();
std::span<const SeaEstimateNumber> SeaEstimateSteadyNumbers();

// The answer to a batch of measurements: the 202 body of POST /twins/{id}/measurements
// {"accepted", "rejected": [{"index", "pointer", "reason", "detail"}], "ignored", "t_s",
// "tracking"}, and with `message` the stream's {"type": "measure_ack", ...the same}
// (the OpenAPI document requires all but `ignored`).
// `rejected` is any range of items with index, pointer, reason and detail members (the
// parsers' MeasurementRejection, api/measurements.h, with the twin's own rejections).
void AppendMeasureRejectionJson(std::string& out, size_t index, std::string_view pointer,
                                std::string_view reason, std::string_view detail);
void AppendMeasureAckTail(std::string& out, size_t ignored, double t_s,
                          core::TrackingStatus tracking);
template <class Rejections>
void AppendMeasureAckJson(std::string& out, size_t accepted, const Rejections& rejected,
                          size_t ignored, double t_s, core::TrackingStatus tracking, bool message) {
  out += message ? "{\"type\":\"measure_ack\",\"accepted\":" : "{\"accepted\":";
  AppendJsonInteger(out, accepted);
  out += ",\"rejected\":[";
  bool first = true;
  for (const auto& r : rejected) {
    if (!first) out.push_back(',');
    first = false;
    AppendMeasureRejectionJson(out, r.index, r.pointer, r.reason, r.detail);
  }
  out.push_back(']');
  AppendMeasureAckTail(out, ignored, t_s, tracking);
}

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

// One metrics block ({"rms_roll_deg", ...}, wire units): a forecast's `horizon`.
void AppendMetricsBlockJson(std::string& out, const core::MetricsBlock& block);
// A forecast's `ensemble`: {"n", "seeds": [...], "metrics": {<every metric name>: {"mean", "sd",
// "p10", "p90"}}}: each metric's core::Describe over the members' blocks, the values taken in
// wire units (degrees where the name says deg).
void AppendEnsembleJson(std::string& out, std::span<const uint64_t> seeds,
                        std::span<const core::MetricsBlock> members);

}  // namespace shiptwin::api
