#include "tools/sim_run.h"

#include <algorithm>
#include <cstdio>
#include <cstring>
#include <vector>

#include "api/requests.h"
#include "api/views.h"

namespace shiptwin::tools {

namespace {

void Fnv(uint64_t& h, const void* data, size_t n) {
  const auto* p = static_cast<const unsigned char*>(data);
  for (size_t i = 0; i < n; ++i) {
    h ^= p[i];
    h *= 1099511628211ull;
  }
}

}  // namespace

uint64_t StateHash(const core::TwinState& state) {
  uint64_t h = 14695981039346656037ull;
  Fnv(h, &state.t_s, sizeof state.t_s);
  Fnv(h, &state.tick, sizeof state.tick);
  Fnv(h, &state.seq, sizeof state.seq);
  for (int i = 0; i < core::kTwinStates; ++i) {
    const double v = state.x[i];
    Fnv(h, &v, sizeof v);
  }
  return h;
}

RunSummary RunScenario(const api::Scenario& scenario, std::ostream* csv, core::Twin* end) {
  RunSummary sum;
  core::Twin twin(scenario.twin.config);
  // The server's CSV dialect (api::AppendTelemetryCsvRow); no wall clock: tick_wall_unix_ns 0.
  const std::string id = scenario.twin.id.empty() ? "sim" : scenario.twin.id;
  std::string buffer;
  if (csv != nullptr) buffer = api::TelemetryCsvHeader();
  const uint64_t stride = std::max<uint64_t>(1, scenario.output_stride_ticks);
  size_t next = 0;
  for (uint64_t tick = 0;; ++tick) {
    while (next < scenario.events.size() && scenario.events[next].tick <= tick) {
      api::ApplyChange(twin, scenario.events[next].change);
      ++next;
      ++sum.events_applied;
    }
    if (tick % stride == 0) {
      ++sum.rows;
      if (csv != nullptr) {
        api::AppendTelemetryCsvRow(buffer, id, twin.Telemetry(), 0);
        if (buffer.size() > (1u << 20)) {
          csv->write(buffer.data(), static_cast<std::streamsize>(buffer.size()));
          buffer.clear();
        }
      }
    }
    if (tick >= scenario.duration_ticks) break;
    const core::StepResult step = twin.Step();
    if (!step.advanced) break;  // faulted
    sum.ticks = tick + 1;
  }
  if (csv != nullptr) csv->write(buffer.data(), static_cast<std::streamsize>(buffer.size()));
  sum.status = twin.state().status;
  sum.fault_reason = twin.state().fault_reason;
  sum.metrics = twin.Metrics();
  sum.final_state_hash = StateHash(twin.state());
  if (end != nullptr) *end = twin;
  return sum;
}

nlohmann::json SummaryJson(const api::Scenario& scenario, const RunSummary& s) {
  char hash[17];
  std::snprintf(hash, sizeof hash, "%016llx", static_cast<unsigned long long>(s.final_state_hash));
  std::string metrics;
  api::AppendMetricsJson(metrics, s.metrics);
  return {{"name", scenario.twin.name},
          {"seed", scenario.twin.config.seed},
          {"duration_s", scenario.duration_s},
          {"ticks", s.ticks},
          {"t_end_s", static_cast<double>(s.ticks) / scenario.twin.config.control_hz},
          {"rows", s.rows},
          {"events_applied", s.events_applied},
          {"status", api::StatusWire(s.status)},
          {"fault_reason", s.status == core::TwinStatus::kFaulted ? nlohmann::json(s.fault_reason)
                                                                  : nlohmann::json(nullptr)},
          {"metrics", nlohmann::json::parse(metrics)},
          {"final_state_hash", std::string("fnv1a64:") + hash}};
}

}  // namespace shiptwin::tools
