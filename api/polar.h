// The roll polar (docs/api.md "Polar jobs"): every course and speed of a grid, each forecast from
// a twin's exact state with the chosen controller over several wave realisations, and the
// statistics the bridge asks for — roll RMS and maximum, roll reduction, the rudder and fins'
// work — with the cells that keep within the criteria and the one nearest the current course.
//
// A cell's realisation k is a forecast of the twin with the cell's changes (heading setpoint,
// speed, controller, the sea held in space: encounter_mode follows_heading with the waves'
// direction now, and seed DeriveSeed(config.seed, k)): it turns, settles (SettleRule), then
// gathers horizon_s of statistics. Pure computation on core::Twin values: the server runs the
// cells on its job threads, shiptwin-sim runs them in one process.
#pragma once

#include <atomic>
#include <cstdint>
#include <functional>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "api/problem.h"
#include "api/requests.h"
#include "core/metrics.h"
#include "core/twin.h"

namespace shiptwin::api {

enum class PolarController { kVsc, kBaseline, kRudderOnly };
inline constexpr std::string_view kPolarControllerNames[] = {"vsc", "baseline", "rudder_only"};

// Limits of one request (422 beyond: the pointer of the member).
inline constexpr size_t kMaxPolarCourses = 72;
inline constexpr size_t kMaxPolarSpeeds = 16;
inline constexpr int kMaxPolarSeeds = 32;
inline constexpr double kMaxPolarHorizonS = 3600;

// Limits in SI (rad, N); absent = not applied. A request names at least one: there is no default
// (docs/api.md "Polar jobs" says why).
struct PolarCriteria {
  std::optional<double> roll_rms_rad, roll_max_rad, fin_force_max_n, rudder_rms_rad;
};

struct PolarRequest {
  std::vector<double> courses_rad;  // [0, 2 pi), in request order
  std::vector<double> speeds_mps;   // [3, 10]
  double horizon_s = 600;
  uint64_t horizon_ticks = 0;  // ceil(horizon_s * control_hz)
  int seeds = 4;
  PolarController controller = PolarController::kVsc;
  PolarCriteria criteria;
  size_t cells() const { return courses_rad.size() * speeds_mps.size(); }
};

// {"headings_deg"? | "heading_step_deg"?, "speeds_mps"?, "horizon_s"?, "seeds"?, "controller"?,
// "criteria"?}: strict like every body (unknown keys 422, wrong type 400, range 422 by pointer).
Result<PolarRequest> ParsePolarBody(const nlohmann::json& body, const core::TwinConfig& current);
// The effective request in wire units (the job view's `request`).
nlohmann::json PolarRequestJson(const PolarRequest& request);

// Settling: after the change the twin runs until, over the last kSettleWindowS of simulated
// time, the heading error |psi - psi_d| stayed within kSettleMaxErrorDeg and its mean within
// kSettleMeanErrorDeg, checked at every whole second from kSettleWindowS on; if that has not
// happened by kSettleLimitS the statistics start there anyway and the cell says settled: false.
inline constexpr double kSettleWindowS = 30;
inline constexpr double kSettleMaxErrorDeg = 5;
inline constexpr double kSettleMeanErrorDeg = 1;
inline constexpr double kSettleLimitS = 300;
// What admission counts for one realisation's settling (turns take about 80-150 s).
inline constexpr double kTypicalSettleS = 150;

// Where the polar starts: the twin's state now, and the sea it meets, held in space.
struct PolarOrigin {
  double wave_direction_rad = 0;  // beta: chi_now + psi_now (where the waves travel to)
  double course_rad = 0;          // the heading setpoint now, [0, 2 pi)
  double speed_mps = 0;
  double from_t_s = 0;
  uint64_t from_seq = 0;
  uint64_t base_seed = 0;  // config.seed: realisation k is DeriveSeed(base_seed, k)
};
PolarOrigin OriginOf(const core::Twin& twin);

// The changes of cell `cell` (index = i_course * speeds + i_speed), realisation k >= 1, as the
// JSON a forecast takes in `changes` (and parsed, as a forecast would parse it).
nlohmann::json PolarCellChangesJson(const core::Twin& start, const PolarRequest& request,
                                    size_t cell, uint64_t k);

// One realisation of a cell.
struct PolarRun {
  core::MetricsAccumulator stats;  // the horizon_ticks after settling
  double max_abs_phi_rad = 0;      // over the same ticks
  uint64_t settle_ticks = 0;
  bool settled = false;
  double encounter_angle_rad = 0;  // the wave filter's chi when the statistics start
  double omega0_rad_s = 0;         // the wave filter's encounter frequency then
  double simulated_s = 0;          // settle + statistics
  bool stopped = false;            // keep_going said no
  bool faulted = false;            // the twin faulted (the statistics end there)
};
// Runs realisation k of `cell` from `start` (a simulated twin, not paused). `keep_going` is
// asked every kForecastCheckTicks ticks.
PolarRun RunPolarRealisation(const core::Twin& start, const PolarRequest& request, size_t cell,
                             uint64_t k, const std::function<bool()>& keep_going = {});

// A cell: its realisations, summarised.
struct PolarCellResult {
  std::vector<PolarRun> runs;  // k = 1..seeds
};

// The job's answer (docs/api.md "Polar jobs"): grid, cells with means and standard errors over
// the seeds, feasibility, the recommended cell.
void AppendPolarResultJson(std::string& out, const PolarRequest& request, const PolarOrigin& origin,
                           const core::Twin& start, std::span<const PolarCellResult> cells);

// The feasible cell nearest the current course and speed: distance |delta course| / 10 deg +
// |delta speed| / (1 m/s); ties go to the lower index. nullopt when none is feasible.
struct CellSummary {
  double course_rad = 0, speed_mps = 0;
  bool feasible = false;
};
std::optional<size_t> NearestFeasible(std::span<const CellSummary> cells, double course_rad,
                                      double speed_mps);

}  // namespace shiptwin::api
