#include "core/estimator.h"

#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <cstdio>

#include "core/linear_kf.h"
#include "core/twin.h"
#include "tests/unit/core/estimator_test_util.h"

namespace shiptwin::core {
namespace {

using testing::Channels;
using testing::EstimatorModelFor;
using testing::RunTracking;
using testing::TrackingRun;

TwinConfig TruthConfig(int sea_state, double chi_deg, uint64_t seed) {
  TwinConfig c;
  c.sea.sea_state = sea_state;
  c.sea.encounter_angle_rad = Deg(chi_deg);
  c.seed = seed;
  return c;
}

TEST(Estimator, NoisyMeasurementsTrackTheTruth) {
  Twin truth(TruthConfig(5, 90, 7));
  const EstimatorModel m = EstimatorModelFor(truth, SensorConfig{});
  TrackingRun run;
  run.duration_s = 200;
  const auto e = RunTracking(truth, m, Channels{}, run);
  std::printf("rms phi %.4f deg p %.4f deg/s v %.4f m/s; nis inside %.3f\n",
              e.rms[kPhi] * kRadToDeg, e.rms[kP] * kRadToDeg, e.rms[kV],
              double(e.nis_inside) / e.nis_count);
  EXPECT_LT(e.rms[kPhi], Deg(0.05));
}

}  // namespace
}  // namespace shiptwin::core
