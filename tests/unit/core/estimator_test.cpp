#include "core/estimator.h"

#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <random>

#include "core/linear_kf.h"
#include "core/twin.h"
#include "core/ukf.h"
#include "tests/unit/core/estimator_test_util.h"

namespace shiptwin::core {
namespace {

using testing::Channels;
using testing::EstimatorModelFor;
using testing::Measure;
using testing::RunTracking;
using testing::TrackingRun;

TwinConfig TruthConfig(int sea_state, double chi_deg, uint64_t seed) {
  TwinConfig c;
  c.sea.sea_state = sea_state;
  c.sea.encounter_angle_rad = Deg(chi_deg);
  c.seed = seed;
  return c;
}

// --- The generic unscented pieces -----------------------------------------------------------

// y = x^2 of x ~ N(mu, s^2): E y = mu^2 + s^2, var y = 4 mu^2 s^2 + 2 s^4. With alpha = 1,
// beta = 2, kappa = 0 the unscented transform gets both exactly (beta = 2 carries the Gaussian
// fourth moment).
TEST(UnscentedTransform, SquareOfAGaussianExactly) {
  for (double mu : {-2.0, 0.0, 0.5, 3.0}) {
    for (double s : {0.1, 1.0, 4.0}) {
      const auto r = UnscentedTransform<1, 1>(
          ColumnVector<1>::Constant(mu), SquareMatrix<1>::Constant(s * s),
          [](const ColumnVector<1>& x) { return ColumnVector<1>::Constant(x[0] * x[0]); });
      ASSERT_TRUE(r.ok);
      EXPECT_NEAR(r.mean[0], mu * mu + s * s, 1e-12 * (1 + mu * mu + s * s));
      const double var = 4 * mu * mu * s * s + 2 * s * s * s * s;
      EXPECT_NEAR(r.cov(0, 0), var, 1e-12 * (1 + var));
      EXPECT_NEAR(r.cross(0, 0), 2 * mu * s * s, 1e-12 * (1 + std::abs(2 * mu * s * s)));
    }
  }
}

// On a linear system the UKF is the Kalman filter: predict + sequential scalar updates give
// the KF recursion's mean and covariance to rounding, for several sigma-point spreads.
TEST(UnscentedPredict, LinearSystemMatchesTheKalmanRecursion) {
  using V = ColumnVector<4>;
  using M = SquareMatrix<4>;
  M A;
  A << 0, 1, 0, 0,       //
      -2, -0.3, 0.5, 0,  //
      0, 0, 0, 1,        //
      0.1, 0, -0.7, -0.2;
  M Phi, Qd;
  VanLoan<4>(A, M::Identity() * 0.05, 0.1, Phi, Qd);
  for (double alpha : {1.0, 0.5, 1e-2}) {
    SigmaParams sp;
    sp.alpha = alpha;
    V x_ukf = V(1, -1, 0.5, 0.2), x_kf = x_ukf;
    M P_ukf = M::Identity(), P_kf = P_ukf;
    std::mt19937_64 rng(5);
    std::normal_distribution<double> n01;
    for (int k = 0; k < 200; ++k) {
      ASSERT_TRUE(UnscentedPredict<4>(
          x_ukf, P_ukf, [&](const V& x) { return V(Phi * x); }, Qd, sp));
      x_kf = Phi * x_kf;
      P_kf = Phi * P_kf * Phi.transpose() + Qd;
      for (int ch : {0, 2}) {
        V h = V::Zero();
        h[ch] = 1;
        const double z = n01(rng);
        ScalarUpdate<4>(x_ukf, P_ukf, h, 0.01, z - x_ukf[ch]);
        const V k_gain = P_kf * h / (h.dot(P_kf * h) + 0.01);
        x_kf += k_gain * (z - x_kf[ch]);
        P_kf = (M::Identity() - k_gain * h.transpose()) * P_kf;
      }
    }
    EXPECT_LT((P_ukf - P_kf).cwiseAbs().maxCoeff(), 1e-10 * P_kf.cwiseAbs().maxCoeff()) << alpha;
    EXPECT_LT((x_ukf - x_kf).cwiseAbs().maxCoeff(), 1e-8) << alpha;
  }
}

// --- The ship filter -------------------------------------------------------------------------

// At tiny amplitude (the ship upright at rest, measurements zero) the ship UKF's covariance
// converges to the linear Kalman filter's steady state of the same model and noise: within
// 1 % on every standard deviation (the UKF integrates the nonlinear model with RK4 sub-steps,
// the linear filter uses the exact exponential of its Jacobian).
TEST(Estimator, TinyAmplitudeCovarianceIsTheLinearFiltersSteadyState) {
  for (int ss : {3, 5}) {
    for (bool gyro : {false, true}) {
      const Twin twin(TruthConfig(ss, 90, 1));
      const EstimatorModel m = EstimatorModelFor(twin, SensorConfig{});
      Measurement zero;
      zero.phi_rad = zero.r_rad_s = zero.psi_rad = zero.delta_rad = zero.fin_force_n = 0;
      if (gyro) zero.p_rad_s = 0;
      const SteadyState<kEstStates> kf = EstimatorSteadyState(m, zero, 0.1, true);
      ASSERT_TRUE(kf.converged);
      EstimatorState s;
      // As many updates as the Riccati iteration took (the fin channel's z1 settles slowest),
      // and 1000 more.
      for (int k = 0; k < kf.iterations + 1000; ++k) {
        zero.t_s = 0.1 * k;
        UpdateEstimator(m, s, zero, zero.t_s, Vec2::Zero());
      }
      const EstVector sd_ukf = EstimatorStdDev(s);
      const EstVector sd_kf = kf.posterior.diagonal().cwiseSqrt();
      const double worst = ((sd_ukf - sd_kf).cwiseAbs().cwiseQuotient(sd_kf)).maxCoeff();
      std::printf("SS%d%s: largest relative difference of a standard deviation %.2e\n", ss,
                  gyro ? " +gyro" : "", worst);
      EXPECT_LT(worst, 0.01);
      EXPECT_LT(s.x.cwiseAbs().maxCoeff(), 1e-12);  // nothing moves
    }
  }
}

// Noise-free measurements of a ship started away from rest (roll 8 deg, sway and yaw rate
// under way) converge to the truth: after 60 s the errors of the measured and the
// reconstructed states are below what the sensors' noise would allow (the filter still
// assumes the configured sigmas), and with sensors 100 times finer the filter follows the
// truth 100 times closer.
TEST(Estimator, NoiseFreeMeasurementsConvergeToTheTruth) {
  for (double fineness : {1.0, 100.0}) {
    TwinConfig config = TruthConfig(5, 90, 11);
    config.initial_state.phi_rad = Deg(8);
    config.initial_state.v_mps = 0.4;
    config.initial_state.r_rad_s = Deg(1);
    Twin truth(config);
    SensorConfig sensors;
    sensors.phi_sigma_rad /= fineness;
    sensors.r_sigma_rad_s /= fineness;
    sensors.psi_sigma_rad /= fineness;
    sensors.delta_sigma_rad /= fineness;
    sensors.fin_force_sigma_n /= fineness;
    EstimatorModel m = EstimatorModelFor(truth, sensors);
    m.tuning.q_delta = 1e-6;
    m.tuning.q_fin = 1e6;
    TrackingRun run;
    run.duration_s = 160;
    run.noise = false;
    double first_error_v = -1;
    run.observe = [&](const Twin& t, const EstimatorState& est, const UpdateReport&) {
      if (first_error_v < 0) first_error_v = std::abs(est.x[kV] - t.state().x[kV]);
    };
    const auto e = RunTracking(truth, m, Channels{}, run);
    Measurement marks;
    marks.phi_rad = marks.r_rad_s = marks.psi_rad = marks.delta_rad = marks.fin_force_n = 0;
    const SteadyState<kEstStates> kf = EstimatorSteadyState(m, marks, 0.1);
    std::printf(
        "x%g finer: rms phi %.2e deg (sensor %.2e), p %.2e deg/s, v %.2e m/s "
        "(first %.2e)\n",
        fineness, e.rms[kPhi] * kRadToDeg, sensors.phi_sigma_rad * kRadToDeg, e.rms[kP] * kRadToDeg,
        e.rms[kV], first_error_v);
    EXPECT_LT(e.rms[kPhi], 0.5 * sensors.phi_sigma_rad);
    EXPECT_LT(e.rms[kPsi], 0.5 * sensors.psi_sigma_rad);
    EXPECT_LT(e.rms[kR], 0.5 * sensors.r_sigma_rad_s);
    EXPECT_LT(e.rms[kP], std::sqrt(kf.posterior(kP, kP)));
    EXPECT_LT(e.rms[kV], std::sqrt(kf.posterior(kV, kV)));
    EXPECT_LT(e.rms[kV], 0.05 * first_error_v);
  }
}

// A gap: the covariance grows through it, the first update after it pulls the estimate back
// and it re-converges; a gap longer than kMaxPredictGapS re-initialises (counted in resets)
// and converges again.
TEST(Estimator, GapThenResume) {
  for (double gap_s : {3.0, 10.0, 45.0}) {
    Twin truth(TruthConfig(5, 135, 21));
    EstimatorModel m = EstimatorModelFor(truth, SensorConfig{});
    std::mt19937_64 rng(4);
    EstimatorState est;
    const Channels channels;
    double sd_before = 0, err_after = 0;
    bool checked_growth = false;
    int resets_reported = 0;
    for (int k = 1; k <= 50 * 240; ++k) {
      truth.Step();
      const double t = truth.state().t_s;
      if (t > 100 && t <= 100 + gap_s) continue;  // no measurements
      if (k % 5) continue;
      if (t > 100 && !checked_growth) {
        EstimatorState predicted = est;  // P grows through the gap
        PredictEstimator(m, predicted, t, truth.state().command);
        EXPECT_GT(std::sqrt(predicted.P(kPhi, kPhi)), 3 * sd_before) << gap_s;
        checked_growth = true;
      }
      const Measurement meas = Measure(truth.state().x, t, channels, m.sensors, &rng);
      const UpdateReport r = UpdateEstimator(m, est, meas, t, truth.state().command);
      resets_reported += r.reinitialised;
      if (t <= 100) sd_before = std::sqrt(est.P(kPhi, kPhi));
      if (t > 100 + gap_s + 60) {
        const double e = est.x[kPhi] - truth.state().x[kPhi];
        err_after = std::max(err_after, std::abs(e));
      }
    }
    const bool long_gap = gap_s > kMaxPredictGapS;
    EXPECT_EQ(est.resets, long_gap ? 1u : 0u) << gap_s;
    EXPECT_EQ(resets_reported, long_gap ? 1 : 0) << gap_s;
    EXPECT_TRUE(checked_growth);
    // Re-converged: within 4 x the linear floor (0.039 deg) at every sample after 60 s.
    EXPECT_LT(err_after, Deg(0.16)) << gap_s;
    EXPECT_NEAR(std::sqrt(est.P(kPhi, kPhi)), sd_before, 0.05 * sd_before) << gap_s;
    EXPECT_NE(est.status, TrackingStatus::kConverging) << gap_s;
  }
}

// An outlier is left out by the gate and counted; the estimate does not follow it. Several
// sizes and channels: only those beyond gate_sigma predicted standard deviations are gated.
TEST(Estimator, OutlierIsGatedAndCounted) {
  struct Spike {
    double* (*channel)(Measurement&);
    double size;
    bool gated;
  };
  const Spike spikes[] = {
      {[](Measurement& m) { return &m.phi_rad; }, Deg(5), true},
      {[](Measurement& m) { return &m.phi_rad; }, Deg(-1), true},
      {[](Measurement& m) { return &m.phi_rad; }, Deg(0.02), false},
      {[](Measurement& m) { return &m.psi_rad; }, Deg(10), true},
      {[](Measurement& m) { return &m.r_rad_s; }, Deg(2), true},
      {[](Measurement& m) { return &m.fin_force_n; }, 5e4, true},
  };
  for (const Spike& spike : spikes) {
    Twin truth(TruthConfig(3, 90, 31));
    const EstimatorModel m = EstimatorModelFor(truth, SensorConfig{});
    std::mt19937_64 rng(8);
    EstimatorState est;
    for (int k = 1; k <= 50 * 100; ++k) {
      truth.Step();
      if (k % 5) continue;
      const double t = truth.state().t_s;
      Measurement meas = Measure(truth.state().x, t, Channels{}, m.sensors, &rng);
      const bool spiked = k == 50 * 80;
      if (spiked) *spike.channel(meas) += spike.size;
      const uint64_t gated_before = est.gated;
      const UpdateReport r = UpdateEstimator(m, est, meas, t, truth.state().command);
      if (spiked) {
        EXPECT_EQ(r.channels_gated, spike.gated ? 1 : 0) << spike.size;
        EXPECT_EQ(est.gated - gated_before, spike.gated ? 1u : 0u);
        EXPECT_EQ(r.channels_used, spike.gated ? 4 : 5);
        EXPECT_EQ(r.nis_dof, r.channels_used);
        EXPECT_LT(std::abs(est.x[kPhi] - truth.state().x[kPhi]), Deg(0.15));
      } else if (t > 20) {
        EXPECT_EQ(r.channels_gated, 0) << t;
      }
    }
  }
}

// The tracking status: a consistent filter ends `tracking`; a constant bias on a measured
// channel the dynamics can tell (1 or 0.5 deg on phi, 0.3 deg/s on r) ends `degraded`, through
// the innovations' mean, the gate or the NIS band. A heading bias cannot be told from a
// heading (nothing else measures the heading's constant part): the filter stays consistent,
// `tracking`, and its heading carries the bias. Never `tracking` while nis_inside is below
// the leave threshold, the gate removes more than gate_fraction_max or an innovation mean is
// beyond its bound.
TEST(Estimator, ConstantBiasEndsDegraded) {
  struct Bias {
    const char* name;
    double phi, psi, r;
    TrackingStatus expected;
  };
  const Bias biases[] = {{"none", 0, 0, 0, TrackingStatus::kTracking},
                         {"phi 1 deg", Deg(1), 0, 0, TrackingStatus::kDegraded},
                         {"phi -0.5 deg", Deg(-0.5), 0, 0, TrackingStatus::kDegraded},
                         {"r 0.3 deg/s", 0, 0, Deg(0.3), TrackingStatus::kDegraded},
                         {"psi 0.5 deg", 0, Deg(0.5), 0, TrackingStatus::kTracking}};
  for (const Bias& b : biases) {
    for (int ss : {3, 5}) {
      Twin truth(TruthConfig(ss, 45, 41));
      const EstimatorModel m = EstimatorModelFor(truth, SensorConfig{});
      std::mt19937_64 rng(9);
      EstimatorState est;
      int tracking_while_inconsistent = 0;
      for (int k = 1; k <= 50 * 200; ++k) {
        truth.Step();
        if (k % 5) continue;
        const double t = truth.state().t_s;
        Measurement meas = Measure(truth.state().x, t, Channels{}, m.sensors, &rng);
        meas.phi_rad += b.phi;
        meas.psi_rad += b.psi;
        meas.r_rad_s += b.r;
        UpdateEstimator(m, est, meas, t, truth.state().command);
        if (est.status == TrackingStatus::kTracking &&
            (est.nis_inside < m.tuning.tracking_leave ||
             est.gate_fraction > m.tuning.gate_fraction_max ||
             est.innovation_mean.cwiseAbs().maxCoeff() > m.tuning.innovation_mean_max)) {
          ++tracking_while_inconsistent;
        }
      }
      std::printf(
          "bias %-12s SS%d: status %s, nis_inside %.2f, gate fraction %.2f, "
          "innovation mean phi %.2f r %.2f psi %.2f delta %.2f fin %.2f\n",
          b.name, ss, kTrackingStatusNames[static_cast<int>(est.status)].data(), est.nis_inside,
          est.gate_fraction, est.innovation_mean[kPhi], est.innovation_mean[kR],
          est.innovation_mean[kPsi], est.innovation_mean[5], est.innovation_mean[6]);
      EXPECT_EQ(tracking_while_inconsistent, 0);
      EXPECT_EQ(est.status, b.expected) << b.name << " SS" << ss;
      if (b.psi != 0) {
        EXPECT_NEAR(est.x[kPsi] - truth.state().x[kPsi], b.psi, Deg(0.1));
      }
    }
  }
}

// Heading wrapped into [0, 360) or (-180, 180] by the sensor: the estimate stays unwrapped and
// continuous while the ship's heading crosses north.
TEST(Estimator, WrappedHeadingIsUnwrappedAgainstTheEstimate) {
  for (bool positive : {true, false}) {
    TwinConfig config = TruthConfig(3, 90, 51);
    config.heading_setpoint_rad = Deg(2);
    config.initial_state.psi_rad = Deg(-2);  // the autopilot turns through north
    Twin truth(config);
    const EstimatorModel m = EstimatorModelFor(truth, SensorConfig{});
    std::mt19937_64 rng(10);
    EstimatorState est;
    double worst = 0, largest_step = 0, previous = kAbsent;
    for (int k = 1; k <= 50 * 120; ++k) {
      truth.Step();
      if (k % 5) continue;
      const double t = truth.state().t_s;
      Measurement meas = Measure(truth.state().x, t, Channels{}, m.sensors, &rng);
      meas.psi_rad = positive ? std::fmod(meas.psi_rad + 4 * kPi, 2 * kPi) : WrapPi(meas.psi_rad);
      const UpdateReport r = UpdateEstimator(m, est, meas, t, truth.state().command);
      EXPECT_EQ(r.channels_gated, 0) << t;
      // The first item sets the estimate's turn count (358 deg and -2 deg are one heading).
      worst = std::max(worst, std::abs(WrapPi(est.x[kPsi] - truth.state().x[kPsi])));
      if (std::isfinite(previous))
        largest_step = std::max(largest_step, std::abs(est.x[kPsi] - previous));
      previous = est.x[kPsi];
    }
    EXPECT_LT(worst, Deg(0.5));
    EXPECT_LT(largest_step, Deg(0.5));  // continuous: no jump of a turn
  }
}

// The channels: fin angle enters as x6 / K_fin(U) with its own sigma; speed is not a state.
TEST(Estimator, MeasurementChannelsMapToStates) {
  const Twin twin(TruthConfig(5, 90, 1));
  const EstimatorModel m = EstimatorModelFor(twin, SensorConfig{});
  Measurement meas;
  meas.t_s = 1;
  meas.phi_rad = 0.1;
  meas.p_rad_s = 0.2;
  meas.r_rad_s = 0.3;
  meas.psi_rad = 0.4;
  meas.delta_rad = 0.05;
  meas.fin_angle_rad = 0.06;
  meas.speed_mps = 7;
  MeasurementChannel c[7];
  ASSERT_EQ(MeasurementChannels(m, meas, c), 6);
  const int states[] = {kPhi, kP, kR, kPsi, 5, 6};
  for (int i = 0; i < 6; ++i) EXPECT_EQ(c[i].state, states[i]);
  EXPECT_TRUE(c[3].angle);
  EXPECT_DOUBLE_EQ(c[5].scale, 1.0 / twin.model().FinForcePerRad());
  EXPECT_DOUBLE_EQ(c[5].sigma, m.sensors.fin_angle_sigma_rad);
  const EstimatorState s = InitEstimator(m, meas, 0.0);
  EXPECT_NEAR(s.x[6], 0.06 * twin.model().FinForcePerRad(), 1e-9);
  EXPECT_DOUBLE_EQ(s.x[kPsi], 0.4);
  meas.fin_angle_rad = kAbsent;
  meas.fin_force_n = 1e4;
  ASSERT_EQ(MeasurementChannels(m, meas, c), 6);
  EXPECT_DOUBLE_EQ(c[5].scale, 1.0);
  EXPECT_DOUBLE_EQ(c[5].sigma, m.sensors.fin_force_sigma_n);
  Measurement only_time;
  only_time.t_s = 2;
  EXPECT_EQ(MeasurementChannels(m, only_time, c), 0);
  // An update without channels predicts only: no NIS, nothing gated.
  EstimatorState t = s;
  const UpdateReport r = UpdateEstimator(m, t, only_time, 2.0, Vec2::Zero());
  EXPECT_EQ(r.nis_dof, 0);
  EXPECT_EQ(r.channels_used, 0);
  EXPECT_GT(t.P(kPhi, kPhi), 0.0);
  EXPECT_DOUBLE_EQ(t.t_s, 2.0);
}

// The covariance stays symmetric positive definite through long runs with irregular sample
// intervals, and the cost of one 10 Hz update is printed (the budget is about 30 us on the
// reference machine; the bound here is generous for a loaded CI host).
TEST(Estimator, IrregularRatesKeepPPositiveDefiniteAndCostIsBounded) {
  Twin truth(TruthConfig(5, 90, 61));
  const EstimatorModel m = EstimatorModelFor(truth, SensorConfig{});
  std::mt19937_64 rng(12);
  std::uniform_int_distribution<int> gap(1, 12);  // 20 ms to 240 ms
  EstimatorState est;
  int next = 5;
  for (int k = 1; k <= 50 * 300; ++k) {
    truth.Step();
    if (k < next) continue;
    next = k + gap(rng);
    const double t = truth.state().t_s;
    UpdateEstimator(m, est, Measure(truth.state().x, t, Channels{}, m.sensors, &rng), t,
                    truth.state().command);
    ASSERT_LT((est.P - est.P.transpose()).cwiseAbs().maxCoeff(), 1e-18 + 0.0 * t);
    ASSERT_EQ(Eigen::LLT<EstMatrix>(est.P).info(), Eigen::Success) << t;
  }
  EXPECT_LT(std::abs(est.x[kPhi] - truth.state().x[kPhi]), Deg(0.2));

  // Cost: 10 Hz updates with all five channels of the accuracy case.
  EstimatorState s = est;
  const Measurement meas = Measure(truth.state().x, s.t_s, Channels{}, m.sensors, nullptr);
  const int n = 2000;
  const auto start = std::chrono::steady_clock::now();
  for (int i = 1; i <= n; ++i) {
    Measurement mi = meas;
    mi.t_s = s.t_s + 0.1;
    UpdateEstimator(m, s, mi, mi.t_s, Vec2::Zero());
  }
  const double us =
      std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - start).count() /
      n;
  std::printf("estimator: %.1f us per 10 Hz update (5 channels, 5 RK4 sub-steps)\n", us);
  EXPECT_LT(us, 2000.0);
}

}  // namespace
}  // namespace shiptwin::core
