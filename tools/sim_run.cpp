#include "tools/sim_run.h"

#include <algorithm>
#include <charconv>
#include <cstdio>
#include <cstring>
#include <vector>

#include "api/requests.h"
#include "api/views.h"

namespace shiptwin::tools {

namespace {

struct Column {
  std::string_view name;
  double (*get)(const core::TelemetrySample&);
};
constexpr Column kColumns[] = {
    {"t_s", [](const core::TelemetrySample& s) { return s.t_s; }},
    {"v_mps", [](const core::TelemetrySample& s) { return s.v_mps; }},
    {"p_rad_s", [](const core::TelemetrySample& s) { return s.p_rad_s; }},
    {"r_rad_s", [](const core::TelemetrySample& s) { return s.r_rad_s; }},
    {"phi_rad", [](const core::TelemetrySample& s) { return s.phi_rad; }},
    {"psi_rad", [](const core::TelemetrySample& s) { return s.psi_rad; }},
    {"psi_d_rad", [](const core::TelemetrySample& s) { return s.psi_d_rad; }},
    {"delta_rad", [](const core::TelemetrySample& s) { return s.delta_rad; }},
    {"delta_cmd_rad", [](const core::TelemetrySample& s) { return s.delta_cmd_rad; }},
    {"fin_force_n", [](const core::TelemetrySample& s) { return s.fin_force_n; }},
    {"fin_force_cmd_n", [](const core::TelemetrySample& s) { return s.fin_force_cmd_n; }},
    {"w_rudder_rad", [](const core::TelemetrySample& s) { return s.w_rudder_rad; }},
    {"w_fin_n", [](const core::TelemetrySample& s) { return s.w_fin_n; }},
    {"eta", [](const core::TelemetrySample& s) { return s.eta; }},
    {"s1", [](const core::TelemetrySample& s) { return s.s1; }},
    {"s2", [](const core::TelemetrySample& s) { return s.s2; }},
    {"phi_shadow_rad", [](const core::TelemetrySample& s) { return s.phi_shadow_rad; }},
};

void Fnv(uint64_t& h, const void* data, size_t n) {
  const auto* p = static_cast<const unsigned char*>(data);
  for (size_t i = 0; i < n; ++i) {
    h ^= p[i];
    h *= 1099511628211ull;
  }
}

}  // namespace

std::span<const std::string_view> SimCsvColumns() {
  static const std::vector<std::string_view> names = [] {
    std::vector<std::string_view> n;
    for (const Column& c : kColumns) n.push_back(c.name);
    return n;
  }();
  return names;
}

std::string SimCsvHeader() {
  std::string out;
  for (const Column& c : kColumns) {
    if (!out.empty()) out.push_back(',');
    out += c.name;
  }
  out.push_back('\n');
  return out;
}

void AppendSimCsvRow(std::string& out, const core::TelemetrySample& s) {
  char buf[32];
  bool first = true;
  for (const Column& c : kColumns) {
    if (!first) out.push_back(',');
    first = false;
    const auto res = std::to_chars(buf, buf + sizeof buf, c.get(s));
    out.append(buf, res.ptr);
  }
  out.push_back('\n');
}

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

RunSummary RunScenario(const api::Scenario& scenario, std::ostream* csv) {
  RunSummary sum;
  core::Twin twin(scenario.twin.config);
  std::string buffer;
  if (csv != nullptr) buffer = SimCsvHeader();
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
        AppendSimCsvRow(buffer, twin.Telemetry());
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
  return sum;
}

nlohmann::json SummaryJson(const api::Scenario& scenario, const RunSummary& s) {
  char hash[17];
  std::snprintf(hash, sizeof hash, "%016llx", static_cast<unsigned long long>(s.final_state_hash));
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
          {"metrics", api::MetricsJson(s.metrics)},
          {"final_state_hash", std::string("fnv1a64:") + hash}};
}

}  // namespace shiptwin::tools
