// The estimator's accuracy targets: a simulated twin (its VSC on, explicit seeds) is the truth;
// phi, psi, r at 10 Hz with sigma 0.05 deg, 0.1 deg, 0.05 deg/s, delta and fin force measured
// with their sigmas, in SS3 and SS5 at 45, 90 and 135 deg, with and without a roll-rate gyro
// (0.05 deg/s). The RMS errors of roll, roll rate and sway over 600 s after 60 s must lie within
// 1.25 x the steady-state standard deviations of the linear Kalman filter of the same case
// (core/linear_kf.h), and NIS inside its 95 % band at least 90 % of the time. The table printed
// is the one docs/estimator.md quotes.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "core/estimator.h"
#include "core/linear_kf.h"
#include "core/twin.h"
#include "tests/unit/core/estimator_test_util.h"

namespace shiptwin::core {
namespace {

using testing::Channels;
using testing::EstimatorModelFor;
using testing::RunTracking;
using testing::TrackingRun;

Measurement ChannelMarks(const Channels& c) {
  Measurement m;
  m.t_s = 0;
  if (c.phi) m.phi_rad = 0;
  if (c.p) m.p_rad_s = 0;
  if (c.r) m.r_rad_s = 0;
  if (c.psi) m.psi_rad = 0;
  if (c.delta) m.delta_rad = 0;
  if (c.fin_force) m.fin_force_n = 0;
  return m;
}

struct Case {
  int sea_state;
  double chi_deg;
  bool gyro;
};

TEST(TrackingAccuracy, WithinTheLinearFilterFloor) {
  const Case cases[] = {{3, 45, false}, {3, 90, false},  {3, 135, false}, {5, 45, false},
                        {5, 90, false}, {5, 135, false}, {3, 45, true},   {3, 90, true},
                        {3, 135, true}, {5, 45, true},   {5, 90, true},   {5, 135, true}};
  std::printf("%-16s %9s %9s %6s | %9s %9s %6s | %9s %9s %6s | %5s\n", "case", "phi ukf", "phi kf",
              "ratio", "p ukf", "p kf", "ratio", "v ukf", "v kf", "ratio", "nis");
  std::printf("%-16s %9s %9s %6s | %9s %9s %6s | %9s %9s %6s | %5s\n", "", "deg", "deg", "",
              "deg/s", "deg/s", "", "m/s", "m/s", "", "in");
  uint64_t seed = 100;
  for (const Case& c : cases) {
    TwinConfig config;
    config.sea.sea_state = c.sea_state;
    config.sea.encounter_angle_rad = Deg(c.chi_deg);
    config.seed = ++seed;
    Twin truth(config);
    EstimatorModel m = EstimatorModelFor(truth, SensorConfig{});
    // The command is known (the truth's, at every tick): the servo model is exact, so the
    // actuators need only a trace of the robustness noise the default tuning gives them for
    // a command that moves between samples.
    m.tuning.q_delta = 1e-6;
    m.tuning.q_fin = 1e6;
    Channels channels;
    channels.p = c.gyro;
    const SteadyState<kEstStates> kf = EstimatorSteadyState(m, ChannelMarks(channels), 0.1);
    ASSERT_TRUE(kf.converged);
    TrackingRun run;
    run.sensor_seed = seed * 31;
    const auto e = RunTracking(truth, m, channels, run);
    const double sd_phi = std::sqrt(kf.posterior(kPhi, kPhi));
    const double sd_p = std::sqrt(kf.posterior(kP, kP));
    const double sd_v = std::sqrt(kf.posterior(kV, kV));
    const double inside = static_cast<double>(e.nis_inside) / e.nis_count;
    char name[32];
    std::snprintf(name, sizeof name, "SS%d %3.0f%s", c.sea_state, c.chi_deg,
                  c.gyro ? " +gyro" : "");
    std::printf("%-16s %9.4f %9.4f %6.2f | %9.4f %9.4f %6.2f | %9.4f %9.4f %6.2f | %5.3f\n", name,
                e.rms[kPhi] * kRadToDeg, sd_phi * kRadToDeg, e.rms[kPhi] / sd_phi,
                e.rms[kP] * kRadToDeg, sd_p * kRadToDeg, e.rms[kP] / sd_p, e.rms[kV], sd_v,
                e.rms[kV] / sd_v, inside);
    EXPECT_LE(e.rms[kPhi], 1.25 * sd_phi) << name;
    EXPECT_LE(e.rms[kP], 1.25 * sd_p) << name;
    EXPECT_LE(e.rms[kV], 1.25 * sd_v) << name;
    EXPECT_GE(inside, 0.9) << name;
  }
}

// A measured twin's way: the filter predicts only at the samples, holding the advice its
// controller computed on the previous estimate as the servo command (the truth's own
// controller acts on the true state at 50 Hz). The servo model then misses how the command
// moved between samples, which the default tuning's actuator noise covers; the measured delta
// and fin force correct the actuator states. Held to the same 1.25 x, and to NIS inside its
// band at least 80 % of the time (the tracking status's threshold: such a twin tracks).
TEST(TrackingAccuracy, AdvisedCommandBetweenSamples) {
  const Case cases[] = {{3, 90, false}, {5, 90, false}, {5, 135, true}};
  uint64_t seed = 300;
  for (const Case& c : cases) {
    TwinConfig config;
    config.sea.sea_state = c.sea_state;
    config.sea.encounter_angle_rad = Deg(c.chi_deg);
    config.seed = ++seed;
    Twin truth(config);
    const EstimatorModel m = EstimatorModelFor(truth, SensorConfig{});
    Channels channels;
    channels.p = c.gyro;
    const SteadyState<kEstStates> kf = EstimatorSteadyState(m, ChannelMarks(channels), 0.1);
    TrackingRun run;
    run.sensor_seed = seed * 31;
    run.predict_each_tick = false;
    run.advise = [&](const EstimatorState& s) {
      const Vec2 u = ComputeControl(truth.model(), config.controller, s.x.head<5>(),
                                    config.heading_setpoint_rad)
                         .u;
      return Vec2(std::clamp(u[kRudder], -m.rudder.max, m.rudder.max),
                  std::clamp(u[kFin], -m.fin.max, m.fin.max));
    };
    const auto e = RunTracking(truth, m, channels, run);
    const double sd_phi = std::sqrt(kf.posterior(kPhi, kPhi));
    const double sd_p = std::sqrt(kf.posterior(kP, kP));
    const double sd_v = std::sqrt(kf.posterior(kV, kV));
    const double inside = static_cast<double>(e.nis_inside) / e.nis_count;
    std::printf(
        "advised SS%d %3.0f%s: phi %.4f/%.4f deg (%.2f)  p %.4f/%.4f deg/s (%.2f)  "
        "v %.4f/%.4f m/s (%.2f)  nis in %.3f\n",
        c.sea_state, c.chi_deg, c.gyro ? " +gyro" : "", e.rms[kPhi] * kRadToDeg, sd_phi * kRadToDeg,
        e.rms[kPhi] / sd_phi, e.rms[kP] * kRadToDeg, sd_p * kRadToDeg, e.rms[kP] / sd_p, e.rms[kV],
        sd_v, e.rms[kV] / sd_v, inside);
    EXPECT_LE(e.rms[kPhi], 1.25 * sd_phi);
    EXPECT_LE(e.rms[kP], 1.25 * sd_p);
    EXPECT_LE(e.rms[kV], 1.25 * sd_v);
    EXPECT_GE(inside, 0.8);
  }
}

}  // namespace
}  // namespace shiptwin::core
