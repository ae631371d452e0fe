#include "core/sea_inversion.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <random>
#include <vector>

#include "core/types.h"
#include "core/waves.h"

namespace shiptwin::core {
namespace {

double Rel(double got, double want) { return std::abs(got - want) / std::abs(want); }

// A branch's sea through the forward map (custom Hs/T1, calibrated with the branch's preset).
WaveFilterParams Forward(const SeaBranch& b, double chi_rad, double speed_mps) {
  return CalibratedWaveFilter({b.preset, true, b.hs_m, b.t1_s}, chi_rad, speed_mps);
}

SeaInversion Invert(const WaveFilterParams& wf, double chi_rad, double speed_mps,
                    double prior_t1_s) {
  return InvertSea(wf.omega0_rad_s, wf.kw_fin, 4e-4, 9e-4, 3e-4, chi_rad, speed_mps, prior_t1_s);
}

struct Sea {
  SeaSpec spec;
  double hs_m, t1_s;
};

// The presets 1-6 and custom seas over the calibrated T1 range [3.5, 8.5] s, none at a midpoint
// between two preset T1s (there the nearest preset is a tie that rounding may break either way).
std::vector<Sea> CalibratedSeas() {
  std::vector<Sea> seas;
  for (int k = 1; k <= kMaxSeaState; ++k) {
    seas.push_back({SeaSpec{k}, SeaStatePresetFor(k).hs_m, SeaStatePresetFor(k).t1_s});
  }
  for (const double t1 : {3.5, 3.9, 4.6, 5.3, 5.8, 6.2, 6.6, 7.0, 7.3, 7.8, 8.3, 8.5}) {
    for (const double hs : {0.4, 1.7, 3.3, 6.0}) seas.push_back({SeaSpec{5, true, hs, t1}, hs, t1});
  }
  return seas;
}

TEST(SeaInversion, EveryCalibratedSeaIsRecoveredAndEveryBranchMapsBack) {
  const double angles_deg[] = {0, 30, 45, 60, 90, 120, 135, 180};
  const double speeds[] = {3, 5, 7, 10};
  int cases = 0, floored = 0, by_count[kMaxSeaBranches + 1] = {};
  double worst_input = 0, worst_preimage = 0;
  for (const Sea& sea : CalibratedSeas()) {
    for (const double chi_deg : angles_deg) {
      for (const double u : speeds) {
        const double chi = chi_deg * kDegToRad;
        const WaveFilterParams wf = CalibratedWaveFilter(sea.spec, chi, u);
        ASSERT_GT(wf.kw_fin, 0.0);
        // A prior far from every branch: the recovery must not depend on it.
        const SeaInversion inv = Invert(wf, chi, u, 20.0);
        ++cases;
        SCOPED_TRACE(::testing::Message() << "Hs " << sea.hs_m << " T1 " << sea.t1_s << " chi "
                                          << chi_deg << " U " << u);
        if (wf.omega0_rad_s <= kOmega0FloorRadS + 1e-9) {
          ++floored;
          EXPECT_TRUE(inv.at_floor);
          // With the true T1 as the prior, the floor branch gives the true Hs.
          const SeaInversion at_prior = Invert(wf, chi, u, sea.t1_s);
          ASSERT_EQ(at_prior.count, 1);
          EXPECT_LE(Rel(at_prior.branches[0].hs_m, sea.hs_m), 1e-9);
          continue;
        }
        ASSERT_FALSE(inv.at_floor);
        ASSERT_GE(inv.count, 1);
        ASSERT_LE(inv.count, kMaxSeaBranches);
        ++by_count[inv.count];
        bool found = false;
        for (int k = 0; k < inv.count; ++k) {
          const SeaBranch& b = inv.branches[k];
          if (k > 0) {
            EXPECT_GT(b.omega_wave_rad_s, inv.branches[k - 1].omega_wave_rad_s);
          }
          const double we = EncounterFrequency(b.omega_wave_rad_s, u, chi);
          EXPECT_EQ(b.overtaking, we < 0) << "branch " << k;
          const double err_input = std::max(Rel(b.t1_s, sea.t1_s), Rel(b.hs_m, sea.hs_m));
          if (err_input <= 1e-9) {
            found = true;
            worst_input = std::max(worst_input, err_input);
          }
          const WaveFilterParams back = Forward(b, chi, u);
          const double err_back =
              std::max(Rel(back.omega0_rad_s, wf.omega0_rad_s), Rel(back.kw_fin, wf.kw_fin));
          worst_preimage = std::max(worst_preimage, err_back);
          EXPECT_LE(err_back, 1e-9) << "branch " << k << " T1 " << b.t1_s << " Hs " << b.hs_m;
          EXPECT_TRUE(std::isfinite(b.t1_sd_s) && b.t1_sd_s > 0) << "branch " << k;
          EXPECT_TRUE(std::isfinite(b.hs_sd_m) && b.hs_sd_m > 0) << "branch " << k;
        }
        EXPECT_TRUE(found);
        // Angles fold like CalibratedWaveFilter's: -chi and 2 pi - chi are the same sea.
        for (const double other : {-chi, 2 * kPi - chi}) {
          const SeaInversion mirrored = Invert(wf, other, u, 20.0);
          ASSERT_EQ(mirrored.count, inv.count);
          for (int k = 0; k < inv.count; ++k) {
            EXPECT_LE(Rel(mirrored.branches[k].t1_s, inv.branches[k].t1_s), 1e-12);
          }
        }
      }
    }
  }
  std::printf(
      "[ figures  ] %d seas x angle x speed: %d at the floor, %d/%d/%d with 1/2/3 branches; "
      "worst input error %.2e, worst preimage error %.2e\n",
      cases, floored, by_count[1], by_count[2], by_count[3], worst_input, worst_preimage);
  EXPECT_GT(by_count[3], 0);  // the grid does reach the three-branch following seas
  EXPECT_GT(floored, 0);      // and the floor
}

TEST(SeaInversion, IssueExampleFindsBothWaveFrequencies) {
  // Issue 15: at 7 m/s and 45 deg, w = 0.647 (SS5's peak) and 1.335 rad/s meet the ship at the
  // same w_e = 0.436 rad/s; the third, overtaken wave is shorter still.
  const double chi = 45 * kDegToRad;
  const WaveFilterParams wf = CalibratedWaveFilter({5}, chi, 7.0);
  const SeaInversion inv = Invert(wf, chi, 7.0, 7.5);
  ASSERT_EQ(inv.count, 3);
  EXPECT_NEAR(inv.branches[0].omega_wave_rad_s, 0.647, 5e-4);
  EXPECT_NEAR(inv.branches[1].omega_wave_rad_s, 1.335, 5e-4);
  for (int k = 0; k < 2; ++k) {
    EXPECT_NEAR(EncounterFrequency(inv.branches[k].omega_wave_rad_s, 7.0, chi), 0.436, 5e-4);
    EXPECT_FALSE(inv.branches[k].overtaking);
  }
  EXPECT_NEAR(inv.branches[0].t1_s, 7.5, 1e-9);
  EXPECT_NEAR(inv.branches[0].hs_m, 2.5, 1e-9);
  EXPECT_EQ(inv.branches[0].preset, 5);
  EXPECT_TRUE(inv.branches[0].in_calibration);
  EXPECT_NEAR(inv.branches[1].t1_s, 3.631, 5e-4);
  EXPECT_EQ(inv.branches[1].preset, 1);
  EXPECT_TRUE(inv.branches[1].in_calibration);
  EXPECT_TRUE(inv.branches[2].overtaking);
  EXPECT_NEAR(EncounterFrequency(inv.branches[2].omega_wave_rad_s, 7.0, chi), -0.436, 5e-4);
  EXPECT_LT(inv.branches[2].t1_s, 3.5);
  EXPECT_FALSE(inv.branches[2].in_calibration);
  EXPECT_EQ(inv.chosen, 0);
}

TEST(SeaInversion, HeadAndBeamSeasHaveOneBranch) {
  for (const double chi_deg : {90.0, 100.0, 120.0, 135.0, 150.0, 180.0}) {
    for (const double u : {3.0, 7.0, 10.0}) {
      for (const int ss : {2, 5}) {
        const double chi = chi_deg * kDegToRad;
        const WaveFilterParams wf = CalibratedWaveFilter({ss}, chi, u);
        const SeaInversion inv = Invert(wf, chi, u, 1.0);
        ASSERT_EQ(inv.count, 1) << chi_deg << " deg, " << u << " m/s";
        EXPECT_EQ(inv.chosen, 0);
        EXPECT_FALSE(inv.branches[0].overtaking);
        EXPECT_NEAR(inv.branches[0].t1_s, SeaStatePresetFor(ss).t1_s, 1e-9);
      }
    }
  }
  // Exactly beam, the folded omega0 is the wave frequency itself.
  const SeaInversion beam = InvertSea(0.8, 1e4, 0, 0, 0, kPi / 2, 7.0, 6.0);
  ASSERT_EQ(beam.count, 1);
  EXPECT_NEAR(beam.branches[0].omega_wave_rad_s, 0.8, 1e-15);
}

TEST(SeaInversion, RootsBeyondGravityWavesAreDropped) {
  // 89.5 deg at 7 m/s: a = U cos(chi) / g = 6.2e-3 s, so the falling and overtaking roots sit
  // near 1/a = 161 rad/s (wavelengths under 2.4 mm, not gravity waves): one branch. At 80 deg
  // they are at 7.4 and 8.7 rad/s and counted.
  const SeaInversion near_beam = InvertSea(0.65, 1e4, 0, 0, 0, 89.5 * kDegToRad, 7.0, 6.0);
  ASSERT_EQ(near_beam.count, 1);
  EXPECT_NEAR(near_beam.branches[0].omega_wave_rad_s, 0.65, 0.01);
  const SeaInversion quartering = InvertSea(0.65, 1e4, 0, 0, 0, 80 * kDegToRad, 7.0, 6.0);
  ASSERT_EQ(quartering.count, 3);
  EXPECT_LT(quartering.branches[2].omega_wave_rad_s, kMaxGravityWaveFrequencyRadS);
  EXPECT_GT(quartering.branches[1].omega_wave_rad_s, 7.0);
}

TEST(SeaInversion, ChosenBranchFollowsPriorT1) {
  const double chi = 45 * kDegToRad;
  const WaveFilterParams wf = CalibratedWaveFilter({5}, chi, 7.0);
  const SeaInversion ref = Invert(wf, chi, 7.0, 7.5);
  ASSERT_EQ(ref.count, 3);
  const double t0 = ref.branches[0].t1_s, t1 = ref.branches[1].t1_s, t2 = ref.branches[2].t1_s;
  EXPECT_EQ(Invert(wf, chi, 7.0, 9.0).chosen, 0);
  EXPECT_EQ(Invert(wf, chi, 7.0, 0.5 * (t0 + t1) + 0.01).chosen, 0);
  EXPECT_EQ(Invert(wf, chi, 7.0, 0.5 * (t0 + t1) - 0.01).chosen, 1);
  EXPECT_EQ(Invert(wf, chi, 7.0, 3.4).chosen, 1);
  EXPECT_EQ(Invert(wf, chi, 7.0, 0.5 * (t1 + t2) - 0.01).chosen, 2);
  EXPECT_EQ(Invert(wf, chi, 7.0, 0.5).chosen, 2);
  // A tie (equal distances to branches 0 and 1) goes to the lower index, and one step towards
  // branch 1 from there chooses it. Both distances are exact differences (Sterbenz: each T1 is
  // within a factor 2 of the midpoint), so a tie needs the midpoint itself to be representable:
  // step omega0 by ulps until it is (a few tries; bounded).
  double w0 = wf.omega0_rad_s, mid = 0.0;
  bool tie = false;
  for (int attempt = 0; attempt < 64 && !tie; ++attempt, w0 = std::nextafter(w0, 1.0)) {
    const SeaInversion s = InvertSea(w0, wf.kw_fin, 4e-4, 9e-4, 3e-4, chi, 7.0, 7.5);
    ASSERT_EQ(s.count, 3);
    const double a = s.branches[0].t1_s, b = s.branches[1].t1_s;
    mid = 0.5 * (a + b);
    tie = std::abs(a - mid) == std::abs(b - mid);
    if (tie) {
      EXPECT_EQ(InvertSea(w0, wf.kw_fin, 4e-4, 9e-4, 3e-4, chi, 7.0, mid).chosen, 0);
      EXPECT_EQ(InvertSea(w0, wf.kw_fin, 4e-4, 9e-4, 3e-4, chi, 7.0, std::nextafter(mid, b)).chosen,
                1);
    }
  }
  EXPECT_TRUE(tie) << "no representable midpoint found";
}

TEST(SeaInversion, FloorLeavesT1ToThePrior) {
  // SS1 (T1 3.5 s) in following seas at 7 m/s: |w_e| = 0.016 rad/s, floored to 0.20.
  const WaveFilterParams wf = CalibratedWaveFilter({1}, 0.0, 7.0);
  ASSERT_EQ(wf.omega0_rad_s, kOmega0FloorRadS);
  for (const double prior : {3.5, 8.2}) {
    const SeaInversion inv = Invert(wf, 0.0, 7.0, prior);
    EXPECT_TRUE(inv.at_floor);
    ASSERT_EQ(inv.count, 1);
    EXPECT_EQ(inv.chosen, 0);
    const SeaBranch& b = inv.branches[0];
    EXPECT_EQ(b.t1_s, prior);
    EXPECT_EQ(b.omega_wave_rad_s, IttcPeakFrequency(prior));
    EXPECT_TRUE(std::isinf(b.t1_sd_s));
    EXPECT_TRUE(std::isfinite(b.hs_sd_m));
    EXPECT_TRUE(b.in_calibration);
    // Hs from K_w,fin with the prior's preset: the sea whose calibrated fin-channel RMS is the
    // estimated filter's K_w / (2 sqrt(lambda omega0)).
    const WaveFilterParams back = Forward(b, 0.0, 7.0);
    EXPECT_LE(Rel(back.sigma_fin_n, wf.sigma_fin_n), 1e-12);
    // T1 = 3.5 s floors too, so it is a preimage; 8.2 s would not (|w_e| = 0.34 rad/s): the prior
    // is then only a guess the data contradict, and the filter does not map back.
    if (prior == 3.5) {
      EXPECT_EQ(back.omega0_rad_s, kOmega0FloorRadS);
      EXPECT_LE(Rel(back.kw_fin, wf.kw_fin), 1e-12);
    } else {
      EXPECT_GT(back.omega0_rad_s, 0.3);
    }
  }
  EXPECT_EQ(Invert(wf, 0.0, 7.0, 3.5).branches[0].preset, 1);
  EXPECT_NEAR(Invert(wf, 0.0, 7.0, 3.5).branches[0].hs_m, 0.05, 1e-12);
  EXPECT_EQ(Invert(wf, 0.0, 7.0, 8.2).branches[0].preset, 6);
  // The floor's tolerance: 0.5e-9 above is still the floor, 1e-8 above is a determined T1.
  EXPECT_TRUE(InvertSea(0.2 + 0.5e-9, 100, 0, 0, 0, 0, 7.0, 3.5).at_floor);
  const SeaInversion above = InvertSea(0.2 + 1e-8, 100, 1e-4, 0, 0, 0, 7.0, 3.5);
  EXPECT_FALSE(above.at_floor);
  ASSERT_EQ(above.count, 3);
  EXPECT_TRUE(std::isfinite(above.branches[0].t1_sd_s));
}

TEST(SeaInversion, TangentPointHasInfiniteT1Sd) {
  // Following seas at 7 m/s: w_e(w) = w - a w^2 peaks at w = 1/(2a) = 0.70 rad/s (T1 6.92 s),
  // where the rising and falling branches meet and d w_e / d w = 0.
  const double u = 7.0, a = u / 9.81;
  const double t1 = IttcPeakFrequency(1.0) * 2.0 * a;
  const WaveFilterParams wf = CalibratedWaveFilter({4, true, 1.5, t1}, 0.0, u);
  const SeaInversion inv = Invert(wf, 0.0, u, t1);
  ASSERT_EQ(inv.count, 2);  // the double root and the overtaking branch
  EXPECT_NEAR(inv.branches[0].t1_s, t1, 1e-12 * t1);
  EXPECT_NEAR(inv.branches[0].hs_m, 1.5, 1e-9);
  EXPECT_TRUE(std::isinf(inv.branches[0].t1_sd_s));
  EXPECT_TRUE(std::isfinite(inv.branches[0].hs_sd_m));
  EXPECT_TRUE(inv.branches[1].overtaking);
  EXPECT_TRUE(std::isfinite(inv.branches[1].t1_sd_s));
  // Without uncertainty in omega0 the tangent T1 has none either (0, not inf x 0 = NaN).
  EXPECT_EQ(InvertSea(wf.omega0_rad_s, wf.kw_fin, 0, 1e-4, 0, 0, u, t1).branches[0].t1_sd_s, 0);
  // Just below the top: two close branches with large, finite sd; just above: only overtaking.
  const double top = 0.25 / a;
  const SeaInversion below = InvertSea(top * (1 - 1e-6), 1e4, 1e-4, 0, 0, 0, u, t1);
  ASSERT_EQ(below.count, 3);
  EXPECT_GT(below.branches[0].t1_sd_s, 10.0);
  EXPECT_TRUE(std::isfinite(below.branches[1].t1_sd_s));
  // Just above, within 2 sd (sd of ln omega0 0.01): the top of the parabola as a branch of its
  // own (beyond_peak) besides the overtaking one, and it is the one the prior's T1 chooses.
  const SeaInversion over = InvertSea(top * (1 + 1e-6), 1e4, 1e-4, 0, 0, 0, u, t1);
  ASSERT_EQ(over.count, 2);
  EXPECT_TRUE(over.branches[0].beyond_peak);
  EXPECT_FALSE(over.branches[0].overtaking);
  EXPECT_NEAR(over.branches[0].t1_s, t1, 1e-12 * t1);
  EXPECT_TRUE(std::isinf(over.branches[0].t1_sd_s));
  EXPECT_EQ(over.chosen, 0);
  EXPECT_TRUE(over.branches[1].overtaking);
  EXPECT_FALSE(over.branches[1].beyond_peak);
  // 1.9 sd above it still; 2.1 sd above only the overtaking branch is left.
  EXPECT_EQ(InvertSea(top * std::exp(0.019), 1e4, 1e-4, 0, 0, 0, u, t1).count, 2);
  const SeaInversion far = InvertSea(top * std::exp(0.021), 1e4, 1e-4, 0, 0, 0, u, t1);
  ASSERT_EQ(far.count, 1);
  EXPECT_TRUE(far.branches[0].overtaking);
}

// The cases for the uncertainty checks: three following-sea branches, a head sea, a quartering
// sea at low speed.
struct SdCase {
  int ss;
  double chi_deg, u;
};
constexpr SdCase kSdCases[] = {{5, 45, 7}, {3, 135, 7}, {4, 60, 3}, {6, 30, 5}};

TEST(SeaInversion, DeltaMethodSdMatchesFiniteDifferences) {
  const double var_w = 4e-4, var_k = 9e-4, cov = 3e-4;
  const double h = 1e-6;
  for (const SdCase& c : kSdCases) {
    const double chi = c.chi_deg * kDegToRad;
    const WaveFilterParams wf = CalibratedWaveFilter({c.ss}, chi, c.u);
    const double lw = std::log(wf.omega0_rad_s), lk = std::log(wf.kw_fin);
    const SeaInversion inv = InvertSea(wf.omega0_rad_s, wf.kw_fin, var_w, var_k, cov, chi, c.u, 7);
    auto at = [&](double dlw, double dlk) {
      return InvertSea(std::exp(lw + dlw), std::exp(lk + dlk), 0, 0, 0, chi, c.u, 7);
    };
    const SeaInversion wp = at(h, 0), wm = at(-h, 0), kp = at(0, h), km = at(0, -h);
    ASSERT_GE(inv.count, 1);
    for (const SeaInversion* s : {&wp, &wm, &kp, &km}) ASSERT_EQ(s->count, inv.count);
    for (int k = 0; k < inv.count; ++k) {
      SCOPED_TRACE(::testing::Message()
                   << "SS" << c.ss << " " << c.chi_deg << " deg " << c.u << " m/s branch " << k);
      ASSERT_EQ(wp.branches[k].preset, wm.branches[k].preset);
      // Jacobian of (ln T1, ln Hs) in (ln omega0, ln K_w) by central differences.
      auto d = [&](const SeaInversion& p, const SeaInversion& m, bool t1) {
        const double vp = t1 ? p.branches[k].t1_s : p.branches[k].hs_m;
        const double vm = t1 ? m.branches[k].t1_s : m.branches[k].hs_m;
        return (std::log(vp) - std::log(vm)) / (2 * h);
      };
      const double jt_w = d(wp, wm, true), jt_k = d(kp, km, true);
      const double jh_w = d(wp, wm, false), jh_k = d(kp, km, false);
      EXPECT_NEAR(jt_k, 0.0, 1e-9);  // K_w does not move T1
      EXPECT_NEAR(jh_w, -0.5, 1e-6);
      EXPECT_NEAR(jh_k, 1.0, 1e-6);
      const double var_t1 = jt_w * jt_w * var_w;
      const double var_hs = jh_w * jh_w * var_w + 2 * jh_w * jh_k * cov + jh_k * jh_k * var_k;
      const SeaBranch& b = inv.branches[k];
      EXPECT_NEAR(b.t1_sd_s, b.t1_s * std::sqrt(var_t1), 1e-6 * b.t1_sd_s);
      EXPECT_NEAR(b.hs_sd_m, b.hs_m * std::sqrt(var_hs), 1e-6 * b.hs_sd_m);
    }
  }
}

TEST(SeaInversion, DeltaMethodSdMatchesMonteCarlo) {
  // Draws of (ln omega0, ln K_w) from the estimate's Gaussian (sd 1 % and 3 %, correlation 0.5;
  // Cholesky of the covariance), a fixed seed and the project's own normal generator.
  const double sw = 0.01, sk = 0.03, rho = 0.5;
  const double var_w = sw * sw, var_k = sk * sk, cov = rho * sw * sk;
  constexpr int kDraws = 20000;
  for (const SdCase& c : kSdCases) {
    const double chi = c.chi_deg * kDegToRad;
    const WaveFilterParams wf = CalibratedWaveFilter({c.ss}, chi, c.u);
    const SeaInversion inv = InvertSea(wf.omega0_rad_s, wf.kw_fin, var_w, var_k, cov, chi, c.u, 7);
    std::mt19937_64 rng(15);
    double sum_t[kMaxSeaBranches] = {}, sum_t2[kMaxSeaBranches] = {};
    double sum_h[kMaxSeaBranches] = {}, sum_h2[kMaxSeaBranches] = {};
    int n = 0;
    for (int i = 0; i < kDraws; ++i) {
      const NormalPair z = DrawNormalPair(rng);
      const double dlw = sw * z.rudder;
      const double dlk = sk * (rho * z.rudder + std::sqrt(1 - rho * rho) * z.fin);
      const SeaInversion s = InvertSea(wf.omega0_rad_s * std::exp(dlw), wf.kw_fin * std::exp(dlk),
                                       0, 0, 0, chi, c.u, 7);
      if (s.count != inv.count) continue;  // a draw past the tangent point: not this branch set
      bool same_presets = true;
      for (int k = 0; k < inv.count; ++k) {
        same_presets = same_presets && s.branches[k].preset == inv.branches[k].preset;
      }
      if (!same_presets) continue;  // Hs jumps with the preset; the delta method is within one
      ++n;
      for (int k = 0; k < inv.count; ++k) {
        sum_t[k] += s.branches[k].t1_s;
        sum_t2[k] += s.branches[k].t1_s * s.branches[k].t1_s;
        sum_h[k] += s.branches[k].hs_m;
        sum_h2[k] += s.branches[k].hs_m * s.branches[k].hs_m;
      }
    }
    ASSERT_GT(n, kDraws * 9 / 10);
    for (int k = 0; k < inv.count; ++k) {
      const double mt = sum_t[k] / n, mh = sum_h[k] / n;
      const double sd_t = std::sqrt((sum_t2[k] / n - mt * mt) * n / (n - 1));
      const double sd_h = std::sqrt((sum_h2[k] / n - mh * mh) * n / (n - 1));
      const SeaBranch& b = inv.branches[k];
      std::printf(
          "[ figures  ] SS%d %3.0f deg %4.1f m/s branch %d: T1 %.3f s sd %.4f (MC %.4f), "
          "Hs %.3f m sd %.4f (MC %.4f), %d draws\n",
          c.ss, c.chi_deg, c.u, k, b.t1_s, b.t1_sd_s, sd_t, b.hs_m, b.hs_sd_m, sd_h, n);
      EXPECT_NEAR(sd_t, b.t1_sd_s, 0.03 * b.t1_sd_s) << "branch " << k;
      EXPECT_NEAR(sd_h, b.hs_sd_m, 0.03 * b.hs_sd_m) << "branch " << k;
    }
  }
}

TEST(SeaInversion, InvalidEstimateGivesNoBranch) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  for (const double w0 : {0.0, -0.5, nan, std::numeric_limits<double>::infinity()}) {
    const SeaInversion inv = InvertSea(w0, 1e4, 0, 0, 0, 1.0, 7.0, 7.5);
    EXPECT_EQ(inv.count, 0);
    EXPECT_EQ(inv.chosen, -1);
  }
  EXPECT_EQ(InvertSea(0.6, -1.0, 0, 0, 0, 1.0, 7.0, 7.5).count, 0);
  EXPECT_EQ(InvertSea(0.6, nan, 0, 0, 0, 1.0, 7.0, 7.5).count, 0);
  // At the floor the T1 is the prior's: without one there is no branch.
  for (const double prior : {0.0, nan}) {
    const SeaInversion floor = InvertSea(0.2, 1e4, 0, 0, 0, 0.0, 7.0, prior);
    EXPECT_TRUE(floor.at_floor);
    EXPECT_EQ(floor.count, 0);
    EXPECT_EQ(floor.chosen, -1);
  }
  // No waves: K_w = 0 is Hs = 0 on every branch.
  const SeaInversion calm = InvertSea(0.6, 0.0, 1e-4, 1e-4, 0, 2.5, 7.0, 7.5);  // bow seas
  ASSERT_EQ(calm.count, 1);
  EXPECT_EQ(calm.branches[0].hs_m, 0.0);
  EXPECT_EQ(calm.branches[0].hs_sd_m, 0.0);
}

}  // namespace
}  // namespace shiptwin::core
