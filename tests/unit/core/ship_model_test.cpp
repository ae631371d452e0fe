// The plant against docs/model.md §8 reference values (RK4, h = 0.01 s, U = 7 m/s, inputs straight
// to the hull) and the linearised roll mode of §1.
#include "core/ship_model.h"

#include <gtest/gtest.h>

#include <cmath>

#include "tests/unit/core/test_util.h"

namespace shiptwin::core {
namespace {

using testing::PrintedTolerance;
using testing::SimulatePlant;

Vec5 State(double v, double p, double r, double phi, double psi) {
  Vec5 x;
  x << v, p, r, phi, psi;
  return x;
}

TEST(ShipModel, MassMatrixMatchesNavalVessel) {
  const ShipModel m(VesselParams{}, 7.0);
  const Mat3& M = m.MassMatrix();
  EXPECT_NEAR(M(0, 0), 7.54998e5, 1.0);
  EXPECT_NEAR(M(0, 1), 6.79718e5, 1.0);
  EXPECT_NEAR(M(0, 2), 1.76447e5, 1.0);
  EXPECT_NEAR(M(1, 0), 8.7718e4, 1.0);
  EXPECT_NEAR(M(1, 1), 3.15030e6, 1.0);
  EXPECT_EQ(M(1, 2), 0.0);
  EXPECT_NEAR(M(2, 0), -1.761553e6, 1.0);
  EXPECT_EQ(M(2, 1), 0.0);
  EXPECT_NEAR(M(2, 2), 8.6634e7, 1.0);
}

TEST(ShipModel, RudderLiftAndInputGain) {
  const ShipModel m(VesselParams{}, 7.0);
  EXPECT_NEAR(m.RudderLiftPerRad(), 2.345935e5, 0.05);
  EXPECT_NEAR(m.FinForcePerRad() * 28.8 * kDegToRad, 1.88e5, 500.0);  // fin force limit
  EXPECT_NEAR(m.FinForcePerRad() * 23.0 * kDegToRad, 1.5e5, 1e-6);    // fin rate limit
  const Mat32& g = m.InputGain();                                     // docs/model.md §3
  EXPECT_NEAR(g(0, 0), 0.50896, 5e-5);
  EXPECT_NEAR(g(1, 0), -0.20853, 5e-5);
  EXPECT_NEAR(g(2, 0), -0.044919, 5e-7);
  EXPECT_NEAR(g(0, 1), -2.7979e-6, 5e-10);
  EXPECT_NEAR(g(1, 1), 2.6173e-6, 5e-10);
  EXPECT_NEAR(g(2, 1), -4.8995e-8, 5e-12);
  // Both scale with U^2.
  const ShipModel m10(VesselParams{}, 10.0);
  EXPECT_NEAR(m10.RudderLiftPerRad() / m.RudderLiftPerRad(), 100.0 / 49.0, 1e-12);
  EXPECT_NEAR(m10.FinForcePerRad() / m.FinForcePerRad(), 100.0 / 49.0, 1e-12);
}

TEST(ShipModel, DerivativeReferencePaperVariant) {
  const ShipModel m(VesselParams{}, 7.0);
  const Vec5 dx = m.Derivative(State(0.5, 0.05, 0.02, 0.1, 0.2), Vec2(0.1, 2e4));
  const double want[5] = {0.026521161, -0.11392819, -0.019035583, 0.05, 0.019900083};
  for (int i = 0; i < 5; ++i) EXPECT_NEAR(dx[i], want[i], PrintedTolerance(want[i], 8)) << i;
}

TEST(ShipModel, DerivativeReferenceMssVariant) {
  VesselParams p;
  p.variant = ModelVariant::kMss;
  const ShipModel m(p, 7.0);
  const Vec5 dx = m.Derivative(State(0.5, 0.05, 0.02, 0.1, 0.2), Vec2(0.1, 2e4));
  // docs/model.md §8 prints psi_dot with the paper's cos(phi); MSS has psi_dot = r.
  const double want[4] = {0.026356168, -0.11392359, -0.018347292, 0.05};
  for (int i = 0; i < 4; ++i) EXPECT_NEAR(dx[i], want[i], PrintedTolerance(want[i], 8)) << i;
  EXPECT_EQ(dx[kPsi], 0.02);
}

TEST(ShipModel, RudderStepReference) {
  const ShipModel m(VesselParams{}, 7.0);
  const Vec2 u(10.0 * kDegToRad, 0.0);
  const Vec5 x10 = SimulatePlant(m, Vec5::Zero(), u, 10.0);
  EXPECT_NEAR(x10[kV], 0.56246, PrintedTolerance(0.56246, 5));
  EXPECT_NEAR(x10[kP], 9.978e-3, PrintedTolerance(9.978e-3, 4));
  EXPECT_NEAR(x10[kR], -2.8087e-2, PrintedTolerance(2.8087e-2, 5));
  EXPECT_NEAR(x10[kPhi], 1.4397e-2, PrintedTolerance(1.4397e-2, 5));
  EXPECT_NEAR(x10[kPsi], -0.19767, PrintedTolerance(0.19767, 5));
  const Vec5 x100 = SimulatePlant(m, x10, u, 90.0);
  EXPECT_NEAR(x100[kV], 0.91881, PrintedTolerance(0.91881, 5));
  EXPECT_NEAR(x100[kR], -3.3079e-2, PrintedTolerance(3.3079e-2, 5));
  EXPECT_NEAR(x100[kPhi], 2.5701e-2, PrintedTolerance(2.5701e-2, 5));
  EXPECT_NEAR(x100[kPsi], -3.13403, PrintedTolerance(3.13403, 6));
}

TEST(ShipModel, FinStepReference) {
  const ShipModel m(VesselParams{}, 7.0);
  const Vec2 u(0.0, 5e4);
  const Vec5 x10 = SimulatePlant(m, Vec5::Zero(), u, 10.0);
  EXPECT_NEAR(x10[kV], -0.10405, PrintedTolerance(0.10405, 5));
  EXPECT_NEAR(x10[kP], -3.556e-2, PrintedTolerance(3.556e-2, 4));
  EXPECT_NEAR(x10[kR], 1.1207e-3, PrintedTolerance(1.1207e-3, 5));
  EXPECT_NEAR(x10[kPhi], 8.7048e-2, PrintedTolerance(8.7048e-2, 5));
  const Vec5 x100 = SimulatePlant(m, x10, u, 90.0);
  EXPECT_NEAR(x100[kV], -0.24762, PrintedTolerance(0.24762, 5));
  EXPECT_NEAR(x100[kR], 3.8195e-3, PrintedTolerance(3.8195e-3, 5));
  EXPECT_NEAR(x100[kPhi], 9.2321e-2, PrintedTolerance(9.2321e-2, 5));
  EXPECT_NEAR(x100[kPsi], 0.30815, PrintedTolerance(0.30815, 5));
}

TEST(ShipModel, RollDecayReference) {
  const ShipModel m(VesselParams{}, 7.0);
  const Vec5 x0 = State(0, 0, 0, 10.0 * kDegToRad, 0);
  const Vec5 x5 = SimulatePlant(m, x0, Vec2::Zero(), 5.0);
  EXPECT_NEAR(x5[kP], 6.2963e-2, PrintedTolerance(6.2963e-2, 5));
  EXPECT_NEAR(x5[kPhi], 7.5909e-2, PrintedTolerance(7.5909e-2, 5));
  const Vec5 x10 = SimulatePlant(m, x5, Vec2::Zero(), 5.0);
  EXPECT_NEAR(x10[kPhi], 1.5762e-2, PrintedTolerance(1.5762e-2, 5));
  const Vec5 x20 = SimulatePlant(m, x10, Vec2::Zero(), 10.0);
  EXPECT_NEAR(x20[kPhi], -1.5710e-2, PrintedTolerance(1.5710e-2, 5));
}

// GIVEN a 0.5 deg roll release, WHEN the hull rolls freely, THEN the damped frequency and the
// damping ratio are those of the linearised roll mode (docs/model.md §1: -0.104 +- 1.136j).
TEST(ShipModel, SmallFreeDecayMatchesLinearRollMode) {
  const ShipModel m(VesselParams{}, 7.0);
  Vec5 x = State(0, 0, 0, 0.5 * kDegToRad, 0);
  const double h = 0.001;
  double prev_phi = x[kPhi];
  std::vector<double> crossings;  // times of downward zero crossings
  std::vector<double> peaks;      // positive peaks
  double prev_p = 0.0;
  for (int i = 1; i <= 60000 && peaks.size() < 6; ++i) {
    x = testing::SimulatePlant(m, x, Vec2::Zero(), h, h);
    const double t = i * h;
    if (prev_phi > 0 && x[kPhi] <= 0) {
      crossings.push_back(t - h * x[kPhi] / (x[kPhi] - prev_phi));
    }
    if (prev_p > 0 && x[kP] <= 0 && x[kPhi] > 0) peaks.push_back(x[kPhi]);
    prev_phi = x[kPhi];
    prev_p = x[kP];
  }
  ASSERT_GE(crossings.size(), 4u);
  ASSERT_GE(peaks.size(), 3u);
  const double period = (crossings[3] - crossings[0]) / 3.0;
  const double wd = 2.0 * kPi / period;
  EXPECT_NEAR(wd, 1.136, 0.01 * 1.136);
  const double delta = std::log(peaks[0] / peaks[2]) / 2.0;  // log decrement per cycle
  const double zeta = delta / std::sqrt(4.0 * kPi * kPi + delta * delta);
  EXPECT_NEAR(zeta, 0.091, 0.05 * 0.091);
}

}  // namespace
}  // namespace shiptwin::core
