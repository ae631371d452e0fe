#include "core/zero_dynamics.h"

#include <gtest/gtest.h>

namespace shiptwin::core {
namespace {

TEST(ZeroDynamics, DefaultGeometryAtSevenMetresPerSecond) {  // docs/model.md §3
  const ZeroDynamics zd = ComputeZeroDynamics(ShipModel(VesselParams{}, 7.0));
  EXPECT_NEAR(zd.alpha, 0.17068, 5e-6);
  EXPECT_NEAR(zd.beta, 0.20118, 5e-6);
  EXPECT_NEAR(zd.a, 0.0220, 5e-5);
  EXPECT_NEAR(zd.b, 0.159, 5e-4);
  EXPECT_GT(zd.a, 0);  // V = eta^2/2 proves global asymptotic stability
  EXPECT_GT(zd.b, 0);
}

TEST(ZeroDynamics, KernelOfInputGainAndSpeedScaling) {
  const ShipModel m7(VesselParams{}, 7.0);
  const ZeroDynamics zd7 = ComputeZeroDynamics(m7);
  const Eigen::RowVector3d w(zd7.alpha, zd7.beta, 1.0);
  // [alpha beta 1] g = 0: the matched inputs do not drive eta.
  EXPECT_NEAR((w * m7.InputGain())(0) / m7.InputGain().col(0).norm(), 0.0, 1e-12);
  EXPECT_NEAR((w * m7.InputGain())(1) / m7.InputGain().col(1).norm(), 0.0, 1e-12);
  // b grows with U; alpha, beta and a do not depend on it.
  const ZeroDynamics zd10 = ComputeZeroDynamics(ShipModel(VesselParams{}, 10.0));
  EXPECT_NEAR(zd10.alpha, zd7.alpha, 1e-12);
  EXPECT_NEAR(zd10.beta, zd7.beta, 1e-12);
  EXPECT_NEAR(zd10.a, zd7.a, 1e-12);
  EXPECT_NEAR(zd10.b, zd7.b * 10.0 / 7.0, 1e-12);
}

TEST(ZeroDynamics, BetaTiltZeroCase) {  // docs/model.md §3 robustness line
  VesselParams p;
  p.fin_tilt_rad = 0.0;
  const ZeroDynamics zd = ComputeZeroDynamics(ShipModel(p, 7.0));
  EXPECT_NEAR(zd.alpha, 0.1512, 5e-5);
  EXPECT_NEAR(zd.beta, 0.1537, 5e-5);
  EXPECT_NEAR(zd.a, 0.0366, 5e-5);
  EXPECT_NEAR(zd.b, 0.171, 5e-4);
}

}  // namespace
}  // namespace shiptwin::core
