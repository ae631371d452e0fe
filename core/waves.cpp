#include "core/waves.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>

#include "core/types.h"
#include "core/wave_calibration_table.h"

namespace shiptwin::core {
namespace {

constexpr std::array<SeaStatePreset, kMaxSeaState + 1> kPresets{{
    {0.0, 7.5},   // 0 calm: no waves (T1 only keeps the filter well defined)
    {0.05, 3.5},  // 1
    {0.15, 5.0},  // 2
    {0.3, 6.0},   // 3 (paper)
    {1.2, 6.8},   // 4
    {2.5, 7.5},   // 5 (paper)
    {4.0, 8.5},   // 6
}};

// sigma_rudder = 0.5 deg * Hs / 2.5 m (docs/model.md §5.3 [A], bounded by the paper's Fig. 4).
double RudderSigma(double hs_m) { return 0.5 * kDegToRad * hs_m / 2.5; }

}  // namespace

SeaStatePreset SeaStatePresetFor(int sea_state) {
  return kPresets[static_cast<size_t>(std::clamp(sea_state, 0, kMaxSeaState))];
}

double IttcSpectrum(double omega, double hs_m, double t1_s) {
  if (omega <= 0.0) return 0.0;
  const double t4 = t1_s * t1_s * t1_s * t1_s;
  const double a = 173.0 * hs_m * hs_m / t4;
  const double b = 691.0 / t4;
  const double w2 = omega * omega;
  return a / (w2 * w2 * omega) * std::exp(-b / (w2 * w2));
}

double IttcPeakFrequency(double t1_s) {
  const double b = 691.0 / (t1_s * t1_s * t1_s * t1_s);
  return std::pow(4.0 * b / 5.0, 0.25);
}

double EncounterFrequency(double omega, double speed_mps, double chi_rad) {
  return omega - omega * omega * speed_mps * std::cos(chi_rad) / 9.81;
}

double CalibratedFinSigma(int sea_state, double chi_deg, double speed_mps) {
  const int s = std::clamp(sea_state, 1, kCalibSeaStates) - 1;
  const double fa = std::clamp(chi_deg, 0.0, 180.0) / kCalibAngleStepDeg;
  const double fu =
      (std::clamp(speed_mps, kCalibSpeedMin, 10.0) - kCalibSpeedMin) / kCalibSpeedStep;
  const int ia = std::min(static_cast<int>(fa), kCalibAngles - 2);
  const int iu = std::min(static_cast<int>(fu), kCalibSpeeds - 2);
  const double ta = fa - ia, tu = fu - iu;
  const auto& t = kWaveCalibrationSigmaFin[s];
  return (1 - tu) * ((1 - ta) * t[iu][ia] + ta * t[iu][ia + 1]) +
         tu * ((1 - ta) * t[iu + 1][ia] + ta * t[iu + 1][ia + 1]);
}

WaveFilterParams CalibratedWaveFilter(const SeaSpec& sea, double chi_rad, double speed_mps) {
  WaveFilterParams wf;
  // Angles beyond [0, pi] mirror (long-crested waves, port/starboard symmetric response).
  const double chi = std::abs(WrapPi(chi_rad));
  const double chi_deg = chi * kRadToDeg;

  int preset = sea.sea_state;
  double hs = SeaStatePresetFor(preset).hs_m;
  double t1 = SeaStatePresetFor(preset).t1_s;
  double hs_scale = 1.0;
  if (sea.custom) {
    hs = sea.hs_m;
    t1 = sea.t1_s;
    // Rule 3 of wave-calibration/README.md: the preset with the nearest T1, scaled by Hs.
    preset = 1;
    for (int k = 2; k <= kMaxSeaState; ++k) {
      if (std::abs(kPresets[k].t1_s - t1) < std::abs(kPresets[preset].t1_s - t1)) preset = k;
    }
    hs_scale = hs / kPresets[preset].hs_m;
    if (kPresets[preset].t1_s != t1) {
      char buf[160];
      std::snprintf(buf, sizeof buf,
                    "custom sea: fin-channel calibration of preset %d (T1 = %.1f s) scaled by Hs",
                    preset, kPresets[preset].t1_s);
      wf.note = buf;
    }
  }
  // omega0 = max(|w_e(w_p)|, 0.20 rad/s), in closed form (wave-calibration README, rule 1).
  wf.omega0_rad_s = std::max(std::abs(EncounterFrequency(IttcPeakFrequency(t1), speed_mps, chi)),
                             kOmega0FloorRadS);
  if (hs <= 0.0) return wf;  // calm: zero gains

  if (speed_mps < kCalibSpeedMin || speed_mps > 10.0) {
    if (!wf.note.empty()) wf.note += "; ";
    wf.note += "speed outside the calibrated 3-10 m/s: calibration clamped";
  }
  const double root = 2.0 * std::sqrt(wf.lambda * wf.omega0_rad_s);
  wf.sigma_fin_n = CalibratedFinSigma(preset, chi_deg, speed_mps) * hs_scale;
  wf.sigma_rudder_rad = RudderSigma(hs);
  // K_w = 2 sigma_y sqrt(lambda w0) for unit-intensity noise (q = 1, docs/model.md §5.1).
  wf.kw_fin = wf.sigma_fin_n * root;
  wf.kw_rudder = wf.sigma_rudder_rad * root;
  return wf;
}

NormalPair DrawNormalPair(std::mt19937_64& rng) {
  constexpr double k2Pow53Inv = 1.0 / 9007199254740992.0;
  const double u1 = (static_cast<double>(rng() >> 11) + 1.0) * k2Pow53Inv;  // (0, 1]
  const double u2 = static_cast<double>(rng() >> 11) * k2Pow53Inv;          // [0, 1)
  const double radius = std::sqrt(-2.0 * std::log(u1));
  const double angle = 2.0 * kPi * u2;
  return {radius * std::cos(angle), radius * std::sin(angle)};
}

uint64_t DeriveSeed(uint64_t base, uint64_t k) {
  uint64_t z = base + k * 0x9E3779B97F4A7C15ULL;
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
  z ^= z >> 31;
  return z & ((uint64_t{1} << 53) - 1);
}

}  // namespace shiptwin::core
