// Integrator oracles: closed-form actuator responses first, then CVODE against RK4 on the
// paper's closed loop.
#include "core/integrator.h"

#include <gtest/gtest.h>

#include <cmath>

#include "core/twin.h"

namespace shiptwin::core {
namespace {

ClosedLoopSystem CalmSystem(const ShipModel& model, double rate) {
  ClosedLoopSystem sys;
  sys.model = &model;
  sys.rudder = {1.0, rate, 0.1};
  sys.fin = {1e6, 1e9, 0.1};
  sys.waves = CalibratedWaveFilter({0}, 0.0, 7.0);
  return sys;
}

// x_a = c (1 - exp(-t/t_c)) while the rate limit does not bind.
TEST(Integrators, ActuatorFirstOrderResponseClosedForm) {
  const ShipModel model(VesselParams{}, 7.0);
  ClosedLoopSystem sys = CalmSystem(model, 100.0);
  sys.command = Vec2(0.05, 1e4);
  TwinVector rk = TwinVector::Zero(), cv = TwinVector::Zero();
  CvodeIntegrator cvode(1e-10, 1e-14);
  for (int i = 1; i <= 50; ++i) {
    ASSERT_TRUE(IntegrateRk4(sys, rk, 0.02, 1).ok);
    ASSERT_TRUE(cvode.Integrate(sys, cv, 0.02).ok);
    const double exact = 1.0 - std::exp(-0.02 * i / 0.1);
    EXPECT_NEAR(rk[kActRudder], 0.05 * exact, 1e-6);
    EXPECT_NEAR(rk[kActFin], 1e4 * exact, 1e-1);
    EXPECT_NEAR(cv[kActRudder], 0.05 * exact, 1e-9);
    EXPECT_NEAR(cv[kActFin], 1e4 * exact, 1e-4);
  }
}

// While |c - x|/t_c exceeds the rate limit the actuator ramps at exactly that rate.
TEST(Integrators, ActuatorRateLimitRampClosedForm) {
  const ShipModel model(VesselParams{}, 7.0);
  ClosedLoopSystem sys = CalmSystem(model, 20.0 * kDegToRad);
  sys.command = Vec2(0.5, 0.0);
  TwinVector x = TwinVector::Zero();
  for (int i = 1; i <= 50; ++i) {  // 1 s: x = 0.349 rad, still (0.5 - x)/0.1 > rate
    ASSERT_TRUE(IntegrateRk4(sys, x, 0.02, 1).ok);
    EXPECT_NEAR(x[kActRudder], 20.0 * kDegToRad * 0.02 * i, 1e-12);
  }
}

TEST(Integrators, MagnitudeLimitHolds) {
  const ShipModel model(VesselParams{}, 7.0);
  ClosedLoopSystem sys = CalmSystem(model, 100.0);
  sys.rudder.max = 0.1;
  sys.command = Vec2(0.5, 0.0);
  TwinVector x = TwinVector::Zero();
  for (int i = 0; i < 100; ++i) ASSERT_TRUE(IntegrateRk4(sys, x, 0.02, 1).ok);
  EXPECT_EQ(x[kActRudder], 0.1);
}

TEST(Integrators, NonFiniteStateIsReportedNotThrown) {
  const ShipModel model(VesselParams{}, 7.0);
  ClosedLoopSystem sys = CalmSystem(model, 1.0);
  TwinVector x = TwinVector::Zero();
  x[kPlant] = std::nan("");
  EXPECT_FALSE(IntegrateRk4(sys, x, 0.02, 1).ok);
  x[kPlant] = std::nan("");
  CvodeIntegrator cvode(1e-8, 1e-10);
  const IntegrationStatus s = cvode.Integrate(sys, x, 0.02);
  EXPECT_FALSE(s.ok);
  EXPECT_FALSE(s.error.empty());
}

// The paper's SS5/135 scenario, 1000 s, the same noise: CVODE (rtol 1e-10) and RK4 (h = 5 ms)
// agree to max |d phi| <= 1e-5 rad.
TEST(Integrators, CvodeAgreesWithRk4OnThePaperClosedLoop) {
  TwinConfig cfg;
  cfg.seed = 1;
  cfg.controller.mode = ControllerMode::kOff;
  TwinConfig cfg_rk = cfg, cfg_cv = cfg;
  cfg_rk.integrator_options.rk4_max_step_s = 0.005;
  cfg_cv.integrator = IntegratorKind::kCvode;
  cfg_cv.integrator_options.cvode_rtol = 1e-10;
  cfg_cv.integrator_options.cvode_atol = 1e-12;
  Twin rk(cfg_rk), cv(cfg_cv);
  ControllerConfig vsc;
  double max_dphi = 0.0, max_phi = 0.0;
  for (int i = 1; i <= 50000; ++i) {
    if (i == 15001) {  // t = 300 s: VSC on
      rk.SetController(vsc);
      cv.SetController(vsc);
    }
    if (i == 30001) {  // t = 600 s: heading 10 deg
      rk.SetHeadingSetpoint(10 * kDegToRad);
      cv.SetHeadingSetpoint(10 * kDegToRad);
    }
    ASSERT_TRUE(rk.Step().advanced);
    ASSERT_FALSE(cv.Step().faulted) << cv.state().fault_reason;
    const double dphi = std::abs(rk.state().x[kPhi] - cv.state().x[kPhi]);
    max_dphi = std::max(max_dphi, dphi);
    max_phi = std::max(max_phi, std::abs(rk.state().x[kPhi]));
  }
  EXPECT_GT(max_phi, 5 * kDegToRad);  // the comparison ran through real motion
  EXPECT_LE(max_dphi, 1e-5);
  RecordProperty("max_dphi_rad", std::to_string(max_dphi));
}

}  // namespace
}  // namespace shiptwin::core
