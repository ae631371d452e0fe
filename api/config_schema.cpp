#include "api/config_schema.h"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstring>
#include <deque>
#include <regex>
#include <stdexcept>
#include <string>
#include <type_traits>
#include <utility>

#include "api/json_body.h"
#include "api/units.h"
#include "core/twin_config.h"

namespace shiptwin::api {

using nlohmann::json;

namespace {

// Small builders so that each row of the table reads as one line of the contract.
struct Row {
  FieldSpec s;
  Row& Unit(std::string_view u) {
    s.unit = u;
    return *this;
  }
  Row& Min(double v, bool exclusive = false) {
    s.min = v;
    s.min_exclusive = exclusive;
    return *this;
  }
  Row& Max(double v, bool exclusive = false) {
    s.max = v;
    s.max_exclusive = exclusive;
    return *this;
  }
  Row& Default(std::string_view j) {
    s.default_json = j;
    return *this;
  }
  Row& Note(std::string_view n) {
    s.default_note = n;
    return *this;
  }
  Row& Runtime(std::string_view by) {
    s.runtime_changeable = true;
    s.changed_by = by;
    return *this;
  }
  Row& Required() {
    s.required = true;
    return *this;
  }
  Row& Pattern(std::string_view p) {
    s.pattern = p;
    return *this;
  }
  Row& Enum(std::vector<std::string_view> values) {
    s.enum_values = std::move(values);
    return *this;
  }
  operator FieldSpec() const { return s; }  // NOLINT
};
Row Field(std::string_view pointer, FieldType type, std::string_view description) {
  Row r;
  r.s.pointer = pointer;
  r.s.type = type;
  r.s.description = description;
  return r;
}
constexpr FieldType kNum = FieldType::kNumber;
constexpr FieldType kInt = FieldType::kInteger;
constexpr FieldType kStr = FieldType::kString;
constexpr FieldType kBool = FieldType::kBoolean;
constexpr FieldType kEnumT = FieldType::kEnum;
constexpr FieldType kObj = FieldType::kObject;
constexpr FieldType kArr = FieldType::kArray;

constexpr std::string_view kIdPattern = kTwinIdPattern;
// Names are free text without control characters (C0 and DEL), which have no place in a display
// name and would let a name forge lines in logs or terminals.
constexpr std::string_view kNamePattern = R"(^[^\u0000-\u001f\u007f]*$)";
constexpr std::string_view kHeading = "PUT /api/v1/twins/{id}/heading";
constexpr std::string_view kSea = "PUT /api/v1/twins/{id}/sea-state";
constexpr std::string_view kController = "PUT /api/v1/twins/{id}/controller";
constexpr std::string_view kPatch = "PATCH /api/v1/twins/{id}";

// The twin configuration's rows, derived from core::TwinConfig::Visit by the wire rule
// (docs/api.md "Conventions"): one row per object and leaf, pointer = the path of member names,
// except that a field whose SI unit is rad or rad/s goes on the wire in degrees (deg, deg/s) with
// its name's `_rad` / `_rad_s` suffix turned into `_deg` / `_deg_s` and its range and default
// converted by WireDegrees. The default is the default-constructed struct's value. Runtime
// changes go through the object's route (heading, sea, controller) or, for top-level fields,
// PATCH. The identity rows (id, name) are the API's own.
struct ConfigTable {
  std::vector<FieldSpec> rows;
  std::vector<ConfigLeaf> leaves;
  std::deque<std::string> text;  // the derived pointers and defaults the rows point into
};

std::string_view RouteOf(std::string_view top) {
  if (top == "heading") return kHeading;
  if (top == "sea") return kSea;
  if (top == "controller") return kController;
  return kPatch;
}

// The fields of one source only: a measured twin's sensors and feed, a simulated twin's
// plant (vessel.scale). Rows at or below these pointers carry the source's name.
std::string_view SourceOnly(std::string_view pointer) {
  static constexpr std::pair<std::string_view, std::string_view> kOnly[] = {
      {"/sensors", "measured"},
      {"/feed_from", "measured"},
      {"/sea_estimation", "measured"},
      {"/vessel", "simulated"}};
  for (const auto& [top, source] : kOnly) {
    if (pointer == top || (pointer.starts_with(top) && pointer.substr(top.size()).starts_with("/")))
      return source;
  }
  return {};
}

struct TableBuilder {
  ConfigTable& table;
  const char* base;  // the default configuration being visited
  std::string prefix;
  std::string_view changed_by;

  std::string_view Keep(std::string s) { return table.text.emplace_back(std::move(s)); }

  template <class F>
  void Object(const core::FieldInfo& f, F&& members) {
    const std::string saved = prefix;
    const std::string_view saved_route = changed_by;
    if (prefix.empty()) changed_by = f.runtime ? RouteOf(f.name) : std::string_view{};
    prefix += "/" + std::string(f.name);
    FieldSpec row = Field(Keep(prefix), kObj, f.description);
    row.source_only = SourceOnly(row.pointer);
    if (f.runtime) {
      row.runtime_changeable = true;
      row.changed_by = changed_by;
    }
    table.rows.push_back(row);
    members(*this);
    prefix = saved;
    changed_by = saved_route;
  }
  template <class F>
  void Group(const core::FieldInfo& f, F&& members) {
    Object(f, members);
  }
  template <class T>
  void operator()(const T& member, const core::FieldInfo& f) {
    if constexpr (core::HasFields<T>) {
      Object(f, [&](auto& self) { T::Visit(member, self); });
    } else {
      Leaf(member, f, nullptr);
    }
  }
  template <class T>
  void operator()(const T& member, const core::FieldInfo& f, const bool& present) {
    Leaf(member, f, &present);
  }

  template <class T>
  void Leaf(const T& member, const core::FieldInfo& f, const bool* present) {
    ConfigLeaf leaf;
    leaf.offset = static_cast<size_t>(reinterpret_cast<const char*>(&member) - base);
    if (present) leaf.presence = static_cast<size_t>(reinterpret_cast<const char*>(present) - base);
    FieldSpec row;
    const bool degrees = f.unit == "rad" || f.unit == "rad/s";
    if constexpr (std::is_enum_v<T>) {
      static_assert(std::is_same_v<std::underlying_type_t<T>, int>);
      leaf.kind = LeafKind::kEnum;
      row.type = kEnumT;
      row.enum_values.assign(f.enum_names.begin(), f.enum_names.end());
      row.default_json = Keep("\"" + std::string(f.enum_names[static_cast<size_t>(member)]) + "\"");
    } else if constexpr (std::is_same_v<T, double>) {
      leaf.kind = degrees ? LeafKind::kDegrees : LeafKind::kNumber;
      row.type = kNum;
      char buf[40];
      const auto end = std::to_chars(buf, buf + sizeof buf, degrees ? WireDegrees(member) : member);
      row.default_json = Keep(std::string(buf, end.ptr));
    } else if constexpr (std::is_same_v<T, std::string>) {
      // The configuration's string leaves name twins on this server (feed_from): a twin id,
      // validated like every id; "" (the initialiser) is "none" and is left out of the
      // effective configuration.
      leaf.kind = LeafKind::kString;
      row.type = kStr;
      row.pattern = kIdPattern;
      row.min = 1;
      row.max = 36;
      if (!member.empty()) row.default_json = Keep(json(member).dump());
    } else if constexpr (std::is_same_v<T, bool>) {
      leaf.kind = LeafKind::kBool;
      row.type = kBool;
      row.default_json = Keep(member ? "true" : "false");
    } else if constexpr (std::is_same_v<T, int>) {
      leaf.kind = LeafKind::kInteger;
      row.type = kInt;
      row.default_json = Keep(std::to_string(member));
    } else {
      static_assert(std::is_same_v<T, uint64_t>, "a field type the wire rule does not know");
      leaf.kind = LeafKind::kUnsigned;
      row.type = kInt;
      row.default_json = Keep(std::to_string(member));
    }
    auto wire = [&](double v) { return degrees ? WireDegrees(v) : v; };
    row.pointer = Keep(prefix + "/" + WireFieldName(f.name, degrees));
    row.unit = degrees ? (f.unit == "rad" ? "deg" : "deg/s") : f.unit;
    if (std::isfinite(f.min)) {
      row.min = wire(f.min);
      row.min_exclusive = f.min_open;
    }
    if (std::isfinite(f.max)) {
      row.max = wire(f.max);
      row.max_exclusive = f.max_open;
    }
    row.description = f.description;
    row.source_only = SourceOnly(row.pointer);
    if (!f.default_note.empty()) {
      row.default_json = {};
      row.default_note = f.default_note;
    }
    if (f.runtime) {
      row.runtime_changeable = true;
      row.changed_by = prefix.empty() ? kPatch : changed_by;
    }
    table.rows.push_back(row);
    table.leaves.push_back(leaf);
  }
};

const ConfigTable& TwinConfigTable() {
  static const ConfigTable table = [] {
    ConfigTable t;
    t.rows.push_back(Field("/id", kStr,
                           "Twin id; on POST the server makes one unless the X-Twin-Id header "
                           "gives it")
                         .Pattern(kIdPattern)
                         .Min(1)
                         .Max(36)
                         .Note("made by the server"));
    t.rows.push_back(Field("/name", kStr, "Display name (no control characters)")
                         .Max(64)
                         .Pattern(kNamePattern)
                         .Note("the id")
                         .Runtime(kPatch));
    const core::TwinConfig defaults;
    TableBuilder builder{t, reinterpret_cast<const char*>(&defaults), "", {}};
    core::TwinConfig::Visit(defaults, builder);
    // The leaves point at their rows once the rows stop moving.
    size_t leaf = 0;
    for (const FieldSpec& row : t.rows) {
      if (row.type != kObj && row.pointer != "/id" && row.pointer != "/name") {
        t.leaves[leaf++].row = &row;
      }
    }
    return t;
  }();
  return table;
}

// The measurement item's rows, built by the configuration's wire rule from a default
// core::Measurement (the builder's leaves are not needed: the parsers bind the items).
struct MeasurementTable {
  std::vector<FieldSpec> rows;
  ConfigTable scratch;  // the builder's rows and the text they point into
};

const MeasurementTable& MeasurementItemTable() {
  static const MeasurementTable table = [] {
    MeasurementTable t;
    const core::Measurement defaults;
    TableBuilder builder{t.scratch, reinterpret_cast<const char*>(&defaults), "", {}};
    core::Measurement::Visit(defaults, builder);
    t.rows = t.scratch.rows;
    for (FieldSpec& row : t.rows) {
      row.default_json = {};  // absent = not measured (the initialiser is NaN)
      row.default_note = {};
      row.required = row.pointer == "/t_s";
    }
    return t;
  }();
  return table;
}

std::vector<FieldSpec> CopyRows(std::span<const FieldSpec> from, std::string_view prefix) {
  std::vector<FieldSpec> out;
  for (const FieldSpec& f : from) {
    if (f.pointer == prefix || f.pointer.starts_with(std::string(prefix) + "/")) out.push_back(f);
  }
  return out;
}

std::vector<FieldSpec> BuildRuntimeChange() {
  std::vector<FieldSpec> out;
  for (std::string_view p : {"/heading", "/sea", "/controller", "/speed_mps", "/seed"}) {
    for (FieldSpec f : CopyRows(TwinConfigFields(), p)) {
      // Inside a change nothing has a default: absent means unchanged.
      f.default_json = {};
      f.default_note = {};
      if (p == "/seed") {
        // Not a runtime field of the twin (PATCH refuses it): a change restarts the wave-noise
        // generator from it, so one realisation of a forecast can be run alone.
        f.description =
            "Restart the wave-noise generator from this seed (the waves from then on are this "
            "seed's realisation; the configuration's seed becomes it)";
      }
      out.push_back(f);
    }
  }
  return out;
}

std::vector<FieldSpec> BuildPatch() {
  std::vector<FieldSpec> out;
  for (std::string_view p : {"/name", "/speed_mps", "/time_scale", "/telemetry_hz", "/sensors"}) {
    for (FieldSpec f : CopyRows(TwinConfigFields(), p)) {
      f.default_json = {};
      f.default_note = {};
      out.push_back(f);
    }
  }
  return out;
}

}  // namespace

std::string_view SourceWire(core::TwinSource source) {
  return core::kTwinSourceNames[static_cast<size_t>(source) < std::size(core::kTwinSourceNames)
                                    ? static_cast<size_t>(source)
                                    : 0];
}

bool FieldAppliesTo(const FieldSpec& row, core::TwinSource source) {
  return row.source_only.empty() || row.source_only == SourceWire(source);
}

std::span<const FieldSpec> TwinConfigFields() { return TwinConfigTable().rows; }

std::span<const ConfigLeaf> TwinConfigLeaves() { return TwinConfigTable().leaves; }

const ConfigLeaf* FindLeaf(std::string_view pointer) {
  for (const ConfigLeaf& leaf : TwinConfigLeaves()) {
    if (leaf.row->pointer == pointer) return &leaf;
  }
  return nullptr;
}

json ConfigLeaf::Get(const core::TwinConfig& config) const {
  const char* at = reinterpret_cast<const char*>(&config) + offset;
  if (presence) {
    bool present = false;
    std::memcpy(&present, reinterpret_cast<const char*>(&config) + *presence, sizeof present);
    if (!present) return nullptr;
  }
  auto load = [at](auto v) {
    std::memcpy(&v, at, sizeof v);
    return v;
  };
  switch (kind) {
    case LeafKind::kString: {
      const std::string& s = *reinterpret_cast<const std::string*>(at);
      return s.empty() ? json() : json(s);
    }
    case LeafKind::kNumber:
      return load(double{});
    case LeafKind::kDegrees:
      return WireDegrees(load(double{}));
    case LeafKind::kInteger:
      return load(int{});
    case LeafKind::kUnsigned:
      return load(uint64_t{});
    case LeafKind::kBool:
      return load(bool{});
    case LeafKind::kEnum:
      return row
          ->enum_values[std::min(static_cast<size_t>(load(int{})), row->enum_values.size() - 1)];
  }
  return nullptr;
}

void ConfigLeaf::Set(core::TwinConfig& config, const json& value) const {
  char* at = reinterpret_cast<char*>(&config) + offset;
  if (presence) {
    const bool present = true;
    std::memcpy(reinterpret_cast<char*>(&config) + *presence, &present, sizeof present);
  }
  auto store = [at](auto v) { std::memcpy(at, &v, sizeof v); };
  switch (kind) {
    case LeafKind::kString:
      *reinterpret_cast<std::string*>(at) = value.get<std::string>();
      return;
    case LeafKind::kNumber:
      return store(value.get<double>());
    case LeafKind::kDegrees:
      return store(DegToRad(value.get<double>()));
    case LeafKind::kInteger:
      return store(static_cast<int>(value.get<double>()));
    case LeafKind::kUnsigned:  // validated: an integer in range, possibly written as 3.0
      return store(value.is_number_float() ? static_cast<uint64_t>(value.get<double>())
                                           : value.get<uint64_t>());
    case LeafKind::kBool:
      return store(value.get<bool>());
    case LeafKind::kEnum: {
      const std::string& name = value.get_ref<const std::string&>();
      const auto& names = row->enum_values;
      const auto it = std::find(names.begin(), names.end(), name);
      return store(static_cast<int>(it == names.end() ? 0 : it - names.begin()));
    }
  }
}

std::span<const FieldSpec> MeasurementItemFields() { return MeasurementItemTable().rows; }

std::span<const FieldSpec> RuntimeChangeFields() {
  static const std::vector<FieldSpec> table = BuildRuntimeChange();
  return table;
}

std::span<const FieldSpec> PatchFields() {
  static const std::vector<FieldSpec> table = BuildPatch();
  return table;
}

std::span<const FieldSpec> ForecastFields() {
  static const std::vector<FieldSpec> table = {
      Field("/horizon_s", kNum, "Simulated time to predict (rounded up to whole control ticks)")
          .Unit("s")
          .Min(0, true)
          .Max(3600)
          .Required(),
      Field("/changes", kObj,
            "Runtime changes applied at the start of the forecast (RuntimeChange)"),
      Field("/include_trajectory", kBool, "Return the predicted states every output_interval_s")
          .Default("false"),
      Field("/output_interval_s", kNum,
            "Trajectory interval, a multiple of the control period (at most 20000 points after "
            "the starting one)")
          .Unit("s")
          .Min(0, true)
          .Max(3600)
          .Note("the telemetry period"),
      Field("/ensemble", kInt,
            "Ensemble members N: member 0 is the plain forecast, member k >= 1 its waves from "
            "seed DeriveSeed(seed, k) and, on a measured twin, its start drawn from the "
            "estimate's posterior; the answer adds the members' statistics over the horizon "
            "(`ensemble`) and member 0's (`horizon`)")
          .Min(1)
          .Max(100)
          .Note("20 on a measured twin; 1 on a simulated twin, whose answer then has no "
                "`ensemble`"),
  };
  return table;
}

std::span<const FieldSpec> PolarFields() {
  static const std::vector<FieldSpec> table = {
      Field("/headings_deg", kArr,
            "Courses to evaluate: heading setpoints in [0, 360) deg clockwise from north, "
            "distinct, 1 to 72 of them; not with heading_step_deg")
          .Note("every heading_step_deg"),
      Field("/heading_step_deg", kNum,
            "Courses 0, step, 2 step, ... below 360 deg; must divide 360; not with headings_deg")
          .Unit("deg")
          .Min(5)
          .Max(180)
          .Default("10"),
      Field("/speeds_mps", kArr, "Speeds to evaluate, each in [3, 10] m/s, distinct, 1 to 16")
          .Default("[3,4,5,6,7,8,9,10]"),
      Field("/horizon_s", kNum,
            "Statistics time of each realisation, after the turn has settled (rounded up to "
            "whole control ticks)")
          .Unit("s")
          .Min(0, true)
          .Max(3600)
          .Default("600"),
      Field("/seeds", kInt,
            "Wave realisations per cell (k = 1..seeds, seed DeriveSeed(config.seed, k), the "
            "same in every cell)")
          .Min(1)
          .Max(32)
          .Default("4"),
      Field("/controller", kEnumT,
            "vsc: the paper's fins-rudder VSC; baseline: PD autopilot + PD fins; rudder_only: "
            "the PD autopilot with the fins off (off cannot hold a course)")
          .Enum({"vsc", "baseline", "rudder_only"})
          .Default("\"vsc\""),
      Field("/criteria", kObj,
            "Limits a cell must keep (its means over the seeds), at least one; there is no "
            "default (docs/api.md, Polar jobs: criteria)")
          .Required(),
      Field("/criteria/roll_rms_deg", kNum, "RMS roll limit").Unit("deg").Min(0, true).Max(90),
      Field("/criteria/roll_max_deg", kNum, "Largest |roll| limit")
          .Unit("deg")
          .Min(0, true)
          .Max(90),
      Field("/criteria/fin_force_max_n", kNum, "Largest |fin force| limit")
          .Unit("N")
          .Min(0, true)
          .Max(1e7),
      Field("/criteria/rudder_rms_deg", kNum, "RMS rudder angle limit")
          .Unit("deg")
          .Min(0, true)
          .Max(90),
  };
  return table;
}

std::span<const FieldSpec> ForkFields() {
  static const std::vector<FieldSpec> table = {
      Field("/id", kStr, "Id of the new twin")
          .Pattern(kIdPattern)
          .Min(1)
          .Max(36)
          .Note("made by the server"),
      Field("/name", kStr, "Name of the new twin (no control characters)")
          .Max(64)
          .Pattern(kNamePattern)
          .Note("the id"),
      Field("/changes", kObj, "Runtime changes applied to the fork (RuntimeChange)"),
  };
  return table;
}

std::span<const FieldSpec> ScenarioFields() {
  static const std::vector<FieldSpec> table = {
      Field("/duration_s", kNum, "Simulated duration").Unit("s").Min(0, true).Max(86400).Required(),
      Field("/output_interval_s", kNum, "CSV row interval, a multiple of the control period")
          .Unit("s")
          .Min(0, true)
          .Max(86400)
          .Note("the telemetry period"),
      Field("/events", kArr,
            "Runtime changes at given times: [{\"t_s\", heading?, sea?, "
            "controller?, speed_mps?}], applied in time order")
          .Default("[]"),
      Field("/polar", kObj,
            "shiptwin-sim polar's request (a PolarRequest body), run from the state at "
            "duration_s; shiptwin-sim run ignores it"),
  };
  return table;
}

std::span<const FieldSpec> ScenarioEventFields() {
  static const std::vector<FieldSpec> table = [] {
    std::vector<FieldSpec> t = {
        Field("/t_s", kNum, "Simulated time of the change").Unit("s").Min(0).Max(86400).Required()};
    for (const FieldSpec& f : RuntimeChangeFields()) t.push_back(f);
    return t;
  }();
  return table;
}

const FieldSpec* FindField(std::span<const FieldSpec> table, std::string_view pointer) {
  for (const FieldSpec& f : table) {
    if (f.pointer == pointer) return &f;
  }
  return nullptr;
}

namespace {
std::string_view ParentOf(std::string_view pointer) {
  const size_t slash = pointer.rfind('/');
  return slash == std::string_view::npos ? std::string_view{} : pointer.substr(0, slash);
}
std::string_view LastToken(std::string_view pointer) {
  const size_t slash = pointer.rfind('/');
  return slash == std::string_view::npos ? pointer : pointer.substr(slash + 1);
}

std::string Num(double v) {
  char buf[40];
  auto res = std::to_chars(buf, buf + sizeof buf, v);
  return std::string(buf, res.ptr);
}

// ^[a-z0-9][a-z0-9-]{0,35}$ byte by byte (ECMAScript ranges compare the char values).
bool MatchesIdPattern(std::string_view v) {
  if (v.empty() || v.size() > 36) return false;
  for (size_t i = 0; i < v.size(); ++i) {
    const char c = v[i];
    if (!((c >= 'a' && c <= 'z') || (c >= '0' && c <= '9') || (i > 0 && c == '-'))) return false;
  }
  return true;
}
// ^[^\u0000-\u001f\u007f]*$: no byte 0x00-0x1f or 0x7f (bytes of multi-byte UTF-8 are >= 0x80).
bool MatchesNamePattern(std::string_view v) {
  for (char ch : v) {
    const auto c = static_cast<unsigned char>(ch);
    if (c < 0x20 || c == 0x7f) return false;
  }
  return true;
}

}  // namespace

bool MatchesPattern(std::string_view pattern, std::string_view value) {
  // Compared by content, so a pattern equal to the table's (from anywhere) takes the fast path.
  if (pattern == kIdPattern) return MatchesIdPattern(value);
  if (pattern == kNamePattern) return MatchesNamePattern(value);
  // The tables have no other pattern; one from elsewhere is compiled for the call (one that
  // does not compile matches nothing).
  try {
    return std::regex_match(value.begin(), value.end(),
                            std::regex(std::string(pattern), std::regex::ECMAScript));
  } catch (const std::exception&) {
    return false;
  }
}

std::vector<const FieldSpec*> ChildFields(std::span<const FieldSpec> table,
                                          std::string_view object_pointer) {
  std::vector<const FieldSpec*> out;
  for (const FieldSpec& f : table) {
    if (ParentOf(f.pointer) == object_pointer) out.push_back(&f);
  }
  return out;
}

std::string_view FieldTypeName(FieldType type) {
  switch (type) {
    case FieldType::kNumber:
      return "number";
    case FieldType::kInteger:
      return "integer";
    case FieldType::kString:
      return "string";
    case FieldType::kBoolean:
      return "boolean";
    case FieldType::kEnum:
      return "string";
    case FieldType::kObject:
      return "object";
    case FieldType::kArray:
      return "array";
  }
  return "unknown";
}

std::string RangeText(const FieldSpec& spec) {
  if (spec.type == FieldType::kEnum) {
    std::string s = "one of ";
    for (size_t i = 0; i < spec.enum_values.size(); ++i) {
      if (i) s += ", ";
      s += spec.enum_values[i];
    }
    return s;
  }
  if (spec.type == FieldType::kString) {
    std::string s;
    if (!spec.pattern.empty()) s = "matching " + std::string(spec.pattern);
    if (spec.max)
      s += (s.empty() ? "" : ", ") + std::string("at most ") + Num(*spec.max) + " characters";
    return s;
  }
  if (spec.type != FieldType::kNumber && spec.type != FieldType::kInteger) return {};
  std::string unit = spec.unit.empty() ? "" : " " + std::string(spec.unit);
  if (spec.min && spec.max) {
    return std::string(spec.min_exclusive ? "(" : "[") + Num(*spec.min) + ", " + Num(*spec.max) +
           (spec.max_exclusive ? ")" : "]") + unit;
  }
  if (spec.min) return std::string(spec.min_exclusive ? "> " : ">= ") + Num(*spec.min) + unit;
  if (spec.max) return std::string(spec.max_exclusive ? "< " : "<= ") + Num(*spec.max) + unit;
  return "finite" + unit;
}

bool CheckField(const FieldSpec& spec, const json& value, const std::string& at,
                ProblemCollector& problems) {
  const std::string_view expected = FieldTypeName(spec.type);
  auto type_error = [&] {
    problems.TypeError(
        at, "must be " +
                std::string(spec.type == FieldType::kInteger || spec.type == FieldType::kArray ||
                                    spec.type == FieldType::kObject
                                ? "an "
                                : "a ") +
                std::string(expected) + ", got " + std::string(value.type_name()));
    return false;
  };
  switch (spec.type) {
    case FieldType::kNumber:
    case FieldType::kInteger: {
      if (!value.is_number()) return type_error();
      const double v = value.get<double>();
      if (!std::isfinite(v)) {
        problems.ValueError(at, "must be finite");
        return false;
      }
      if (spec.type == FieldType::kInteger && value.is_number_float() && std::floor(v) != v) {
        problems.ValueError(at, "must be an integer, got " + Num(v));
        return false;
      }
      if (spec.type == FieldType::kInteger && value.is_number_integer() &&
          !value.is_number_unsigned() && value.get<int64_t>() < 0 && spec.min && *spec.min >= 0) {
        problems.ValueError(at, "must be in " + RangeText(spec) + ", got " + value.dump());
        return false;
      }
      const bool below = spec.min && (spec.min_exclusive ? !(v > *spec.min) : !(v >= *spec.min));
      const bool above = spec.max && (spec.max_exclusive ? !(v < *spec.max) : !(v <= *spec.max));
      // Integers above 2^53 round to a double that may equal the bound: compare exactly.
      const bool big = spec.type == FieldType::kInteger && value.is_number_unsigned() && spec.max &&
                       value.get<uint64_t>() > static_cast<uint64_t>(*spec.max);
      if (below || above || big) {
        problems.ValueError(at, "must be in " + RangeText(spec) + ", got " +
                                    (value.is_number_float() ? Num(v) : value.dump()));
        return false;
      }
      return true;
    }
    case FieldType::kString: {
      if (!value.is_string()) return type_error();
      const std::string& s = value.get_ref<const std::string&>();
      const size_t n = Utf8Length(s);
      if (spec.max && static_cast<double>(n) > *spec.max) {
        problems.ValueError(
            at, "must be at most " + Num(*spec.max) + " characters, got " + std::to_string(n));
        return false;
      }
      if (spec.min && static_cast<double>(n) < *spec.min) {
        problems.ValueError(at, "must be at least " + Num(*spec.min) + " characters");
        return false;
      }
      if (!spec.pattern.empty() && !MatchesPattern(spec.pattern, s)) {
        problems.ValueError(at, "must match " + std::string(spec.pattern));
        return false;
      }
      return true;
    }
    case FieldType::kBoolean:
      if (!value.is_boolean()) return type_error();
      return true;
    case FieldType::kEnum: {
      if (!value.is_string()) return type_error();
      const std::string& s = value.get_ref<const std::string&>();
      for (std::string_view e : spec.enum_values) {
        if (s == e) return true;
      }
      problems.ValueError(at, "must be " + RangeText(spec) + ", got \"" + s + "\"");
      return false;
    }
    case FieldType::kObject:
      if (!value.is_object()) return type_error();
      return true;
    case FieldType::kArray:
      if (!value.is_array()) return type_error();
      return true;
  }
  return false;
}

void CheckUnknownKeys(std::span<const FieldSpec> table, std::string_view object_pointer,
                      const json& object, const std::string& at, ProblemCollector& problems) {
  ValidateObject(table, object_pointer, object, at, problems, nullptr, {}, false);
}

void ValidateObject(std::span<const FieldSpec> table, std::string_view object_pointer,
                    const json& object, const std::string& at, ProblemCollector& problems,
                    const FieldVisitor& visit, std::span<const std::string_view> extra_keys,
                    bool check_values) {
  if (!object.is_object()) {
    problems.TypeError(at, "must be an object, got " + std::string(object.type_name()));
    return;
  }
  const std::vector<const FieldSpec*> children = ChildFields(table, object_pointer);
  for (auto it = object.begin(); it != object.end(); ++it) {
    bool known = false;
    for (const FieldSpec* c : children) known = known || LastToken(c->pointer) == it.key();
    for (std::string_view e : extra_keys) known = known || e == it.key();
    if (!known) problems.ValueError(JsonPointerAppend(at, it.key()), "unknown field");
  }
  if (!check_values) return;
  for (const FieldSpec* c : children) {
    const std::string key(LastToken(c->pointer));
    const std::string here = JsonPointerAppend(at, key);
    auto found = object.find(key);
    if (found == object.end()) {
      if (c->required) problems.ValueError(here, "required");
      continue;
    }
    if (!CheckField(*c, *found, here, problems)) continue;
    if (c->type == FieldType::kObject && !ChildFields(table, c->pointer).empty()) {
      ValidateObject(table, c->pointer, *found, here, problems, visit, {}, true);
    } else if (visit) {
      visit(*c, *found, here);
    }
  }
}

}  // namespace shiptwin::api
