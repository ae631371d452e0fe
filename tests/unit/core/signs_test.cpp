// The model's sign conventions (docs/physics.md, "Sign conventions"), checked from the equations
// of core/ship_model.cpp and by running the plant and the whole twin:
//   body frame x forward, y starboard, z down (SNAME); v > 0 to starboard, r > 0 turns the bow to
//   starboard, psi grows clockwise seen from above; phi > 0 is starboard side down;
//   delta > 0 turns the ship to port (r < 0, psi decreasing) and heels it to port at first;
//   N_fins > 0 rolls the ship to starboard (K > 0), the opposite of the MSS fin block.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "core/ship_model.h"
#include "core/twin.h"
#include "tests/unit/core/test_util.h"

namespace shiptwin::core {
namespace {

using testing::SimulatePlant;

// Moment [K, N] about the CG of a lateral force fy acting at (x, z) in a frame with x forward,
// y starboard, z down: M = r x F with r = (x, 0, z), F = (0, fy, 0).
struct RollYaw {
  double k, n;
};
RollYaw MomentOfLateralForce(double x_m, double z_m, double fy) { return {-z_m * fy, x_m * fy}; }

// GIVEN the rudder column of T_cs, WHEN it is read as a lateral force at the rudder's centre of
// pressure, THEN that point lies aft of the CG (x = -LCG) and below it (z = +R_rud): the column is
// r x F in a frame with x forward and z down, and a positive delta pushes the stern to starboard.
TEST(Signs, RudderColumnIsAForceAftAndBelowTheCgInAZDownFrame) {
  for (double speed : {3.0, 7.0, 10.0}) {
    const ShipModel m(VesselParams{}, speed);
    const VesselParams& h = m.params();
    ASSERT_GT(h.lcg_m, 0.0);
    ASSERT_GT(h.rudder_roll_arm_m, 0.0);
    const double fy = m.ControlColumns()(0, kRudder);  // Y per rad of rudder
    EXPECT_GT(fy, 0.0) << speed;
    const RollYaw expected = MomentOfLateralForce(-h.lcg_m, h.rudder_roll_arm_m, fy);
    EXPECT_DOUBLE_EQ(m.ControlColumns()(1, kRudder), expected.k) << speed;
    EXPECT_DOUBLE_EQ(m.ControlColumns()(2, kRudder), expected.n) << speed;
    EXPECT_LT(expected.k, 0.0);  // roll moment to port
    EXPECT_LT(expected.n, 0.0);  // yaw moment to port
  }
}

// GIVEN the ship at rest relative to the water in calm water at speed U, WHEN the rudder steps to
// +delta (straight to the hull), THEN r < 0 throughout and psi decreases: a positive rudder angle
// turns the ship to port; a negative one turns it to starboard, symmetrically.
TEST(Signs, PositiveRudderTurnsToPort) {
  for (double speed : {3.0, 7.0, 10.0}) {
    const ShipModel m(VesselParams{}, speed);
    for (double delta_deg : {1.0, 5.0, 10.0, -5.0}) {
      Vec5 x = Vec5::Zero();
      const Vec2 u(delta_deg * kDegToRad, 0.0);
      double psi_prev = 0.0;
      for (int second = 1; second <= 60; ++second) {
        x = SimulatePlant(m, x, u, 1.0);
        EXPECT_LT(std::copysign(1.0, delta_deg) * x[kR], 0.0) << speed << " " << delta_deg;
        EXPECT_LT(std::copysign(1.0, delta_deg) * (x[kPsi] - psi_prev), 0.0)
            << speed << " m/s, " << delta_deg << " deg, t " << second;
        psi_prev = x[kPsi];
      }
    }
  }
  // The case of the convention's statement: +5 deg at 7 m/s from rest.
  const ShipModel m(VesselParams{}, 7.0);
  const Vec5 x = SimulatePlant(m, Vec5::Zero(), Vec2(5.0 * kDegToRad, 0.0), 20.0);
  EXPECT_LT(x[kR], 0.0);
  EXPECT_LT(x[kPsi], -2.0 * kDegToRad);
}

// GIVEN a +10 deg rudder step at 7 m/s, THEN the ship first heels inward to port (the rudder's
// lift acts below the CG: phi < 0 in the first second) and then, in the steady turn to port,
// heels outward, to starboard, with phi > 0 and v > 0 (drift outward) -- the behaviour of a
// displacement hull, and the reason positive phi reads "starboard side down".
TEST(Signs, PositiveRollIsStarboardSideDown) {
  const ShipModel m(VesselParams{}, 7.0);
  const Vec2 u(10.0 * kDegToRad, 0.0);
  Vec5 x = Vec5::Zero();
  double phi_min_early = 0.0;
  for (int i = 0; i < 10; ++i) {
    x = SimulatePlant(m, x, u, 0.1);
    phi_min_early = std::min(phi_min_early, x[kPhi]);
  }
  EXPECT_LT(phi_min_early, 0.0);  // inward (port) heel from the rudder's roll moment
  x = SimulatePlant(m, x, u, 99.0);
  EXPECT_LT(x[kR], 0.0);    // turning to port ...
  EXPECT_GT(x[kPhi], 0.0);  // ... heeled outward, to starboard
  EXPECT_GT(x[kV], 0.0);    // drifting outward, to starboard
  // A roll moment K > 0 (a weight moved to starboard: r x F with F = (0, 0, +W) at y > 0) gives
  // a steady positive heel against the restoring moment -rho g V GM phi.
  const VesselParams& h = m.params();
  const double restoring = h.rho_kg_m3 * h.g_m_s2 * h.volume_m3 * h.gm_m;
  Vec5 heeled = Vec5::Zero();
  heeled[kPhi] = 0.01;
  const Vec3 acc = m.MassMatrix() * m.DriftAccel(heeled);  // forces, rows Y, K, N
  EXPECT_LT(acc[1], 0.0);
  EXPECT_NEAR(acc[1],
              -restoring * 0.01 + h.k_phiuu * 0.01 * 49.0 +
                  h.k_phiphiphi * m.params().MassKg() * h.g_m_s2 * 1e-6,
              1e-6 * restoring);
}

// GIVEN a positive fin force (straight to the hull), THEN the roll moment is +2 R_fins per newton
// and the ship rolls to starboard (p > 0 at first, phi > 0 at rest): the paper's eq. 11 sign,
// the opposite of the MSS "Stabilizer Fins forces" block (K = -2 r_f N_f, "positive fin angle
// rolls to port").
TEST(Signs, PositiveFinForceRollsToStarboard) {
  for (double speed : {3.0, 7.0, 10.0}) {
    const ShipModel m(VesselParams{}, speed);
    EXPECT_DOUBLE_EQ(m.ControlColumns()(1, kFin), 2.0 * m.params().fin_roll_arm_m);
    for (double force : {1e4, 5e4, -3e4}) {
      const Vec5 early = SimulatePlant(m, Vec5::Zero(), Vec2(0.0, force), 0.5);
      EXPECT_GT(std::copysign(1.0, force) * early[kP], 0.0) << speed << " " << force;
      const Vec5 settled = SimulatePlant(m, early, Vec2(0.0, force), 60.0);
      EXPECT_GT(std::copysign(1.0, force) * settled[kPhi], 0.0) << speed << " " << force;
    }
  }
}

// The whole twin (actuators, controller, integrator) agrees: in calm water the baseline autopilot
// reaches a +10 deg setpoint with negative rudder (to starboard) and a -10 deg one with positive
// rudder; its fin law answers a starboard heel with negative fin force, which rolls the ship back
// to port and damps the roll.
TEST(Signs, TheTwinsControllersActWithTheseSigns) {
  for (double setpoint_deg : {10.0, -10.0}) {
    TwinConfig c;
    c.seed = 5;
    c.sea.sea_state = 0;
    c.controller.mode = ControllerMode::kBaseline;
    c.heading_setpoint_rad = setpoint_deg * kDegToRad;
    Twin twin(c);
    double delta_sum = 0.0;
    for (int i = 0; i < 50 * 10; ++i) {
      twin.Step();
      delta_sum += twin.Telemetry().delta_rad;
    }
    const double sign = std::copysign(1.0, setpoint_deg);
    EXPECT_LT(sign * delta_sum, 0.0) << setpoint_deg;
    for (int i = 0; i < 50 * 110; ++i) twin.Step();
    EXPECT_NEAR(twin.Telemetry().psi_rad, setpoint_deg * kDegToRad, 1.5 * kDegToRad);
  }
  for (double phi_deg : {5.0, -5.0}) {
    double roll_energy[2] = {0.0, 0.0};  // sum of phi^2 over 10 s: baseline, off
    for (int k = 0; k < 2; ++k) {
      TwinConfig c;
      c.seed = 6;
      c.sea.sea_state = 0;
      c.controller.mode = k == 0 ? ControllerMode::kBaseline : ControllerMode::kOff;
      c.initial_state.phi_rad = phi_deg * kDegToRad;
      Twin twin(c);
      twin.Step();
      if (k == 0) {
        EXPECT_LT(std::copysign(1.0, phi_deg) * twin.Telemetry().fin_force_cmd_n, 0.0) << phi_deg;
      }
      for (int i = 0; i < 50 * 10; ++i) {
        twin.Step();
        roll_energy[k] += twin.Telemetry().phi_rad * twin.Telemetry().phi_rad;
      }
    }
    // The fins' answer damps the roll: less roll than with the actuators at zero.
    EXPECT_LT(roll_energy[0], 0.7 * roll_energy[1]) << phi_deg;
  }
}

}  // namespace
}  // namespace shiptwin::core
