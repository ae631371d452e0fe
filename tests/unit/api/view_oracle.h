// The views as nlohmann documents, built independently of api/views.cpp's writers from the
// contract's explicit field lists (docs/api.md "WebSocket", "Twin view"): the oracle the tests
// compare the written text with (json_oracle.h IsDocumentText). Non-finite numbers are null.
#pragma once

#include <cmath>
#include <span>
#include <string>
#include <string_view>

#include <nlohmann/json.hpp>

#include "api/problem.h"
#include "api/twin_codec.h"
#include "api/units.h"
#include "core/twin.h"
#include "core/waves.h"

namespace shiptwin::test_oracle {

using core::TelemetrySample;
using nlohmann::json;

inline json Number(double v) { return std::isfinite(v) ? json(v) : json(nullptr); }

inline const char* Status(core::TwinStatus s) {
  return s == core::TwinStatus::kRunning  ? "running"
         : s == core::TwinStatus::kPaused ? "paused"
                                          : "faulted";
}

struct NumericField {
  std::string_view name;
  double (*get)(const TelemetrySample&);
};
// The frame's numeric fields in the contract's order, with their conversions.
inline constexpr NumericField kTelemetryNumeric[] = {
    {"t_s", [](const TelemetrySample& s) { return s.t_s; }},
    {"phi_deg", [](const TelemetrySample& s) { return api::RadToDeg(s.phi_rad); }},
    {"p_deg_s", [](const TelemetrySample& s) { return api::RadToDeg(s.p_rad_s); }},
    {"psi_deg", [](const TelemetrySample& s) { return api::RadToDeg(s.psi_rad); }},
    {"r_deg_s", [](const TelemetrySample& s) { return api::RadToDeg(s.r_rad_s); }},
    {"v_mps", [](const TelemetrySample& s) { return s.v_mps; }},
    {"psi_d_deg", [](const TelemetrySample& s) { return api::RadToDeg(s.psi_d_rad); }},
    {"delta_cmd_deg", [](const TelemetrySample& s) { return api::RadToDeg(s.delta_cmd_rad); }},
    {"delta_deg", [](const TelemetrySample& s) { return api::RadToDeg(s.delta_rad); }},
    {"fin_force_cmd_n", [](const TelemetrySample& s) { return s.fin_force_cmd_n; }},
    {"fin_force_n", [](const TelemetrySample& s) { return s.fin_force_n; }},
    {"fin_angle_deg", [](const TelemetrySample& s) { return api::RadToDeg(s.fin_angle_rad); }},
    {"w_rudder_deg", [](const TelemetrySample& s) { return api::RadToDeg(s.w_rudder_rad); }},
    {"w_fin_n", [](const TelemetrySample& s) { return s.w_fin_n; }},
    {"s1", [](const TelemetrySample& s) { return s.s1; }},
    {"s2", [](const TelemetrySample& s) { return s.s2; }},
    {"eta", [](const TelemetrySample& s) { return s.eta; }},
    {"phi_shadow_deg", [](const TelemetrySample& s) { return api::RadToDeg(s.phi_shadow_rad); }},
    {"rsr_roll_pct", [](const TelemetrySample& s) { return s.rsr_roll_pct; }},
    {"rsr_roll_rate_pct", [](const TelemetrySample& s) { return s.rsr_roll_rate_pct; }},
    {"rot_deg_s", [](const TelemetrySample& s) { return api::RadToDeg(s.rot_rad_s); }},
    {"u_mps", [](const TelemetrySample& s) { return s.u_mps; }},
    {"lat_deg", [](const TelemetrySample& s) { return api::RadToDeg(s.lat_rad); }},
    {"lon_deg", [](const TelemetrySample& s) { return api::RadToDeg(s.lon_rad); }},
    {"cog_deg", [](const TelemetrySample& s) { return api::RadToDeg(s.cog_rad); }},
    {"sog_mps", [](const TelemetrySample& s) { return s.sog_mps; }},
    {"nis", [](const TelemetrySample& s) { return s.nis; }},
    {"sd_v_mps", [](const TelemetrySample& s) { return s.sd_v_mps; }},
    {"sd_p_deg_s", [](const TelemetrySample& s) { return api::RadToDeg(s.sd_p_rad_s); }},
    {"sd_r_deg_s", [](const TelemetrySample& s) { return api::RadToDeg(s.sd_r_rad_s); }},
    {"sd_phi_deg", [](const TelemetrySample& s) { return api::RadToDeg(s.sd_phi_rad); }},
    {"sd_psi_deg", [](const TelemetrySample& s) { return api::RadToDeg(s.sd_psi_rad); }},
    {"phi_meas_deg", [](const TelemetrySample& s) { return api::RadToDeg(s.phi_meas_rad); }},
    {"psi_meas_deg", [](const TelemetrySample& s) { return api::RadToDeg(s.psi_meas_rad); }},
    {"advised_delta_deg",
     [](const TelemetrySample& s) { return api::RadToDeg(s.advised_delta_rad); }},
    {"advised_fin_force_n", [](const TelemetrySample& s) { return s.advised_fin_force_n; }},
};

inline const char* Tracking(core::TrackingStatus t) {
  switch (t) {
    case core::TrackingStatus::kNone:
      return "none";
    case core::TrackingStatus::kConverging:
      return "converging";
    case core::TrackingStatus::kTracking:
      return "tracking";
    case core::TrackingStatus::kDegraded:
      return "degraded";
    case core::TrackingStatus::kStale:
      return "stale";
  }
  return "?";
}

struct MetricField {
  std::string_view name;
  double (*get)(const core::MetricsBlock&);
};
using core::MetricsBlock;
inline constexpr MetricField kMetrics[] = {
    {"rms_roll_deg", [](const MetricsBlock& m) { return api::RadToDeg(m.rms_roll_rad); }},
    {"rms_roll_rate_deg_s",
     [](const MetricsBlock& m) { return api::RadToDeg(m.rms_roll_rate_rad_s); }},
    {"rms_roll_shadow_deg",
     [](const MetricsBlock& m) { return api::RadToDeg(m.rms_roll_shadow_rad); }},
    {"rms_roll_rate_shadow_deg_s",
     [](const MetricsBlock& m) { return api::RadToDeg(m.rms_roll_rate_shadow_rad_s); }},
    {"rsr_roll_pct", [](const MetricsBlock& m) { return m.rsr_roll_pct; }},
    {"rsr_roll_rate_pct", [](const MetricsBlock& m) { return m.rsr_roll_rate_pct; }},
    {"rudder_max_deg", [](const MetricsBlock& m) { return api::RadToDeg(m.rudder_max_rad); }},
    {"rudder_rms_deg", [](const MetricsBlock& m) { return api::RadToDeg(m.rudder_rms_rad); }},
    {"fin_force_max_n", [](const MetricsBlock& m) { return m.fin_force_max_n; }},
    {"fin_force_rms_n", [](const MetricsBlock& m) { return m.fin_force_rms_n; }},
    {"rudder_rate_limited_pct", [](const MetricsBlock& m) { return m.rudder_rate_limited_pct; }},
    {"fin_rate_limited_pct", [](const MetricsBlock& m) { return m.fin_rate_limited_pct; }},
    {"heading_error_rms_deg",
     [](const MetricsBlock& m) { return api::RadToDeg(m.heading_error_rms_rad); }},
    {"eta_max", [](const MetricsBlock& m) { return m.eta_max; }},
    {"duration_s", [](const MetricsBlock& m) { return m.duration_s; }},
};

inline json TelemetryStateJson(const TelemetrySample& sample) {
  json j = {{"seq", sample.seq},
            {"status", Status(sample.status)},
            {"tracking", Tracking(sample.tracking)},
            {"nis_dof", sample.nis_dof}};
  for (const NumericField& f : kTelemetryNumeric) j[std::string(f.name)] = Number(f.get(sample));
  return j;
}

inline json TelemetryFrameJson(std::string_view twin, const TelemetrySample& s, int64_t wall) {
  json j = TelemetryStateJson(s);
  j["type"] = "telemetry";
  j["twin"] = twin;
  j["tick_wall_unix_ns"] = wall;
  return j;
}

inline json MetricsBlockJson(const MetricsBlock& block) {
  json j = json::object();
  for (const MetricField& f : kMetrics) j[std::string(f.name)] = Number(f.get(block));
  return j;
}

inline json MetricsJson(const core::MetricsReport& report) {
  return {{"since_reset", MetricsBlockJson(report.since_reset)},
          {"window", MetricsBlockJson(report.window)}};
}

inline json LimitsJson(const core::Twin& twin) {
  const core::ActuatorConfig& a = twin.config().actuators;
  const double k_fin = twin.model().FinForcePerRad();
  return {{"rudder_max_deg", api::WireDegrees(a.rudder_max_rad)},
          {"rudder_rate_deg_s", api::WireDegrees(a.rudder_rate_rad_s)},
          {"fin_force_max_n", Number(k_fin * a.fin_max_rad)},
          {"fin_force_rate_n_s", Number(k_fin * a.fin_rate_rad_s)}};
}

inline json SeaEffectiveJson(const core::Twin& twin) {
  const core::SeaConfig& cfg = twin.config().sea;
  const core::SeaStatePreset sea = cfg.custom ? core::SeaStatePreset{cfg.hs_m, cfg.t1_s}
                                              : core::SeaStatePresetFor(cfg.sea_state);
  const core::WaveFilterParams& w = twin.wave_filter();
  json beta = nullptr;
  if (cfg.encounter_mode == core::EncounterMode::kFollowsHeading) {
    double b = std::fmod(twin.state().wave_direction_rad, 2 * core::kPi);
    if (b < 0) b += 2 * core::kPi;
    beta = Number(api::WireDegrees(b));
  }
  return {{"encounter_angle_deg", Number(api::WireDegrees(w.encounter_angle_rad))},
          {"wave_direction_deg", beta},
          {"hs_m", Number(sea.hs_m)},
          {"t1_s", Number(sea.t1_s)},
          {"omega0_rad_s", Number(w.omega0_rad_s)},
          {"wave_rudder_sigma_deg", Number(api::RadToDeg(w.sigma_rudder_rad))},
          {"wave_fin_sigma_n", Number(w.sigma_fin_n)},
          {"kw_fin", Number(w.kw_fin)},
          {"kw_rudder", Number(w.kw_rudder)},
          {"note", w.note.empty() ? json(nullptr) : json(w.note)}};
}

inline json TwinViewJson(const api::TwinIdentity& identity, const core::Twin& twin,
                         bool include_state) {
  const api::TwinSpec current{identity, twin.config()};
  const core::TwinState& st = twin.state();
  json j = {{"id", identity.id},
            {"name", identity.name.empty() ? identity.id : identity.name},
            {"status", Status(st.status)},
            {"fault_reason",
             st.status == core::TwinStatus::kFaulted ? json(st.fault_reason) : json(nullptr)},
            {"t_s", Number(st.t_s)},
            {"seq", st.seq},
            {"config", api::TwinConfigJson(current)},
            {"metrics", MetricsJson(twin.Metrics())},
            {"limits", LimitsJson(twin)},
            {"sea_effective", SeaEffectiveJson(twin)}};
  if (include_state) j["state"] = TelemetryStateJson(twin.Telemetry());
  return j;
}

inline json EventJson(std::string_view kind, std::string_view twin, double t_s, uint64_t seq,
                      const json& details, uint64_t event_id, int64_t wall_unix_ns) {
  return {{"type", "event"},      {"kind", kind},
          {"twin", twin},         {"t_s", Number(t_s)},
          {"seq", seq},           {"details", details},
          {"event_id", event_id}, {"wall_unix_ns", wall_unix_ns}};
}

inline json ForecastJson(double horizon_s, const core::Twin& predicted,
                         std::span<const TelemetrySample> trajectory, bool include_trajectory) {
  const core::TwinState& st = predicted.state();
  json j = {{"horizon_s", Number(horizon_s)},
            {"t_s", Number(st.t_s)},
            {"seq", st.seq},
            {"status", Status(st.status)},
            {"fault_reason",
             st.status == core::TwinStatus::kFaulted ? json(st.fault_reason) : json(nullptr)},
            {"config", api::ConfigJson(predicted.config())},
            {"metrics", MetricsJson(predicted.Metrics())},
            {"state", TelemetryStateJson(predicted.Telemetry())}};
  if (include_trajectory) {
    json traj = json::array();
    for (const TelemetrySample& s : trajectory) traj.push_back(TelemetryStateJson(s));
    j["trajectory"] = std::move(traj);
  }
  return j;
}

}  // namespace shiptwin::test_oracle
