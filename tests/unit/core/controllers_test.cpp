#include "core/controllers.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "core/twin.h"

namespace shiptwin::core {
namespace {

// With the exact model as nominal, the VSC makes the sliding variables obey
// s_dot = -K tanh(eps s) exactly (eq. 44), at any state with cos(phi) != 0.
TEST(Vsc, SlidingDynamicsAreImposedExactly) {
  const ShipModel model(VesselParams{}, 7.0);
  const VscGains gains;
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (int trial = 0; trial < 200; ++trial) {
    Vec5 x;
    x << 0.5 * u(rng), 0.1 * u(rng), 0.05 * u(rng), 0.5 * u(rng), 3.0 * u(rng);
    const double psi_d = 0.5 * u(rng);
    const ControlOutput c = VscControl(model, gains, x, psi_d);
    const Vec5 dx = model.Derivative(x, c.u);
    const double phi = x[kPhi];
    const double s1_dot = dx[kP] + gains.lambda_roll_per_s * x[kP];
    const double s2_dot = dx[kR] * std::cos(phi) - x[kR] * std::sin(phi) * x[kP] +
                          gains.lambda_yaw_per_s * x[kR] * std::cos(phi);
    EXPECT_NEAR(s1_dot, -gains.k_roll_rad_s2 * std::tanh(gains.eps_roll_s_per_rad * c.s1), 1e-10);
    EXPECT_NEAR(s2_dot, -gains.k_yaw_rad_s2 * std::tanh(gains.eps_yaw_s_per_rad * c.s2), 1e-10);
  }
}

TEST(Vsc, MssVariantUsesPsiDotEqualsR) {
  VesselParams p;
  p.variant = ModelVariant::kMss;
  const ShipModel model(p, 7.0);
  const VscGains gains;
  Vec5 x;
  x << 0.2, 0.03, 0.01, 0.2, 0.1;
  const ControlOutput c = VscControl(model, gains, x, 0.0);
  const Vec5 dx = model.Derivative(x, c.u);
  EXPECT_NEAR(dx[kR] + gains.lambda_yaw_per_s * x[kR],
              -gains.k_yaw_rad_s2 * std::tanh(gains.eps_yaw_s_per_rad * c.s2), 1e-10);
}

TEST(Baseline, PdLawsAndSigns) {
  const BaselineGains g;
  Vec5 x;
  x << 0, 0.01, 0.002, 0.05, 0.3;
  const ControlOutput c = BaselineControl(g, VscGains{}, x, 0.1, ModelVariant::kPaper);
  EXPECT_NEAR(c.u[kRudder], g.k_psi * 0.2 + g.k_r_s * 0.002, 1e-15);
  EXPECT_NEAR(c.u[kFin], -g.k_phi_n_per_rad * 0.05 - g.k_p_n_s_per_rad * 0.01, 1e-9);
}

TEST(Controller, OffCommandsNothing) {
  const ShipModel model(VesselParams{}, 7.0);
  ControllerConfig cfg;
  cfg.mode = ControllerMode::kOff;
  Vec5 x;
  x << 0.1, 0.1, 0.01, 0.1, 0.1;
  EXPECT_EQ(ComputeControl(model, cfg, x, 0.0).u, Vec2::Zero());
}

struct Outcome {
  double phi_max_late, psi_err_late;
};

Outcome RunCalm(ControllerMode mode) {
  TwinConfig cfg;
  cfg.sea.sea_state = 0;
  cfg.controller.mode = mode;
  cfg.initial_state.phi_rad = 5.0 * kDegToRad;
  cfg.heading_setpoint_rad = 10.0 * kDegToRad;
  Twin twin(cfg);
  Outcome o{0, 0};
  for (int i = 0; i < 200 * 50; ++i) {
    twin.Step();
    if (twin.state().t_s > 150) {
      o.phi_max_late = std::max(o.phi_max_late, std::abs(twin.Telemetry().phi_rad));
    }
  }
  o.psi_err_late = std::abs(twin.Telemetry().psi_rad - cfg.heading_setpoint_rad);
  return o;
}

// GIVEN calm water, a 5 deg heel and a 10 deg heading error, WHEN the VSC runs 200 s through
// the actuator machinery, THEN roll is gone and the heading has converged.
TEST(Vsc, ClosedLoopConvergesInCalmWater) {
  const Outcome o = RunCalm(ControllerMode::kVsc);
  EXPECT_LT(o.phi_max_late, 0.01 * kDegToRad);
  EXPECT_LT(o.psi_err_late, 0.1 * kDegToRad);
}

TEST(Baseline, ClosedLoopConvergesInCalmWater) {
  const Outcome o = RunCalm(ControllerMode::kBaseline);
  EXPECT_LT(o.phi_max_late, 0.05 * kDegToRad);
  EXPECT_LT(o.psi_err_late, 0.5 * kDegToRad);
}

}  // namespace
}  // namespace shiptwin::core
