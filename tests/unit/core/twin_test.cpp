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
