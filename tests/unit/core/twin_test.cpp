#include "core/twin.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>

namespace shiptwin::core {
namespace {

bool BitEqual(const TwinVector& a, const TwinVector& b) {
  return std::memcmp(a.data(), b.data(), sizeof(double) * kTwinStates) == 0;
}

TwinConfig PaperConfig(uint64_t seed) {
  TwinConfig cfg;
  cfg.seed = seed;
  cfg.sea.sea_state = 5;
  cfg.sea.encounter_angle_rad = 90 * kDegToRad;
  return cfg;
}

TEST(Twin, SameSeedSameTrajectoryOtherSeedAnother) {
  Twin a(PaperConfig(7)), b(PaperConfig(7)), c(PaperConfig(8));
  for (int i = 0; i < 3000; ++i) {
    a.Step();
    b.Step();
    c.Step();
  }
  EXPECT_TRUE(BitEqual(a.state().x, b.state().x));
  EXPECT_FALSE(BitEqual(a.state().x, c.state().x));
}

// snapshot -> restore -> continue equals an uninterrupted run, bit for bit; so does a copy.
TEST(Twin, SnapshotRestoreContinueIsBitExact) {
  for (IntegratorKind kind : {IntegratorKind::kRk4, IntegratorKind::kCvode}) {
    TwinConfig cfg = PaperConfig(11);
    cfg.integrator = kind;
    cfg.sea.encounter_mode = EncounterMode::kFollowsHeading;
    Twin live(cfg);
    for (int i = 0; i < 1000; ++i) live.Step();
    live.SetHeadingSetpoint(0.3);
    const TwinState snap = live.state();
    const TwinConfig snap_cfg = live.config();
    Twin fork = live;
    Twin restored = Twin::FromState(snap_cfg, snap);
    for (int i = 0; i < 1000; ++i) {
      live.Step();
      fork.Step();
      restored.Step();
    }
    EXPECT_TRUE(BitEqual(live.state().x, restored.state().x));
    EXPECT_TRUE(BitEqual(live.state().x, fork.state().x));
    EXPECT_EQ(live.state().seq, restored.state().seq);
    EXPECT_EQ(live.Metrics().window.rms_roll_rad, restored.Metrics().window.rms_roll_rad);
  }
}

TEST(Twin, TelemetryStrideAndTime) {
  TwinConfig cfg = PaperConfig(1);
  cfg.control_hz = 50;
  cfg.telemetry_hz = 10;
  Twin t(cfg);
  int frames = 0;
  for (int i = 0; i < 500; ++i) frames += t.Step().telemetry_due ? 1 : 0;
  EXPECT_EQ(frames, 100);
  EXPECT_EQ(t.state().seq, 100u);
  EXPECT_DOUBLE_EQ(t.state().t_s, 10.0);
  t.SetTelemetryHz(25);
  for (int i = 0; i < 50; ++i) frames += t.Step().telemetry_due ? 1 : 0;
  EXPECT_EQ(frames, 125);
}

TEST(Twin, ResetRestartsTimeKeepsSeqCounting) {
  Twin fresh(PaperConfig(3));
  Twin t(PaperConfig(3));
  for (int i = 0; i < 500; ++i) t.Step();
  const uint64_t seq = t.state().seq;
  t.Reset();
  EXPECT_EQ(t.state().t_s, 0.0);
  EXPECT_EQ(t.state().seq, seq);
  for (int i = 0; i < 200; ++i) {
    t.Step();
    fresh.Step();
  }
  EXPECT_TRUE(BitEqual(t.state().x, fresh.state().x));
}

TEST(Twin, NonFiniteStateFaultsAndStops) {
  TwinConfig cfg = PaperConfig(1);
  cfg.initial_state.v_mps = std::nan("");
  Twin t(cfg);
  const StepResult r = t.Step();
  EXPECT_TRUE(r.faulted);
  EXPECT_EQ(t.state().status, TwinStatus::kFaulted);
  EXPECT_FALSE(t.state().fault_reason.empty());
  EXPECT_FALSE(t.Step().advanced);
  t.SetPaused(false);
  EXPECT_EQ(t.state().status, TwinStatus::kFaulted);
  t.Reset();
  EXPECT_EQ(t.state().status, TwinStatus::kRunning);
}

TEST(Twin, PausedTwinDoesNotAdvance) {
  Twin t(PaperConfig(1));
  t.Step();
  t.SetPaused(true);
  EXPECT_FALSE(t.Step().advanced);
  EXPECT_DOUBLE_EQ(t.state().t_s, 0.02);
  t.SetPaused(false);
  EXPECT_TRUE(t.Step().advanced);
}

// A controller switch is bumpless: the command slews from the actual actuator position at the
// rate limits, so it never jumps by more than rate * dt per tick.
TEST(Twin, ControllerSwitchIsBumpless) {
  TwinConfig cfg = PaperConfig(5);
  cfg.controller.mode = ControllerMode::kOff;
  Twin t(cfg);
  for (int i = 0; i < 3000; ++i) t.Step();
  ControllerConfig vsc;
  t.SetController(vsc);
  const double dt = t.control_period_s();
  const double rudder_step = cfg.actuators.rudder_rate_rad_s * dt;
  const double fin_step = t.model().FinForcePerRad() * cfg.actuators.fin_rate_rad_s * dt;
  Vec2 prev = t.state().command;
  EXPECT_EQ(prev, Vec2::Zero());
  int slewing_ticks = 0;
  for (int i = 0; i < 500; ++i) {
    const bool slewing = t.state().bumpless.active;
    t.Step();
    const Vec2 cmd = t.state().command;
    if (slewing) {
      ++slewing_ticks;
      EXPECT_LE(std::abs(cmd[kRudder] - prev[kRudder]), rudder_step * (1 + 1e-12));
      EXPECT_LE(std::abs(cmd[kFin] - prev[kFin]), fin_step * (1 + 1e-12));
    }
    prev = cmd;
  }
  EXPECT_GT(slewing_ticks, 3);  // the raw VSC command is far from the actuators at switch-on
  EXPECT_FALSE(t.state().bumpless.active);  // and the law has taken over since
}

TEST(Twin, FollowsHeadingChangesEncounterFrequency) {
  TwinConfig cfg = PaperConfig(1);
  cfg.sea.encounter_angle_rad = 135 * kDegToRad;
  cfg.sea.encounter_mode = EncounterMode::kFollowsHeading;
  cfg.heading_setpoint_rad = 45 * kDegToRad;
  Twin t(cfg);
  const double w0_start = t.wave_filter().omega0_rad_s;
  EXPECT_NEAR(w0_start, 0.857, 5e-4);
  for (int i = 0; i < 200 * 50; ++i) t.Step();
  // The ship turned 45 deg toward the waves' direction: now beam seas (90 deg).
  EXPECT_NEAR(t.wave_filter().omega0_rad_s, 0.647, 0.02);
}

TEST(Twin, SpeedChangeRescalesActuatorAuthority) {
  Twin t(PaperConfig(1));
  const double k7 = t.model().FinForcePerRad();
  t.SetSpeed(10.0);
  EXPECT_NEAR(t.model().FinForcePerRad() / k7, 100.0 / 49.0, 1e-12);
  EXPECT_NEAR(t.zero_dynamics().b, 0.159 * 10.0 / 7.0, 1e-3);
  for (int i = 0; i < 100; ++i) EXPECT_TRUE(t.Step().advanced);
}

}  // namespace
}  // namespace shiptwin::core

namespace shiptwin::core {
namespace {

VesselScale OneFactor(int which, double f) {
  VesselScale s;
  double* members[] = {&s.roll_damping,      &s.roll_restoring, &s.roll_inertia,
                       &s.fin_effectiveness, &s.rudder_lift,    &s.yaw_damping};
  *members[which] = f;
  return s;
}

bool SameParams(const VesselParams& a, const VesselParams& b) {
  return std::memcmp(&a, &b, sizeof a) == 0;
}

// Factors of 1 are the nominal model itself: the same parameters byte for byte, no second
// model, the same trajectory bit for bit.
TEST(TwinScale, OnesAreTheNominalModel) {
  const VesselParams nominal;
  EXPECT_TRUE(SameParams(ScaledVesselParams(nominal, VesselScale{}), nominal));
  TwinConfig cfg = PaperConfig(3);
  cfg.controller.mode = ControllerMode::kVsc;
  Twin plain(cfg);
  cfg.vessel_scale = VesselScale{};
  Twin ones(cfg);
  EXPECT_EQ(&ones.plant_model(), &ones.model());
  for (int i = 0; i < 2000; ++i) {
    plain.Step();
    ones.Step();
  }
  EXPECT_TRUE(BitEqual(plain.state().x, ones.state().x));
}

// Each factor, below and above 1, multiplies exactly its documented coefficients and nothing
// else; the plant integrates the scaled hull while the controller keeps the nominal model.
TEST(TwinScale, EachFactorChangesThePlantNotTheController) {
  const VesselParams n;
  for (int which = 0; which < 6; ++which) {
    for (double f : {0.8, 1.2, 0.5, 2.0}) {
      SCOPED_TRACE(::testing::Message() << "factor " << which << " = " << f);
      const VesselScale scale = OneFactor(which, f);
      const VesselParams p = ScaledVesselParams(n, scale);
      VesselParams want = n;
      switch (which) {
        case 0:
          want.k_p *= f, want.k_pp *= f, want.k_up *= f;
          break;
        case 1:
          want.gm_m *= f, want.k_phiphiphi *= f;
          break;
        case 2:
          want.ix_kg_m2 *= f;
          break;
        case 3:
          want.fin_lift_slope_n_per_rad_ref *= f;
          break;
        case 4:
          want.rudder_dcl_dalpha_per_rad *= f;
          break;
        default:
          want.n_ur *= f, want.n_rr *= f;
      }
      EXPECT_TRUE(SameParams(p, want));

      TwinConfig cfg = PaperConfig(5);
      cfg.controller.mode = ControllerMode::kVsc;
      cfg.initial_state.phi_rad = 5 * kDegToRad;
      cfg.initial_state.r_rad_s = 0.02;
      Twin nominal(cfg);
      cfg.vessel_scale = scale;
      Twin scaled(cfg);
      EXPECT_NE(&scaled.plant_model(), &scaled.model());
      EXPECT_TRUE(SameParams(scaled.model().params(), n));
      EXPECT_TRUE(SameParams(scaled.plant_model().params(), want));
      EXPECT_EQ(scaled.zero_dynamics().alpha, nominal.zero_dynamics().alpha);
      // The first command is the nominal law on the same initial state.
      nominal.Step();
      scaled.Step();
      EXPECT_EQ(scaled.state().command, nominal.state().command);
      for (int i = 0; i < 500; ++i) {
        nominal.Step();
        scaled.Step();
      }
      EXPECT_FALSE(BitEqual(scaled.state().x, nominal.state().x));
      // A copy keeps the scaled plant.
      Twin copy = scaled;
      EXPECT_TRUE(SameParams(copy.plant_model().params(), want));
      copy.Step();
      scaled.Step();
      EXPECT_TRUE(BitEqual(copy.state().x, scaled.state().x));
    }
  }
}

// Rudder lift and fin effectiveness change what the actuators do to the hull, not the sea: with
// the controller off the plant and the shadow follow the nominal waves (to rounding).
TEST(TwinScale, ActuatorFactorsDoNotChangeTheWaves) {
  for (int which : {3, 4}) {
    for (double f : {0.8, 1.25}) {
      TwinConfig cfg = PaperConfig(9);
      cfg.controller.mode = ControllerMode::kOff;
      Twin nominal(cfg);
      cfg.vessel_scale = OneFactor(which, f);
      Twin scaled(cfg);
      for (int i = 0; i < 3000; ++i) {
        nominal.Step();
        scaled.Step();
      }
      const double phi = nominal.state().x[kShadow + kPhi];
      EXPECT_NEAR(scaled.state().x[kShadow + kPhi], phi, 1e-9 + 1e-9 * std::abs(phi));
      EXPECT_NEAR(scaled.state().x[kPlant + kPhi], nominal.state().x[kPlant + kPhi],
                  1e-9 + 1e-9 * std::abs(phi));
    }
  }
}

}  // namespace
}  // namespace shiptwin::core
