// Scenario files of `shiptwin-sim run` (tools/README.md):
// a twin configuration plus `duration_s` (0, 86400], `output_interval_s` (a multiple of the
// control period) and `events` [{"t_s", "heading"?, "sea"?, "controller"?, "speed_mps"?}].
// Parsed strictly (problems name their pointers, e.g. "/events/2/sea/hs_m"). Events are sorted
// by time, stably (equal times keep file order); each applies before the first tick that starts
// at or after its time.
#pragma once

#include <cstdint>
#include <optional>
#include <string_view>
#include <vector>

#include <nlohmann/json.hpp>

#include "api/problem.h"
#include "api/requests.h"
#include "api/twin_codec.h"

namespace shiptwin::api {

inline constexpr double kMaxScenarioDurationS = 86400.0;

struct ScenarioEvent {
  double t_s = 0;
  RuntimeChange change;
  uint64_t tick = 0;  // control tick before which it applies: ceil(t_s * control_hz)
};

struct Scenario {
  TwinSpec twin;  // no seed in the file -> seed 0 (deterministic), seed_given false
  double duration_s = 0;
  double output_interval_s = 0;  // default: the telemetry period
  std::vector<ScenarioEvent> events;
  uint64_t duration_ticks = 0;       // round(duration_s * control_hz)
  uint64_t output_stride_ticks = 1;  // control ticks per output row
  // `polar`: the request `shiptwin-sim polar` runs from the state at duration_s (a PolarRequest
  // body, api/polar.h; checked by that command against the twin's configuration). run ignores it.
  std::optional<nlohmann::json> polar;
};

Result<Scenario> ParseScenario(const nlohmann::json& body);
Result<Scenario> ParseScenarioText(std::string_view text);  // JSON text (limits as a file: 1 MiB)

}  // namespace shiptwin::api
