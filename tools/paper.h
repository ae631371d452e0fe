// `shiptwin-sim paper`: the paper's Tables 1-2 (Carletti et al. 2010, §4.2; docs/model.md §6).
// SS3 / SS5 x 45 / 90 / 135 deg at U = 7 m/s, 1000 s: controller off until 300 s, then VSC
// (an event, bumpless), heading setpoint 0 -> 10 deg at 600 s; seeds 1..N. RSR = 100 (1 - S_c /
// S_u) with S the RMS of phi (or phi_dot) of the controlled plant and of the twin's shadow
// (uncontrolled) plant on the same wave realisation, both over t in [300, 1000] s, accumulated
// from every control tick.
#pragma once

#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "core/twin_config.h"

namespace shiptwin::tools {

struct PaperCase {
  int sea_state;
  double encounter_angle_deg;
  double paper_rsr_roll;       // Table 1/2 row RSR(phi)
  double paper_rsr_roll_rate;  // Table 1/2 row RSR(phi_dot)
};
std::span<const PaperCase> PaperCases();

// One seed of one case.
struct PaperRun {
  uint64_t seed = 0;
  bool faulted = false;
  double rsr_roll = 0, rsr_roll_rate = 0;
  double rudder_max_deg = 0, rudder_p99_after_320s_deg = 0, rudder_max_after_320s_deg = 0;
  double fin_force_max_n = 0, fin_force_max_after_320s_n = 0;
  double rudder_rate_limited_pct = 0, fin_rate_limited_pct = 0;
  double shadow_rms_roll_deg = 0, controlled_rms_roll_deg = 0;
  std::optional<double> heading_t9_s;  // none: psi never reached 9 deg
  double heading_overshoot_deg = 0;
  double eta_max = 0;
  double wall_s = 0;
};

// The twin configuration of a case and seed (controller off; events applied by RunPaperCase),
// with the plant's mismatch factors `scale` (the controller keeps the nominal model).
core::TwinConfig PaperConfig(const PaperCase& c, uint64_t seed,
                             const core::VesselScale& scale = {});
PaperRun RunPaperCase(const PaperCase& c, uint64_t seed, const core::VesselScale& scale = {});

// Per case over seeds: RSR mean and sample standard deviation; maxima (rudder_max, fin maxima,
// eta_max) are the maxima over seeds; the other figures are means over seeds.
struct PaperSummary {
  PaperCase c;
  double rsr_roll = 0, rsr_roll_std = 0, rsr_roll_rate = 0, rsr_roll_rate_std = 0;
  PaperRun aggregate;  // figures aggregated as above (seed = number of seeds)
  std::vector<PaperRun> per_seed;
};
PaperSummary Summarise(const PaperCase& c, std::vector<PaperRun> runs);

// Runs every case x seed on `threads` std::threads (results do not depend on the count).
std::vector<PaperSummary> RunPaper(int seeds, int threads, const core::VesselScale& scale = {});

// The robustness study (`paper --mismatch`, docs/physics.md "Model mismatch"): the paper's
// cases with the plant off the controller's model — the nominal model, every sign pattern of
// roll damping, roll restoring and roll inertia at +-20 %, then fin effectiveness, rudder lift
// and yaw damping at +-20 % one at a time.
struct MismatchSet {
  std::string label;  // "nominal", "damping -20% restoring +20% inertia -20%", ...
  core::VesselScale scale;
};
std::vector<MismatchSet> MismatchSets();
struct MismatchRow {
  MismatchSet set;
  std::vector<PaperSummary> cases;
};
std::vector<MismatchRow> RunMismatch(int seeds, int threads);
nlohmann::json MismatchJson(const std::vector<MismatchRow>& rows, double wall_s);
std::string MismatchTable(const std::vector<MismatchRow>& rows, double wall_s);

nlohmann::json PaperJson(const std::vector<PaperSummary>& cases, double wall_s);
std::string PaperTable(const std::vector<PaperSummary>& cases, double wall_s);

// Helpers (exposed for tests): q-quantile (0..1) of values by the nearest-rank rule, and the
// mean / sample standard deviation.
double Quantile(std::vector<double> values, double q);
double Mean(std::span<const double> v);
double SampleStd(std::span<const double> v);

}  // namespace shiptwin::tools
