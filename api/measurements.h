// Strict parsers of a ship's measurements into core::Measurement (docs/api.md "Measurements"):
// the JSON body {"items": [...]} and the items of the stream's `measure` op, text/csv, NMEA 0183
// text and Signal K deltas. Pure functions, no I/O, never throw.
//
// Item fields are derived from core::Measurement::Visit by the wire rule of docs/api.md
// "Conventions" (a field in rad or rad/s goes on the wire in degrees, `_rad` -> `_deg`,
// `_rad_s` -> `_deg_s`): t_s, phi_deg, p_deg_s, r_deg_s, psi_deg, delta_deg, fin_angle_deg,
// fin_force_n, speed_mps. Values outside the Visit range are rejected, never clamped.
//
// Two kinds of failure:
//  - a whole-body failure (not JSON, not an object, no items array, no t_s column, over the
//    limits) is a Problem (api/problem.h): 400 malformed / wrong type, 413 over a limit, 422 a
//    missing member, an unknown member or column;
//  - everything else is a rejection of one item (JSON, CSV row), one line (NMEA) or one value
//    (Signal K), with its index, a JSON Pointer, a reason from MeasurementRejectReason (names
//    usable as Prometheus label values) and a human detail; the rest of the body is used.
// A JSON or CSV item is all or nothing: an item with any problem is rejected as a whole, with
// one rejection naming its first problem. NMEA lines and Signal K values are separate
// readings: a bad one is rejected and the sample is made of the others.
#pragma once

#include <cstddef>
#include <cstdint>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include <nlohmann/json.hpp>

#include "api/problem.h"
#include "core/fields.h"
#include "core/measurement.h"

namespace shiptwin::api {

// Limits of one body (and of one stream message's items).
inline constexpr size_t kMaxMeasurementItems = 10'000;       // JSON items, CSV rows -> 413
inline constexpr size_t kMaxMeasurementBodyBytes = 1 << 20;  // JSON, CSV, NMEA bodies -> 413
inline constexpr size_t kMaxNmeaLineChars = 82;  // '$' or '!' to LF inclusive (NMEA 0183)
inline constexpr size_t kMaxNmeaLines = 10'000;  // lines of one NMEA body, blank ones too -> 413
inline constexpr size_t kMaxSignalKUpdates = 1'000;  // updates of one delta -> 413
inline constexpr size_t kMaxSignalKValues = 10'000;  // values of one delta, all updates

enum class MeasurementRejectReason : uint8_t {
  kNotAnObject,       // an item / update / value that is not a JSON object
  kUnknownField,      // an item member that is not a wire field
  kBadType,           // a value of the wrong JSON type (string, bool, array, ...)
  kNonFinite,         // nan, inf, a number beyond double's range (CSV)
  kOutOfRange,        // outside the field's range
  kMissingTime,       // no t_s
  kConflict,          // fin angle and fin force in one item
  kNoChannel,         // t_s and nothing else
  kMalformed,         // not a number (CSV cell), a bad NMEA frame or field
  kColumnCount,       // a CSV row with more or fewer cells than the header
  kBadChecksum,       // NMEA checksum does not match
  kMissingChecksum,   // NMEA line without `*hh`
  kLineTooLong,       // NMEA line over 82 characters including CR LF
  kUnknownSentence,   // NMEA sentence type not read and not known
  kInvalidStatus,     // NMEA status / mode V (data not valid)
  kDuplicateChannel,  // a channel given twice in one NMEA body / Signal K update
  kBadTimestamp,      // Signal K timestamp that is not YYYY-MM-DDTHH:MM:SS(.f)Z
  kCount
};
// The label value of each reason, indexed by its enumerator: "not_an_object", ...
std::span<const std::string_view> MeasurementRejectReasonNames();
std::string_view ToString(MeasurementRejectReason reason);

// One wire field of an item, derived from core::Measurement::Visit.
struct MeasurementField {
  std::string name;      // wire name ("phi_deg")
  core::FieldInfo info;  // the SI declaration (name "phi_rad", SI range)
  bool degrees = false;  // wire value in degrees (deg, deg/s)
  size_t offset = 0;     // of the double in core::Measurement
  double wire_min = 0;   // the range in wire units
  double wire_max = 0;
  double& Of(core::Measurement& m) const;
  double Of(const core::Measurement& m) const;
};
std::span<const MeasurementField> MeasurementFields();  // Visit order; t_s first
// The field of `wire_name`, or nullptr.
const MeasurementField* FindMeasurementField(std::string_view wire_name);

struct MeasurementItem {
  core::Measurement m;
  size_t index = 0;     // item / row / update index (NMEA: 0)
  std::string pointer;  // "/items/3", "/3", "/updates/0", "" (NMEA)
};

struct MeasurementRejection {
  size_t index = 0;     // item, CSV data row (0 = the row after the header), NMEA line, update
  std::string pointer;  // "/items/3/phi_deg", "/3/phi_deg", "/4/1", "/updates/0/values/2/value"
  std::string reason;   // ToString(code)
  std::string detail;   // for people
  MeasurementRejectReason code = MeasurementRejectReason::kMalformed;
};

struct ParsedMeasurements {
  std::vector<MeasurementItem> items;  // in body order
  std::vector<MeasurementRejection> rejected;
  // NMEA: known sentences with no estimator channel (RMC, GGA, VTG, ...), XDR without a roll
  // reading, and a heading given again with the same value by the other sentence (HDT / THS).
  // Signal K: values of paths that are not read, and null values.
  size_t ignored = 0;
  std::string context;  // Signal K: the delta's context ("vessels.self" when absent)
};

// application/json {"items": [...]}: nothing else at the top level.
Result<ParsedMeasurements> ParseMeasurementsJson(std::string_view body);
// The items array of a parsed document at `pointer_prefix` (the stream op's "/items"): the same
// item rules; a non-array is a 400, more than kMaxMeasurementItems a 413.
Result<ParsedMeasurements> ParseMeasurementItems(const nlohmann::json& items,
                                                 std::string_view pointer_prefix);
// text/csv: a header row of wire names (any subset containing t_s, any order; an unknown or
// repeated column is a 422), then rows of numbers; an empty cell is absent; LF or CR LF; blank
// lines skipped; spaces around a cell ignored; quoted cells are not supported (a quoted cell is
// malformed). Rejection pointers are /<data row>/<column name> (/<data row> for the row).
Result<ParsedMeasurements> ParseMeasurementsCsv(std::string_view body);
// text/plain NMEA 0183: one body = one sample at `stamp_t_s` (ship time). Rejection index = the
// line (0-based), pointer /<line> or /<line>/<field number> (the address field is 0).
Result<ParsedMeasurements> ParseMeasurementsNmea(std::string_view body, double stamp_t_s);
// A Signal K delta {"context"?, "updates": [{"timestamp"?, "$source"?, "source"?, "values":
// [{"path", "value"}]}]}: one item per update with at least one channel, at the update's
// timestamp (Unix seconds) or `stamp_t_s` without one.
Result<ParsedMeasurements> ParseSignalKMeasurements(const nlohmann::json& delta, double stamp_t_s);

// The Signal K paths read, and what each gives (docs/api.md "Measurements").
struct SignalKMeasurementPath {
  std::string_view path;
  std::string_view channel;  // the wire field it sets ("phi_deg"; attitude: its roll)
  double sign = 1;           // channel = sign x value (steering.rudderAngle: -1)
};
std::span<const SignalKMeasurementPath> SignalKMeasurementPaths();

// RFC 3339 UTC in the strict form YYYY-MM-DDTHH:MM:SS(.f{1,9})?Z (the form api/signalk.cpp
// writes): Unix seconds, or NaN when `text` is not of that form or not a real date and time.
double ParseUtcTimestamp(std::string_view text);

}  // namespace shiptwin::api
