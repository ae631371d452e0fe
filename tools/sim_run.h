// `shiptwin-sim run`: runs a scenario (api/scenario.h) through core::Twin, applying each event
// before the first tick that starts at or after its time, and writes the telemetry CSV of the
// API (api::AppendTelemetryCsvRow, tools/README.md) every output_interval_s (first row at t = 0).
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

struct RunSummary {
  uint64_t ticks = 0;
  uint64_t rows = 0;
  uint64_t events_applied = 0;
  core::TwinStatus status = core::TwinStatus::kRunning;
  std::string fault_reason;
  core::MetricsReport metrics;
  uint64_t final_state_hash = 0;  // FNV-1a 64 over t, tick, seq and the 16 state doubles
};

// Runs the scenario; writes the CSV to `csv` when not null; leaves the final twin in `end` when
// not null (shiptwin-sim polar starts there).
RunSummary RunScenario(const api::Scenario& scenario, std::ostream* csv, core::Twin* end = nullptr);

uint64_t StateHash(const core::TwinState& state);
nlohmann::json SummaryJson(const api::Scenario& scenario, const RunSummary& summary);

}  // namespace shiptwin::tools
