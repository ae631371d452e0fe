// Wave disturbance (docs/model.md §5, with the sea-state presets).
//
// The paper's disturbance: unit-intensity white noise through Fossen's 2nd-order wave filter
//   h(s) = K_w s / (s^2 + 2 lambda w0 s + w0^2)
// in both input channels (rudder [rad], fins [N]). State space per channel, integrated with the
// plant:  z1_dot = z2,  z2_dot = -w0^2 z1 - 2 lambda w0 z2 + n,  w = K_w z2.
// Noise convention (§5.1): q = 1; n_k = N(0,1)/sqrt(dt) held over the control tick.
// K_w comes from the calibration tables of wave-calibration/ (§5.3 extended to the whole
// envelope) with the documented interpolation rule.
#pragma once

#include <cstdint>
#include <random>
#include <string>

namespace shiptwin::core {

inline constexpr double kWaveLambda = 0.2573;     // MSS linear-spectrum fit for modified PM (§5.1)
inline constexpr double kOmega0FloorRadS = 0.20;  // wave-calibration README

struct SeaStatePreset {
  double hs_m;
  double t1_s;
};
// Presets 0-6 of docs/model.md §5.2 (0 = calm, no waves).
SeaStatePreset SeaStatePresetFor(int sea_state);
inline constexpr int kMaxSeaState = 6;

// ITTC / modified Pierson-Moskowitz spectrum with mean period T1 (§5.2): S = A w^-5 exp(-B/w^4),
// A = 173 Hs^2/T1^4, B = 691/T1^4 [m^2 s].
double IttcSpectrum(double omega_rad_s, double hs_m, double t1_s);
// Peak frequency (4B/5)^(1/4) of that spectrum (= 4.849/T1).
double IttcPeakFrequency(double t1_s);
// Encounter frequency w_e = w - w^2 U cos(chi)/g; chi = 0 following, pi head seas ([ENC]).
double EncounterFrequency(double omega_rad_s, double speed_mps, double chi_rad);

struct WaveFilterParams {
  double omega0_rad_s = 0.0;  // filter centre = max(|w_e(w_p)|, 0.20)
  double lambda = kWaveLambda;
  double kw_rudder = 0.0;         // K_w of the rudder channel [rad * sqrt(s)]
  double kw_fin = 0.0;            // K_w of the fin channel [N * sqrt(s)]
  double sigma_rudder_rad = 0.0;  // stationary RMS of the filter outputs
  double sigma_fin_n = 0.0;
  // The encounter angle chi the filter was made for, wrapped to (-pi, pi] (the filter itself
  // uses |chi|: the response is port/starboard symmetric). Set by the twin.
  double encounter_angle_rad = 0.0;
  // Set when the calibration could not be used as is: a custom (Hs, T1) scaled from the nearest
  // preset T1, or a speed clamped to the table's [3, 10] m/s. Empty otherwise.
  std::string note;
};

// Calibrated filter for a sea (preset 0-6, or custom Hs/T1 when custom is true), encounter
// angle chi in rad (folded into [0, pi]) and forward speed.
struct SeaSpec {
  int sea_state = 5;
  bool custom = false;  // hs_m / t1_s given explicitly
  double hs_m = 2.5;
  double t1_s = 7.5;
};
WaveFilterParams CalibratedWaveFilter(const SeaSpec& sea, double chi_rad, double speed_mps);

// sigma_fin [N] from the dense calibration table, bilinear in (angle, speed) for a preset
// 1-6 (the interpolation rule of wave-calibration/README.md, step 2).
double CalibratedFinSigma(int sea_state, double chi_deg, double speed_mps);

// Draws the two noise samples of one control tick from the twin's generator: a Box-Muller pair
// from two 53-bit uniforms; the first normal feeds the rudder channel, the second the fin
// channel (docs/physics.md "Control tick"). Implemented here so results do not depend on the
// standard library's normal_distribution.
struct NormalPair {
  double rudder;
  double fin;
};
NormalPair DrawNormalPair(std::mt19937_64& rng);

// The seed of realisation `k` (k >= 1) derived from a twin's seed, for the runs that need more
// than one wave realisation from one state (polar jobs, ensemble forecasts): SplitMix64's
// finaliser (Steele, Lea & Flood, "Fast splittable pseudorandom number generators", OOPSLA 2014)
// of base + k * 0x9E3779B97F4A7C15, kept to 53 bits so the wire's JSON numbers carry it exactly.
// Distinct k give unrelated streams; the same (base, k) always the same seed.
uint64_t DeriveSeed(uint64_t base, uint64_t k);

}  // namespace shiptwin::core
