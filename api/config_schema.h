// The ONE table of every wire field of a twin configuration (docs/api.md "Twin
// view", `config`) and of the other request bodies, with JSON pointer, type, unit, range (and
// whether each bound is exclusive), enum values, default, description and whether the field may
// change while the twin runs (and by which route). The codecs validate through
// CheckField(); the OpenAPI document is generated from these tables; a unit test checks that
// the two agree with each other and with the contract.
//
// Object fields are listed too (type kObject); the keys allowed inside an object are exactly the
// table rows whose pointer is one level below it, so unknown keys are rejected from the table.
#pragma once

#include <cstdint>
#include <functional>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include <nlohmann/json.hpp>

#include "api/problem.h"
#include "core/measurement.h"
#include "core/twin_config.h"

namespace shiptwin::api {

enum class FieldType { kNumber, kInteger, kString, kBoolean, kEnum, kObject, kArray };

struct FieldSpec {
  std::string_view pointer;  // "/sea/hs_m" (relative to the body the table describes)
  FieldType type = FieldType::kNumber;
  std::string_view unit;      // "m", "s", "deg", "deg/s", "m/s", "Hz", "N", "" (none)
  std::optional<double> min;  // numbers / integers; for strings: minimum length
  bool min_exclusive = false;
  std::optional<double> max;  // numbers / integers; for strings: maximum length (code points)
  bool max_exclusive = false;
  std::vector<std::string_view> enum_values;  // kEnum
  std::string_view pattern;       // kString: ECMA-262 regex the value must match ("" = any)
  std::string_view default_json;  // JSON text of the default, "" when made by the server
  std::string_view default_note;  // prose for defaults that are not a literal ("the id", ...)
  std::string_view description;
  bool runtime_changeable = false;  // may change while running (and through which endpoint)
  std::string_view changed_by;      // "PUT /api/v1/twins/{id}/heading", "PATCH ...", ""
  bool required = false;            // required in its object (request bodies)
  // Twin configuration rows that belong to one source only ("measured": sensors, feed_from;
  // "simulated": vessel); "" = every twin. A body that gives such a field for the other source
  // is a 422 naming it, and the effective configuration of a twin leaves the other source's
  // fields out (SourceOfRow, FieldAppliesTo).
  std::string_view source_only;
};

// Twin configuration: POST/PUT body, scenario files, snapshots, the twin view's `config`.
// Derived from core::TwinConfig::Visit (core/fields.h) by the wire rule; plus id and name.
std::span<const FieldSpec> TwinConfigFields();

// Where each leaf row of TwinConfigFields() (other than id and name) lives in a
// core::TwinConfig, and its conversion: the one binding of every configuration field.
enum class LeafKind { kNumber, kDegrees, kInteger, kUnsigned, kEnum, kString, kBool };
struct ConfigLeaf {
  const FieldSpec* row = nullptr;
  LeafKind kind = LeafKind::kNumber;
  size_t offset = 0;               // of the member in core::TwinConfig
  std::optional<size_t> presence;  // of the bool that says the member is set (hs_m, t1_s)
  // The member's wire value (degrees where the row says deg; null when not present, and for an
  // empty string; a non-finite double stays one, which the writer prints as null).
  nlohmann::json Get(const core::TwinConfig& config) const;
  // Stores a value that passed CheckField(*row) (and sets the presence flag).
  void Set(core::TwinConfig& config, const nlohmann::json& value) const;
};
std::span<const ConfigLeaf> TwinConfigLeaves();  // in row order
const ConfigLeaf* FindLeaf(std::string_view pointer);
// One measurement item ({"t_s", "phi_deg", ...}: POST /twins/{id}/measurements, the stream's
// measure op, the CSV columns), derived from core::Measurement::Visit by the same wire rule:
// t_s required, every channel optional (absent = not measured), no defaults. The OpenAPI
// document's MeasurementItem (the parsers read items through api/measurements.h, from the same
// list; a test checks the two agree).
std::span<const FieldSpec> MeasurementItemFields();

// POST /twins/{id}/forecast body; `changes` has the RuntimeChange shape (RuntimeChangeFields).
std::span<const FieldSpec> ForecastFields();
// POST /twins/{id}/polar body (api/polar.h; arrays' items are checked by ParsePolarBody).
std::span<const FieldSpec> PolarFields();
// POST /twins/{id}/fork body: optional `id`, `name`, `changes`.
std::span<const FieldSpec> ForkFields();
// A runtime change ({"heading", "sea", "controller", "speed_mps"}); scenario events add `t_s`.
std::span<const FieldSpec> RuntimeChangeFields();
// A scenario file adds these to a twin configuration; each event = {"t_s"} + a runtime change.
std::span<const FieldSpec> ScenarioFields();
// One scenario event: {"t_s"} + the RuntimeChangeFields rows.
std::span<const FieldSpec> ScenarioEventFields();
// PATCH /twins/{id} (merge patch) fields.
std::span<const FieldSpec> PatchFields();

inline constexpr std::string_view kTwinIdPattern = "^[a-z0-9][a-z0-9-]{0,35}$";

// The wire name of a source ("simulated", "measured").
std::string_view SourceWire(core::TwinSource source);
// Whether a twin configuration row is a field of a twin of this source (source_only).
bool FieldAppliesTo(const FieldSpec& row, core::TwinSource source);

// The row of `pointer` in `table`, or nullptr.
const FieldSpec* FindField(std::span<const FieldSpec> table, std::string_view pointer);
// Rows one level below `object_pointer` ("" = the top level), in table order.
std::vector<const FieldSpec*> ChildFields(std::span<const FieldSpec> table,
                                          std::string_view object_pointer);

// Validates `value` against `spec` and records problems at `at` (the pointer in the actual body,
// which may carry a prefix): wrong JSON type -> TypeError; out of range, non-finite, non-integral
// integer, enum miss, pattern miss, too long -> ValueError. Returns true when valid.
bool CheckField(const FieldSpec& spec, const nlohmann::json& value, const std::string& at,
                ProblemCollector& problems);
// Records a ValueError for every key of `object` that `table` has no row for under
// `object_pointer`; `at` is the object's pointer in the body.
void CheckUnknownKeys(std::span<const FieldSpec> table, std::string_view object_pointer,
                      const nlohmann::json& object, const std::string& at,
                      ProblemCollector& problems);

// Called for every valid value present that the walk does not descend into: leaves, and
// objects / arrays without child rows (e.g. a forecast's `changes`, a scenario's `events`).
using FieldVisitor =
    std::function<void(const FieldSpec& spec, const nlohmann::json& value, const std::string& at)>;
// The table-driven walk every codec uses: checks `object` (at body pointer `at`) against the
// rows under `object_pointer` — unknown keys (except extra_keys), required members, types and
// ranges, recursing into objects that have child rows — and calls `visit` for each valid value.
// check_values = false checks the unknown keys of this level only.
void ValidateObject(std::span<const FieldSpec> table, std::string_view object_pointer,
                    const nlohmann::json& object, const std::string& at, ProblemCollector& problems,
                    const FieldVisitor& visit, std::span<const std::string_view> extra_keys = {},
                    bool check_values = true);

// Whether `value` matches `pattern` (a FieldSpec::pattern, ECMAScript, whole string) exactly as
// std::regex_match would: the table's id and name patterns by hand-written matchers, any other
// pattern through std::regex. Thread-safe; a pattern that does not compile matches nothing.
bool MatchesPattern(std::string_view pattern, std::string_view value);

// "[3, 10] m/s", "(0, 14] m", "one of paper, mss" — the range text used in messages and docs.
std::string RangeText(const FieldSpec& spec);
std::string_view FieldTypeName(FieldType type);  // "number", "integer", ... (JSON Schema names)

}  // namespace shiptwin::api
