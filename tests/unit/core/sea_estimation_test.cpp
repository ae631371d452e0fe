// The sea and roll mode estimated with the state (core/estimator.h SeaTuning): a simulated twin
// (its VSC on, explicit seeds) is the ship; the filter starts from a wrong prior sea and must
// find the ship's wave filter (w0, K_w,fin) within the bounds after 300 s, with a spread
// that covers the truth; with every prior spread 0 the joint filter is the 11-state one.
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <cstdio>

#include "core/estimator.h"
#include "core/twin.h"
#include "tests/unit/core/estimator_test_util.h"
#include "tests/unit/core/measured_feed.h"

namespace shiptwin::core {
namespace {

using testing::Channels;
using testing::EstimatorModelFor;
using testing::RunTracking;
using testing::TrackingRun;

SeaTuning FrozenSea() {
  SeaTuning t;
  t.enabled = true;
  t.prior_sd_ln_omega0 = t.prior_sd_ln_kw_fin = t.prior_sd_ln_kw_rudder = 0;
  t.prior_sd_roll_restoring = t.prior_sd_roll_damping = 0;
  t.prior_sd_rudder_offset_rad = t.prior_sd_fin_offset_n = 0;
  return t;
}

// Every parameter frozen at its prior: the 16-state filter carries the 11 states as the plain
// filter does (its sigma points spread as far, the frozen parameters' points sit on the mean,
// the process noise is the same block), to rounding (3.5e-14 of a standard deviation).
TEST(SeaEstimation, FrozenParametersGiveThePlainFilter) {
  TwinConfig config;
  config.sea.sea_state = 3;
  config.seed = 21;
  Twin truth(config);
  EstimatorModel plain = EstimatorModelFor(truth, SensorConfig{});
  EstimatorModel joint = plain;
  joint.sea = FrozenSea();
  EstimatorState a, b;
  std::mt19937_64 rng(3);
  double worst = 0;
  for (int k = 1; k <= 6000; ++k) {
    truth.Step();
    if (k % 5) continue;
    const double t = truth.state().t_s;
    const Measurement m = testing::Measure(truth.state().x, t, Channels{}, plain.sensors, &rng);
    UpdateEstimator(plain, a, m, t, truth.state().command);
    UpdateEstimator(joint, b, m, t, truth.state().command);
    ASSERT_TRUE(b.sea.isZero());
    const EstVector sd = EstimatorStdDev(a);
    for (int i = 0; i < kEstStates; ++i) {
      worst = std::max(worst, std::abs(a.x[i] - b.x[i]) / sd[i]);
      ASSERT_NEAR(std::sqrt(b.P(i, i)), sd[i], 1e-9 * sd[i]) << i;
    }
  }
  std::printf("largest difference of the estimates: %.2g standard deviations\n", worst);
  EXPECT_LT(worst, 1e-9);
}

struct SeaCase {
  int sea_state;
  double chi_deg;
};

// The prior is 25 % off in w0 and 40 % off in K_w,fin; after 300 s at 10 Hz (phi, psi, r, delta,
// fin force measured, the command held between samples; the roll mode taken as known) each is
// within 3 of its reported standard deviations, w0 within 10 % and K_w,fin within 20 % of the
// ship's. 20 %, not the 15 %: in SS3 the estimate's own spread is 8-17 % after 300 s
// (a 300 s record of this narrow-band sea holds about 20-50 independent cycles, so its variance
// alone is uncertain by 20-30 %, and the fin-force sensor's 2 kN noise is the size of the wave
// force), and the figures printed are 1.5-16 % (docs/estimator.md "The sea").
TEST(SeaEstimation, FindsTheShipsSeaFromAWrongPrior) {
  const SeaCase cases[] = {{3, 45}, {3, 90}, {3, 135}, {5, 45}, {5, 90}, {5, 135}};
  uint64_t seed = 500;
  double us_per_update = 0;
  std::printf("%-8s %8s %8s %6s %6s | %9s %9s %6s %6s\n", "case", "w0", "true", "err%", "z",
              "kw_fin", "true", "err%", "z");
  for (const SeaCase& c : cases) {
    TwinConfig config;
    config.sea.sea_state = c.sea_state;
    config.sea.encounter_angle_rad = Deg(c.chi_deg);
    config.seed = ++seed;
    Twin truth(config);
    const WaveFilterParams true_waves = truth.wave_filter();
    EstimatorModel m = EstimatorModelFor(truth, SensorConfig{});
    m.sea.enabled = true;
    m.waves.omega0_rad_s *= 1.25;
    m.waves.kw_fin *= 0.6;
    EstimatorState last;
    TrackingRun run;
    run.duration_s = 300;
    run.predict_each_tick = false;
    run.sensor_seed = seed * 7;
    int updates = 0;
    run.observe = [&](const Twin&, const EstimatorState& s, const UpdateReport&) {
      last = s;
      ++updates;
    };
    const auto start = std::chrono::steady_clock::now();
    RunTracking(truth, m, Channels{}, run);
    const std::chrono::duration<double, std::micro> took = std::chrono::steady_clock::now() - start;
    // The truth's 5 ticks per sample are included (about 2 us).
    us_per_update = std::max(us_per_update, took.count() / std::max(updates, 1));
    const SeaReading sea = ReadSea(m, last);
    const double w0_err = sea.waves.omega0_rad_s / true_waves.omega0_rad_s - 1;
    const double kw_err = sea.waves.kw_fin / true_waves.kw_fin - 1;
    const double w0_z =
        (sea.theta[kSeaLnOmega0] - std::log(true_waves.omega0_rad_s / m.waves.omega0_rad_s)) /
        sea.sd[kSeaLnOmega0];
    const double kw_z = (sea.theta[kSeaLnKwFin] - std::log(true_waves.kw_fin / m.waves.kw_fin)) /
                        sea.sd[kSeaLnKwFin];
    char name[16];
    std::snprintf(name, sizeof name, "SS%d %3.0f", c.sea_state, c.chi_deg);
    std::printf("%-8s %8.4f %8.4f %6.1f %6.2f | %9.0f %9.0f %6.1f %6.2f | c %.3f d %.3f\n", name,
                sea.waves.omega0_rad_s, true_waves.omega0_rad_s, 100 * w0_err, w0_z,
                sea.waves.kw_fin, true_waves.kw_fin, 100 * kw_err, kw_z, sea.roll_restoring_scale,
                sea.roll_damping_scale);
    EXPECT_LE(std::abs(w0_err), 0.10) << name;
    EXPECT_LE(std::abs(kw_err), 0.20) << name;
    EXPECT_LE(std::abs(w0_z), 3.0) << name;
    EXPECT_LE(std::abs(kw_z), 3.0) << name;
  }
  std::printf("cost: at most %.1f us per 10 Hz update (16 states, 33 sigma points)\n",
              us_per_update);
}

// The closed form behind the variance matching's spread (core/estimator.cpp
// MatchKwFinVariance): the output z2 of the wave filter s / (s^2 + 2 lambda w0 s + w0^2) driven
// by unit white noise has variance 1 / (4 lambda w0), and its sample variance over T seconds
// is uncertain by var(ln s^2) = 1 / (lambda w0 T). Over 64 realisations of 240 s the spread of
// ln(s) is that within the sampling of a standard deviation of 63 degrees of freedom.
TEST(SeaEstimation, SampleVarianceOfTheWaveOutputHasTheClosedFormSpread) {
  const int n = 64;
  const double skip_s = 60, record_s = 240;
  double sum = 0, sum2 = 0, w0 = 0, lambda = 0;
  for (int k = 0; k < n; ++k) {
    TwinConfig config;
    config.sea.sea_state = 5;
    config.sea.encounter_angle_rad = Deg(90);
    config.seed = 900 + static_cast<uint64_t>(k);
    Twin twin(config);
    w0 = twin.wave_filter().omega0_rad_s;
    lambda = twin.wave_filter().lambda;
    const int skip = static_cast<int>(skip_s * config.control_hz);
    const int ticks = static_cast<int>(record_s * config.control_hz);
    for (int i = 0; i < skip; ++i) twin.Step();
    double acc = 0;
    for (int i = 0; i < ticks; ++i) {
      twin.Step();
      const double z2 = twin.state().x[kWaveFin + 1];
      acc += z2 * z2;
    }
    const double ln_s = 0.5 * std::log(acc / ticks * 4.0 * lambda * w0);
    sum += ln_s;
    sum2 += ln_s * ln_s;
  }
  const double mean = sum / n;
  const double sd = std::sqrt((sum2 - n * mean * mean) / (n - 1));
  const double predicted = 0.5 / std::sqrt(lambda * w0 * record_s);
  std::printf("ln(s / sigma): mean %+.4f, sd %.4f, closed form %.4f\n", mean, sd, predicted);
  EXPECT_GT(sd / predicted, 0.75);
  EXPECT_LT(sd / predicted, 1.3);
  EXPECT_NEAR(mean, 0.0, 3.0 * predicted / std::sqrt(n));
}

// Sixteen ships (SS5 and SS6, three angles, their own seeds), each measured for 300 s by a
// twin whose prior is the neighbouring preset: the reported K_w,fin (variance matching) is
// unbiased within its spread (the mean of ln(K / K_ship) / sd within 3 / sqrt(16) of 0) and its
// spread is honest (RMS of the z below 1.5). The filter's own K is printed beside it.
TEST(SeaEstimation, ReportedKwFinIsUnbiasedWithinItsSpread) {
  const struct {
    int sea_state, prior;
    double chi_deg;
  } cases[] = {{5, 4, 45}, {5, 4, 90}, {5, 4, 135}, {6, 5, 90}};
  double zsum = 0, z2sum = 0, own_sum = 0;
  int n = 0;
  for (const auto& c : cases) {
    for (int k = 0; k < 4; ++k) {
      TwinConfig truth;
      truth.sea.sea_state = c.sea_state;
      truth.sea.encounter_angle_rad = Deg(c.chi_deg);
      truth.seed = 3000 + static_cast<uint64_t>(100 * c.sea_state + c.chi_deg + k);
      TwinConfig measured = truth;
      measured.sea.sea_state = c.prior;
      measured.source = TwinSource::kMeasured;
      Twin twin(measured);
      testing::ShipFeed feed(truth, 10, truth.seed + 1);
      for (int i = 0; i < 3000; ++i) ASSERT_TRUE(twin.Measure(feed.Next()).applied);
      const double ship = Twin(truth).wave_filter().kw_fin;
      const EstimatorModel m = twin.estimator_model();
      const EstimatorState& e = twin.state().estimator;
      const SeaReading sea = ReadSea(m, e);
      ASSERT_GT(e.kw_var, 0);
      const double z = std::log(sea.waves.kw_fin / ship) / sea.sd[kSeaLnKwFin];
      const double own = m.waves.kw_fin * std::exp(e.sea[kSeaLnKwFin]) / ship - 1;
      std::printf("SS%d %3.0f #%d: K_w,fin %+6.1f %% (z %+5.2f), the filter's own %+6.1f %%\n",
                  c.sea_state, c.chi_deg, k, 100 * (sea.waves.kw_fin / ship - 1), z, 100 * own);
      zsum += z;
      z2sum += z * z;
      own_sum += own;
      ++n;
    }
  }
  const double mean_z = zsum / n, rms_z = std::sqrt(z2sum / n);
  std::printf("mean z %+.2f, RMS z %.2f; the filter's own K_w,fin %+.1f %% on average\n", mean_z,
              rms_z, 100 * own_sum / n);
  EXPECT_LT(std::abs(mean_z), 3.0 / std::sqrt(n));
  EXPECT_LT(rms_z, 1.5);
}

// A rudder sensor reading 0.3 deg high and a fin-force sensor 1.5 kN high: the steady offsets
// take them (each the bias's negative within 3 of its sd, 300 s of SS5 beam seas), and the
// encounter frequency is not pulled by them (within 6 %).
TEST(SeaEstimation, SteadyOffsetsTakeSensorBiases) {
  TwinConfig truth;
  truth.sea.sea_state = 5;
  truth.sea.encounter_angle_rad = Deg(90);
  truth.seed = 4242;
  const double b_delta = Deg(0.3), b_fin = 1500;
  TwinConfig measured = truth;
  measured.source = TwinSource::kMeasured;
  Twin twin(measured);
  testing::ShipFeed feed(truth, 10, 4243);
  for (int i = 0; i < 3000; ++i) {
    Measurement item = feed.Next();
    item.delta_rad += b_delta;
    item.fin_force_n += b_fin;
    ASSERT_TRUE(twin.Measure(item).applied);
  }
  const SeaReading sea = ReadSea(twin.estimator_model(), twin.state().estimator);
  const double w0_err = sea.waves.omega0_rad_s / Twin(truth).wave_filter().omega0_rad_s - 1;
  std::printf("rudder offset %.3f deg (sd %.3f), fin offset %.0f N (sd %.0f), w0 %+.1f %%\n",
              sea.theta[kSeaRudderOffset] / kDegToRad, sea.sd[kSeaRudderOffset] / kDegToRad,
              sea.theta[kSeaFinOffset], sea.sd[kSeaFinOffset], 100 * w0_err);
  EXPECT_NEAR(sea.theta[kSeaRudderOffset], -b_delta, 3 * sea.sd[kSeaRudderOffset]);
  EXPECT_NEAR(sea.theta[kSeaFinOffset], -b_fin, 3 * sea.sd[kSeaFinOffset]);
  EXPECT_LT(std::abs(w0_err), 0.06);
}

}  // namespace
}  // namespace shiptwin::core
