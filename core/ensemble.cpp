#include "core/ensemble.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

#include <Eigen/Eigenvalues>

#include "core/closed_loop.h"
#include "core/waves.h"

namespace shiptwin::core {

namespace {

template <int N>
Eigen::Matrix<double, N, 1> Draw(const Eigen::Matrix<double, N, 1>& mean,
                                 const Eigen::Matrix<double, N, N>& P, const ActuatorLimits& rudder,
                                 const ActuatorLimits& fin, std::mt19937_64& rng) {
  using Vector = Eigen::Matrix<double, N, 1>;
  using Matrix = Eigen::Matrix<double, N, N>;
  // P = D C D: the correlation matrix C is of order one whatever the states' units.
  Vector d = Vector::Zero();
  for (int i = 0; i < N; ++i) {
    const double v = P(i, i);
    d[i] = std::isfinite(v) && v > 0 ? std::sqrt(v) : 0.0;
  }
  Matrix c = Matrix::Identity();
  for (int i = 0; i < N; ++i) {
    for (int j = 0; j < N; ++j) {
      if (i != j && d[i] > 0 && d[j] > 0) c(i, j) = 0.5 * (P(i, j) + P(j, i)) / (d[i] * d[j]);
    }
  }
  const Eigen::SelfAdjointEigenSolver<Matrix> eig(c);
  Matrix root = Matrix::Zero();  // D V sqrt(L): root root^T = P
  if (eig.info() == Eigen::Success) {
    const Vector lambda = eig.eigenvalues().cwiseMax(0.0).cwiseSqrt();
    root = d.asDiagonal() * eig.eigenvectors() * lambda.asDiagonal();
  }
  Vector z;
  for (int i = 0; i < N; i += 2) {
    const NormalPair n = DrawNormalPair(rng);
    z[i] = n.rudder;
    if (i + 1 < N) z[i + 1] = n.fin;
  }
  Vector x = mean + root * z;
  x[kActRudder] = std::clamp(x[kActRudder], -rudder.max, rudder.max);
  x[kActFin] = std::clamp(x[kActFin], -fin.max, fin.max);
  return x;
}

}  // namespace

EstVector DrawEstimate(const EstVector& mean, const EstMatrix& P, const ActuatorLimits& rudder,
                       const ActuatorLimits& fin, std::mt19937_64& rng) {
  return Draw<kEstStates>(mean, P, rudder, fin, rng);
}

JointVector DrawJointEstimate(const EstVector& mean_x, const EstimatorState& estimate,
                              const ActuatorLimits& rudder, const ActuatorLimits& fin,
                              std::mt19937_64& rng) {
  const SeaPosterior sea = ReportedSea(estimate);
  JointVector mean;
  mean << mean_x, sea.theta;
  JointMatrix P;
  P << estimate.P, sea.cross, sea.cross.transpose(), sea.P;
  return Draw<kJointStates>(mean, P, rudder, fin, rng);
}

double SortedQuantile(std::span<const double> sorted, double q) {
  if (sorted.empty()) return 0.0;
  const double h = static_cast<double>(sorted.size() - 1) * std::clamp(q, 0.0, 1.0);
  const auto lo = static_cast<size_t>(std::floor(h));
  if (lo + 1 >= sorted.size()) return sorted.back();
  return sorted[lo] + (h - static_cast<double>(lo)) * (sorted[lo + 1] - sorted[lo]);
}

Spread Describe(std::span<const double> values) {
  Spread s;
  if (values.empty()) return s;
  const auto n = static_cast<double>(values.size());
  if (std::any_of(values.begin(), values.end(), [](double v) { return std::isnan(v); })) {
    const double nan = std::numeric_limits<double>::quiet_NaN();
    return {nan, nan, nan, nan};
  }
  double sum = 0;
  for (double v : values) sum += v;
  s.mean = sum / n;
  if (values.size() > 1) {
    double ss = 0;
    for (double v : values) ss += (v - s.mean) * (v - s.mean);
    s.sd = std::sqrt(ss / (n - 1));
  }
  std::vector<double> sorted(values.begin(), values.end());
  std::sort(sorted.begin(), sorted.end());
  s.p10 = SortedQuantile(sorted, 0.10);
  s.p90 = SortedQuantile(sorted, 0.90);
  return s;
}

}  // namespace shiptwin::core
