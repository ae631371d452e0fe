// The linear Kalman filter of the estimator's 11 states (core/estimator.h) at the
// straight-course operating point (x = 0, no command): the reference the unscented filter is
// held to. The linear model is the Jacobian of the same derivative function the UKF
// integrates (EstimatorDerivative), so the two cannot drift apart; it is discretised over the
// measurement period by Van Loan (core/ukf.h), and the steady-state covariance comes from the
// discrete algebraic Riccati equation, iterated to convergence (Simon 2006, §7.3):
//
//   P-_{k+1} = Phi P+_k Phi' + Qd,   P+_k = P-_k - P-_k H' (H P-_k H' + R)^-1 H P-_k
//
// with the measurement update taken channel by channel (exact for the diagonal R of
// independent sensors).
#pragma once

#include <span>
#include <vector>

#include "core/estimator.h"
#include "core/ukf.h"

namespace shiptwin::core {

// One scalar measurement row z = h' x + v, var v = r.
template <int N>
struct ScalarChannel {
  ColumnVector<N> h;
  double r = 0;
};

template <int N>
struct SteadyState {
  SquareMatrix<N> prior;      // P- (before the measurement update)
  SquareMatrix<N> posterior;  // P+ (after it)
  int iterations = 0;
  bool converged = false;
};

// The measurement update of a covariance by independent scalar channels.
template <int N>
SquareMatrix<N> MeasurementUpdateCovariance(SquareMatrix<N> P,
                                            std::span<const ScalarChannel<N>> channels) {
  for (const ScalarChannel<N>& c : channels) {
    const ColumnVector<N> ph = P * c.h;
    const double S = c.h.dot(ph) + c.r;
    P -= ph * ph.transpose() / S;
    Symmetrise<N>(P);
  }
  return P;
}

// Riccati iteration from P- = Qd until the largest change of an entry is below
// tol times the largest entry (or max_iterations).
template <int N>
SteadyState<N> SteadyStateKalman(const SquareMatrix<N>& Phi, const SquareMatrix<N>& Qd,
                                 std::span<const ScalarChannel<N>> channels, double tol = 1e-12,
                                 int max_iterations = 1000000) {
  SteadyState<N> s;
  s.prior = Qd;
  for (s.iterations = 1; s.iterations <= max_iterations; ++s.iterations) {
    s.posterior = MeasurementUpdateCovariance<N>(s.prior, channels);
    SquareMatrix<N> next = Phi * s.posterior * Phi.transpose() + Qd;
    Symmetrise<N>(next);
    const double change = (next - s.prior).cwiseAbs().maxCoeff();
    const double size = next.cwiseAbs().maxCoeff();
    s.prior = next;
    if (change <= tol * size) {
      s.converged = true;
      break;
    }
  }
  s.posterior = MeasurementUpdateCovariance<N>(s.prior, channels);
  return s;
}

struct LinearEstimatorModel {
  EstMatrix A;   // d(x_dot)/dx at the operating point
  EstMatrix Qc;  // continuous process-noise density
};

// The Jacobian of EstimatorDerivative at x = 0 with no command, and the process noise
// (the wave model's alone, or with the tuning's robustness densities).
LinearEstimatorModel LinearizeEstimator(const EstimatorModel& m, bool robustness = false);

struct DiscreteEstimatorModel {
  EstMatrix Phi;
  EstMatrix Qd;
};
DiscreteEstimatorModel DiscretizeEstimator(const LinearEstimatorModel& lin, double dt_s);

// The scalar channels of the measurement's present channels (finite values mark them; the
// values themselves are not used), with the sensors' sigmas of m.
std::vector<ScalarChannel<kEstStates>> EstimatorChannels(const EstimatorModel& m,
                                                         const Measurement& channels);

// The steady-state covariance of the linear filter for these channels sampled every
// period_s.
SteadyState<kEstStates> EstimatorSteadyState(const EstimatorModel& m, const Measurement& channels,
                                             double period_s, bool robustness = false);

}  // namespace shiptwin::core
