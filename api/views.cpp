#include "api/views.h"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <string>
#include <vector>

#include "api/json_text.h"
#include "api/units.h"
#include "core/waves.h"

namespace shiptwin::api {

using core::TelemetrySample;
using nlohmann::json;

void AppendDouble(std::string& out, double value) {
  if (!std::isfinite(value)) {
    out += "null";
    return;
  }
  char buf[32];
  const auto res = std::to_chars(buf, buf + sizeof buf, value);
  out.append(buf, res.ptr);
}

namespace {

void AppendCsvDouble(std::string& out, double value) {
  char buf[32];
  const auto res = std::to_chars(buf, buf + sizeof buf, value);  // nan / inf as is
  out.append(buf, res.ptr);
}

template <class Int>
void AppendInt(std::string& out, Int value) {
  char buf[24];
  const auto res = std::to_chars(buf, buf + sizeof buf, value);
  out.append(buf, res.ptr);
}

void AppendJsonString(std::string& out, std::string_view s) {
  static constexpr char kHex[] = "0123456789abcdef";
  out.push_back('"');
  for (char ch : s) {
    const auto c = static_cast<unsigned char>(ch);
    if (c == '"' || c == '\\') {
      out.push_back('\\');
      out.push_back(ch);
    } else if (c < 0x20) {
      out += "\\u00";
      out.push_back(kHex[c >> 4]);
      out.push_back(kHex[c & 0xF]);
    } else {
      out.push_back(ch);
    }
  }
  out.push_back('"');
}

// The numeric telemetry fields, in frame order, with their wire conversion.
struct NumericField {
  std::string_view name;
  double (*get)(const TelemetrySample&);
};
constexpr NumericField kNumericFields[] = {
    {"t_s", [](const TelemetrySample& s) { return s.t_s; }},
    {"phi_deg", [](const TelemetrySample& s) { return RadToDeg(s.phi_rad); }},
    {"p_deg_s", [](const TelemetrySample& s) { return RadToDeg(s.p_rad_s); }},
    {"psi_deg", [](const TelemetrySample& s) { return RadToDeg(s.psi_rad); }},
    {"r_deg_s", [](const TelemetrySample& s) { return RadToDeg(s.r_rad_s); }},
    {"v_mps", [](const TelemetrySample& s) { return s.v_mps; }},
    {"psi_d_deg", [](const TelemetrySample& s) { return RadToDeg(s.psi_d_rad); }},
    {"delta_cmd_deg", [](const TelemetrySample& s) { return RadToDeg(s.delta_cmd_rad); }},
    {"delta_deg", [](const TelemetrySample& s) { return RadToDeg(s.delta_rad); }},
    {"fin_force_cmd_n", [](const TelemetrySample& s) { return s.fin_force_cmd_n; }},
    {"fin_force_n", [](const TelemetrySample& s) { return s.fin_force_n; }},
    {"fin_angle_deg", [](const TelemetrySample& s) { return RadToDeg(s.fin_angle_rad); }},
    {"w_rudder_deg", [](const TelemetrySample& s) { return RadToDeg(s.w_rudder_rad); }},
    {"w_fin_n", [](const TelemetrySample& s) { return s.w_fin_n; }},
    {"s1", [](const TelemetrySample& s) { return s.s1; }},
    {"s2", [](const TelemetrySample& s) { return s.s2; }},
    {"eta", [](const TelemetrySample& s) { return s.eta; }},
    {"phi_shadow_deg", [](const TelemetrySample& s) { return RadToDeg(s.phi_shadow_rad); }},
    {"rsr_roll_pct", [](const TelemetrySample& s) { return s.rsr_roll_pct; }},
    {"rsr_roll_rate_pct", [](const TelemetrySample& s) { return s.rsr_roll_rate_pct; }},
};

static_assert(std::size(kNumericFields) == kTelemetryNumericFieldCount);

const std::vector<std::string_view>& BuildTelemetryNames() {
  static const std::vector<std::string_view> names = [] {
    std::vector<std::string_view> n = {"twin", "seq"};
    for (const NumericField& f : kNumericFields) n.push_back(f.name);
    n.push_back("status");
    n.push_back("tick_wall_unix_ns");
    return n;
  }();
  return names;
}

struct MetricField {
  std::string_view name;
  double (*get)(const core::MetricsBlock&);
};
constexpr MetricField kMetricFields[] = {
    {"rms_roll_deg", [](const core::MetricsBlock& m) { return RadToDeg(m.rms_roll); }},
    {"rms_roll_rate_deg_s", [](const core::MetricsBlock& m) { return RadToDeg(m.rms_roll_rate); }},
    {"rms_roll_shadow_deg",
     [](const core::MetricsBlock& m) { return RadToDeg(m.rms_roll_shadow); }},
    {"rms_roll_rate_shadow_deg_s",
     [](const core::MetricsBlock& m) { return RadToDeg(m.rms_roll_rate_shadow); }},
    {"rsr_roll_pct", [](const core::MetricsBlock& m) { return m.rsr_roll_pct; }},
    {"rsr_roll_rate_pct", [](const core::MetricsBlock& m) { return m.rsr_roll_rate_pct; }},
    {"rudder_max_deg", [](const core::MetricsBlock& m) { return RadToDeg(m.rudder_max); }},
    {"rudder_rms_deg", [](const core::MetricsBlock& m) { return RadToDeg(m.rudder_rms); }},
    {"fin_force_max_n", [](const core::MetricsBlock& m) { return m.fin_force_max; }},
    {"fin_force_rms_n", [](const core::MetricsBlock& m) { return m.fin_force_rms; }},
    {"rudder_rate_limited_pct",
     [](const core::MetricsBlock& m) { return m.rudder_rate_limited_pct; }},
    {"fin_rate_limited_pct", [](const core::MetricsBlock& m) { return m.fin_rate_limited_pct; }},
    {"heading_error_rms_deg",
     [](const core::MetricsBlock& m) { return RadToDeg(m.heading_error_rms); }},
    {"eta_max", [](const core::MetricsBlock& m) { return m.eta_max; }},
    {"duration_s", [](const core::MetricsBlock& m) { return m.duration_s; }},
};

json JsonNumber(double v) { return std::isfinite(v) ? json(v) : json(nullptr); }

}  // namespace

const char* StatusWire(core::TwinStatus status) {
  switch (status) {
    case core::TwinStatus::kRunning:
      return "running";
    case core::TwinStatus::kPaused:
      return "paused";
    case core::TwinStatus::kFaulted:
      return "faulted";
  }
  return "running";
}

std::span<const std::string_view> TelemetryFieldNames() { return BuildTelemetryNames(); }

std::span<const std::string_view> TelemetryNumericFieldNames() {
  // After twin and seq.
  return std::span<const std::string_view>(BuildTelemetryNames())
      .subspan(2, kTelemetryNumericFieldCount);
}

std::array<double, kTelemetryNumericFieldCount> TelemetryNumericValues(
    const TelemetrySample& sample) {
  std::array<double, kTelemetryNumericFieldCount> values{};
  for (size_t i = 0; i < kTelemetryNumericFieldCount; ++i) {
    values[i] = kNumericFields[i].get(sample);
  }
  return values;
}

void AppendTelemetryFrameJson(std::string& out, std::string_view twin_id,
                              const TelemetrySample& sample, int64_t tick_wall_unix_ns) {
  out += "{\"type\":\"telemetry\",\"twin\":";
  AppendJsonString(out, twin_id);
  out += ",\"seq\":";
  AppendInt(out, sample.seq);
  for (const NumericField& f : kNumericFields) {
    out += ",\"";
    out += f.name;
    out += "\":";
    AppendDouble(out, f.get(sample));
  }
  out += ",\"status\":\"";
  out += StatusWire(sample.status);
  out += "\",\"tick_wall_unix_ns\":";
  AppendInt(out, tick_wall_unix_ns);
  out.push_back('}');
}

std::string TelemetryFrameJson(std::string_view twin_id, const TelemetrySample& sample,
                               int64_t tick_wall_unix_ns) {
  std::string out;
  out.reserve(640);
  AppendTelemetryFrameJson(out, twin_id, sample, tick_wall_unix_ns);
  return out;
}

json TelemetryStateJson(const TelemetrySample& sample) {
  json j = json::object();
  j["seq"] = sample.seq;
  for (const NumericField& f : kNumericFields) j[std::string(f.name)] = JsonNumber(f.get(sample));
  j["status"] = StatusWire(sample.status);
  return j;
}

std::string TelemetryCsvHeader() {
  std::string out;
  bool first = true;
  for (std::string_view n : TelemetryFieldNames()) {
    if (!first) out.push_back(',');
    out += n;
    first = false;
  }
  out.push_back('\n');
  return out;
}

void AppendTelemetryCsvRow(std::string& out, std::string_view twin_id,
                           const TelemetrySample& sample, int64_t tick_wall_unix_ns) {
  // Ids match ^[a-z0-9][a-z0-9-]*$: no quoting needed; anything else is quoted (RFC 4180).
  if (IsValidTwinId(twin_id)) {
    out += twin_id;
  } else {
    out.push_back('"');
    for (char c : twin_id) {
      if (c == '"') out.push_back('"');
      out.push_back(c);
    }
    out.push_back('"');
  }
  out.push_back(',');
  AppendInt(out, sample.seq);
  for (const NumericField& f : kNumericFields) {
    out.push_back(',');
    AppendCsvDouble(out, f.get(sample));
  }
  out.push_back(',');
  out += StatusWire(sample.status);
  out.push_back(',');
  AppendInt(out, tick_wall_unix_ns);
  out.push_back('\n');
}

std::span<const std::string_view> MetricNames() {
  static const std::vector<std::string_view> names = [] {
    std::vector<std::string_view> n;
    for (const MetricField& f : kMetricFields) n.push_back(f.name);
    return n;
  }();
  return names;
}

json MetricsBlockJson(const core::MetricsBlock& block) {
  json j = json::object();
  for (const MetricField& f : kMetricFields) j[std::string(f.name)] = JsonNumber(f.get(block));
  return j;
}

json MetricsJson(const core::MetricsReport& report) {
  return {{"since_reset", MetricsBlockJson(report.since_reset)},
          {"window", MetricsBlockJson(report.window)}};
}

json LimitsJson(const core::Twin& twin) {
  const core::ActuatorConfig& a = twin.config().actuators;
  const double k_fin = twin.model().FinForcePerRad();
  return {{"rudder_max_deg", WireDegrees(a.rudder_max_rad)},
          {"rudder_rate_deg_s", WireDegrees(a.rudder_rate_rad_s)},
          {"fin_force_max_n", JsonNumber(k_fin * a.fin_max_rad)},
          {"fin_force_rate_n_s", JsonNumber(k_fin * a.fin_rate_rad_s)}};
}

namespace {
// The sea's Hs and T1 in effect: a preset's, or the custom ones.
core::SeaStatePreset EffectiveHsT1(const core::SeaConfig& sea) {
  return sea.custom ? core::SeaStatePreset{sea.hs_m, sea.t1_s}
                    : core::SeaStatePresetFor(sea.sea_state);
}

// beta in [0, 360) deg when the sea keeps its direction (follows_heading), else null.
json WaveDirectionJson(const core::Twin& twin) {
  if (twin.config().sea.encounter_mode != core::EncounterMode::kFollowsHeading) return nullptr;
  double beta = std::fmod(twin.state().wave_direction_rad, 2 * core::kPi);
  if (beta < 0) beta += 2 * core::kPi;
  return JsonNumber(WireDegrees(beta));
}

json SeaEffectiveJson(const core::Twin& twin) {
  const core::SeaStatePreset sea = EffectiveHsT1(twin.config().sea);
  const core::WaveFilterParams& w = twin.wave_filter();
  return {{"encounter_angle_deg", JsonNumber(WireDegrees(w.encounter_angle_rad))},
          {"wave_direction_deg", WaveDirectionJson(twin)},
          {"hs_m", JsonNumber(sea.hs_m)},
          {"t1_s", JsonNumber(sea.t1_s)},
          {"omega0_rad_s", JsonNumber(w.omega0_rad_s)},
          {"wave_rudder_sigma_deg", JsonNumber(RadToDeg(w.sigma_rudder_rad))},
          {"wave_fin_sigma_n", JsonNumber(w.sigma_fin_n)},
          {"note", w.note.empty() ? json(nullptr) : json(w.note)}};
}
}  // namespace

json TwinViewJson(const TwinSpec& identity, const core::Twin& twin, bool include_state) {
  try {
    TwinSpec current = identity;
    current.config = twin.config();
    const core::TwinState& st = twin.state();
    json j = json::object();
    j["id"] = identity.id;
    j["name"] = identity.name.empty() ? identity.id : identity.name;
    j["status"] = StatusWire(st.status);
    j["fault_reason"] =
        st.status == core::TwinStatus::kFaulted ? json(st.fault_reason) : json(nullptr);
    j["t_s"] = JsonNumber(st.t_s);
    j["seq"] = st.seq;
    j["config"] = TwinConfigJson(current);
    if (include_state) j["state"] = TelemetryStateJson(twin.Telemetry());
    j["metrics"] = MetricsJson(twin.Metrics());
    j["limits"] = LimitsJson(twin);
    j["sea_effective"] = SeaEffectiveJson(twin);
    return j;
  } catch (...) {
    return {{"id", identity.id}};
  }
}

namespace {

// Keys in the order the document's std::map prints them.
template <class T, size_t N>
std::vector<const T*> SortedByName(const T (&fields)[N]) {
  std::vector<const T*> out;
  for (const T& f : fields) out.push_back(&f);
  std::sort(out.begin(), out.end(), [](const T* a, const T* b) { return a->name < b->name; });
  return out;
}

void AppendKey(std::string& out, std::string_view key, bool& first) {
  if (!first) out.push_back(',');
  first = false;
  AppendJsonKey(out, key);
}

void AppendMetricsBlockText(std::string& out, const core::MetricsBlock& block) {
  static const std::vector<const MetricField*> sorted = SortedByName(kMetricFields);
  out.push_back('{');
  bool first = true;
  for (const MetricField* f : sorted) {
    AppendKey(out, f->name, first);
    AppendJsonNumber(out, f->get(block));
  }
  out.push_back('}');
}

void AppendMetricsText(std::string& out, const core::MetricsReport& report) {
  out += "{\"since_reset\":";
  AppendMetricsBlockText(out, report.since_reset);
  out += ",\"window\":";
  AppendMetricsBlockText(out, report.window);
  out.push_back('}');
}

// TelemetryStateJson's members: seq, the numeric fields and status, sorted.
void AppendTelemetryStateText(std::string& out, const TelemetrySample& sample) {
  struct Key {
    std::string_view name;
    const NumericField* field;  // null: seq or status
  };
  static const std::vector<Key> sorted = [] {
    std::vector<Key> k = {{"seq", nullptr}, {"status", nullptr}};
    for (const NumericField& f : kNumericFields) k.push_back({f.name, &f});
    std::sort(k.begin(), k.end(), [](const Key& a, const Key& b) { return a.name < b.name; });
    return k;
  }();
  out.push_back('{');
  bool first = true;
  for (const Key& k : sorted) {
    AppendKey(out, k.name, first);
    if (k.field != nullptr) {
      AppendJsonNumber(out, k.field->get(sample));
    } else if (k.name == "seq") {
      AppendInt(out, sample.seq);
    } else {
      AppendJsonStringDump(out, StatusWire(sample.status));
    }
  }
  out.push_back('}');
}

void AppendLimitsText(std::string& out, const core::Twin& twin) {
  const core::ActuatorConfig& a = twin.config().actuators;
  const double k_fin = twin.model().FinForcePerRad();
  out += "{\"fin_force_max_n\":";
  AppendJsonNumber(out, k_fin * a.fin_max_rad);
  out += ",\"fin_force_rate_n_s\":";
  AppendJsonNumber(out, k_fin * a.fin_rate_rad_s);
  out += ",\"rudder_max_deg\":";
  AppendJsonNumber(out, WireDegrees(a.rudder_max_rad));
  out += ",\"rudder_rate_deg_s\":";
  AppendJsonNumber(out, WireDegrees(a.rudder_rate_rad_s));
  out.push_back('}');
}

void AppendSeaEffectiveText(std::string& out, const core::Twin& twin) {
  const core::SeaStatePreset sea = EffectiveHsT1(twin.config().sea);
  const core::WaveFilterParams& w = twin.wave_filter();
  out += "{\"encounter_angle_deg\":";
  AppendJsonNumber(out, WireDegrees(w.encounter_angle_rad));
  out += ",\"hs_m\":";
  AppendJsonNumber(out, sea.hs_m);
  out += ",\"note\":";
  if (w.note.empty()) {
    out += "null";
  } else {
    AppendJsonStringDump(out, w.note);
  }
  out += ",\"omega0_rad_s\":";
  AppendJsonNumber(out, w.omega0_rad_s);
  out += ",\"t1_s\":";
  AppendJsonNumber(out, sea.t1_s);
  out += ",\"wave_direction_deg\":";
  AppendJsonValue(out, WaveDirectionJson(twin));
  out += ",\"wave_fin_sigma_n\":";
  AppendJsonNumber(out, w.sigma_fin_n);
  out += ",\"wave_rudder_sigma_deg\":";
  AppendJsonNumber(out, RadToDeg(w.sigma_rudder_rad));
  out.push_back('}');
}

enum class ViewMember {
  kConfig,
  kFaultReason,
  kId,
  kLimits,
  kMetrics,
  kName,
  kSeaEffective,
  kSeq,
  kState,
  kStatus,
  kTs
};
struct ViewKey {
  std::string_view name;
  ViewMember member;
};
const std::vector<ViewKey>& ViewKeys() {
  static const std::vector<ViewKey> keys = [] {
    std::vector<ViewKey> k = {{"config", ViewMember::kConfig},
                              {"fault_reason", ViewMember::kFaultReason},
                              {"id", ViewMember::kId},
                              {"limits", ViewMember::kLimits},
                              {"metrics", ViewMember::kMetrics},
                              {"name", ViewMember::kName},
                              {"sea_effective", ViewMember::kSeaEffective},
                              {"seq", ViewMember::kSeq},
                              {"state", ViewMember::kState},
                              {"status", ViewMember::kStatus},
                              {"t_s", ViewMember::kTs}};
    std::sort(k.begin(), k.end(),
              [](const ViewKey& a, const ViewKey& b) { return a.name < b.name; });
    return k;
  }();
  return keys;
}

void AppendViewMember(std::string& out, ViewMember m, const TwinSpec& identity,
                      const core::Twin& twin) {
  const core::TwinState& st = twin.state();
  switch (m) {
    case ViewMember::kConfig: {
      TwinSpec current = identity;
      current.config = twin.config();
      AppendTwinConfigJson(out, current);
      return;
    }
    case ViewMember::kFaultReason:
      if (st.status == core::TwinStatus::kFaulted) {
        AppendJsonStringDump(out, st.fault_reason);
      } else {
        out += "null";
      }
      return;
    case ViewMember::kId:
      AppendJsonStringDump(out, identity.id);
      return;
    case ViewMember::kLimits:
      AppendLimitsText(out, twin);
      return;
    case ViewMember::kMetrics:
      AppendMetricsText(out, twin.Metrics());
      return;
    case ViewMember::kName:
      AppendJsonStringDump(out, identity.name.empty() ? identity.id : identity.name);
      return;
    case ViewMember::kSeaEffective:
      AppendSeaEffectiveText(out, twin);
      return;
    case ViewMember::kSeq:
      AppendInt(out, st.seq);
      return;
    case ViewMember::kState:
      AppendTelemetryStateText(out, twin.Telemetry());
      return;
    case ViewMember::kStatus:
      AppendJsonStringDump(out, StatusWire(st.status));
      return;
    case ViewMember::kTs:
      AppendJsonNumber(out, st.t_s);
      return;
  }
}

}  // namespace

void AppendTwinViewJson(std::string& out, const TwinSpec& identity, const core::Twin& twin,
                        bool include_state, std::span<const JsonMember> extra) {
  // The extra members sorted by key (stably: of equal keys the last one counts, as the last
  // assignment to a document member does).
  std::vector<JsonMember> added(extra.begin(), extra.end());
  std::stable_sort(added.begin(), added.end(),
                   [](const JsonMember& a, const JsonMember& b) { return a.key < b.key; });
  const size_t start = out.size();
  try {
    out.push_back('{');
    bool first = true;
    size_t next = 0;  // of `added`
    // Writes the added members with keys before `key` (all when null); true when one has `key`.
    auto flush_added = [&](const std::string_view* key) {
      bool replaces = false;
      while (next < added.size() && (key == nullptr || added[next].key <= *key)) {
        const size_t last = next;
        while (next + 1 < added.size() && added[next + 1].key == added[last].key) ++next;
        AppendKey(out, added[next].key, first);
        out += added[next].value_json;
        replaces = replaces || (key != nullptr && added[next].key == *key);
        ++next;
      }
      return replaces;
    };
    for (const ViewKey& k : ViewKeys()) {
      if (k.member == ViewMember::kState && !include_state) continue;
      if (flush_added(&k.name)) continue;
      AppendKey(out, k.name, first);
      AppendViewMember(out, k.member, identity, twin);
    }
    flush_added(nullptr);
    out.push_back('}');
  } catch (...) {
    out.resize(start);
    json j = {{"id", identity.id}};
    for (const JsonMember& m : added)
      j[std::string(m.key)] = json::parse(m.value_json, nullptr, false);
    out += j.dump(-1, ' ', false, json::error_handler_t::replace);
  }
}

std::string TwinViewText(const TwinSpec& identity, const core::Twin& twin, bool include_state,
                         std::span<const JsonMember> extra) {
  std::string out;
  out.reserve(3072);
  AppendTwinViewJson(out, identity, twin, include_state, extra);
  return out;
}

const char* ToWire(EventKind kind) {
  switch (kind) {
    case EventKind::kSetpointChanged:
      return "setpoint_changed";
    case EventKind::kSeaChanged:
      return "sea_changed";
    case EventKind::kControllerChanged:
      return "controller_changed";
    case EventKind::kPaused:
      return "paused";
    case EventKind::kResumed:
      return "resumed";
    case EventKind::kReset:
      return "reset";
    case EventKind::kFaulted:
      return "faulted";
    case EventKind::kDeleted:
      return "deleted";
    case EventKind::kRestored:
      return "restored";
  }
  return "unknown";
}

std::span<const EventKind> AllEventKinds() {
  static constexpr EventKind kAll[] = {
      EventKind::kSetpointChanged, EventKind::kSeaChanged, EventKind::kControllerChanged,
      EventKind::kPaused,          EventKind::kResumed,    EventKind::kReset,
      EventKind::kFaulted,         EventKind::kDeleted,    EventKind::kRestored};
  return kAll;
}

json EventJson(EventKind kind, std::string_view twin_id, double t_s, uint64_t seq,
               const json& details) {
  return {{"type", "event"}, {"kind", ToWire(kind)},
          {"twin", twin_id}, {"t_s", JsonNumber(t_s)},
          {"seq", seq},      {"details", details.is_object() ? details : json::object()}};
}

void AppendEventJson(std::string& out, EventKind kind, std::string_view twin_id, double t_s,
                     uint64_t seq, std::string_view details_json, uint64_t event_id,
                     int64_t wall_unix_ns) {
  // The document's members in its (sorted) key order.
  out += "{\"details\":";
  out += details_json;
  out += ",\"event_id\":";
  AppendInt(out, event_id);
  out += ",\"kind\":\"";
  out += ToWire(kind);
  out += "\",\"seq\":";
  AppendInt(out, seq);
  out += ",\"t_s\":";
  AppendJsonNumber(out, t_s);
  out += ",\"twin\":";
  AppendJsonStringDump(out, twin_id);
  out += ",\"type\":\"event\",\"wall_unix_ns\":";
  AppendInt(out, wall_unix_ns);
  out.push_back('}');
}

json HelloJson(const TwinSpec& identity, const core::Twin& twin, int64_t server_time_unix_ns) {
  return {{"type", "hello"},
          {"schema_version", kSchemaVersion},
          {"server_time_unix_ns", server_time_unix_ns},
          {"twin", TwinViewJson(identity, twin, false)}};
}

json FleetHelloJson(int64_t server_time_unix_ns) {
  return {{"type", "hello"},
          {"schema_version", kSchemaVersion},
          {"server_time_unix_ns", server_time_unix_ns}};
}

json GapJson(std::string_view twin_id, uint64_t from_seq, uint64_t to_seq) {
  return {{"type", "gap"}, {"twin", twin_id}, {"from_seq", from_seq}, {"to_seq", to_seq}};
}

json ErrorMessageJson(const Problem& problem) {
  return {{"type", "error"}, {"problem", ProblemToJson(problem)}};
}

json PongJson(int64_t server_time_unix_ns) {
  return {{"type", "pong"}, {"server_time_unix_ns", server_time_unix_ns}};
}

json ForecastJson(double horizon_s, const core::Twin& predicted,
                  std::span<const TelemetrySample> trajectory, bool include_trajectory) {
  try {
    const core::TwinState& st = predicted.state();
    json j = {{"horizon_s", JsonNumber(horizon_s)},
              {"t_s", JsonNumber(st.t_s)},
              {"seq", st.seq},
              {"status", StatusWire(st.status)},
              {"fault_reason",
               st.status == core::TwinStatus::kFaulted ? json(st.fault_reason) : json(nullptr)},
              {"config", ConfigJson(predicted.config())},
              {"metrics", MetricsJson(predicted.Metrics())},
              {"state", TelemetryStateJson(predicted.Telemetry())}};
    if (include_trajectory) {
      json traj = json::array();
      for (const TelemetrySample& s : trajectory) traj.push_back(TelemetryStateJson(s));
      j["trajectory"] = std::move(traj);
    }
    return j;
  } catch (...) {
    return json::object();
  }
}

}  // namespace shiptwin::api
