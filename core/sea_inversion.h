// The estimated sea in the user's terms (issue 15): the wave filter's estimated centre omega0
// and fin-channel gain K_w,fin turned back into a significant wave height Hs and a mean period
// T1, by inverting the forward map of CalibratedWaveFilter (core/waves.cpp;
// docs/wave-calibration/README.md, rules 1-3):
//   w_p = IttcPeakFrequency(T1),  omega0 = max(|w_e(w_p)|, 0.20),
//   w_e(w) = w - a w^2,  a = U cos(chi) / g,
//   K_w,fin = CalibratedFinSigma(preset, chi, U) * (Hs / Hs_preset) * 2 sqrt(lambda omega0),
// with the preset of the nearest T1. In following seas (a > 0) w_e is not monotonic in w: up to
// three wave frequencies meet the ship at the same |w_e| (the rising and the falling side of the
// parabola, and the waves the ship overtakes, w_e < 0), so the inversion returns every branch
// and a rule picks one. Pure, allocation-free (fixed arrays).
#pragma once

namespace shiptwin::core {

struct SeaBranch {
  double omega_wave_rad_s = 0;  // the wave (peak) frequency of this branch
  double t1_s = 0, t1_sd_s = 0;
  double hs_m = 0, hs_sd_m = 0;
  int preset = 0;               // the calibration preset used (nearest T1)
  bool in_calibration = false;  // T1 within [presets' min T1, max T1]
  bool overtaking = false;      // w_e(w_p) < 0: the ship outruns the waves (following seas)
  // The estimate lies above the highest encounter frequency these following seas can give,
  // 1 / (4a), but within 2 of its standard deviations: this branch is the top of the parabola
  // (w_p = 1 / (2a), t1_sd_s infinite), the nearest wave frequency the data allow. It maps back
  // to omega0 = 1 / (4a), not to the estimate.
  bool beyond_peak = false;
};

inline constexpr int kMaxSeaBranches = 3;

// Roots above this wave frequency are not reported: w_e = w - w^2 U cos(chi)/g rests on the
// deep-water gravity-wave dispersion k = w^2/g, which stops holding where surface tension takes
// over, at wavelengths of about 1.7 cm (the phase-speed minimum of capillary-gravity waves,
// 2 pi sqrt(sigma / (rho g)) with sigma = 0.074 N/m; Lamb, Hydrodynamics, 6th ed. 1932, ch. IX),
// i.e. w = sqrt(g 2 pi / 0.017 m) = 60 rad/s. Such roots are artefacts of the formula: near beam
// seas (a -> 0+) the falling-side and overtaking roots go to 1/a (about 1e16 rad/s at a computed
// cos(pi/2)), and this bound is what leaves beam seas with their one branch.
inline constexpr double kMaxGravityWaveFrequencyRadS = 60.0;

struct SeaInversion {
  SeaBranch branches[kMaxSeaBranches];  // by increasing omega_wave_rad_s
  int count = 0;
  int chosen = -1;        // by the rule: branch with T1 nearest prior_t1_s (ties: lower index)
  bool at_floor = false;  // omega0 at/below the 0.20 rad/s floor (+1e-9): T1 not determined;
                          // then one branch with the prior's T1 (t1_sd_s = +inf) and Hs from kw_fin
                          // (the Hs whose calibrated fin RMS is the estimate's
                          // K_w / (2 sqrt(lambda omega0))). It maps back to the estimate only if
                          // the prior's T1 floors too; otherwise the data contradict the prior's
                          // T1, and no T1 with |w_e| <= 0.20 is preferred over another.
};

// omega0, kw_fin: the estimate; var_ln_omega0, var_ln_kw, cov_ln: covariance of
// (ln omega0, ln kw_fin); chi_rad any angle (folded like CalibratedWaveFilter), speed_mps as
// CalibratedWaveFilter takes it.
//
// Uncertainty by the delta method within a branch (its preset held fixed): T1 = c / w_p with
// d w_p / d omega0 = 1 / |1 - 2 a w_p|, so sd(T1) = T1 sd(ln omega0) omega0 / (w_p |1 - 2 a w_p|);
// ln Hs = ln kw_fin - 0.5 ln omega0 + const(preset), so
// var(ln Hs) = var_ln_kw + 0.25 var_ln_omega0 - cov_ln and hs_sd_m = Hs sqrt(var(ln Hs)).
// At the tangent point w_p = 1 / (2a) (the top of the parabola, where the rising and falling
// branches meet and are reported as one) T1 is to first order unobservable: t1_sd_s = +inf
// (nlohmann::json dumps a non-finite number as null, the contract's "not known").
// An omega0 that is not finite and positive, or a negative or non-finite kw_fin, gives no
// branch (count 0, chosen -1); so does the floor with a prior T1 that is not finite and positive.
SeaInversion InvertSea(double omega0_rad_s, double kw_fin, double var_ln_omega0, double var_ln_kw,
                       double cov_ln, double chi_rad, double speed_mps, double prior_t1_s);

}  // namespace shiptwin::core
