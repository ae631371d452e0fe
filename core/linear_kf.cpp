#include "core/linear_kf.h"

#include <vector>

namespace shiptwin::core {

LinearEstimatorModel LinearizeEstimator(const EstimatorModel& m, bool robustness) {
  return {EstimatorJacobian(m, EstVector::Zero(), Vec2::Zero()),
          EstimatorProcessNoise(m, robustness)};
}

DiscreteEstimatorModel DiscretizeEstimator(const LinearEstimatorModel& lin, double dt_s) {
  DiscreteEstimatorModel d;
  VanLoan<kEstStates>(lin.A, lin.Qc, dt_s, d.Phi, d.Qd);
  return d;
}

std::vector<ScalarChannel<kEstStates>> EstimatorChannels(const EstimatorModel& m,
                                                         const Measurement& channels) {
  MeasurementChannel rows[7];
  const int n = MeasurementChannels(m, channels, rows);
  std::vector<ScalarChannel<kEstStates>> out;
  for (int i = 0; i < n; ++i) {
    ScalarChannel<kEstStates> c;
    c.h = EstVector::Zero();
    c.h[rows[i].state] = rows[i].scale;
    c.r = rows[i].sigma * rows[i].sigma;
    out.push_back(c);
  }
  return out;
}

SteadyState<kEstStates> EstimatorSteadyState(const EstimatorModel& m, const Measurement& channels,
                                             double period_s, bool robustness) {
  const DiscreteEstimatorModel d = DiscretizeEstimator(LinearizeEstimator(m, robustness), period_s);
  const std::vector<ScalarChannel<kEstStates>> rows = EstimatorChannels(m, channels);
  return SteadyStateKalman<kEstStates>(d.Phi, d.Qd, rows);
}

}  // namespace shiptwin::core
