// Helpers shared by the estimator tests: the estimator's model for a simulated twin (the
// twin's nominal model, limits and sea), and a run of the estimator against such a twin as the
// truth, sampled at a fixed rate with white sensor noise.
#pragma once

#include <cmath>
#include <functional>
#include <random>

#include "core/estimator.h"
#include "core/twin.h"

namespace shiptwin::core::testing {

inline EstimatorModel EstimatorModelFor(const Twin& twin, const SensorConfig& sensors) {
  EstimatorModel m;
  m.model = &twin.model();
  const ActuatorConfig& a = twin.config().actuators;
  const double k_fin = twin.model().FinForcePerRad();
  m.rudder = {a.rudder_max_rad, a.rudder_rate_rad_s, a.time_constant_s};
  m.fin = {k_fin * a.fin_max_rad, k_fin * a.fin_rate_rad_s,
           a.fin_time_constant_given ? a.fin_time_constant_s : a.time_constant_s};
  m.waves = twin.wave_filter();
  m.sensors = sensors;
  return m;
}

// Which channels a run measures.
struct Channels {
  bool phi = true, p = false, r = true, psi = true, delta = true, fin_force = true;
};

// A measurement of the truth's state x with the sensors' noise (noise off: exact values).
inline Measurement Measure(const TwinVector& x, double t_s, const Channels& c,
                           const SensorConfig& s, std::mt19937_64* rng) {
  std::normal_distribution<double> n01(0.0, 1.0);
  auto noisy = [&](double value, double sigma) { return value + (rng ? sigma * n01(*rng) : 0.0); };
  Measurement m;
  m.t_s = t_s;
  if (c.phi) m.phi_rad = noisy(x[kPlant + kPhi], s.phi_sigma_rad);
  if (c.p) m.p_rad_s = noisy(x[kPlant + kP], s.p_sigma_rad_s);
  if (c.r) m.r_rad_s = noisy(x[kPlant + kR], s.r_sigma_rad_s);
  if (c.psi) m.psi_rad = noisy(x[kPlant + kPsi], s.psi_sigma_rad);
  if (c.delta) m.delta_rad = noisy(x[kActRudder], s.delta_sigma_rad);
  if (c.fin_force) m.fin_force_n = noisy(x[kActFin], s.fin_force_sigma_n);
  return m;
}

struct TrackingRun {
  double duration_s = 660;
  double skip_s = 60;        // errors are accumulated after this
  int ticks_per_sample = 5;  // 50 Hz twin, 10 Hz samples
  bool noise = true;         // sensor noise on the measurements
  // true: predict with the truth's command at every control tick (the command known);
  // false: predict only inside the 10 Hz updates, with `advise` of the previous estimate held
  // (a measured twin's way), or without `advise` the truth's command at the previous sample.
  bool predict_each_tick = true;
  std::function<Vec2(const EstimatorState&)> advise;
  uint64_t sensor_seed = 1;
  // Called after every update with the truth, the estimate and the update's report.
  std::function<void(const Twin&, const EstimatorState&, const UpdateReport&)> observe;
};

struct TrackingErrors {
  double rms[kEstStates] = {};
  int samples = 0;
  int nis_inside = 0;  // updates whose NIS was inside its 95 % band (after skip_s)
  int nis_count = 0;
  double us_per_update = 0;
};

// Runs the estimator against `truth` (stepped here) and returns the RMS error of each state.
inline TrackingErrors RunTracking(Twin& truth, const EstimatorModel& m, const Channels& channels,
                                  const TrackingRun& run) {
  std::mt19937_64 rng(run.sensor_seed);
  EstimatorState est;
  TrackingErrors out;
  double sum[kEstStates] = {};
  const double dt = truth.control_period_s();
  const int ticks = static_cast<int>(std::lround(run.duration_s / dt));
  Vec2 held = Vec2::Zero();
  for (int k = 1; k <= ticks; ++k) {
    truth.Step();
    const double t = truth.state().t_s;
    const Vec2 cmd = truth.state().command;
    if (run.predict_each_tick && est.initialised) PredictEstimator(m, est, t, cmd);
    if (k % run.ticks_per_sample != 0) continue;
    const Measurement meas =
        Measure(truth.state().x, t, channels, m.sensors, run.noise ? &rng : nullptr);
    const UpdateReport report =
        UpdateEstimator(m, est, meas, t, run.predict_each_tick ? cmd : held);
    held = run.advise ? run.advise(est) : cmd;
    if (run.observe) run.observe(truth, est, report);
    if (t <= run.skip_s) continue;
    for (int i = 0; i < kEstStates; ++i) {
      double e = est.x[i] - truth.state().x[i];
      sum[i] += e * e;
    }
    ++out.samples;
    if (report.nis_dof > 0) {
      const ChiSquareBand band = NisBand95(report.nis_dof);
      out.nis_inside += report.nis >= band.lo && report.nis <= band.hi;
      ++out.nis_count;
    }
  }
  for (int i = 0; i < kEstStates; ++i) out.rms[i] = std::sqrt(sum[i] / std::max(out.samples, 1));
  return out;
}

}  // namespace shiptwin::core::testing
