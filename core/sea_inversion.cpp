#include "core/sea_inversion.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "core/types.h"
#include "core/waves.h"

namespace shiptwin::core {
namespace {

constexpr double kG = 9.81;  // the g of EncounterFrequency, so the two maps are exact inverses
// omega0 within this of the 0.20 rad/s floor counts as floored: the estimator's ln omega0
// reaches the floor only approximately, and there |w_e| says nothing about T1.
constexpr double kFloorTolerance = 1e-9;
// 1 - 4 a omega0 within this of 0 is the tangent point (a double root). The two roots are
// (1 -+ sqrt(D)) / (2a), so a |D| this small puts them within 1e-6 (relative) of each other,
// which no estimate resolves; and the tangent point maps back to omega0 within |D| = 1e-12
// relative, so it is still a preimage. Without it, rounding in a forward-mapped tangent sea
// (D = +-1e-16) would give two roots 1e-8 apart or none.
constexpr double kTangentTolerance = 1e-12;

// The calibration preset of a T1: the nearest preset T1, ties to the lower preset (the rule and
// the loop of CalibratedWaveFilter, so a branch maps back through the same table).
int NearestPreset(double t1_s) {
  int preset = 1;
  for (int k = 2; k <= kMaxSeaState; ++k) {
    if (std::abs(SeaStatePresetFor(k).t1_s - t1_s) <
        std::abs(SeaStatePresetFor(preset).t1_s - t1_s)) {
      preset = k;
    }
  }
  return preset;
}

// What every branch of one inversion shares.
struct Inputs {
  double omega0;
  double kw_fin;
  double sd_ln_omega0;
  double sd_ln_hs;
  double chi_deg;
  double speed_mps;
  double a;  // U cos(chi) / g
};

// Hs of a sea of that preset whose fin-channel filter has centre omega0 and gain kw_fin:
// K_w,fin = sigma_fin(preset) (Hs / Hs_preset) 2 sqrt(lambda omega0) solved for Hs (rule 3 of
// wave-calibration/README.md: within a preset's T1 everything scales with Hs).
double HsFromGain(const Inputs& in, int preset) {
  const double root = 2.0 * std::sqrt(kWaveLambda * in.omega0);
  return SeaStatePresetFor(preset).hs_m * in.kw_fin /
         (CalibratedFinSigma(preset, in.chi_deg, in.speed_mps) * root);
}

void FillSeaFromT1(const Inputs& in, double t1_s, SeaBranch& b) {
  const double t1_min = SeaStatePresetFor(1).t1_s;  // presets 1..6 by increasing T1
  const double t1_max = SeaStatePresetFor(kMaxSeaState).t1_s;
  b.t1_s = t1_s;
  b.preset = NearestPreset(t1_s);
  b.in_calibration = t1_s >= t1_min && t1_s <= t1_max;
  b.hs_m = HsFromGain(in, b.preset);
  b.hs_sd_m = b.hs_m * in.sd_ln_hs;
}

// One root w of |w - a w^2| = omega0; slope = |d w_e / d w| = |1 - 2 a w| there, passed in the
// cancellation-free form the root was computed from (sqrt of the discriminant).
SeaBranch MakeBranch(const Inputs& in, double w, double slope, bool overtaking) {
  SeaBranch b;
  b.omega_wave_rad_s = w;
  b.overtaking = overtaking;
  // T1 = c / w_p with c = IttcPeakFrequency(1 s) = (4 * 691 / 5)^(1/4) = 4.849 (waves.cpp).
  FillSeaFromT1(in, IttcPeakFrequency(1.0) / w, b);
  // d ln w_p / d ln omega0 = (omega0 / w_p) / |1 - 2 a w_p|: infinite at the tangent point,
  // where omega0 does not move to first order as w_p does.
  if (in.sd_ln_omega0 == 0.0) {
    b.t1_sd_s = 0.0;
  } else if (slope > 0.0) {
    b.t1_sd_s = b.t1_s * in.sd_ln_omega0 * in.omega0 / (w * slope);
  } else {
    b.t1_sd_s = std::numeric_limits<double>::infinity();
  }
  return b;
}

void Push(SeaInversion& out, const SeaBranch& b) {
  if (!(b.omega_wave_rad_s > 0.0) || b.omega_wave_rad_s > kMaxGravityWaveFrequencyRadS) return;
  if (out.count < kMaxSeaBranches) out.branches[out.count++] = b;
}

}  // namespace

SeaInversion InvertSea(double omega0_rad_s, double kw_fin, double var_ln_omega0, double var_ln_kw,
                       double cov_ln, double chi_rad, double speed_mps, double prior_t1_s) {
  SeaInversion out;
  if (!std::isfinite(omega0_rad_s) || !(omega0_rad_s > 0.0) || !std::isfinite(kw_fin) ||
      kw_fin < 0.0) {
    return out;
  }
  // The folding of CalibratedWaveFilter: |wrap(chi)| in [0, pi], 0 following seas.
  const double chi = std::abs(WrapPi(chi_rad));
  Inputs in;
  in.omega0 = omega0_rad_s;
  in.kw_fin = kw_fin;
  in.sd_ln_omega0 = std::sqrt(std::max(var_ln_omega0, 0.0));
  // var(ln Hs) of ln Hs = ln K_w - 0.5 ln omega0 + const; a covariance that is not positive
  // semi-definite (rounding) must not give a NaN.
  in.sd_ln_hs = std::sqrt(std::max(var_ln_kw + 0.25 * var_ln_omega0 - cov_ln, 0.0));
  in.chi_deg = chi * kRadToDeg;
  in.speed_mps = speed_mps;
  in.a = speed_mps * std::cos(chi) / kG;

  out.at_floor = omega0_rad_s <= kOmega0FloorRadS + kFloorTolerance;
  if (out.at_floor) {
    // Every sea with |w_e(w_p)| <= 0.20 gives this omega0: the data keep K_w,fin (so Hs, given
    // a T1) but not T1; take the prior's T1 and say it is undetermined.
    if (!std::isfinite(prior_t1_s) || !(prior_t1_s > 0.0)) return out;
    SeaBranch b;
    b.omega_wave_rad_s = IttcPeakFrequency(prior_t1_s);
    b.overtaking = EncounterFrequency(b.omega_wave_rad_s, speed_mps, chi) < 0.0;
    FillSeaFromT1(in, prior_t1_s, b);
    b.t1_sd_s = std::numeric_limits<double>::infinity();
    out.branches[0] = b;
    out.count = 1;
    out.chosen = 0;
    return out;
  }

  const double a = in.a;
  const double w0 = omega0_rad_s;
  // w - a w^2 = omega0. The smaller root in the form 2 omega0 / (1 + sqrt(D)), D = 1 - 4 a omega0:
  // exact for a = 0 (w = omega0), no cancellation as a -> 0 of either sign; for a <= 0 (beam and
  // head seas) it is the only positive root. Its slope 1 - 2 a w is +sqrt(D).
  const double d = 1.0 - 4.0 * a * w0;
  if (a <= 0.0) {
    const double s = std::sqrt(d);
    Push(out, MakeBranch(in, 2.0 * w0 / (1.0 + s), s, false));
  } else {
    if (d < -kTangentTolerance && std::log(4.0 * a * w0) <= 2.0 * in.sd_ln_omega0) {
      SeaBranch top = MakeBranch(in, 0.5 / a, 0.0, false);
      top.beyond_peak = true;
      Push(out, top);
    }
    if (d >= -kTangentTolerance) {
      if (d <= kTangentTolerance) {
        // The tangent point w = 1 / (2a): one double root, where the sides meet.
        Push(out, MakeBranch(in, 0.5 / a, 0.0, false));
      } else {
        const double s = std::sqrt(d);
        // Rising side (slope +sqrt(D)) and falling side (slope -sqrt(D)), (1 + sqrt(D)) / (2a).
        Push(out, MakeBranch(in, 2.0 * w0 / (1.0 + s), s, false));
        Push(out, MakeBranch(in, (1.0 + s) / (2.0 * a), s, false));
      }
    }
    // Overtaking: w - a w^2 = -omega0, the positive root (1 + sqrt(1 + 4 a omega0)) / (2a), above
    // both others; slope -sqrt(1 + 4 a omega0).
    const double s = std::sqrt(1.0 + 4.0 * a * w0);
    Push(out, MakeBranch(in, (1.0 + s) / (2.0 * a), s, true));
  }

  if (out.count > 0) {
    out.chosen = 0;
    for (int k = 1; k < out.count; ++k) {
      if (std::abs(out.branches[k].t1_s - prior_t1_s) <
          std::abs(out.branches[out.chosen].t1_s - prior_t1_s)) {
        out.chosen = k;
      }
    }
  }
  return out;
}

}  // namespace shiptwin::core
