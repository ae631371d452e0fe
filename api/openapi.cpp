#include "api/openapi.h"

#include <string>

#include "api/config_schema.h"
#include "api/measurements.h"
#include "api/polar.h"
#include "api/problem.h"
#include "api/routes.h"
#include "api/twin_codec.h"
#include "api/version.h"
#include "api/views.h"
#include "core/estimator.h"
#include "core/waves.h"

namespace shiptwin::api {

using nlohmann::json;

namespace {

json Ref(std::string_view component) {
  return {{"$ref", "#/components/schemas/" + std::string(component)}};
}

std::string_view LastToken(std::string_view pointer) {
  const size_t slash = pointer.rfind('/');
  return slash == std::string_view::npos ? pointer : pointer.substr(slash + 1);
}

// "Unit: m/s. Range: [3, 10] m/s. Default: 7. Changeable at runtime: PATCH ...".
std::string Describe(const FieldSpec& f) {
  std::string d(f.description);
  if (!d.empty() && d.back() != '.') d += ".";
  if (!f.unit.empty()) d += " Unit: " + std::string(f.unit) + ".";
  const std::string range = RangeText(f);
  if (!range.empty() && f.type != FieldType::kEnum) d += " Range: " + range + ".";
  if (!f.default_note.empty()) d += " Default: " + std::string(f.default_note) + ".";
  if (!f.source_only.empty()) {
    d += " Only on a " + std::string(f.source_only) + " twin (422 on the other source).";
  }
  if (f.runtime_changeable && !f.changed_by.empty()) {
    d += " Changeable while running (" + std::string(f.changed_by) + ").";
  }
  return d;
}

// A table-driven schema; `refs` maps childless object rows to component schemas.
json SchemaFor(std::span<const FieldSpec> table, const FieldSpec& f,
               const std::vector<std::pair<std::string_view, std::string_view>>& refs);

json ObjectSchema(std::span<const FieldSpec> table, std::string_view object_pointer,
                  const std::vector<std::pair<std::string_view, std::string_view>>& refs) {
  json props = json::object();
  json required = json::array();
  for (const FieldSpec* c : ChildFields(table, object_pointer)) {
    props[std::string(LastToken(c->pointer))] = SchemaFor(table, *c, refs);
    if (c->required) required.push_back(std::string(LastToken(c->pointer)));
  }
  json s = {{"type", "object"}, {"additionalProperties", false}, {"properties", props}};
  if (!required.empty()) s["required"] = required;
  return s;
}

json SchemaFor(std::span<const FieldSpec> table, const FieldSpec& f,
               const std::vector<std::pair<std::string_view, std::string_view>>& refs) {
  for (const auto& [ptr, component] : refs) {
    if (ptr == f.pointer) return Ref(component);
  }
  json s = json::object();
  switch (f.type) {
    case FieldType::kNumber:
    case FieldType::kInteger:
      s["type"] = f.type == FieldType::kInteger ? "integer" : "number";
      if (f.type == FieldType::kInteger) s["format"] = "int64";
      if (f.min) {
        s["minimum"] = *f.min;
        if (f.min_exclusive) s["exclusiveMinimum"] = true;
      }
      if (f.max) {
        s["maximum"] = *f.max;
        if (f.max_exclusive) s["exclusiveMaximum"] = true;
      }
      break;
    case FieldType::kString:
      s["type"] = "string";
      if (f.min) s["minLength"] = static_cast<int>(*f.min);
      if (f.max) s["maxLength"] = static_cast<int>(*f.max);
      if (!f.pattern.empty()) s["pattern"] = f.pattern;
      break;
    case FieldType::kBoolean:
      s["type"] = "boolean";
      break;
    case FieldType::kEnum: {
      s["type"] = "string";
      json e = json::array();
      for (std::string_view v : f.enum_values) e.push_back(v);
      s["enum"] = e;
      break;
    }
    case FieldType::kObject:
      s = ObjectSchema(table, f.pointer, refs);
      break;
    case FieldType::kArray:
      s["type"] = "array";
      s["items"] = json::object();
      break;
  }
  if (!f.default_json.empty()) s["default"] = json::parse(f.default_json);
  const std::string d = Describe(f);
  if (!d.empty()) s["description"] = d;
  return s;
}

// Unit of a wire name from its suffix (docs/api.md "Conventions").
std::string UnitOfName(std::string_view name) {
  auto ends = [&](std::string_view suffix) { return name.ends_with(suffix); };
  if (ends("_deg_s")) return "deg/s";
  if (ends("_rad_s")) return "rad/s";
  if (ends("_deg")) return "deg";
  if (ends("_rad")) return "rad";
  if (ends("_mps")) return "m/s";
  if (ends("_unix_ns")) return "ns since the Unix epoch";
  if (ends("_n")) return "N";
  if (ends("_s")) return "s";
  if (ends("_hz")) return "Hz";
  if (ends("_pct")) return "%";
  return "";
}

json NumberProp(std::string_view name, std::string_view what) {
  std::string d(what);
  const std::string unit = UnitOfName(name);
  if (!unit.empty()) d += (d.empty() ? "" : " ") + std::string("Unit: ") + unit + ".";
  json s = {{"type", "number"}, {"nullable", true}};
  if (!d.empty()) s["description"] = d;
  return s;
}

const WireField* TelemetryField(std::string_view name) {
  for (const WireField& f : TelemetrySampleFields()) {
    if (f.name == name) return &f;
  }
  return nullptr;
}

json TelemetryProps(bool frame) {
  json props = json::object();
  for (std::string_view n : TelemetryFieldNames()) {
    const std::string name(n);
    if (name == "twin") {
      if (frame) props[name] = {{"type", "string"}, {"description", "Twin id"}};
    } else if (name == "seq") {
      props[name] = {{"type", "integer"},
                     {"format", "int64"},
                     {"minimum", 0},
                     {"description", "Telemetry frame number, +1 per frame at telemetry_hz"}};
    } else if (name == "status") {
      props[name] = {{"type", "string"}, {"enum", {"running", "paused", "faulted"}}};
    } else if (const WireField* f = TelemetryField(name); f != nullptr && !f->enum_names.empty()) {
      json e = json::array();
      for (std::string_view v : f->enum_names) e.push_back(v);
      props[name] = {{"type", "string"}, {"enum", e}, {"description", std::string(f->description)}};
    } else if (f != nullptr && f->integer) {
      props[name] = {{"type", "integer"},
                     {"format", "int64"},
                     {"minimum", 0},
                     {"description", std::string(f->description)}};
    } else if (name == "tick_wall_unix_ns") {
      if (frame) {
        props[name] = {
            {"type", "integer"},
            {"format", "int64"},
            {"description", "Wall-clock time of the tick. Unit: ns since the Unix epoch."}};
      }
    } else if (f != nullptr) {
      props[name] = NumberProp(name, std::string(f->description) + ".");
    }
  }
  return props;
}

json RequiredAll(const json& props) {
  json r = json::array();
  for (auto it = props.begin(); it != props.end(); ++it) r.push_back(it.key());
  return r;
}

const std::vector<std::pair<std::string_view, std::string_view>> kNoRefs;

// The component schemas, in parts: as one function of nested initialisers, this file took
// more than 4 CPU minutes to compile under ASan+UBSan (under 1 minute in parts).
void AddProblemAndRequestSchemas(json& schemas) {
  const std::vector<std::pair<std::string_view, std::string_view>> change_ref = {
      {"/changes", "RuntimeChange"}};

  schemas["FieldProblem"] = {
      {"type", "object"},
      {"required", {"pointer", "detail"}},
      {"properties",
       {{"pointer", {{"type", "string"}, {"description", "JSON Pointer (RFC 6901) into the body"}}},
        {"detail", {{"type", "string"}}}}}};
  schemas["Problem"] = {
      {"type", "object"},
      {"description", "RFC 9457 problem details (application/problem+json)"},
      {"required", {"type", "title", "status", "detail"}},
      {"properties",
       {{"type", {{"type", "string"}}},
        {"title", {{"type", "string"}}},
        {"status", {{"type", "integer"}}},
        {"detail", {{"type", "string"}}},
        {"errors",
         {{"type", "array"},
          {"description",
           "The bad fields: every one, up to 20 (and pointers of 16 KiB in "
           "all; the first is always listed)"},
          {"items", Ref("FieldProblem")}}},
        {"errors_omitted",
         {{"type", "integer"},
          {"minimum", 1},
          {"description", "How many bad fields `errors` leaves out (present only then)"}}}}}};

  json config = ObjectSchema(TwinConfigFields(), "", kNoRefs);
  config["description"] =
      "Twin configuration: every field optional on input; the effective configuration (all "
      "fields, seed included) on output. Degrees where names say _deg.";
  schemas["TwinConfig"] = config;

  json change = ObjectSchema(RuntimeChangeFields(), "", kNoRefs);
  change["description"] =
      "Runtime changes; partial sea and controller objects merge onto the "
      "current values.";
  schemas["RuntimeChange"] = change;

  json heading = ObjectSchema(TwinConfigFields(), "/heading", kNoRefs);
  heading["required"] = {"setpoint_deg"};
  schemas["HeadingRequest"] = heading;
  json sea = ObjectSchema(TwinConfigFields(), "/sea", kNoRefs);
  sea["minProperties"] = 1;
  sea["description"] =
      "sea_state, or hs_m and t1_s (both or neither), and/or encounter_angle_deg, "
      "encounter_mode; merges onto the current sea.";
  schemas["SeaStateRequest"] = sea;
  json ctl = ObjectSchema(TwinConfigFields(), "/controller", kNoRefs);
  ctl["minProperties"] = 1;
  schemas["ControllerRequest"] = ctl;
  json patch = ObjectSchema(PatchFields(), "", kNoRefs);
  patch["description"] = "RFC 7386 merge patch; null is not allowed for these fields (422).";
  schemas["TwinPatch"] = patch;
  schemas["ForkRequest"] = ObjectSchema(ForkFields(), "", change_ref);
  schemas["ForecastRequest"] = ObjectSchema(ForecastFields(), "", change_ref);
}

// The telemetry frame and state, history, metrics, limits and the effective sea.
void AddTelemetrySchemas(json& schemas) {
  json tprops = TelemetryProps(true);
  json frame_props = {{"type", {{"type", "string"}, {"enum", {"telemetry"}}}}};
  frame_props.update(tprops);
  schemas["TelemetryFrame"] = {{"type", "object"},
                               {"description", "One telemetry frame (WebSocket message)"},
                               {"required", RequiredAll(frame_props)},
                               {"properties", frame_props}};
  json sprops = TelemetryProps(false);
  schemas["TelemetryState"] = {{"type", "object"},
                               {"description", "The latest telemetry fields"},
                               {"required", RequiredAll(sprops)},
                               {"properties", sprops}};
  schemas["TelemetryHistory"] = {
      {"type", "object"},
      {"required", {"twin", "telemetry_hz", "last_s", "history_s", "items"}},
      {"properties",
       {{"twin", {{"type", "string"}, {"description", "Twin id"}}},
        {"telemetry_hz", NumberProp("telemetry_hz", "The twin's telemetry rate.")},
        {"last_s", NumberProp("last_s",
                              "The history returned: the query's last_s, at most "
                              "history_s.")},
        {"history_s", NumberProp("history_s", "Simulated seconds the server keeps (--history-s).")},
        {"items", {{"type", "array"}, {"items", Ref("TelemetryFrame")}}},
        {"next_cursor", {{"type", "string"}, {"nullable", true}}}}}};

  json mprops = json::object();
  for (const WireField& f : MetricFields()) {
    mprops[f.name] = NumberProp(f.name, std::string(f.description) + ".");
  }
  schemas["MetricsBlock"] = {
      {"type", "object"}, {"required", RequiredAll(mprops)}, {"properties", mprops}};
  schemas["Metrics"] = {
      {"type", "object"},
      {"required", {"since_reset", "window"}},
      {"properties",
       {{"since_reset", Ref("MetricsBlock")},
        {"window", Ref("MetricsBlock")},
        {"twin", {{"type", "string"}, {"description", "Twin id (GET .../metrics only)"}}},
        {"t_s", NumberProp("t_s", "Simulated time of the metrics (GET .../metrics only).")},
        {"metrics_window_s",
         NumberProp("metrics_window_s",
                    "Length of the sliding window of `window` (GET .../metrics only).")}}}};
  json lprops = {
      {"rudder_max_deg", NumberProp("rudder_max_deg", "")},
      {"rudder_rate_deg_s", NumberProp("rudder_rate_deg_s", "")},
      {"fin_force_max_n", NumberProp("fin_force_max_n", "K_fin(U) x fin_max.")},
      {"fin_force_rate_n_s", NumberProp("fin_force_rate_n_s", "K_fin(U) x fin_rate. Unit: N/s.")}};
  lprops["fin_force_rate_n_s"]["description"] = "K_fin(U) x fin_rate. Unit: N/s.";
  schemas["Limits"] = {{"type", "object"},
                       {"description", "Effective actuator limits at the current speed"},
                       {"required", RequiredAll(lprops)},
                       {"properties", lprops}};
  json seaeff = {
      {"encounter_angle_deg",
       NumberProp("encounter_angle_deg",
                  "Encounter angle chi(t) now, in (-180, 180] (0 following seas, 180 "
                  "head seas; the wave filter uses |chi|). Unit: deg.")},
      {"wave_direction_deg",
       {{"type", "number"},
        {"nullable", true},
        {"description",
         "Wave direction beta in [0, 360): where the waves travel to, clockwise "
         "from north (chi = beta - psi); null when encounter_mode is fixed (the sea "
         "turns with the ship). Unit: deg."}}},
      {"hs_m", NumberProp("hs_m", "Unit: m.")},
      {"t1_s", NumberProp("t1_s", "")},
      {"omega0_rad_s", NumberProp("omega0_rad_s", "Wave filter centre frequency.")},
      {"wave_rudder_sigma_deg", NumberProp("wave_rudder_sigma_deg", "")},
      {"wave_fin_sigma_n", NumberProp("wave_fin_sigma_n", "")},
      {"kw_fin", NumberProp("kw_fin", "Fin-channel gain K_w,fin. Unit: N s^0.5.")},
      {"kw_rudder", NumberProp("kw_rudder", "Rudder-channel gain K_w,rud. Unit: rad s^0.5.")},
      {"note", {{"type", "string"}, {"nullable", true}}}};
  seaeff["hs_m"]["description"] = "Significant wave height in use. Unit: m.";
  schemas["SeaEffective"] = {{"type", "object"},
                             {"description", "The sea in use and its calibrated wave filter"},
                             {"properties", seaeff}};

  // Measurements (POST /twins/{id}/measurements, the stream's measure op).
}

// A measured twin's estimate of the sea (api/views.h AppendEstimateSeaJson).
void AddSeaEstimateSchemas(json& schemas) {
  const json boolean = {{"type", "boolean"}};
  // The numbers listed once with the writer (api/views.h SeaEstimateNumbers).
  const auto numbers = [](json& props, std::span<const SeaEstimateNumber> list) {
    for (const SeaEstimateNumber& n : list)
      props[std::string(n.name)] = NumberProp(n.name, n.description);
  };
  json roll = {{"estimated", {{"type", "boolean"}, {"description", "sea_estimation.roll_mode"}}}};
  numbers(roll, SeaEstimateRollNumbers());
  json steady = json::object();
  numbers(steady, SeaEstimateSteadyNumbers());
  // The prior is the configured sea's wave filter: those members of SeaEffective.
  json prior = json::object();
  for (const char* name : {"omega0_rad_s", "kw_fin", "kw_rudder", "hs_m", "t1_s"}) {
    prior[name] = schemas.at("SeaEffective").at("properties").at(name);
  }
  const json branch = {
      {"omega_wave_rad_s", NumberProp("omega_wave_rad_s", "The wave frequency of this branch.")},
      {"t1_s", NumberProp("t1_s", "")},
      {"t1_sd_s", NumberProp("t1_sd_s", "Null when not finite (the tangent point).")},
      {"hs_m", NumberProp("hs_m", "")},
      {"hs_sd_m", NumberProp("hs_sd_m", "")},
      {"preset", {{"type", "integer"}, {"minimum", 0}, {"maximum", 6}}},
      {"in_calibration", boolean},
      {"overtaking", boolean},
      {"beyond_peak",
       {{"type", "boolean"},
        {"description",
         "The estimate is above the highest encounter frequency of these following seas, "
         "within 2 sd: the branch is that peak"}}}};
  schemas["SeaBranch"] = {{"type", "object"},
                          {"description",
                           "One wave frequency that meets the ship at the estimated encounter "
                           "frequency, as Hs and T1"},
                          {"required", RequiredAll(branch)},
                          {"properties", branch}};
  json props = {
      {"rudder_observable",
       {{"type", "boolean"},
        {"description", "The data pinned K_w,rud: its spread is below half its prior's"}}},
      {"roll_mode", {{"type", "object"}, {"required", RequiredAll(roll)}, {"properties", roll}}},
      {"steady",
       {{"type", "object"},
        {"description",
         "The steady offsets estimated beside the sea (what the waves' filters, with no response "
         "at frequency 0, cannot hold)"},
        {"required", RequiredAll(steady)},
        {"properties", steady}}},
      {"prior",
       {{"type", "object"},
        {"description", "The configured sea's"},
        {"required", RequiredAll(prior)},
        {"properties", prior}}},
      {"hs_m", NumberProp("hs_m", "The chosen branch's.")},
      {"hs_sd_m", NumberProp("hs_sd_m", "")},
      {"t1_s", NumberProp("t1_s", "The chosen branch's.")},
      {"t1_sd_s", NumberProp("t1_sd_s", "")},
      {"branch",
       {{"type", "integer"}, {"nullable", true}, {"minimum", 0}, {"description", "Index chosen"}}},
      {"branch_rule", {{"type", "string"}, {"enum", {"nearest_prior_t1"}}}},
      {"branches", {{"type", "array"}, {"maxItems", 3}, {"items", Ref("SeaBranch")}}},
      {"note", {{"type", "string"}, {"nullable", true}}}};
  numbers(props, SeaEstimateNumbers());
  schemas["SeaEstimate"] = {{"type", "object"},
                            {"description",
                             "The sea a measured twin estimates (sea_estimation.enabled): "
                             "docs/api.md \"Sea estimation\""},
                            {"required", RequiredAll(props)},
                            {"properties", props}};
}

// Measurements in, their acks and the estimate.
void AddMeasurementSchemas(json& schemas) {
  json item = ObjectSchema(MeasurementItemFields(), "", kNoRefs);
  item["description"] =
      "One sample of a ship's sensors: t_s (the ship's clock) and any of the channels; an "
      "absent channel is not measured. Signs as in docs/api.md, Sign conventions (the NMEA and "
      "Signal K rudder angle is -delta_deg).";
  schemas["MeasurementItem"] = item;
  schemas["MeasurementBatch"] = {
      {"type", "object"},
      {"additionalProperties", false},
      {"required", {"items"}},
      {"description",
       "application/json: {\"items\": [...]}, in time order; each item is applied or "
       "rejected on its own"},
      {"properties",
       {{"items",
         {{"type", "array"},
          {"maxItems", kMaxMeasurementItems},
          {"items", Ref("MeasurementItem")}}}}}};
  schemas["MeasurementRejection"] = {
      {"type", "object"},
      {"required", {"index", "pointer", "reason", "detail"}},
      {"properties",
       {{"index",
         {{"type", "integer"},
          {"format", "int64"},
          {"minimum", 0},
          {"description", "The item's index in the batch (CSV: data row, from 0)"}}},
        {"pointer",
         {{"type", "string"},
          {"description", "JSON Pointer of the bad item or field (/items/3/phi_deg)"}}},
        {"reason",
         {{"type", "string"},
          {"description",
           "Why, as counted by shiptwin_measurements_rejected_total{reason} (docs/api.md, "
           "Measurements)"}}},
        {"detail", {{"type", "string"}}}}}};
  json tracking_names = json::array();
  for (std::string_view n : core::kTrackingStatusNames) tracking_names.push_back(n);
  const json ack_props = {
      {"accepted",
       {{"type", "integer"},
        {"format", "int64"},
        {"minimum", 0},
        {"description", "Items applied to the twin"}}},
      {"rejected", {{"type", "array"}, {"items", Ref("MeasurementRejection")}}},
      {"ignored",
       {{"type", "integer"},
        {"format", "int64"},
        {"minimum", 0},
        {"description", "Known NMEA sentences with no estimator channel, skipped"}}},
      {"t_s", NumberProp("t_s", "The twin's time after the batch.")},
      {"tracking",
       {{"type", "string"}, {"enum", tracking_names}, {"description", "Tracking status now"}}}};
  schemas["MeasurementAck"] = {
      {"type", "object"}, {"required", RequiredAll(ack_props)}, {"properties", ack_props}};
  json ws_ack = {{"type", {{"type", "string"}, {"enum", {"measure_ack"}}}}};
  ws_ack.update(ack_props);
  schemas["MeasureAckMessage"] = {
      {"type", "object"},
      {"description", "The answer to a measure op, as the POST's 202 body"},
      {"required", RequiredAll(ws_ack)},
      {"properties", ws_ack}};
  json sd_props = json::object();
  for (std::string_view n : EstimateSdNames()) {
    sd_props[std::string(n)] = NumberProp(n, "Standard deviation (null before the first item).");
  }
  const json estimate_props = {
      {"tracking", {{"type", "string"}, {"enum", tracking_names}}},
      {"nis", NumberProp("nis", "Normalised innovation squared of the last update.")},
      {"nis_dof", {{"type", "integer"}, {"format", "int64"}, {"minimum", 0}}},
      {"nis_inside",
       NumberProp("nis_inside",
                  "Recent fraction of updates with NIS inside its 95 % chi-square band.")},
      {"updates", {{"type", "integer"}, {"format", "int64"}, {"minimum", 0}}},
      {"gated",
       {{"type", "integer"},
        {"format", "int64"},
        {"minimum", 0},
        {"description", "Channels left out by the outlier gate"}}},
      {"resets",
       {{"type", "integer"},
        {"format", "int64"},
        {"minimum", 0},
        {"description", "Re-initialisations after a gap too long to predict across"}}},
      {"origin_s", NumberProp("origin_s", "Ship time of t_s = 0 (null before the first item).")},
      {"clock_offset_s",
       NumberProp("clock_offset_s",
                  "Server arrival Unix time minus ship time, the minimum over recent items "
                  "(null until a timed item arrived).")},
      {"last_item_age_s",
       NumberProp("last_item_age_s", "Server time since the last applied item.")},
      {"sd", {{"type", "object"}, {"required", RequiredAll(sd_props)}, {"properties", sd_props}}}};
  schemas["Estimate"] = {{"type", "object"},
                         {"description", "A measured twin's estimator (measured twins only)"},
                         {"required", RequiredAll(estimate_props)},
                         {"properties", estimate_props}};
  schemas["Estimate"]["properties"]["sea"] = Ref("SeaEstimate");
  AddSeaEstimateSchemas(schemas);
}

// The twin's views, lists, events, forecasts and the server's own documents.
void AddViewSchemas(json& schemas) {
  schemas["TwinView"] = {
      {"type", "object"},
      {"required", {"id", "name", "status", "fault_reason", "t_s", "seq", "config", "metrics"}},
      {"properties",
       {{"id", {{"type", "string"}, {"pattern", "^[a-z0-9][a-z0-9-]{0,35}$"}}},
        {"name", {{"type", "string"}}},
        {"status", {{"type", "string"}, {"enum", {"running", "paused", "faulted"}}}},
        {"fault_reason", {{"type", "string"}, {"nullable", true}}},
        {"t_s", NumberProp("t_s", "Simulated time since reset.")},
        {"seq", {{"type", "integer"}, {"format", "int64"}}},
        {"config", Ref("TwinConfig")},
        {"state", Ref("TelemetryState")},
        {"metrics", Ref("Metrics")},
        {"limits", Ref("Limits")},
        {"sea_effective", Ref("SeaEffective")},
        {"estimate", Ref("Estimate")},
        {"real_time_factor",
         {{"type", "number"},
          {"description",
           "Simulated seconds per wall second over the last completed second of "
           "scheduling (0 when not running)"}}},
        {"tick_lateness_max_s",
         {{"type", "number"}, {"description", "Worst tick lateness in that window. Unit: s."}}},
        {"forked_from",
         {{"type", "string"}, {"description", "The parent's id (in the answer to a fork)"}}}}}};
  schemas["TwinList"] = {
      {"type", "object"},
      {"required", {"scope", "items", "next_cursor"}},
      {"properties",
       {{"scope",
         {{"type", "string"},
          {"enum", {"replica"}},
          {"description", "The list holds this server's twins (each replica lists its own)"}}},
        {"items", {{"type", "array"}, {"items", Ref("TwinView")}}},
        {"next_cursor", {{"type", "string"}, {"nullable", true}}}}}};
  json kinds = json::array();
  for (EventKind k : AllEventKinds()) kinds.push_back(ToWire(k));
  schemas["Event"] = {{"type", "object"},
                      {"required", {"type", "kind", "twin", "t_s", "seq", "details"}},
                      {"properties",
                       {{"type", {{"type", "string"}, {"enum", {"event"}}}},
                        {"kind", {{"type", "string"}, {"enum", kinds}}},
                        {"twin", {{"type", "string"}}},
                        {"t_s", NumberProp("t_s", "")},
                        {"seq", {{"type", "integer"}, {"format", "int64"}}},
                        {"details", {{"type", "object"}}},
                        {"event_id", {{"type", "integer"}, {"format", "int64"}}},
                        {"wall_unix_ns", {{"type", "integer"}, {"format", "int64"}}}}}};
  schemas["EventList"] = {{"type", "object"},
                          {"required", {"items"}},
                          {"properties",
                           {{"twin", {{"type", "string"}}},
                            {"items", {{"type", "array"}, {"items", Ref("Event")}}},
                            {"next_cursor", {{"type", "string"}, {"nullable", true}}}}}};
  schemas["ForecastResult"] = {
      {"type", "object"},
      {"required", {"horizon_s", "t_s", "seq", "status", "metrics", "state"}},
      {"properties",
       {{"horizon_s", NumberProp("horizon_s", "")},
        {"t_s", NumberProp("t_s", "Predicted simulated time at the end.")},
        {"seq", {{"type", "integer"}, {"format", "int64"}}},
        {"status", {{"type", "string"}, {"enum", {"running", "paused", "faulted"}}}},
        {"fault_reason", {{"type", "string"}, {"nullable", true}}},
        {"config", Ref("TwinConfig")},
        {"metrics", Ref("Metrics")},
        {"state", Ref("TelemetryState")},
        {"trajectory", {{"type", "array"}, {"items", Ref("TelemetryState")}}},
        {"twin", {{"type", "string"}}},
        {"from_t_s", NumberProp("from_t_s", "Simulated time the forecast started from.")},
        {"from_seq", {{"type", "integer"}, {"format", "int64"}}},
        {"horizon", Ref("MetricsBlock")},
        {"ensemble", Ref("Ensemble")}}}};
  // The statistics of one metric over an ensemble's members (core::Describe).
  json spread_props = {
      {"mean", {{"type", "number"}, {"nullable", true}, {"description", "Mean over the members."}}},
      {"sd",
       {{"type", "number"},
        {"nullable", true},
        {"description", "Sample standard deviation (divisor N - 1; 0 when N = 1)."}}},
      {"p10",
       {{"type", "number"},
        {"nullable", true},
        {"description",
         "10 % percentile, linear between order statistics (numpy's default): "
         "x[floor(h)] + (h - floor(h)) (x[floor(h) + 1] - x[floor(h)]), h = (N - 1) 0.1."}}},
      {"p90",
       {{"type", "number"},
        {"nullable", true},
        {"description", "90 % percentile, the same rule."}}}};
  schemas["EnsembleSpread"] = {
      {"type", "object"}, {"required", RequiredAll(spread_props)}, {"properties", spread_props}};
  json ensemble_metrics = json::object();
  for (const WireField& f : MetricFields()) {
    ensemble_metrics[f.name] = Ref("EnsembleSpread");
  }
  schemas["Ensemble"] = {
      {"type", "object"},
      {"description",
       "An ensemble forecast's members: each member's metrics over the horizon only, "
       "described over the members (docs/api.md \"Forecast\")."},
      {"required", {"n", "seeds", "metrics"}},
      {"properties",
       {{"n", {{"type", "integer"}, {"minimum", 1}, {"maximum", 100}}},
        {"seeds",
         {{"type", "array"},
          {"description",
           "Each member's wave seed: member 0 the twin's (after the changes), member k "
           "DeriveSeed(seed, k)."},
          {"items", {{"type", "integer"}, {"format", "int64"}, {"minimum", 0}}}}},
        {"metrics",
         {{"type", "object"},
          {"required", RequiredAll(ensemble_metrics)},
          {"properties", ensemble_metrics}}}}}};
  schemas["Version"] = {{"type", "object"},
                        {"required", {"version", "api_version", "schema_version"}},
                        {"properties",
                         {{"version", {{"type", "string"}}},
                          {"api_version", {{"type", "string"}}},
                          {"schema_version", {{"type", "string"}}},
                          {"build", {{"type", "object"}}}}}};
  // GET /nmea: the NMEA 0183 sources (docs/api.md "NMEA 0183").
  schemas["NmeaInfo"] = {
      {"type", "object"},
      {"required", {"tcp", "default_hz", "min_hz", "max_hz"}},
      {"additionalProperties", false},
      {"properties",
       {{"tcp",
         {{"type", "object"},
          {"nullable", true},
          {"required", {"host", "port", "twin", "hz"}},
          {"additionalProperties", false},
          {"properties",
           {{"host", {{"type", "string"}, {"description", "The address the port binds"}}},
            {"port", {{"type", "integer"}, {"minimum", 1}, {"maximum", 65535}}},
            {"twin", {{"type", "string"}, {"description", "The twin it streams"}}},
            {"hz", {{"type", "number"}, {"description", "Sentence sets per second"}}}}},
          {"description", "The --nmea-port TCP source; null when the server has none"}}},
        {"default_hz", {{"type", "number"}, {"description", "GET /twins/{id}/nmea without hz"}}},
        {"min_hz", {{"type", "number"}}},
        {"max_hz", {{"type", "number"}}}}}};
  // GET /sea-states: the presets a configuration's sea.sea_state names (api/sea_states.h).
  schemas["SeaStatePreset"] = {
      {"type", "object"},
      {"required", {"sea_state", "hs_m", "t1_s"}},
      {"properties",
       {{"sea_state",
         {{"type", "integer"},
          {"format", "int64"},
          {"minimum", 0},
          {"maximum", core::kMaxSeaState},
          {"description", "The preset's number, as in TwinConfig sea.sea_state"}}},
        {"hs_m",
         {{"type", "number"},
          {"minimum", 0},
          {"description", "Significant wave height of the preset (0: calm, no waves). Unit: m."}}},
        {"t1_s",
         {{"type", "number"},
          {"minimum", 0},
          {"exclusiveMinimum", true},
          {"description", "Mean wave period T1 of the preset. Unit: s."}}}}}};
  schemas["SeaStateList"] = {{"type", "object"},
                             {"required", {"items"}},
                             {"properties",
                              {{"items",
                                {{"type", "array"},
                                 {"description", "Every preset, from 0 (calm) up, in order"},
                                 {"items", Ref("SeaStatePreset")}}}}}};
  schemas["Probe"] = {
      {"type", "object"},
      {"properties", {{"status", {{"type", "string"}, {"enum", {"live", "ready"}}}}}}};
  schemas["OpenApiDocument"] = {{"type", "object"}, {"description", "An OpenAPI 3.0 document"}};

  // WebSocket messages (after the 101 upgrade).
  schemas["HelloMessage"] = {{"type", "object"},
                             {"required", {"type", "schema_version", "server_time_unix_ns"}},
                             {"properties",
                              {{"type", {{"type", "string"}, {"enum", {"hello"}}}},
                               {"schema_version", {{"type", "string"}}},
                               {"server_time_unix_ns", {{"type", "integer"}, {"format", "int64"}}},
                               {"twin", Ref("TwinView")}}}};
  schemas["GapMessage"] = {{"type", "object"},
                           {"required", {"type", "from_seq", "to_seq"}},
                           {"properties",
                            {{"type", {{"type", "string"}, {"enum", {"gap"}}}},
                             {"twin", {{"type", "string"}}},
                             {"from_seq", {{"type", "integer"}, {"format", "int64"}}},
                             {"to_seq", {{"type", "integer"}, {"format", "int64"}}}}}};
  schemas["ErrorMessage"] = {
      {"type", "object"},
      {"required", {"type", "problem"}},
      {"properties",
       {{"type", {{"type", "string"}, {"enum", {"error"}}}}, {"problem", Ref("Problem")}}}};
  schemas["PongMessage"] = {
      {"type", "object"},
      {"required", {"type"}},
      {"properties",
       {{"type", {{"type", "string"}, {"enum", {"pong"}}}},
        {"server_time_unix_ns", {{"type", "integer"}, {"format", "int64"}}}}}};
  schemas["ServerMessage"] = {
      {"description", "Server-to-client WebSocket message, discriminated by type"},
      {"oneOf",
       {Ref("HelloMessage"), Ref("TelemetryFrame"), Ref("Event"), Ref("GapMessage"),
        Ref("ErrorMessage"), Ref("PongMessage"), Ref("MeasureAckMessage"), Ref("JobMessage")}}};

  // Signal K v1 (docs/api.md "Signal K"): the documents are the specification's; where its data
  // model is open (vessels by key, the tree below a vessel) the schemas are too.
}

// Polar jobs (docs/api.md "Polar jobs"; api/polar.h, server/jobs.h).
void AddJobSchemas(json& schemas) {
  json req = ObjectSchema(PolarFields(), "", kNoRefs);
  req["properties"]["headings_deg"]["items"] = {
      {"type", "number"}, {"minimum", 0}, {"maximum", 360}, {"exclusiveMaximum", true}};
  req["properties"]["headings_deg"]["minItems"] = 1;
  req["properties"]["headings_deg"]["maxItems"] = kMaxPolarCourses;
  req["properties"]["headings_deg"]["uniqueItems"] = true;
  req["properties"]["speeds_mps"]["items"] = {{"type", "number"}, {"minimum", 3}, {"maximum", 10}};
  req["properties"]["speeds_mps"]["minItems"] = 1;
  req["properties"]["speeds_mps"]["maxItems"] = kMaxPolarSpeeds;
  req["properties"]["speeds_mps"]["uniqueItems"] = true;
  req["description"] =
      "Every member optional (no body: the defaults). The grid is headings x speeds; cells "
      "are listed heading-major.";
  schemas["PolarRequest"] = req;
  const json integer = {{"type", "integer"}, {"format", "int64"}};
  const json progress = {
      {"type", "object"},
      {"required", {"cells_done", "cells_total", "simulated_s"}},
      {"properties",
       {{"cells_done", integer},
        {"cells_total", integer},
        {"simulated_s", NumberProp("simulated_s", "Simulated time run so far (all cells).")},
        {"eta_s", NumberProp("eta_s", "Wall time left, estimated; null until a cell is done.")}}}};
  json mean_se = {{"type", "object"},
                  {"required", {"mean", "se"}},
                  {"properties",
                   {{"mean", {{"type", "number"}}},
                    {"se",
                     {{"type", "number"},
                      {"nullable", true},
                      {"description", "Standard error of the mean over the seeds (null: one)"}}}}}};
  schemas["MeanSe"] = mean_se;
  json cell_props = {
      {"course_deg", NumberProp("course_deg", "Heading setpoint of the cell, clockwise from N.")},
      {"speed_mps", NumberProp("speed_mps", "")},
      {"encounter_angle_deg",
       NumberProp("encounter_angle_deg",
                  "chi = beta - course in (-180, 180] (0 following, 180 head seas).")},
      {"encounter_frequency_rad_s",
       NumberProp("encounter_frequency_rad_s",
                  "The wave filter's centre omega0 met on that course (mean over seeds).")},
      {"settle_s", {{"type", "array"}, {"items", {{"type", "number"}}}}},
      {"settled", {{"type", "boolean"}}},
      {"faulted", {{"type", "boolean"}}},
      {"feasible", {{"type", "boolean"}}},
      {"violates", {{"type", "array"}, {"items", {{"type", "string"}}}}}};
  for (const PolarCellMetric& m : PolarCellMetrics())
    cell_props[std::string(m.name)] = Ref("MeanSe");
  json cell_required = json::array();
  for (const auto& [k, v] : cell_props.items()) cell_required.push_back(k);
  schemas["PolarCell"] = {
      {"type", "object"}, {"required", cell_required}, {"properties", cell_props}};
  const json nullable_number = {{"type", "number"}, {"nullable", true}};
  // The answer's criteria: every member of the body's (PolarFields), null when not applied.
  json result_criteria = json::object();
  for (const FieldSpec* f : ChildFields(PolarFields(), "/criteria")) {
    result_criteria[std::string(f->pointer.substr(f->pointer.rfind('/') + 1))] = nullable_number;
  }
  schemas["PolarResult"] = {
      {"type", "object"},
      {"required",
       {"wave_direction_deg", "current", "controller", "horizon_s", "seeds", "criteria",
        "headings_deg", "speeds_mps", "changes", "cells", "recommended"}},
      {"properties",
       {{"wave_direction_deg",
         NumberProp("wave_direction_deg",
                    "beta, where the waves travel to, clockwise from north, held in space.")},
        {"current",
         {{"type", "object"},
          {"properties",
           {{"course_deg", NumberProp("course_deg", "")},
            {"speed_mps", NumberProp("speed_mps", "")}}}}},
        {"controller", {{"type", "string"}, {"enum", {"vsc", "baseline", "rudder_only"}}}},
        {"horizon_s", NumberProp("horizon_s", "")},
        {"seeds", {{"type", "array"}, {"items", integer}}},
        {"criteria", {{"type", "object"}, {"properties", result_criteria}}},
        {"headings_deg", {{"type", "array"}, {"items", {{"type", "number"}}}}},
        {"speeds_mps", {{"type", "array"}, {"items", {{"type", "number"}}}}},
        {"changes", Ref("RuntimeChange")},
        {"cells", {{"type", "array"}, {"items", Ref("PolarCell")}}},
        {"recommended",
         {{"type", "object"},
          {"nullable", true},
          {"description", "The feasible cell nearest the current course and speed"},
          {"properties",
           {{"course_deg", NumberProp("course_deg", "")},
            {"speed_mps", NumberProp("speed_mps", "")},
            {"cell", integer}}}}}}}};
  const json status = {{"type", "string"},
                       {"enum", {"queued", "running", "done", "failed", "cancelled"}}};
  schemas["Job"] = {
      {"type", "object"},
      {"required", {"id", "kind", "twin", "status", "from_t_s", "from_seq", "request", "progress"}},
      {"properties",
       {{"id", {{"type", "string"}}},
        {"kind", {{"type", "string"}, {"enum", {"polar"}}}},
        {"twin", {{"type", "string"}}},
        {"status", status},
        {"from_t_s", NumberProp("from_t_s", "Simulated time of the state the job starts from.")},
        {"from_seq", integer},
        {"request", Ref("PolarRequest")},
        {"progress", progress},
        {"elapsed_s", NumberProp("elapsed_s", "Wall time since it started running.")},
        {"error", {{"type", "string"}}},
        {"result", Ref("PolarResult")}}}};
  schemas["JobList"] = {{"type", "object"},
                        {"required", {"items"}},
                        {"properties", {{"items", {{"type", "array"}, {"items", Ref("Job")}}}}}};
  schemas["JobMessage"] = {{"type", "object"},
                           {"required", {"type", "twin", "job", "kind", "status", "progress"}},
                           {"properties",
                            {{"type", {{"type", "string"}, {"enum", {"job"}}}},
                             {"twin", {{"type", "string"}}},
                             {"job", {{"type", "string"}}},
                             {"kind", {{"type", "string"}, {"enum", {"polar"}}}},
                             {"status", status},
                             {"progress", progress}}}};
}

// Signal K.
void AddSignalKSchemas(json& schemas) {
  const json any_object = {{"type", "object"}, {"additionalProperties", true}};
  schemas["SignalKDiscovery"] = {{"type", "object"},
                                 {"required", {"endpoints", "server"}},
                                 {"properties",
                                  {{"endpoints",
                                    {{"type", "object"},
                                     {"required", {"v1"}},
                                     {"properties",
                                      {{"v1",
                                        {{"type", "object"},
                                         {"required", {"version", "signalk-http", "signalk-ws"}},
                                         {"properties",
                                          {{"version", {{"type", "string"}}},
                                           {"signalk-http", {{"type", "string"}}},
                                           {"signalk-ws", {{"type", "string"}}}}}}}}}}},
                                   {"server",
                                    {{"type", "object"},
                                     {"required", {"id", "version"}},
                                     {"properties",
                                      {{"id", {{"type", "string"}, {"enum", {"shiptwin"}}}},
                                       {"version", {{"type", "string"}}}}}}}}}};
  schemas["SignalKVessel"] = {
      {"type", "object"},
      {"description",
       "One twin: uuid, name and the leaves of docs/api.md \"Signal K\", each {value, $source, "
       "timestamp, meta {units, description}}"},
      {"required", {"uuid", "name"}},
      {"properties", {{"uuid", {{"type", "string"}}}, {"name", {{"type", "string"}}}}},
      {"additionalProperties", true}};
  schemas["SignalKVessels"] = {{"type", "object"},
                               {"description", "Vessels by key (urn:mrn:signalk:uuid:<uuid>)"},
                               {"additionalProperties", Ref("SignalKVessel")}};
  schemas["SignalKSources"] = any_object;
  schemas["SignalKModel"] = {{"type", "object"},
                             {"required", {"version", "self", "vessels", "sources"}},
                             {"properties",
                              {{"version", {{"type", "string"}}},
                               {"self", {{"type", "string"}}},
                               {"vessels", Ref("SignalKVessels")},
                               {"sources", Ref("SignalKSources")}}}};
  schemas["SignalKSelf"] = {{"type", "string"},
                            {"description", "The self vessel's context, vessels.urn:mrn:..."}};
  schemas["SignalKValue"] = {
      {"description", "The part of the vessel's tree at the path: a branch, a leaf or a value"}};
  schemas["SignalKHello"] = {{"type", "object"},
                             {"required", {"name", "version", "roles"}},
                             {"properties",
                              {{"name", {{"type", "string"}}},
                               {"version", {{"type", "string"}}},
                               {"timestamp", {{"type", "string"}}},
                               {"self", {{"type", "string"}}},
                               {"roles", {{"type", "array"}, {"items", {{"type", "string"}}}}}}}};
  schemas["SignalKDelta"] = {
      {"type", "object"},
      {"required", {"context", "updates"}},
      {"properties",
       {{"context", {{"type", "string"}}},
        {"updates",
         {{"type", "array"},
          {"items",
           {{"type", "object"},
            {"properties",
             {{"source", any_object},
              {"timestamp", {{"type", "string"}}},
              {"values",
               {{"type", "array"},
                {"items",
                 {{"type", "object"},
                  {"required", {"path", "value"}},
                  {"properties", {{"path", {{"type", "string"}}}, {"value", json::object()}}}}}}},
              {"meta",
               {{"type", "array"},
                {"items",
                 {{"type", "object"},
                  {"required", {"path", "value"}},
                  {"properties",
                   {{"path", {{"type", "string"}}},
                    {"value",
                     {{"type", "object"},
                      {"properties",
                       {{"units", {{"type", "string"}}},
                        {"description", {{"type", "string"}}}}}}}}}}}}}}}}}}}}}};
  schemas["SignalKResponse"] = {{"type", "object"},
                                {"required", {"state", "statusCode"}},
                                {"properties",
                                 {{"requestId", {{"type", "string"}}},
                                  {"state", {{"type", "string"}, {"enum", {"COMPLETED"}}}},
                                  {"statusCode", {{"type", "integer"}}},
                                  {"message", {{"type", "string"}}}}}};
  schemas["SignalKStreamMessage"] = {
      {"description", "Signal K stream message: hello, delta, or an answer to a client message"},
      {"oneOf", {Ref("SignalKHello"), Ref("SignalKDelta"), Ref("SignalKResponse")}}};
}

json Components() {
  json schemas = json::object();
  AddProblemAndRequestSchemas(schemas);
  AddTelemetrySchemas(schemas);
  AddMeasurementSchemas(schemas);
  AddViewSchemas(schemas);
  AddJobSchemas(schemas);
  AddSignalKSchemas(schemas);
  json comps = {{"schemas", schemas}};
  comps["securitySchemes"] = {
      {"bearerAuth",
       {{"type", "http"},
        {"scheme", "bearer"},
        {"description", "The --api-key / --read-key value, when the server is started with one"}}},
      {"accessToken",
       {{"type", "apiKey"},
        {"in", "query"},
        {"name", "access_token"},
        {"description", "The key on a WebSocket upgrade (browsers cannot set headers)"}}}};
  return comps;
}

json ProblemResponse(int status) {
  return {{"description", std::string(StatusTitle(status))},
          {"content", {{std::string(kProblemContentType), {{"schema", Ref("Problem")}}}}}};
}

json Operation(const Route& r) {
  json op = {{"operationId", r.operation_id}, {"summary", r.summary}, {"tags", {r.tag}}};
  json params = json::array();
  if (r.path.find("{vessel}") != std::string_view::npos) {
    params.push_back({{"name", "vessel"},
                      {"in", "path"},
                      {"required", true},
                      {"description", "Vessel key (urn:mrn:signalk:uuid:<uuid>) or self"},
                      {"schema", {{"type", "string"}}}});
  }
  if (r.path.find("{path}") != std::string_view::npos) {
    params.push_back({{"name", "path"},
                      {"in", "path"},
                      {"required", true},
                      {"description",
                       "One or more segments below the vessel, separated by / (a Signal K path "
                       "with / for .), e.g. navigation/headingTrue/value"},
                      {"schema", {{"type", "string"}}}});
  }
  if (r.path.find("{job}") != std::string_view::npos) {
    params.push_back({{"name", "job"},
                      {"in", "path"},
                      {"required", true},
                      {"description", "Job id (from the Location of POST /twins/{id}/polar)"},
                      {"schema", {{"type", "string"}, {"pattern", "^j-[a-z0-9]{12}$"}}}});
  }
  if (r.path.find("{id}") != std::string_view::npos) {
    params.push_back({{"name", "id"},
                      {"in", "path"},
                      {"required", true},
                      {"description", "Twin id"},
                      {"schema", {{"type", "string"}, {"pattern", "^[a-z0-9][a-z0-9-]{0,35}$"}}}});
  }
  if (r.id == RouteId::kCreateTwin) {
    params.push_back({{"name", "X-Twin-Id"},
                      {"in", "header"},
                      {"required", false},
                      {"description", "Client-chosen id (else the server makes one)"},
                      {"schema", {{"type", "string"}, {"pattern", "^[a-z0-9][a-z0-9-]{0,35}$"}}}});
  }
  for (const FieldSpec& q : r.query) {
    json schema = SchemaFor(r.query, q, {});
    std::string desc = schema.value("description", "");
    schema.erase("description");
    params.push_back({{"name", q.pointer},
                      {"in", "query"},
                      {"required", false},
                      {"description", desc},
                      {"schema", schema}});
  }
  if (r.websocket && r.id != RouteId::kSignalKStream) {
    params.push_back(
        {{"name", "Sec-WebSocket-Protocol"},
         {"in", "header"},
         {"required", false},
         {"description",
          "Subprotocols the client accepts, in its order of preference: shiptwin.bin.v1 "
          "(telemetry as binary frames, everything else JSON text) or shiptwin.json.v1 (JSON, "
          "the default). The first of them offered is selected; unknown tokens are ignored."},
         {"schema", {{"type", "string"}}}});
  }
  if (!params.empty()) op["parameters"] = params;
  if (!r.request_schema.empty()) {
    json content = json::object();
    for (std::string_view ct : r.request_content_types) {
      if (ct == "text/csv") {
        content[std::string(ct)] = {
            {"schema",
             {{"type", "string"},
              {"description",
               "A header row naming MeasurementItem fields (t_s and any subset, any order), "
               "then one row per item; an empty cell is an absent channel"}}}};
      } else if (ct == "text/plain") {
        content[std::string(ct)] = {
            {"schema",
             {{"type", "string"},
              {"description",
               "NMEA 0183 sentences, one per line: one sample, stamped on arrival minus "
               "sensors.nmea_latency_s"}}}};
      } else {
        content[std::string(ct)] = {{"schema", Ref(r.request_schema)}};
      }
    }
    op["requestBody"] = {{"required", r.request_body_required}, {"content", content}};
  }
  json responses = json::object();
  auto success = [&](int status) {
    json resp = {{"description", std::string(r.summary)}};
    if (status == 201) resp["description"] = "Created";
    if (status == 200 && r.id == RouteId::kPutTwin) {
      resp["description"] = "Exists with an identical configuration";
    }
    if (status == 204) resp["description"] = "Deleted";
    if (status == 204 && r.id == RouteId::kDeleteJob) resp["description"] = "Forgotten";
    if (status == 204) {
      // No body, whatever the route's other answers carry.
    } else if (r.id == RouteId::kSignalKStream) {
      resp["description"] =
          "Switching Protocols (WebSocket). Each server message is one SignalKStreamMessage "
          "(a text message): the hello, then deltas (a meta delta first for each vessel)";
      resp["content"] = {{"application/json", {{"schema", Ref("SignalKStreamMessage")}}}};
    } else if (r.websocket) {
      resp["description"] =
          "Switching Protocols (WebSocket). Each server message is one ServerMessage object "
          "(a text message), except that with the subprotocol shiptwin.bin.v1 telemetry frames "
          "are binary messages (docs/api.md, Binary telemetry frames).";
      resp["content"] = {{"application/json", {{"schema", Ref("ServerMessage")}}}};
      resp["headers"] = {
          {"Sec-WebSocket-Protocol",
           {{"description",
             "The subprotocol selected from the request's: shiptwin.bin.v1 or shiptwin.json.v1; "
             "absent when none of them was offered (the stream is then JSON)"},
            {"schema", {{"type", "string"}, {"enum", {"shiptwin.bin.v1", "shiptwin.json.v1"}}}}}}};
    } else if (!r.response_content_type.empty()) {
      json content = json::object();
      content[std::string(r.response_content_type)] = {{"schema", r.response_schema.empty()
                                                                      ? json{{"type", "string"}}
                                                                      : Ref(r.response_schema)}};
      for (std::string_view alt : r.alt_response_content_types) {
        content[std::string(alt)] = {{"schema", {{"type", "string"}}}};
      }
      resp["content"] = content;
    }
    if (status == 201) {
      resp["headers"] = {
          {"Location", {{"description", "URL of the new twin"}, {"schema", {{"type", "string"}}}}}};
    }
    if (status == 202 && r.id == RouteId::kPolarTwin) {
      resp["headers"] = {
          {"Location", {{"description", "URL of the job"}, {"schema", {{"type", "string"}}}}}};
    }
    responses[std::to_string(status)] = resp;
  };
  success(r.success_status);
  for (int s : r.other_success_statuses) success(s);
  for (int s : r.error_statuses) responses[std::to_string(s)] = ProblemResponse(s);
  if (r.websocket) {
    // Anything but the upgrade (a plain GET, a bad Origin, an unknown twin) is a problem.
    responses["default"] = ProblemResponse(0);
    responses["default"]["description"] = "The upgrade was refused";
  }
  if (r.id == RouteId::kSignalKStream) {
    op["description"] =
        "Client messages (Signal K subscription protocol): {\"context\", \"subscribe\": "
        "[{\"path\", \"period\"?, \"minPeriod\"?, \"format\"?: \"delta\", \"policy\"?}]}, "
        "{\"context\", \"unsubscribe\": [{\"path\"}]} and {} (keepalive). Contexts: "
        "vessels.self, vessels.*, *, vessels.urn:mrn:signalk:uuid:<uuid> (patterns with *). "
        "Unsupported requests are answered {requestId?, state, statusCode: 405, message}, "
        "malformed ones statusCode 400. An API key, when required, goes in Authorization: "
        "Bearer or ?access_token=.";
  } else if (r.websocket) {
    op["description"] =
        "Client messages, one JSON object each: {\"op\": \"subscribe\", \"twins\": [ids], "
        "\"hz\"?} and {\"op\": \"unsubscribe\", \"twins\": [ids]} (fleet stream), "
        "{\"op\": \"set_rate\", \"hz\"} with hz in (0, 100], {\"op\": \"resume\", "
        "\"since_seq\", \"twin\"?} (replays held frames or sends a gap message), "
        "{\"op\": \"ping\"} (answered by pong), and on a measured twin's stream "
        "{\"op\": \"measure\", \"items\": [MeasurementItem]} (answered by measure_ack; it "
        "needs the write key when keys are set). An API key, when required, goes in "
        "?access_token=.";
  }
  if (!responses.contains("429")) responses["429"] = ProblemResponse(429);
  op["responses"] = responses;
  if (r.websocket) {
    op["security"] = {
        json::object(), {{"bearerAuth", json::array()}}, {{"accessToken", json::array()}}};
  }
  return op;
}

std::string MethodKey(Method m) {
  std::string s = ToString(m);
  for (char& c : s) c = static_cast<char>(c - 'A' + 'a');
  return s;
}

}  // namespace

json OpenApiDocument() {
  json doc;
  doc["openapi"] = "3.0.3";
  doc["info"] = {
      {"title", "shiptwin API"},
      {"version", std::string(kApiVersion) + ".schema" + std::string(kSchemaVersion)},
      {"description",
       "Live digital twins of a 51.5 m naval vessel (sway-roll-yaw model, wave disturbance, "
       "fins-rudder VSC of Carletti et al. 2010). JSON everywhere, snake_case, units in the names "
       "(_deg, _deg_s, _rad, _rad_s, _mps, _n, _s, _hz, _pct). Errors are RFC 9457 problem details "
       "whose errors list every bad field as a JSON Pointer. X-Request-Id is accepted or made, and "
       "echoed. Any route may answer 405 (with Allow) for a method it does not serve."},
      {"license",
       {{"name", "UNLICENSED (private)"},
        {"url", "https://docs.npmjs.com/cli/v10/configuring-npm/package-json#license"}}}};
  doc["servers"] = {
      {{"url", "/"}, {"description", "The shiptwin-server that serves this document"}}};
  doc["security"] = {json::object(), {{"bearerAuth", json::array()}}};
  doc["tags"] = {
      {{"name", "twins"}, {"description", "Create, list, read, fork, forecast and delete twins"}},
      {{"name", "control"}, {"description", "Runtime changes: heading, sea, controller, pause"}},
      {{"name", "measurements"},
       {"description",
        "A measured twin's input: a ship's measurements (docs/api.md, Measurements)"}},
      {{"name", "jobs"},
       {"description", "Background jobs: the roll polar (docs/api.md, Polar jobs)"}},
      {{"name", "stream"}, {"description", "WebSocket streams of telemetry and events"}},
      {{"name", "meta"}, {"description", "The API's own description and version"}},
      {{"name", "probes"}, {"description", "Liveness, readiness and Prometheus metrics"}},
      {{"name", "signalk"},
       {"description",
        "Signal K v1 server interface: discovery, the data model, the delta stream "
        "(docs/api.md, Signal K)"}}};
  json paths = json::object();
  for (const Route& r : Routes()) {
    paths[std::string(r.path)][MethodKey(r.method)] = Operation(r);
  }
  doc["paths"] = paths;
  doc["components"] = Components();
  return doc;
}

std::string OpenApiJson() {
  static const std::string text = [] {
    try {
      return OpenApiDocument().dump(2);
    } catch (...) {
      return std::string("{}");
    }
  }();
  return text;
}

}  // namespace shiptwin::api
