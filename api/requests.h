// Runtime-change and other request bodies (docs/api.md "REST"): heading, sea state,
// controller, PATCH (RFC 7386 merge patch), fork and forecast. Every parser is strict (unknown
// keys 422, wrong type 400, out of range 422, every problem named by its JSON pointer), takes the
// twin's current configuration for the checks that depend on it, and never throws.
//
// Partial updates (a sea body with only encounter_angle_deg, a controller body with some gains)
// are kept as patches and merged onto the twin's configuration when applied (ApplyChange), so a
// change parsed earlier (scenario event, forecast) merges onto the configuration of its time.
#pragma once

#include <cstdint>
#include <functional>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

#include "api/config_schema.h"
#include "api/problem.h"
#include "api/twin_codec.h"
#include "core/twin.h"
#include "core/twin_config.h"

namespace shiptwin::api {

// A runtime change: the configuration leaves it sets (wire values that passed their rows, in
// body order) and the parts it touches; a part may be touched without a leaf changing
// ({"sea": {"model": "filtered_noise"}} still re-applies the sea).
struct RuntimeChange {
  std::vector<std::pair<const ConfigLeaf*, nlohmann::json>> values;
  bool heading = false, sea = false, controller = false, speed = false;
  bool seed = false;  // the wave-noise generator restarts from the merged config's seed
  bool empty() const { return !heading && !sea && !controller && !speed && !seed; }
};

// The configuration after the change (only the runtime-changeable parts differ). A sea_state
// without hs_m / t1_s returns the sea to its preset.
core::TwinConfig MergeChange(const core::TwinConfig& current, const RuntimeChange& change);
// Calls the Twin setters for every part touched (speed first, then sea, heading, controller,
// and last the seed: Twin::Reseed), with the change merged onto the twin's current configuration.
void ApplyChange(core::Twin& twin, const RuntimeChange& change);

// {"setpoint_deg"} (required) -> a change with only the heading.
Result<RuntimeChange> ParseHeadingBody(const nlohmann::json& body, const core::TwinConfig& current);
// {"sea_state"} or {"hs_m", "t1_s"}, optional encounter_angle_deg, encounter_mode, model.
Result<RuntimeChange> ParseSeaBody(const nlohmann::json& body, const core::TwinConfig& current);
// {"mode"?, "vsc"?, "baseline"?}, at least one member.
Result<RuntimeChange> ParseControllerBody(const nlohmann::json& body,
                                          const core::TwinConfig& current);
// {"heading"?: {...}, "sea"?: {...}, "controller"?: {...}, "speed_mps"?, "seed"?}; `at` prefixes
// the pointers (e.g. "/changes", "/events/3"); `extra_keys` are members the caller reads (scenario
// events: "t_s").
Result<RuntimeChange> ParseRuntimeChange(const nlohmann::json& body,
                                         const core::TwinConfig& current,
                                         const std::string& at = "",
                                         std::span<const std::string_view> extra_keys = {});

// PATCH /twins/{id}: RFC 7386 merge patch over name, speed_mps, time_scale, telemetry_hz and,
// on a measured twin, sensors (a partial object merges onto the current sensors; on a simulated
// twin 422 naming /sensors). null is not allowed for these (they cannot be removed): 422. A
// configuration field set at creation only (source, feed_from, vessel, ...) is a 422 saying so.
struct TwinPatch {
  std::optional<std::string> name;
  std::optional<double> speed_mps, time_scale, telemetry_hz;
  // The sensors' leaves given (wire values that passed their rows, in body order).
  std::vector<std::pair<const ConfigLeaf*, nlohmann::json>> sensors;
  bool empty() const {
    return !name && !speed_mps && !time_scale && !telemetry_hz && sensors.empty();
  }
};
Result<TwinPatch> ParseTwinPatch(const nlohmann::json& body, const core::TwinConfig& current);
// Applies name to the identity and the rest through the Twin setters (sensors merged onto the
// twin's and set with Twin::SetSensors).
void ApplyPatch(TwinIdentity& identity, core::Twin& twin, const TwinPatch& patch);

// POST /twins/{id}/fork: {"id"?, "name"?, "changes"?}.
struct ForkRequest {
  std::optional<std::string> id;
  std::optional<std::string> name;
  RuntimeChange changes;
};
Result<ForkRequest> ParseForkBody(const nlohmann::json& body, const core::TwinConfig& current);

// POST /twins/{id}/forecast: {"horizon_s" (0, 3600], "changes"?, "include_trajectory"?,
// "output_interval_s"? (a multiple of the control period, default the telemetry period),
// "ensemble"? [1, 100] (default 20 on a measured twin, 1 on a simulated twin)}.
inline constexpr double kMaxForecastHorizonS = 3600.0;
inline constexpr uint64_t kMaxTrajectoryPoints = 20000;
inline constexpr uint64_t kMaxEnsemble = 100;
inline constexpr uint64_t kMeasuredEnsembleDefault = 20;
struct ForecastRequest {
  double horizon_s = 0;
  uint64_t horizon_ticks = 0;  // ceil(horizon_s * control_hz), >= 1
  RuntimeChange changes;
  bool include_trajectory = false;
  double output_interval_s = 0;      // effective interval
  uint64_t output_stride_ticks = 1;  // control ticks per trajectory point
  uint64_t ensemble = 1;             // members (RunEnsemble)
  // The answer carries `ensemble` and `horizon`: `ensemble` was given, or the twin is measured
  // (a simulated twin's answer without it is the plain forecast's, unchanged).
  bool ensemble_answer = false;
};
Result<ForecastRequest> ParseForecastBody(const nlohmann::json& body,
                                          const core::TwinConfig& current);

// The outcome of a forecast: the twin advanced horizon_ticks from a copy, with the changes
// applied first, and (when asked) the samples every output_stride_ticks (first at the start).
struct ForecastOutcome {
  core::Twin twin;
  std::vector<core::TelemetrySample> trajectory;
  bool stopped = false;  // keep_going said no before the horizon was reached
  // The metrics samples of the ticks the forecast ran (StepResult::sample): the horizon's own
  // statistics, core::Summarise(horizon, twin.control_period_s()).
  core::MetricsAccumulator horizon;
};
// Runs a forecast on a copy of `live` (never touches it). Deterministic: with no changes the
// result equals the live twin stepped horizon_ticks, bit for bit. `keep_going`, when given, is
// asked every kForecastCheckTicks ticks; false stops the run (outcome.stopped).
inline constexpr uint64_t kForecastCheckTicks = 64;
ForecastOutcome RunForecast(const core::Twin& live, const ForecastRequest& request,
                            const std::function<bool()>& keep_going = {});

// An ensemble forecast (docs/api.md "Forecast"). Member k's starting twin, its changes and its
// seed. `base` is the seed after the request's changes (MergeChange of the twin's
// configuration): member 0 is the plain forecast (a simulated twin: the twin itself, its noise
// stream continuing; a measured twin: ForkSimulated of the estimate's mean), seed = base. Member
// k >= 1 adds the change {"seed": DeriveSeed(base, k)} (applied after the request's own) and,
// on a measured twin, starts from core::DrawEstimate of the estimate (x_hat, P) with a
// generator seeded DeriveSeed(DeriveSeed(base, k), 1), the actuator states clamped to their
// limits. A simulated twin's members differ by their seeds only.
struct EnsembleMember {
  core::Twin start;
  RuntimeChange changes;
  uint64_t seed = 0;
};
EnsembleMember PrepareEnsembleMember(const core::Twin& live, const RuntimeChange& changes,
                                     uint64_t k);

// The members' outcomes: member 0's whole forecast (trajectory as asked), every member's seed
// and metrics over the horizon (core::Summarise of its ForecastOutcome::horizon).
struct EnsembleOutcome {
  ForecastOutcome plain;
  std::vector<uint64_t> seeds;
  std::vector<core::MetricsBlock> members;
  bool stopped = false;  // keep_going said no: the members after it were not run
};
// Runs request.ensemble members one after another on this thread (RunForecast each, on a copy:
// `live` is never touched), with `keep_going` asked as RunForecast asks it. Deterministic: the
// same twin and request give the same outcome, bit for bit; with ensemble = 1, `plain` equals
// RunForecast(live, request) for a simulated twin.
EnsembleOutcome RunEnsemble(const core::Twin& live, const ForecastRequest& request,
                            const std::function<bool()>& keep_going = {});

// Control ticks in `interval_s` when it is a whole multiple (>= 1) of 1 / control_hz, else 0.
uint64_t TicksInInterval(double interval_s, double control_hz);

}  // namespace shiptwin::api
