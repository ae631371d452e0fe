// Ensemble forecasts' core pieces (core/ensemble.h): draws from a posterior whose states are on
// scales many orders apart reproduce its covariance and clamp the actuators; the statistics
// follow the stated rules (numpy's std(ddof=1) and percentile(method="linear")).
#include "core/ensemble.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>
#include <vector>

#include "core/closed_loop.h"

namespace shiptwin::core {
namespace {

// A covariance with the scales of a measured twin's (m/s, rad/s, rad, N, filter states) and
// strong correlations, one state (the last) of zero variance: P = D A A^T D.
EstMatrix TestCovariance() {
  EstVector scale;
  scale << 0.05, 0.01, 0.002, 0.02, 0.005, 0.01, 2.0e4, 0.3, 0.8, 1.0e3, 3.0e3;
  EstMatrix a = EstMatrix::Zero();
  for (int i = 0; i < kEstStates; ++i) {
    for (int j = 0; j <= i; ++j) a(i, j) = (i == j) ? 1.0 : 0.6 * std::sin(1.0 + i * 7 + j * 3);
  }
  EstMatrix p = scale.asDiagonal() * a * a.transpose() * scale.asDiagonal();
  p.row(kEstStates - 1).setZero();
  p.col(kEstStates - 1).setZero();
  return p;
}

ActuatorLimits Wide(double max) { return {max, 1.0, 0.1}; }

TEST(Ensemble, DrawsReproduceThePosteriorCovariance) {
  const EstMatrix p = TestCovariance();
  EstVector mean;
  mean << 0.1, -0.02, 0.003, 0.05, 1.2, 0.01, 1.0e4, 0.2, -0.5, 300, -200;
  const int n = 20000;
  std::mt19937_64 rng(42);
  std::vector<EstVector> draws;
  for (int i = 0; i < n; ++i) {
    draws.push_back(DrawEstimate(mean, p, Wide(1.0), Wide(1.0e6), rng));
  }
  EstVector m = EstVector::Zero();
  for (const EstVector& x : draws) m += x / n;
  EstMatrix c = EstMatrix::Zero();
  for (const EstVector& x : draws) c += (x - m) * (x - m).transpose() / (n - 1);
  for (int i = 0; i < kEstStates - 1; ++i) {
    const double sd = std::sqrt(p(i, i));
    // The sample mean is within 5 standard errors, the variance within 5 % (its relative
    // standard error is sqrt(2 / n) = 1 %).
    EXPECT_NEAR(m[i], mean[i], 5 * sd / std::sqrt(n)) << i;
    EXPECT_NEAR(c(i, i) / p(i, i), 1.0, 0.05) << i;
    for (int j = 0; j < i; ++j) {
      // Correlations within 0.03 (standard error at most 1 / sqrt(n) = 0.007).
      const double want = p(i, j) / std::sqrt(p(i, i) * p(j, j));
      const double got = c(i, j) / std::sqrt(c(i, i) * c(j, j));
      EXPECT_NEAR(got, want, 0.03) << i << "," << j;
    }
  }
  // A state of zero variance stays at its mean.
  for (const EstVector& x : draws) ASSERT_EQ(x[kEstStates - 1], mean[kEstStates - 1]);
}

TEST(Ensemble, DrawsAreDeterministicAndClampTheActuators) {
  const EstMatrix p = TestCovariance();
  EstVector mean = EstVector::Zero();
  mean[kActRudder] = 0.6;   // at the rudder's limit below
  mean[kActFin] = -9.99e3;  // near the fin's
  std::mt19937_64 a(7), b(7), c(8);
  int at_rudder_limit = 0, at_fin_limit = 0;
  for (int i = 0; i < 200; ++i) {
    const EstVector x = DrawEstimate(mean, p, Wide(0.6), Wide(1.0e4), a);
    const EstVector y = DrawEstimate(mean, p, Wide(0.6), Wide(1.0e4), b);
    const EstVector z = DrawEstimate(mean, p, Wide(0.6), Wide(1.0e4), c);
    ASSERT_TRUE(x == y);
    ASSERT_FALSE(x == z);
    ASSERT_LE(std::abs(x[kActRudder]), 0.6);
    ASSERT_LE(std::abs(x[kActFin]), 1.0e4);
    at_rudder_limit += x[kActRudder] == 0.6;
    at_fin_limit += x[kActFin] == -1.0e4;
  }
  // About half the draws land beyond each limit and are held at it.
  EXPECT_GT(at_rudder_limit, 60);
  EXPECT_GT(at_fin_limit, 60);
  // A zero covariance (an estimator not yet initialised) draws the mean.
  std::mt19937_64 d(1);
  EXPECT_TRUE(DrawEstimate(mean, EstMatrix::Zero(), Wide(1), Wide(1e5), d) == mean);
}

TEST(Ensemble, DescribeFollowsTheStatedRules) {
  // numpy: mean 3.9, std(ddof=1) sqrt(54.9 / 9), percentile([..], 10) = 1.0, (.., 90) = 6.3.
  const std::vector<double> v = {3, 1, 4, 1, 5, 9, 2, 6, 5, 3};
  const Spread s = Describe(v);
  EXPECT_DOUBLE_EQ(s.mean, 3.9);
  EXPECT_DOUBLE_EQ(s.sd, std::sqrt(54.9 / 9));
  EXPECT_DOUBLE_EQ(s.p10, 1.0);
  EXPECT_DOUBLE_EQ(s.p90, 6.3);
  const Spread four = Describe(std::vector<double>{4, 2, 1, 3});
  EXPECT_DOUBLE_EQ(four.p10, 1.3);
  EXPECT_DOUBLE_EQ(four.p90, 3.7);
  EXPECT_DOUBLE_EQ(four.sd, std::sqrt(5.0 / 3));
  // One member: its value, bit for bit, and no spread.
  const double x = 0.1 + 0.2;
  const Spread one = Describe(std::vector<double>{x});
  EXPECT_EQ(one.mean, x);
  EXPECT_EQ(one.p10, x);
  EXPECT_EQ(one.p90, x);
  EXPECT_EQ(one.sd, 0.0);
  EXPECT_TRUE(std::isnan(Describe(std::vector<double>{1, std::nan("")}).p90));
  EXPECT_EQ(SortedQuantile(std::vector<double>{1, 2}, 1.0), 2.0);
  EXPECT_EQ(SortedQuantile(std::vector<double>{1, 2}, 0.0), 1.0);
}

}  // namespace
}  // namespace shiptwin::core
