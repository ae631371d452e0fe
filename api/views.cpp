#include "api/views.h"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <iterator>
#include <string>
#include <vector>

#include "api/units.h"
#include "core/ensemble.h"
#include "core/sea_inversion.h"
#include "core/waves.h"

namespace shiptwin::api {

using core::TelemetrySample;

namespace {

// The wire form of T's field list (core/fields.h), by the unit rule of docs/api.md.
template <class T>
const std::vector<WireField>& WireFieldsOf() {
  static const std::vector<WireField> fields = [] {
    std::vector<WireField> out;
    T sample{};
    T::Visit(sample, [&out](auto& member, const core::FieldInfo& info) {
      using M = std::remove_cvref_t<decltype(member)>;
      WireField f{std::string(info.name), "", info.description, info.unit, false, false, {}};
      f.integer = std::is_integral_v<M>;
      if constexpr (std::is_enum_v<M>) f.enum_names = info.enum_names;
      const bool rad = info.unit == "rad";
      if (rad || info.unit == "rad/s") {
        const std::string_view si = rad ? "_rad" : "_rad_s";
        if (!f.name.ends_with(si)) std::abort();  // a declaration breaking the naming rule
        f.name.replace(f.name.size() - si.size(), si.size(), rad ? "_deg" : "_deg_s");
        f.unit = rad ? "deg" : "deg/s";
        f.degrees = true;
      }
      f.key = ",\"" + f.name + "\":";
      out.push_back(std::move(f));
    });
    return out;
  }();
  return fields;
}

// Writes each field of `value` (T::Visit order) in wire units: ,"name":value (JSON) or ,value
// (CSV).
template <class T, bool kCsv>
struct FieldWriter {
  std::string& out;
  const WireField* field = WireFieldsOf<T>().data();

  template <class M>
  void operator()(const M& member, const core::FieldInfo& info) {
    if constexpr (kCsv) {
      out.push_back(',');
    } else {
      out += field->key;
    }
    if constexpr (std::is_same_v<M, double>) {
      const double v = field->degrees ? RadToDeg(member) : member;
      kCsv ? AppendShortestDouble(out, v) : AppendJsonNumber(out, v);
    } else if constexpr (std::is_enum_v<M>) {
      const std::string_view name = info.enum_names[static_cast<size_t>(member)];
      kCsv ? void(out += name) : AppendJsonString(out, name);
    } else {
      AppendJsonInteger(out, member);
    }
    ++field;
  }
};

// T's fields as a JSON object.
template <class T>
void AppendFieldsObject(std::string& out, const T& value) {
  const size_t at = out.size();
  T::Visit(value, FieldWriter<T, false>{out});
  out[at] = '{';  // the first member's comma
  out.push_back('}');
}

std::vector<std::string_view> Names(std::span<const WireField> fields) {
  std::vector<std::string_view> names;
  for (const WireField& f : fields) names.push_back(f.name);
  return names;
}

// ,"status":...,"fault_reason":...,"t_s":...,"seq":...
void AppendStatusMembers(std::string& out, const core::TwinState& st) {
  out += ",\"status\":\"";
  out += StatusWire(st.status);
  out += "\",\"fault_reason\":";
  if (st.status == core::TwinStatus::kFaulted) {
    AppendJsonString(out, st.fault_reason);
  } else {
    out += "null";
  }
  out += ",\"t_s\":";
  AppendJsonNumber(out, st.t_s);
  out += ",\"seq\":";
  AppendJsonInteger(out, st.seq);
}

void AppendLimitsJson(std::string& out, const core::Twin& twin) {
  const core::ActuatorConfig& a = twin.config().actuators;
  const double k_fin = twin.model().FinForcePerRad();
  out += "{\"rudder_max_deg\":";
  AppendJsonNumber(out, WireDegrees(a.rudder_max_rad));
  out += ",\"rudder_rate_deg_s\":";
  AppendJsonNumber(out, WireDegrees(a.rudder_rate_rad_s));
  out += ",\"fin_force_max_n\":";
  AppendJsonNumber(out, k_fin * a.fin_max_rad);
  out += ",\"fin_force_rate_n_s\":";
  AppendJsonNumber(out, k_fin * a.fin_rate_rad_s);
  out.push_back('}');
}

void AppendSeaEffectiveJson(std::string& out, const core::Twin& twin) {
  const core::SeaConfig& sea = twin.config().sea;
  const core::SeaStatePreset hs_t1 = sea.custom ? core::SeaStatePreset{sea.hs_m, sea.t1_s}
                                                : core::SeaStatePresetFor(sea.sea_state);
  const core::WaveFilterParams& w = twin.wave_filter();
  // beta in [0, 360) deg when the sea keeps its direction (follows_heading), else null.
  double beta = std::fmod(twin.state().wave_direction_rad, 2 * core::kPi);
  if (beta < 0) beta += 2 * core::kPi;
  beta = sea.encounter_mode == core::EncounterMode::kFollowsHeading ? WireDegrees(beta) : NAN;
  out += "{\"encounter_angle_deg\":";
  AppendJsonNumber(out, WireDegrees(w.encounter_angle_rad));
  out += ",\"wave_direction_deg\":";
  AppendJsonNumber(out, beta);
  out += ",\"hs_m\":";
  AppendJsonNumber(out, hs_t1.hs_m);
  out += ",\"t1_s\":";
  AppendJsonNumber(out, hs_t1.t1_s);
  out += ",\"omega0_rad_s\":";
  AppendJsonNumber(out, w.omega0_rad_s);
  out += ",\"wave_rudder_sigma_deg\":";
  AppendJsonNumber(out, RadToDeg(w.sigma_rudder_rad));
  out += ",\"wave_fin_sigma_n\":";
  AppendJsonNumber(out, w.sigma_fin_n);
  out += ",\"kw_fin\":";
  AppendJsonNumber(out, w.kw_fin);
  out += ",\"kw_rudder\":";
  AppendJsonNumber(out, w.kw_rudder);
  out += ",\"note\":";
  if (w.note.empty()) {
    out += "null";
  } else {
    AppendJsonString(out, w.note);
  }
  out.push_back('}');
}

}  // namespace

std::span<const WireField> TelemetrySampleFields() { return WireFieldsOf<TelemetrySample>(); }
std::span<const WireField> MetricFields() { return WireFieldsOf<core::MetricsBlock>(); }

const char* StatusWire(core::TwinStatus status) {
  return core::kTwinStatusNames[static_cast<size_t>(status)].data();
}

std::span<const std::string_view> TelemetryFieldNames() {
  static const std::vector<std::string_view> names = [] {
    std::vector<std::string_view> n = Names(TelemetrySampleFields());
    n.insert(n.begin(), "twin");
    n.push_back("tick_wall_unix_ns");
    return n;
  }();
  return names;
}

std::span<const std::string_view> TelemetryNumericFieldNames() {
  static const std::vector<std::string_view> names = [] {
    std::vector<std::string_view> n;
    TelemetrySample s;
    const WireField* f = TelemetrySampleFields().data();
    TelemetrySample::Visit(s, [&](auto& m, const core::FieldInfo&) {
      if (std::is_same_v<std::remove_cvref_t<decltype(m)>, double>) n.push_back(f->name);
      ++f;
    });
    return n;
  }();
  return names;
}

std::array<double, kTelemetryNumericFieldCount> TelemetryNumericValues(
    const TelemetrySample& sample) {
  std::array<double, kTelemetryNumericFieldCount> values{};
  size_t i = 0;
  const WireField* f = TelemetrySampleFields().data();
  TelemetrySample::Visit(sample, [&](const auto& m, const core::FieldInfo&) {
    if constexpr (std::is_same_v<std::remove_cvref_t<decltype(m)>, double>) {
      values[i++] = f->degrees ? RadToDeg(m) : m;
    }
    ++f;
  });
  return values;
}

void AppendTelemetryFrameJson(std::string& out, std::string_view twin_id,
                              const TelemetrySample& sample, int64_t tick_wall_unix_ns) {
  out += "{\"type\":\"telemetry\",\"twin\":";
  AppendJsonString(out, twin_id);
  TelemetrySample::Visit(sample, FieldWriter<TelemetrySample, false>{out});
  out += ",\"tick_wall_unix_ns\":";
  AppendJsonInteger(out, tick_wall_unix_ns);
  out.push_back('}');
}

std::string TelemetryFrameJson(std::string_view twin_id, const TelemetrySample& sample,
                               int64_t tick_wall_unix_ns) {
  std::string out;
  out.reserve(1536);  // ~1.1 KB (the position and the estimator's fields included)
  AppendTelemetryFrameJson(out, twin_id, sample, tick_wall_unix_ns);
  return out;
}

void AppendTelemetryStateJson(std::string& out, const TelemetrySample& sample) {
  AppendFieldsObject(out, sample);
}

std::string TelemetryCsvHeader() {
  std::string out;
  for (std::string_view n : TelemetryFieldNames()) {
    if (!out.empty()) out.push_back(',');
    out += n;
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
  TelemetrySample::Visit(sample, FieldWriter<TelemetrySample, true>{out});
  out.push_back(',');
  AppendJsonInteger(out, tick_wall_unix_ns);
  out.push_back('\n');
}

std::span<const std::string_view> MetricNames() {
  static const std::vector<std::string_view> names = Names(MetricFields());
  return names;
}

void AppendMetricsJson(std::string& out, const core::MetricsReport& report,
                       std::span<const JsonMember> extra) {
  out += "{\"since_reset\":";
  AppendFieldsObject(out, report.since_reset);
  out += ",\"window\":";
  AppendFieldsObject(out, report.window);
  AppendJsonMembers(out, extra);
  out.push_back('}');
}

void AppendTwinViewJson(std::string& out, const TwinIdentity& identity, const core::Twin& twin,
                        bool include_state, std::span<const JsonMember> extra,
                        const EstimateClock* clock) {
  out += "{\"id\":";
  AppendJsonString(out, identity.id);
  out += ",\"name\":";
  AppendJsonString(out, identity.name.empty() ? identity.id : identity.name);
  AppendStatusMembers(out, twin.state());
  out += ",\"config\":";
  AppendTwinConfigJson(out, TwinSpec{identity, twin.config()});
  if (include_state) {
    out += ",\"state\":";
    AppendTelemetryStateJson(out, twin.Telemetry());
  }
  out += ",\"metrics\":";
  AppendMetricsJson(out, twin.Metrics());
  out += ",\"limits\":";
  AppendLimitsJson(out, twin);
  out += ",\"sea_effective\":";
  AppendSeaEffectiveJson(out, twin);
  if (twin.measured()) {
    out += ",\"estimate\":";
    std::string sea;
    AppendEstimateSeaJson(sea, twin);
    AppendEstimateJson(out, twin.state().estimator, twin.time_origin_s(),
                       core::EstimatedWaveFilter(twin.estimator_model(), twin.state().estimator),
                       clock != nullptr ? *clock : EstimateClock{}, sea);
  }
  AppendJsonMembers(out, extra);
  out.push_back('}');
}

std::string TwinViewText(const TwinIdentity& identity, const core::Twin& twin, bool include_state,
                         std::span<const JsonMember> extra, const EstimateClock* clock) {
  std::string out;
  out.reserve(3072);
  AppendTwinViewJson(out, identity, twin, include_state, extra, clock);
  return out;
}

std::span<const std::string_view> EstimateSdNames() {
  static constexpr std::string_view kNames[] = {"v_mps",       "p_deg_s",      "r_deg_s",
                                                "phi_deg",     "psi_deg",      "delta_deg",
                                                "fin_force_n", "w_rudder_deg", "w_fin_n"};
  return kNames;
}

namespace {

void Member(std::string& out, std::string_view key, double value) {
  out.push_back(',');
  AppendJsonKey(out, key);
  AppendJsonNumber(out, value);
}

// A number of the estimate: NaN (null on the wire) before the estimate has started.
double Known(const SeaEstimateInput& in, double x) { return in.known ? x : NAN; }

// The sds of omega0 and both gains from those of their logarithms (the delta method:
// sd(e^t) = e^t sd(t)).
constexpr SeaEstimateNumber kSeaNumbers[] = {
    {"omega0_rad_s", "Estimated wave filter centre (encounter).",
     [](const SeaEstimateInput& in) { return Known(in, in.reading.waves.omega0_rad_s); }},
    {"omega0_sd_rad_s", "",
     [](const SeaEstimateInput& in) {
       return Known(in, in.reading.waves.omega0_rad_s * in.reading.sd[core::kSeaLnOmega0]);
     }},
    {"kw_fin", "Estimated fin-channel gain. Unit: N s^0.5.",
     [](const SeaEstimateInput& in) { return Known(in, in.reading.waves.kw_fin); }},
    {"kw_fin_sd", "Unit: N s^0.5.",
     [](const SeaEstimateInput& in) {
       return Known(in, in.reading.waves.kw_fin * in.reading.sd[core::kSeaLnKwFin]);
     }},
    {"wave_fin_sigma_n", "Its stationary RMS output.",
     [](const SeaEstimateInput& in) { return Known(in, in.reading.waves.sigma_fin_n); }},
    {"kw_rudder", "Estimated rudder-channel gain. Unit: rad s^0.5.",
     [](const SeaEstimateInput& in) { return Known(in, in.reading.waves.kw_rudder); }},
    {"kw_rudder_sd", "Unit: rad s^0.5.",
     [](const SeaEstimateInput& in) {
       return Known(in, in.reading.waves.kw_rudder * in.reading.sd[core::kSeaLnKwRudder]);
     }},
};

// The scales' sds are 0 when the roll mode is not estimated (the nominal model, known).
constexpr SeaEstimateNumber kSeaRollNumbers[] = {
    {"restoring_scale", "Factor on the roll restoring moment.",
     [](const SeaEstimateInput& in) { return in.reading.roll_restoring_scale; }},
    {"restoring_scale_sd", "",
     [](const SeaEstimateInput& in) {
       return in.roll_estimated ? Known(in, in.reading.roll_restoring_scale *
                                                in.reading.sd[core::kSeaRollRestoring])
                                : 0.0;
     }},
    {"damping_scale", "Factor on the roll damping moment.",
     [](const SeaEstimateInput& in) { return in.reading.roll_damping_scale; }},
    {"damping_scale_sd", "",
     [](const SeaEstimateInput& in) {
       return in.roll_estimated
                  ? Known(in, in.reading.roll_damping_scale * in.reading.sd[core::kSeaRollDamping])
                  : 0.0;
     }},
    {"natural_frequency_rad_s", "Of the roll mode with these scales.",
     [](const SeaEstimateInput& in) { return in.mode.natural_frequency_rad_s; }},
    {"damping_ratio", "", [](const SeaEstimateInput& in) { return in.mode.damping_ratio; }},
};

constexpr SeaEstimateNumber kSeaSteadyNumbers[] = {
    {"rudder_offset_deg",
     "Steady input added to the rudder's: a constant yaw moment (wind, current) or a rudder "
     "sensor's bias, as a rudder angle.",
     [](const SeaEstimateInput& in) {
       return Known(in, in.reading.theta[core::kSeaRudderOffset] * core::kRadToDeg);
     }},
    {"rudder_offset_sd_deg", "",
     [](const SeaEstimateInput& in) {
       return Known(in, in.reading.sd[core::kSeaRudderOffset] * core::kRadToDeg);
     }},
    {"fin_force_offset_n",
     "Steady input added to the fins': a constant roll moment (wind, a list) or a roll or "
     "fin-force sensor's bias, as a fin force.",
     [](const SeaEstimateInput& in) { return Known(in, in.reading.theta[core::kSeaFinOffset]); }},
    {"fin_force_offset_sd_n", "",
     [](const SeaEstimateInput& in) { return Known(in, in.reading.sd[core::kSeaFinOffset]); }},
};

// The numbers of one table as members ("," before each, or before all but the first).
void AppendSeaNumbers(std::string& out, std::span<const SeaEstimateNumber> numbers,
                      const SeaEstimateInput& in, bool first) {
  for (const SeaEstimateNumber& n : numbers) {
    if (!first) out += ',';
    first = false;
    AppendJsonKey(out, n.name);
    AppendJsonNumber(out, n.value(in));
  }
}

}  // namespace

std::span<const SeaEstimateNumber> SeaEstimateNumbers() { return kSeaNumbers; }
std::span<const SeaEstimateNumber> SeaEstimateRollNumbers() { return kSeaRollNumbers; }
std::span<const SeaEstimateNumber> SeaEstimateSteadyNumbers() { return kSeaSteadyNumbers; }

void AppendEstimateSeaJson(std::string& out, const core::Twin& twin) {
  const core::EstimatorModel m = twin.estimator_model();
  if (!m.sea.enabled) return;
  const core::EstimatorState& e = twin.state().estimator;
  const bool known = e.sea_initialised && e.initialised;
  const core::SeaReading r = core::ReadSea(m, e);
  const bool roll = m.sea.prior_sd_roll_restoring > 0 || m.sea.prior_sd_roll_damping > 0;
  const SeaEstimateInput in{
      r, known, roll, core::RollModeOf(*m.model, r.roll_restoring_scale, r.roll_damping_scale)};
  using core::kSeaLnKwFin, core::kSeaLnKwRudder, core::kSeaLnOmega0;
  out += '{';
  AppendSeaNumbers(out, kSeaNumbers, in, true);
  out += ",\"rudder_observable\":";
  out += known && r.sd[kSeaLnKwRudder] < core::kObservableSdFraction * m.sea.prior_sd_ln_kw_rudder
             ? "true"
             : "false";
  out += ",\"roll_mode\":{\"estimated\":";
  out += roll ? "true" : "false";
  AppendSeaNumbers(out, kSeaRollNumbers, in, false);
  out += "},\"steady\":{";
  AppendSeaNumbers(out, kSeaSteadyNumbers, in, true);
  out += "}";
  const core::SeaConfig& sea = twin.config().sea;
  const core::SeaStatePreset prior = sea.custom ? core::SeaStatePreset{sea.hs_m, sea.t1_s}
                                                : core::SeaStatePresetFor(sea.sea_state);
  out += ",\"prior\":{\"omega0_rad_s\":";
  AppendJsonNumber(out, m.waves.omega0_rad_s);
  Member(out, "kw_fin", m.waves.kw_fin);
  Member(out, "kw_rudder", m.waves.kw_rudder);
  Member(out, "hs_m", prior.hs_m);
  Member(out, "t1_s", prior.t1_s);
  out += "}";
  // The sea in the user's terms (core/sea_inversion.h): every branch, the chosen one by the
  // prior's T1.
  core::SeaInversion inv;
  if (known) {
    const core::SeaMatrix P = core::ReportedSea(e).P;
    inv = core::InvertSea(r.waves.omega0_rad_s, r.waves.kw_fin, P(kSeaLnOmega0, kSeaLnOmega0),
                          P(kSeaLnKwFin, kSeaLnKwFin), P(kSeaLnOmega0, kSeaLnKwFin),
                          m.waves.encounter_angle_rad, twin.config().speed_mps, prior.t1_s);
  }
  const bool chosen = inv.chosen >= 0 && inv.chosen < inv.count;
  const core::SeaBranch none{
      .omega_wave_rad_s = NAN, .t1_s = NAN, .t1_sd_s = NAN, .hs_m = NAN, .hs_sd_m = NAN};
  const core::SeaBranch& c = chosen ? inv.branches[inv.chosen] : none;
  Member(out, "hs_m", c.hs_m);
  Member(out, "hs_sd_m", c.hs_sd_m);
  Member(out, "t1_s", c.t1_s);
  Member(out, "t1_sd_s", c.t1_sd_s);
  out += ",\"branch\":";
  if (chosen) {
    AppendJsonInteger(out, inv.chosen);
  } else {
    out += "null";
  }
  out += ",\"branch_rule\":\"nearest_prior_t1\",\"branches\":[";
  for (int i = 0; i < inv.count; ++i) {
    const core::SeaBranch& b = inv.branches[i];
    if (i) out.push_back(',');
    out += "{\"omega_wave_rad_s\":";
    AppendJsonNumber(out, b.omega_wave_rad_s);
    Member(out, "t1_s", b.t1_s);
    Member(out, "t1_sd_s", b.t1_sd_s);
    Member(out, "hs_m", b.hs_m);
    Member(out, "hs_sd_m", b.hs_sd_m);
    out += ",\"preset\":";
    AppendJsonInteger(out, b.preset);
    out += ",\"in_calibration\":";
    out += b.in_calibration ? "true" : "false";
    out += ",\"overtaking\":";
    out += b.overtaking ? "true" : "false";
    out += ",\"beyond_peak\":";
    out += b.beyond_peak ? "true" : "false";
    out += "}";
  }
  out += "],\"note\":";
  if (inv.at_floor) {
    AppendJsonString(out,
                     "the encounter frequency is at the wave filter's 0.20 rad/s floor: T1 is "
                     "not determined by the motion (the prior's T1 is used)");
  } else if (!known) {
    AppendJsonString(out, "no measurement yet");
  } else {
    out += "null";
  }
  out += "}";
}

void AppendEstimateJson(std::string& out, const core::EstimatorState& estimate, double origin_s,
                        const core::WaveFilterParams& waves, const EstimateClock& clock,
                        std::string_view sea) {
  out += "{\"tracking\":";
  const size_t status = static_cast<size_t>(estimate.status);
  AppendJsonString(
      out, core::kTrackingStatusNames[std::min(status, std::size(core::kTrackingStatusNames) - 1)]);
  out += ",\"nis\":";
  AppendJsonNumber(out, estimate.nis);
  out += ",\"nis_dof\":";
  AppendJsonInteger(out, estimate.nis_dof);
  out += ",\"nis_inside\":";
  AppendJsonNumber(out, estimate.nis_inside);
  out += ",\"updates\":";
  AppendJsonInteger(out, estimate.updates);
  out += ",\"gated\":";
  AppendJsonInteger(out, estimate.gated);
  out += ",\"resets\":";
  AppendJsonInteger(out, estimate.resets);
  out += ",\"origin_s\":";
  AppendJsonNumber(out, origin_s);
  out += ",\"clock_offset_s\":";
  AppendJsonNumber(out, clock.clock_offset_s);
  out += ",\"last_item_age_s\":";
  AppendJsonNumber(out, clock.last_item_age_s);
  // sqrt(diag P) in the state order of core/estimator.h: v, p, r, phi, psi, delta, N_fins,
  // z1_rud, z2_rud, z1_fin, z2_fin; the wave inputs are K_w z2 of each channel.
  auto sd = [&](int i) {
    const double var = estimate.P(i, i);
    return estimate.initialised && var >= 0 ? std::sqrt(var) : NAN;
  };
  const double values[] = {sd(0),
                           RadToDeg(sd(1)),
                           RadToDeg(sd(2)),
                           RadToDeg(sd(3)),
                           RadToDeg(sd(4)),
                           RadToDeg(sd(5)),
                           sd(6),
                           RadToDeg(std::abs(waves.kw_rudder) * sd(8)),
                           std::abs(waves.kw_fin) * sd(10)};
  static_assert(std::size(values) == 9);
  out += ",\"sd\":{";
  for (size_t i = 0; i < std::size(values); ++i) {
    if (i) out.push_back(',');
    AppendJsonKey(out, EstimateSdNames()[i]);
    AppendJsonNumber(out, values[i]);
  }
  out += "}";
  if (!sea.empty()) {
    out += ",\"sea\":";
    out += sea;
  }
  out += "}";
}

void AppendMeasureRejectionJson(std::string& out, size_t index, std::string_view pointer,
                                std::string_view reason, std::string_view detail) {
  out += "{\"index\":";
  AppendJsonInteger(out, index);
  out += ",\"pointer\":";
  AppendJsonString(out, pointer);
  out += ",\"reason\":";
  AppendJsonString(out, reason);
  out += ",\"detail\":";
  AppendJsonString(out, detail);
  out.push_back('}');
}

void AppendMeasureAckTail(std::string& out, size_t ignored, double t_s,
                          core::TrackingStatus tracking) {
  out += ",\"ignored\":";
  AppendJsonInteger(out, ignored);
  out += ",\"t_s\":";
  AppendJsonNumber(out, t_s);
  out += ",\"tracking\":";
  const size_t i = static_cast<size_t>(tracking);
  AppendJsonString(
      out, core::kTrackingStatusNames[std::min(i, std::size(core::kTrackingStatusNames) - 1)]);
  out.push_back('}');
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

void AppendEventJson(std::string& out, EventKind kind, std::string_view twin_id, double t_s,
                     uint64_t seq, std::string_view details_json, uint64_t event_id,
                     int64_t wall_unix_ns) {
  out += "{\"type\":\"event\",\"kind\":\"";
  out += ToWire(kind);
  out += "\",\"twin\":";
  AppendJsonString(out, twin_id);
  out += ",\"t_s\":";
  AppendJsonNumber(out, t_s);
  out += ",\"seq\":";
  AppendJsonInteger(out, seq);
  out += ",\"details\":";
  out += details_json;
  out += ",\"event_id\":";
  AppendJsonInteger(out, event_id);
  out += ",\"wall_unix_ns\":";
  AppendJsonInteger(out, wall_unix_ns);
  out.push_back('}');
}

std::string HelloJson(int64_t server_time_unix_ns, std::string_view twin_view_json) {
  std::string out = "{\"type\":\"hello\",\"schema_version\":";
  AppendJsonString(out, kSchemaVersion);
  out += ",\"server_time_unix_ns\":";
  AppendJsonInteger(out, server_time_unix_ns);
  if (!twin_view_json.empty()) {
    out += ",\"twin\":";
    out += twin_view_json;
  }
  out.push_back('}');
  return out;
}

std::string GapJson(std::string_view twin_id, uint64_t from_seq, uint64_t to_seq) {
  std::string out = "{\"type\":\"gap\",\"twin\":";
  AppendJsonString(out, twin_id);
  out += ",\"from_seq\":";
  AppendJsonInteger(out, from_seq);
  out += ",\"to_seq\":";
  AppendJsonInteger(out, to_seq);
  out.push_back('}');
  return out;
}

std::string ErrorMessageJson(const Problem& problem) {
  return "{\"type\":\"error\",\"problem\":" + ProblemJson(problem) + "}";
}

std::string PongJson(int64_t server_time_unix_ns) {
  std::string out = "{\"type\":\"pong\",\"server_time_unix_ns\":";
  AppendJsonInteger(out, server_time_unix_ns);
  out.push_back('}');
  return out;
}

void AppendForecastJson(std::string& out, double horizon_s, const core::Twin& predicted,
                        std::span<const TelemetrySample> trajectory, bool include_trajectory,
                        std::span<const JsonMember> extra) {
  out += "{\"horizon_s\":";
  AppendJsonNumber(out, horizon_s);
  AppendStatusMembers(out, predicted.state());
  out += ",\"config\":";
  AppendJsonValue(out, ConfigJson(predicted.config()));
  out += ",\"metrics\":";
  AppendMetricsJson(out, predicted.Metrics());
  out += ",\"state\":";
  AppendTelemetryStateJson(out, predicted.Telemetry());
  if (include_trajectory) {
    out += ",\"trajectory\":[";
    for (size_t i = 0; i < trajectory.size(); ++i) {
      if (i) out.push_back(',');
      AppendTelemetryStateJson(out, trajectory[i]);
    }
    out.push_back(']');
  }
  AppendJsonMembers(out, extra);
  out.push_back('}');
}

void AppendMetricsBlockJson(std::string& out, const core::MetricsBlock& block) {
  AppendFieldsObject(out, block);
}

void AppendEnsembleJson(std::string& out, std::span<const uint64_t> seeds,
                        std::span<const core::MetricsBlock> members) {
  out += "{\"n\":";
  AppendJsonInteger(out, members.size());
  out += ",\"seeds\":[";
  for (size_t i = 0; i < seeds.size(); ++i) {
    if (i) out.push_back(',');
    AppendJsonInteger(out, seeds[i]);
  }
  out += "],\"metrics\":{";
  // Each member's block as its wire values, in MetricFields() order.
  std::vector<std::vector<double>> values(MetricFields().size());
  for (const core::MetricsBlock& m : members) {
    size_t i = 0;
    core::MetricsBlock::Visit(m, [&](const double& v, const core::FieldInfo&) {
      values[i].push_back(MetricFields()[i].degrees ? RadToDeg(v) : v);
      ++i;
    });
  }
  for (size_t i = 0; i < values.size(); ++i) {
    const core::Spread s = core::Describe(values[i]);
    if (i) out.push_back(',');
    AppendJsonString(out, MetricFields()[i].name);
    out += ":{\"mean\":";
    AppendJsonNumber(out, s.mean);
    out += ",\"sd\":";
    AppendJsonNumber(out, s.sd);
    out += ",\"p10\":";
    AppendJsonNumber(out, s.p10);
    out += ",\"p90\":";
    AppendJsonNumber(out, s.p90);
    out.push_back('}');
  }
  out += "}}";
}

}  // namespace shiptwin::api
