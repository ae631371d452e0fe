#include "api/config_schema.h"

#include <charconv>
#include <cmath>
#include <map>
#include <mutex>
#include <optional>
#include <regex>
#include <string>
#include <utility>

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

constexpr std::string_view kIdPattern = "^[a-z0-9][a-z0-9-]{0,35}$";
// Names are free text without control characters (C0 and DEL), which have no place in a display
// name and would let a name forge lines in logs or terminals.
constexpr std::string_view kNamePattern = R"(^[^\u0000-\u001f\u007f]*$)";
constexpr std::string_view kHeading = "PUT /api/v1/twins/{id}/heading";
constexpr std::string_view kSea = "PUT /api/v1/twins/{id}/sea-state";
constexpr std::string_view kController = "PUT /api/v1/twins/{id}/controller";
constexpr std::string_view kPatch = "PATCH /api/v1/twins/{id}";

std::vector<FieldSpec> BuildTwinConfig() {
  return {
      Field("/id", kStr,
            "Twin id; on POST the server makes one unless the X-Twin-Id header gives it")
          .Pattern(kIdPattern)
          .Min(1)
          .Max(36)
          .Note("made by the server"),
      Field("/name", kStr, "Display name (no control characters)")
          .Max(64)
          .Pattern(kNamePattern)
          .Note("the id")
          .Runtime(kPatch),
      Field("/speed_mps", kNum, "Forward speed U (surge is frozen)")
          .Unit("m/s")
          .Min(3)
          .Max(10)
          .Default("7")
          .Runtime(kPatch),
      Field(
          "/model_variant", kEnumT,
          "paper: psi_dot = r cos(phi), N_phi|uv| on phi|U v| (the paper); mss: MSS navalvessel.m")
          .Enum({"paper", "mss"})
          .Default("\"paper\""),
      Field("/sea", kObj, "Sea state and wave encounter").Runtime(kSea),
      Field("/sea/sea_state", kInt,
            "Sea-state preset (Hs m, T1 s): 0 calm (no waves), 1: 0.05, 3.5; 2: 0.15, 5.0; "
            "3: 0.3, 6.0; 4: 1.2, 6.8; 5: 2.5, 7.5; 6: 4.0, 8.5")
          .Min(0)
          .Max(6)
          .Default("5")
          .Runtime(kSea),
      Field("/sea/hs_m", kNum,
            "Significant wave height; with t1_s (both or neither) overrides the preset")
          .Unit("m")
          .Min(0, true)
          .Max(14)
          .Note("the preset's")
          .Runtime(kSea),
      Field("/sea/t1_s", kNum,
            "Mean wave period T1; with hs_m (both or neither) overrides the preset")
          .Unit("s")
          .Min(2)
          .Max(20)
          .Note("the preset's")
          .Runtime(kSea),
      Field("/sea/encounter_angle_deg", kNum, "Encounter angle: 0 following seas, 180 head seas")
          .Unit("deg")
          .Min(0)
          .Max(180)
          .Default("135")
          .Runtime(kSea),
      Field("/sea/encounter_mode", kEnumT,
            "fixed: the angle stays as set (the paper); follows_heading: angle = wave direction - "
            "psi")
          .Enum({"fixed", "follows_heading"})
          .Default("\"fixed\"")
          .Runtime(kSea),
      Field("/sea/model", kEnumT, "Wave disturbance model (v1 accepts only filtered_noise)")
          .Enum({"filtered_noise"})
          .Default("\"filtered_noise\""),
      Field("/heading", kObj, "Heading autopilot").Runtime(kHeading),
      Field("/heading/setpoint_deg", kNum, "Heading setpoint psi_d")
          .Unit("deg")
          .Min(-180)
          .Max(180, true)
          .Default("0")
          .Runtime(kHeading),
      Field("/controller", kObj, "Fins-rudder controller").Runtime(kController),
      Field("/controller/mode", kEnumT,
            "vsc: the paper's MIMO sliding-mode controller; baseline: PD autopilot + PD fin roll "
            "damping; off: actuators commanded to zero")
          .Enum({"vsc", "baseline", "off"})
          .Default("\"vsc\"")
          .Runtime(kController),
      Field("/controller/vsc", kObj, "VSC gains (docs/model.md section 4)").Runtime(kController),
      Field("/controller/vsc/lambda_roll_per_s", kNum, "Roll sliding-surface slope lambda_1")
          .Unit("1/s")
          .Min(0, true)
          .Default("1.5")
          .Runtime(kController),
      Field("/controller/vsc/k_roll_rad_s2", kNum, "Roll switching gain k_1")
          .Unit("rad/s^2")
          .Min(0, true)
          .Default("0.2")
          .Runtime(kController),
      Field("/controller/vsc/eps_roll_s_per_rad", kNum,
            "Roll boundary-layer sharpness epsilon_1 (tanh)")
          .Unit("s/rad")
          .Min(0, true)
          .Default("20")
          .Runtime(kController),
      Field("/controller/vsc/lambda_yaw_per_s", kNum, "Yaw sliding-surface slope lambda_2")
          .Unit("1/s")
          .Min(0, true)
          .Default("0.1")
          .Runtime(kController),
      Field("/controller/vsc/k_yaw_rad_s2", kNum, "Yaw switching gain k_2")
          .Unit("rad/s^2")
          .Min(0, true)
          .Default("0.003")
          .Runtime(kController),
      Field("/controller/vsc/eps_yaw_s_per_rad", kNum,
            "Yaw boundary-layer sharpness epsilon_2 (tanh)")
          .Unit("s/rad")
          .Min(0, true)
          .Default("20")
          .Runtime(kController),
      Field("/controller/baseline", kObj, "Baseline PD gains (docs/model.md section 7)")
          .Runtime(kController),
      Field("/controller/baseline/k_psi", kNum, "Rudder per heading error")
          .Unit("rad/rad")
          .Min(0)
          .Default("1")
          .Runtime(kController),
      Field("/controller/baseline/k_r_s", kNum, "Rudder per yaw rate")
          .Unit("s")
          .Min(0)
          .Default("4")
          .Runtime(kController),
      Field("/controller/baseline/k_phi_n_per_rad", kNum, "Fin force per roll angle")
          .Unit("N/rad")
          .Min(0)
          .Default("200000")
          .Runtime(kController),
      Field("/controller/baseline/k_p_n_s_per_rad", kNum, "Fin force per roll rate")
          .Unit("N s/rad")
          .Min(0)
          .Default("500000")
          .Runtime(kController),
      Field("/actuators", kObj, "Rudder and fin machinery (rate-limited first-order servos)"),
      Field("/actuators/rudder_max_deg", kNum, "Rudder angle limit")
          .Unit("deg")
          .Min(0, true)
          .Max(45)
          .Default("40"),
      Field("/actuators/rudder_rate_deg_s", kNum, "Rudder rate limit")
          .Unit("deg/s")
          .Min(0, true)
          .Max(30)
          .Default("20"),
      Field("/actuators/fin_max_deg", kNum, "Fin angle limit (force limit = K_fin(U) x fin_max)")
          .Unit("deg")
          .Min(0, true)
          .Max(35)
          .Default("28.8"),
      Field("/actuators/fin_rate_deg_s", kNum,
            "Fin rate limit (force rate limit = K_fin(U) x fin_rate)")
          .Unit("deg/s")
          .Min(0, true)
          .Max(30)
          .Default("23"),
      Field("/actuators/time_constant_s", kNum, "Servo time constant")
          .Unit("s")
          .Min(0.01)
          .Max(1)
          .Default("0.1"),
      Field("/integrator", kEnumT, "rk4: fixed-step RK4 (default); cvode: SUNDIALS CVODE BDF")
          .Enum({"rk4", "cvode"})
          .Default("\"rk4\""),
      Field("/control_hz", kNum, "Control rate (zero-order hold period 1/control_hz)")
          .Unit("Hz")
          .Min(10)
          .Max(100)
          .Default("50"),
      Field("/telemetry_hz", kNum, "Telemetry frame rate; at most control_hz and dividing it")
          .Unit("Hz")
          .Min(1)
          .Max(100)
          .Default("10")
          .Runtime(kPatch),
      Field("/time_scale", kNum,
            "Simulated seconds per wall-clock second (from 0.001: at the slowest, one 10 Hz "
            "tick every 100 s of wall time)")
          .Min(0.001)
          .Max(100)
          .Default("1")
          .Runtime(kPatch),
      Field("/seed", kInt, "Seed of the twin's mt19937_64 wave-noise generator")
          .Min(0)
          .Max(9007199254740991.0)
          .Note("drawn by the server, echoed back"),
      Field("/metrics_window_s", kNum, "Length of the sliding metrics window (simulated time)")
          .Unit("s")
          .Min(10)
          .Max(3600)
          .Default("60"),
      Field("/initial_state", kObj, "Initial plant state (after reset too)"),
      Field("/initial_state/v_mps", kNum, "Sway velocity v (finite)").Unit("m/s").Default("0"),
      Field("/initial_state/p_deg_s", kNum, "Roll rate p (finite)").Unit("deg/s").Default("0"),
      Field("/initial_state/r_deg_s", kNum, "Yaw rate r (finite)").Unit("deg/s").Default("0"),
      Field("/initial_state/phi_deg", kNum, "Roll angle phi")
          .Unit("deg")
          .Min(-60, true)
          .Max(60, true)
          .Default("0"),
      Field("/initial_state/psi_deg", kNum, "Heading psi (finite)").Unit("deg").Default("0"),
  };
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
  for (std::string_view p : {"/heading", "/sea", "/controller", "/speed_mps"}) {
    for (FieldSpec f : CopyRows(TwinConfigFields(), p)) {
      // Inside a change nothing has a default: absent means unchanged.
      f.default_json = {};
      f.default_note = {};
      out.push_back(f);
    }
  }
  return out;
}

std::vector<FieldSpec> BuildPatch() {
  std::vector<FieldSpec> out;
  for (std::string_view p : {"/name", "/speed_mps", "/time_scale", "/telemetry_hz"}) {
    for (FieldSpec f : CopyRows(TwinConfigFields(), p)) {
      f.default_json = {};
      f.default_note = {};
      out.push_back(f);
    }
  }
  return out;
}

}  // namespace

std::span<const FieldSpec> TwinConfigFields() {
  static const std::vector<FieldSpec> table = BuildTwinConfig();
  return table;
}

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

// Any other pattern: compiled once, on first use, and kept (std::map nodes do not move; matching
// through a const std::regex from several threads is safe). nullopt = the pattern does not
// compile, which matches nothing, as before.
bool MatchesCompiledPattern(std::string_view pattern, std::string_view value) {
  static std::mutex mutex;
  static std::map<std::string, std::optional<std::regex>, std::less<>> compiled;
  const std::optional<std::regex>* re = nullptr;
  {
    std::lock_guard<std::mutex> lock(mutex);
    auto it = compiled.find(pattern);
    if (it == compiled.end()) {
      std::optional<std::regex> made;
      try {
        made.emplace(std::string(pattern), std::regex::ECMAScript);
      } catch (const std::exception&) {
        made.reset();
      }
      it = compiled.emplace(std::string(pattern), std::move(made)).first;
    }
    re = &it->second;
  }
  if (!re->has_value()) return false;
  try {
    return std::regex_match(value.begin(), value.end(), **re);
  } catch (const std::exception&) {
    return false;
  }
}
}  // namespace

bool MatchesPattern(std::string_view pattern, std::string_view value) {
  // Compared by content, so a pattern equal to the table's (from anywhere) takes the fast path.
  if (pattern == kIdPattern) return MatchesIdPattern(value);
  if (pattern == kNamePattern) return MatchesNamePattern(value);
  return MatchesCompiledPattern(pattern, value);
}

namespace {
size_t CodePoints(const std::string& s) {
  size_t n = 0;
  for (char c : s) {
    if ((static_cast<unsigned char>(c) & 0xC0) != 0x80) ++n;
  }
  return n;
}
}  // namespace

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
      const size_t n = CodePoints(s);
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
