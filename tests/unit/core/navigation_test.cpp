// Dead reckoning (core/navigation.h) against closed forms: the WGS84 radii at the equator and
// the pole, a straight run along the equator, a constant-rate turn against the circle it
// draws, the pole crossing; and the twin's position: a starboard turn moves it east, reset
// returns it to the start, a fork and a restore continue it.
#include "core/navigation.h"

#include <gtest/gtest.h>

#include <cmath>

#include "core/twin.h"

namespace shiptwin::core {
namespace {

constexpr double kB2 = 1.0 - kWgs84E2;  // (b / a)^2

TEST(Navigation, RadiiOfCurvatureMatchTheirClosedFormsAtTheEquatorAndThePole) {
  EXPECT_NEAR(MeridionalRadius(0), kWgs84A * kB2, 1e-6);
  EXPECT_NEAR(PrimeVerticalRadius(0), kWgs84A, 1e-6);
  for (double pole : {kPi / 2, -kPi / 2}) {
    EXPECT_NEAR(MeridionalRadius(pole), kWgs84A / std::sqrt(kB2), 1e-6);
    EXPECT_NEAR(PrimeVerticalRadius(pole), kWgs84A / std::sqrt(kB2), 1e-6);
  }
  // Published values: M(0) = 6335439.327 m, N(0) = 6378137 m, polar radius 6399593.626 m.
  EXPECT_NEAR(MeridionalRadius(0), 6335439.327, 1e-3);
  EXPECT_NEAR(MeridionalRadius(kPi / 2), 6399593.626, 1e-3);
}

TEST(Navigation, GroundVelocityRotatesSurgeAndSwayByTheHeading) {
  for (double psi : {0.0, 0.3, kPi / 2, 2.0, -1.0, 7.0}) {
    for (double v : {0.0, 0.4, -0.7}) {
      const Vec2 g = GroundVelocity(7.0, v, psi);
      EXPECT_NEAR(g[0], 7.0 * std::cos(psi) - v * std::sin(psi), 1e-12);
      EXPECT_NEAR(g[1], 7.0 * std::sin(psi) + v * std::cos(psi), 1e-12);
      EXPECT_NEAR(SpeedOverGround(g), std::hypot(7.0, v), 1e-12);
      // COG = psi + the drift angle atan(v / U), in [0, 2 pi).
      const double cog = CourseOverGround(g);
      EXPECT_GE(cog, 0.0);
      EXPECT_LT(cog, 2 * kPi);
      EXPECT_NEAR(WrapPi(cog - psi - std::atan2(v, 7.0)), 0.0, 1e-12);
    }
  }
  EXPECT_LT(CourseOverGround(Vec2(1.0, -1e-17)), 2 * kPi);
}

TEST(Navigation, EastAlongTheEquatorAdvancesTheLongitudeByDistanceOverA) {
  GeoPosition p{0.0, Deg(179.9)};
  for (int i = 0; i < 1000; ++i) p = MoveBy(p, 0.0, 100.0);
  EXPECT_EQ(p.lat_rad, 0.0);
  // 100 km east of 179.9 E: across the antimeridian, in [-pi, pi).
  EXPECT_NEAR(p.lon_rad, Deg(179.9) + 1e5 / kWgs84A - 2 * kPi, 1e-12);
}

TEST(Navigation, AConstantRateTurnDrawsItsCircle) {
  // U = 7 m/s turning at 2 deg/s from north, 50 Hz, trapezoid per tick as the twin does; the
  // circle of radius U / omega in the tangent plane at the start (the equator, where the
  // plane's metres are M(0) and N(0) per radian).
  const double u = 7.0, omega = Deg(2), dt = 0.02;
  GeoPosition p{0.0, 0.0};
  double psi = 0.0;
  for (int i = 0; i < 9000; ++i) {  // 180 s: one full circle
    const double psi1 = psi + omega * dt;
    const Vec2 d = 0.5 * dt * (GroundVelocity(u, 0, psi) + GroundVelocity(u, 0, psi1));
    p = MoveBy(p, d[0], d[1]);
    psi = psi1;
    const double t = (i + 1) * dt, radius = u / omega;
    const double north = p.lat_rad * MeridionalRadius(0);
    const double east = p.lon_rad * PrimeVerticalRadius(0);
    ASSERT_NEAR(north, radius * std::sin(omega * t), 0.05) << t;
    ASSERT_NEAR(east, radius * (1 - std::cos(omega * t)), 0.05) << t;
  }
  EXPECT_NEAR(p.lat_rad * MeridionalRadius(0), 0.0, 0.05);
  EXPECT_NEAR(p.lon_rad * PrimeVerticalRadius(0), 0.0, 0.05);
}

TEST(Navigation, CrossingAPoleReflectsTheLatitudeAndTurnsTheLongitude) {
  const GeoPosition north = MoveBy({Deg(90) - 10.0 / kWgs84A, Deg(10)}, 30.0, 0.0);
  EXPECT_LE(north.lat_rad, kPi / 2);
  EXPECT_NEAR(north.lat_rad, Deg(90) - (30.0 / MeridionalRadius(kPi / 2) - 10.0 / kWgs84A), 1e-12);
  EXPECT_NEAR(north.lon_rad, Deg(-170), 1e-12);
  const GeoPosition south = MoveBy({Deg(-90) + 10.0 / kWgs84A, Deg(-100)}, -30.0, 5.0);
  EXPECT_GE(south.lat_rad, -kPi / 2);
  EXPECT_TRUE(std::isfinite(south.lon_rad));
  EXPECT_GE(south.lon_rad, -kPi);
  EXPECT_LT(south.lon_rad, kPi);
}

TwinConfig CalmConfig(double psi_rad) {
  TwinConfig c;
  c.sea.sea_state = 0;
  c.heading_setpoint_rad = psi_rad;
  c.initial_state.psi_rad = psi_rad;
  return c;
}

TEST(TwinPosition, ASteadyCourseInCalmWaterRunsTheClosedFormTrack) {
  for (double psi_deg : {0.0, 90.0, -135.0}) {
    TwinConfig c = CalmConfig(Deg(psi_deg));
    c.position = {0.0, 0.0};
    Twin twin(c);
    for (int i = 0; i < 5000; ++i) twin.Step();  // 100 s
    const TelemetrySample t = twin.Telemetry();
    const double d = 7.0 * 100.0;
    // In calm water at the setpoint nothing moves but the ship: v = r = 0 exactly.
    EXPECT_EQ(t.v_mps, 0.0);
    EXPECT_NEAR(t.lat_rad * MeridionalRadius(0), d * std::cos(Deg(psi_deg)), 1e-3) << psi_deg;
    EXPECT_NEAR(t.lon_rad * PrimeVerticalRadius(0), d * std::sin(Deg(psi_deg)), 1e-3) << psi_deg;
    EXPECT_NEAR(WrapPi(t.cog_rad - Deg(psi_deg)), 0.0, 1e-12);
    EXPECT_DOUBLE_EQ(t.sog_mps, 7.0);
    EXPECT_DOUBLE_EQ(t.u_mps, 7.0);
  }
}

TEST(TwinPosition, AStarboardTurnMovesEastWithAPositiveRateOfTurn) {
  TwinConfig c = CalmConfig(0.0);
  Twin twin(c);
  const TelemetrySample start = twin.Telemetry();
  EXPECT_EQ(start.lat_rad, Deg(40.5));
  EXPECT_EQ(start.lon_rad, Deg(12.5));
  twin.SetHeadingSetpoint(Deg(30));  // to starboard
  double max_rot = 0;
  for (int i = 0; i < 3000; ++i) {
    twin.Step();
    max_rot = std::max(max_rot, twin.Telemetry().rot_rad_s);
  }
  const TelemetrySample t = twin.Telemetry();
  EXPECT_GT(max_rot, Deg(0.5));
  EXPECT_GT(t.lat_rad, start.lat_rad);
  EXPECT_GT(t.lon_rad, start.lon_rad);
  EXPECT_GT(t.cog_rad, Deg(10));
  EXPECT_LT(t.cog_rad, Deg(45));
  // The rate of turn is the heading's: r cos(phi) in the paper's kinematics.
  EXPECT_DOUBLE_EQ(t.rot_rad_s, t.r_rad_s * std::cos(t.phi_rad));
}

TEST(TwinPosition, ResetReturnsToTheStartAndForksAndRestoresContinueIt) {
  TwinConfig c;
  c.seed = 7;
  c.position = {Deg(-33.9), Deg(151.3)};
  Twin twin(c);
  for (int i = 0; i < 500; ++i) twin.Step();
  Twin fork = twin;
  Twin restored = Twin::FromState(twin.config(), twin.state());
  TwinState no_position = twin.state();
  no_position.position = TwinState{}.position;  // a state file that predates positions
  Twin upgraded = Twin::FromState(twin.config(), no_position);
  EXPECT_EQ(upgraded.Telemetry().lat_rad, c.position.lat_rad);
  EXPECT_EQ(upgraded.Telemetry().lon_rad, c.position.lon_rad);
  for (int i = 0; i < 500; ++i) {
    twin.Step();
    fork.Step();
    restored.Step();
  }
  EXPECT_NE(twin.Telemetry().lat_rad, c.position.lat_rad);
  EXPECT_EQ(fork.Telemetry().lat_rad, twin.Telemetry().lat_rad);
  EXPECT_EQ(restored.Telemetry().lon_rad, twin.Telemetry().lon_rad);
  twin.Reset();
  EXPECT_EQ(twin.Telemetry().lat_rad, c.position.lat_rad);
  EXPECT_EQ(twin.Telemetry().lon_rad, c.position.lon_rad);
}

}  // namespace
}  // namespace shiptwin::core
