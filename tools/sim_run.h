// `shiptwin-sim run`: runs a scenario (api/scenario.h) through core::Twin, applying each event
// before the first tick that starts at or after its time, and writes the SI CSV of
// tools/README.md every output_interval_s (first row at t = 0).
#pragma once

#include <cstdint>
#include <ostream>
#include <span>
#include <string>
#include <string_view>

#include <nlohmann/json.hpp>

#include "api/scenario.h"
#include "core/twin.h"

namespace shiptwin::tools {

// The CSV columns, in order: t_s, v_mps, p_rad_s, r_rad_s, phi_rad, psi_rad, psi_d_rad,
// delta_rad, delta_cmd_rad, fin_force_n, fin_force_cmd_n, w_rudder_rad, w_fin_n, eta, s1, s2,
// phi_shadow_rad.
std::span<const std::string_view> SimCsvColumns();
std::string SimCsvHeader();
// One row, numbers in shortest round-trip form (std::to_chars).
void AppendSimCsvRow(std::string& out, const core::TelemetrySample& s);

struct RunSummary {
  uint64_t ticks = 0;
  uint64_t rows = 0;
  uint64_t events_applied = 0;
  core::TwinStatus status = core::TwinStatus::kRunning;
  std::string fault_reason;
  core::MetricsReport metrics;
  uint64_t final_state_hash = 0;  // FNV-1a 64 over t, tick, seq and the 16 state doubles
};

// Runs the scenario; writes the CSV to `csv` when not null.
RunSummary RunScenario(const api::Scenario& scenario, std::ostream* csv);

uint64_t StateHash(const core::TwinState& state);
nlohmann::json SummaryJson(const api::Scenario& scenario, const RunSummary& summary);

}  // namespace shiptwin::tools
