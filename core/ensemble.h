// Ensemble forecasts (docs/api.md "Forecast", docs/estimator.md "Ensemble forecasts"): the
// starting states drawn from a measured twin's posterior, and the statistics of a metric over
// the members. Plain functions: no I/O, no clocks, no threads.
#pragma once

#include <random>
#include <span>

#include "core/actuators.h"
#include "core/estimator.h"

namespace shiptwin::core {

// One draw from N(mean, P) over the estimated states (core/estimator.h), with the actuator
// states (rudder angle, fin force) clamped to their magnitude limits. P is factorised as
// P = D C D with D = sqrt(diag P) and C the correlation matrix, C = V L V^T by its symmetric
// eigen-decomposition (negative eigenvalues of rounding set to zero), so the draw
// mean + D V sqrt(L) z, z ~ N(0, I), is exact for a positive semi-definite P whose states are
// on scales many orders apart (radians and newtons); a state of zero variance stays at its mean.
// The normals are DrawNormalPair's (the same on every standard library), z[0], z[1] from the
// first pair and so on.
EstVector DrawEstimate(const EstVector& mean, const EstMatrix& P, const ActuatorLimits& rudder,
                       const ActuatorLimits& fin, std::mt19937_64& rng);

// The same over the states and the sea parameters of an estimate whose sea is estimated
// (core/estimator.h kJointStates: x[0..10] around mean_x, then theta around estimate.sea), from
// their joint covariance.
JointVector DrawJointEstimate(const EstVector& mean_x, const EstimatorState& estimate,
                              const ActuatorLimits& rudder, const ActuatorLimits& fin,
                              std::mt19937_64& rng);

// The statistics an ensemble answers for each metric: the mean, the sample standard deviation
// (divisor N - 1; 0 when N = 1) and the 10 % and 90 % percentiles by linear interpolation
// between order statistics (numpy's default, "linear"; Hyndman & Fan 1996, definition 7): with
// the values sorted x_0 <= ... <= x_{N-1} and h = (N - 1) q, P_q = x_floor(h) + (h - floor(h))
// (x_floor(h)+1 - x_floor(h)). NaN values make every statistic NaN; no values, all zero.
struct Spread {
  double mean = 0, sd = 0, p10 = 0, p90 = 0;
};
Spread Describe(std::span<const double> values);
// The q-quantile (q in [0, 1]) of sorted values by the rule above.
double SortedQuantile(std::span<const double> sorted, double q);

}  // namespace shiptwin::core
