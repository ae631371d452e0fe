#include "core/linear_kf.h"

#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <cmath>
#include <cstdio>

#include "core/twin.h"
#include "tests/unit/core/estimator_test_util.h"

namespace shiptwin::core {
namespace {

using M1 = SquareMatrix<1>;
using M2 = SquareMatrix<2>;

TEST(MatrixExponential, RotationAndScalars) {
  for (double wt : {0.0, 0.1, 1.0, 3.0, 40.0}) {
    M2 A;
    A << 0, -wt, wt, 0;
    const M2 E = MatrixExponential(A);
    EXPECT_NEAR(E(0, 0), std::cos(wt), 1e-12) << wt;
    EXPECT_NEAR(E(1, 0), std::sin(wt), 1e-12) << wt;
    EXPECT_NEAR(E(0, 1), -std::sin(wt), 1e-12) << wt;
  }
  for (double a : {-30.0, -1.0, 0.5, 5.0}) {
    const M1 E = MatrixExponential(M1::Constant(a));
    EXPECT_NEAR(E(0, 0) / std::exp(a), 1.0, 1e-13) << a;
  }
}

// First-order Gauss-Markov x_dot = -a x + w, E[w w] = q: Phi = e^{-a dt},
// Qd = q (1 - e^{-2 a dt}) / (2 a).
TEST(VanLoan, FirstOrderGaussMarkov) {
  for (double a : {0.05, 1.0, 20.0}) {
    for (double dt : {0.01, 0.1, 2.0}) {
      M1 Phi, Qd;
      VanLoan<1>(M1::Constant(-a), M1::Constant(3.0), dt, Phi, Qd);
      EXPECT_NEAR(Phi(0, 0) / std::exp(-a * dt), 1.0, 1e-12);
      EXPECT_NEAR(Qd(0, 0) / (3.0 * (1.0 - std::exp(-2.0 * a * dt)) / (2.0 * a)), 1.0, 1e-10)
          << a << " " << dt;
    }
  }
}

// Continuous white-noise acceleration (constant velocity): Phi = [1 dt; 0 1],
// Qd = q [dt^3/3 dt^2/2; dt^2/2 dt] (Bar-Shalom, Li and Kirubarajan 2001, §6.2.2).
TEST(VanLoan, ConstantVelocity) {
  for (double dt : {0.05, 0.5, 3.0}) {
    const double q = 0.7;
    M2 A = M2::Zero(), Qc = M2::Zero(), Phi, Qd;
    A(0, 1) = 1.0;
    Qc(1, 1) = q;
    VanLoan<2>(A, Qc, dt, Phi, Qd);
    EXPECT_NEAR(Phi(0, 1), dt, 1e-13);
    EXPECT_NEAR(Phi(0, 0), 1.0, 1e-13);
    EXPECT_NEAR(Qd(0, 0), q * dt * dt * dt / 3, 1e-12 * q * dt * dt * dt);
    EXPECT_NEAR(Qd(0, 1), q * dt * dt / 2, 1e-12 * q * dt * dt);
    EXPECT_NEAR(Qd(1, 1), q * dt, 1e-12 * q * dt);
  }
}

// The scalar steady-state Kalman filter of a sampled first-order Gauss-Markov process measured
// directly: the prior P solves P = phi^2 P R / (P + R) + Qd, i.e.
// P^2 + (R (1 - phi^2) - Qd) P - Qd R = 0; the posterior is P R / (P + R).
TEST(SteadyStateKalman, ScalarGaussMarkovClosedForm) {
  for (double a : {0.1, 1.0, 10.0}) {
    for (double r : {1e-4, 1.0, 100.0}) {
      const double dt = 0.1, q = 2.0;
      M1 Phi, Qd;
      VanLoan<1>(M1::Constant(-a), M1::Constant(q), dt, Phi, Qd);
      const double phi2 = Phi(0, 0) * Phi(0, 0), qd = Qd(0, 0);
      const double b = r * (1.0 - phi2) - qd;
      const double prior = 0.5 * (-b + std::sqrt(b * b + 4.0 * qd * r));
      const double posterior = prior * r / (prior + r);
      const ScalarChannel<1> ch{ColumnVector<1>::Constant(1.0), r};
      const SteadyState<1> s = SteadyStateKalman<1>(Phi, Qd, std::span(&ch, 1));
      ASSERT_TRUE(s.converged);
      EXPECT_NEAR(s.prior(0, 0) / prior, 1.0, 1e-9) << a << " " << r;
      EXPECT_NEAR(s.posterior(0, 0) / posterior, 1.0, 1e-9) << a << " " << r;
    }
  }
}

// The alpha-beta filter: a constant-velocity target with discrete white-noise acceleration
// (Qd = s_w^2 [T^4/4 T^3/2; T^3/2 T^2]) measured in position with noise s_v. With the
// manoeuvring index lambda = s_w T^2 / s_v the steady-state gains are (Kalata 1984;
// Bar-Shalom, Li and Kirubarajan 2001, §6.5.3)
//   alpha = -(lambda^2 + 8 lambda - (lambda + 4) sqrt(lambda^2 + 8 lambda)) / 8
//   beta  = (lambda^2 + 4 lambda - lambda sqrt(lambda^2 + 8 lambda)) / 4
// and the posterior covariance is s_v^2 [alpha, beta / T; beta / T, beta (alpha - beta / 2)
// / ((1 - alpha) T^2)].
TEST(SteadyStateKalman, ConstantVelocityAlphaBeta) {
  for (double T : {0.1, 0.5, 2.0}) {
    for (double sw : {0.01, 0.3, 5.0}) {
      const double sv = 1.3;
      M2 Phi, Qd;
      Phi << 1, T, 0, 1;
      Qd << T * T * T * T / 4, T * T * T / 2, T * T * T / 2, T * T;
      Qd *= sw * sw;
      ScalarChannel<2> ch;
      ch.h << 1, 0;
      ch.r = sv * sv;
      const SteadyState<2> s = SteadyStateKalman<2>(Phi, Qd, std::span(&ch, 1));
      ASSERT_TRUE(s.converged);
      const double lambda = sw * T * T / sv;
      const double root = std::sqrt(lambda * lambda + 8 * lambda);
      const double alpha = -(lambda * lambda + 8 * lambda - (lambda + 4) * root) / 8;
      const double beta = (lambda * lambda + 4 * lambda - lambda * root) / 4;
      const double r = sv * sv;
      EXPECT_NEAR(s.posterior(0, 0) / (alpha * r), 1.0, 1e-8) << T << " " << sw;
      EXPECT_NEAR(s.posterior(0, 1) / (beta / T * r), 1.0, 1e-8) << T << " " << sw;
      EXPECT_NEAR(s.posterior(1, 1) / (beta * (alpha - beta / 2) / ((1 - alpha) * T * T) * r), 1.0,
                  1e-8)
          << T << " " << sw;
    }
  }
}

// The linearised model is the Jacobian of the derivative the UKF integrates: its blocks are
// the wave filters, the servos, the kinematics and the model's input gain.
TEST(LinearEstimator, JacobianHasTheModelsBlocks) {
  TwinConfig config;
  config.sea.sea_state = 5;
  config.sea.encounter_angle_rad = Deg(90);
  const Twin twin(config);
  const EstimatorModel m = testing::EstimatorModelFor(twin, SensorConfig{});
  const LinearEstimatorModel lin = LinearizeEstimator(m);
  const double w0 = m.waves.omega0_rad_s, lambda = m.waves.lambda;
  for (int base : {7, 9}) {
    EXPECT_NEAR(lin.A(base, base + 1), 1.0, 1e-9);
    EXPECT_NEAR(lin.A(base + 1, base), -w0 * w0, 1e-9);
    EXPECT_NEAR(lin.A(base + 1, base + 1), -2 * lambda * w0, 1e-9);
  }
  EXPECT_NEAR(lin.A(5, 5), -1.0 / m.rudder.time_constant_s, 1e-6);
  EXPECT_NEAR(lin.A(6, 6), -1.0 / m.fin.time_constant_s, 1e-6);
  EXPECT_NEAR(lin.A(kPhi, kP), 1.0, 1e-9);
  EXPECT_NEAR(lin.A(kPsi, kR), 1.0, 1e-9);
  const Mat32& g = twin.model().InputGain();
  for (int row = 0; row < 3; ++row) {
    EXPECT_NEAR(lin.A(row, 5) / g(row, kRudder), 1.0, 1e-6);
    EXPECT_NEAR(lin.A(row, 6) / g(row, kFin), 1.0, 1e-6);
    EXPECT_NEAR(lin.A(row, 8) / (g(row, kRudder) * m.waves.kw_rudder), 1.0, 1e-6);
    EXPECT_NEAR(lin.A(row, 10) / (g(row, kFin) * m.waves.kw_fin), 1.0, 1e-6);
  }
  EXPECT_EQ(lin.Qc(8, 8), 1.0);
  EXPECT_EQ(lin.Qc(10, 10), 1.0);
  EXPECT_EQ(lin.Qc.sum(), 2.0);  // the wave model's noise alone
}

// The issue's scale: with phi, psi, r at 10 Hz and the actuators measured, the linear filter's
// roll floor is about 0.03-0.04 deg (below the sensor's 0.05 deg), its roll-rate floor without
// a gyro 0.08-0.35 deg/s.
TEST(LinearEstimator, SteadyStateFloorsOfTheIssue) {
  for (int ss : {3, 5}) {
    for (double chi : {45.0, 90.0, 135.0}) {
      TwinConfig config;
      config.sea.sea_state = ss;
      config.sea.encounter_angle_rad = Deg(chi);
      const Twin twin(config);
      const EstimatorModel m = testing::EstimatorModelFor(twin, SensorConfig{});
      Measurement channels;
      channels.phi_rad = channels.r_rad_s = channels.psi_rad = channels.delta_rad = 0;
      channels.fin_force_n = 0;
      const SteadyState<kEstStates> s = EstimatorSteadyState(m, channels, 0.1);
      ASSERT_TRUE(s.converged);
      const double sd_phi = std::sqrt(s.posterior(kPhi, kPhi)) * kRadToDeg;
      const double sd_p = std::sqrt(s.posterior(kP, kP)) * kRadToDeg;
      std::printf(
          "SS%d %3.0f deg: roll floor %.4f deg, roll-rate floor %.4f deg/s (%d iterations)\n", ss,
          chi, sd_phi, sd_p, s.iterations);
      EXPECT_GT(sd_phi, 0.025);
      EXPECT_LT(sd_phi, 0.045);
      EXPECT_GT(sd_p, 0.07);
      EXPECT_LT(sd_p, 0.40);
      // The posterior is below the prior and positive semi-definite (the measured actuators,
      // with no process noise of their own here, become known exactly).
      EXPECT_LT(s.posterior.trace(), s.prior.trace());
      const Eigen::SelfAdjointEigenSolver<EstMatrix> eig(s.posterior);
      EXPECT_GE(eig.eigenvalues().minCoeff(), -1e-12 * eig.eigenvalues().maxCoeff());
    }
  }
}

}  // namespace
}  // namespace shiptwin::core
