#include "api/scenario.h"

#include <algorithm>
#include <cmath>
#include <string>

#include "api/config_schema.h"
#include "api/json_body.h"

namespace shiptwin::api {

using nlohmann::json;

namespace {
uint64_t CeilTicks(double t_s, double hz) {
  return static_cast<uint64_t>(std::max(0.0, std::ceil(t_s * hz - 1e-9)));
}
}  // namespace

Result<Scenario> ParseScenario(const json& body) {
  try {
    ProblemCollector problems;
    if (!body.is_object()) {
      problems.TypeError("",
                         "a scenario must be a JSON object, got " + std::string(body.type_name()));
      return problems.Build();
    }
    Scenario sc;
    ParseOptions opts;
    opts.extra_keys = {"duration_s", "output_interval_s", "events", "polar"};
    Result<TwinSpec> twin = ParseTwinSpec(body, opts);
    if (twin.ok()) {
      sc.twin = twin.value();
    } else {
      problems.Merge(twin.problem());
    }
    if (!sc.twin.seed_given) sc.twin.config.seed = 0;  // deterministic without a seed
    const double hz = sc.twin.config.control_hz;

    // The scenario's own members; the configuration's keys were checked above.
    std::vector<std::string> keys;
    for (auto it = body.begin(); it != body.end(); ++it) keys.push_back(it.key());
    std::vector<std::string_view> extra(keys.begin(), keys.end());
    std::optional<double> interval;
    const json* events = nullptr;
    std::string events_at;
    ValidateObject(
        ScenarioFields(), "", body, "", problems,
        [&](const FieldSpec& row, const json& v, const std::string& at) {
          if (row.pointer == "/duration_s") sc.duration_s = v.get<double>();
          if (row.pointer == "/output_interval_s") interval = v.get<double>();
          if (row.pointer == "/events") {
            events = &v;
            events_at = at;
          }
          if (row.pointer == "/polar") sc.polar = v;
        },
        extra);
    if (sc.duration_s > 0) sc.duration_ticks = CeilTicks(sc.duration_s, hz);
    if (interval) {
      sc.output_stride_ticks = TicksInInterval(*interval, hz);
      if (sc.output_stride_ticks == 0) {
        problems.ValueError(
            "/output_interval_s",
            "must be a whole multiple of the control period " + json(1.0 / hz).dump() + " s");
      }
    } else {
      sc.output_stride_ticks =
          static_cast<uint64_t>(std::max(1.0, std::round(hz / sc.twin.config.telemetry_hz)));
    }
    sc.output_interval_s = static_cast<double>(sc.output_stride_ticks) / hz;

    if (events != nullptr) {
      const FieldSpec* t_spec = FindField(ScenarioEventFields(), "/t_s");
      static constexpr std::string_view kEventExtra[] = {"t_s"};
      for (size_t i = 0; i < events->size(); ++i) {
        const json& e = (*events)[i];
        const std::string at = JsonPointerAppend(events_at, i);
        if (!e.is_object()) {
          problems.TypeError(at, "an event must be an object, got " + std::string(e.type_name()));
          continue;
        }
        ScenarioEvent ev;
        const std::string t_at = JsonPointerAppend(at, "t_s");
        bool t_ok = false;
        if (auto t = e.find("t_s"); t == e.end()) {
          problems.ValueError(t_at, "required");
        } else if (CheckField(*t_spec, *t, t_at, problems)) {
          ev.t_s = t->get<double>();
          t_ok = true;
          if (sc.duration_s > 0 && ev.t_s > sc.duration_s) {
            problems.ValueError(t_at, "after the end of the scenario (duration_s " +
                                          json(sc.duration_s).dump() + ")");
          }
        }
        Result<RuntimeChange> change = ParseRuntimeChange(
            e, sc.twin.config, at, std::span<const std::string_view>(kEventExtra));
        if (!change.ok()) {
          problems.Merge(change.problem());
          continue;
        }
        if (change->empty()) {
          problems.ValueError(at,
                              "an event must change something (heading, sea, controller, "
                              "speed_mps)");
          continue;
        }
        ev.change = std::move(change).value();
        if (t_ok) {
          ev.tick = CeilTicks(ev.t_s, hz);
          sc.events.push_back(std::move(ev));
        }
      }
    }
    if (!problems.empty()) return problems.Build();
    std::stable_sort(sc.events.begin(), sc.events.end(),
                     [](const ScenarioEvent& a, const ScenarioEvent& b) { return a.t_s < b.t_s; });
    return sc;
  } catch (const std::exception& e) {
    return MakeProblem(400, std::string("invalid scenario: ") + e.what());
  }
}

Result<Scenario> ParseScenarioText(std::string_view text) {
  JsonBodyLimits limits;
  limits.max_bytes = 1024 * 1024;
  limits.max_array_length = 100000;
  Result<json> body = ParseJsonBody(text, limits);
  if (!body.ok()) return std::move(body).problem();
  return ParseScenario(body.value());
}

}  // namespace shiptwin::api
