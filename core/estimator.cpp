#include "core/estimator.h"

#include <algorithm>
#include <cmath>

namespace shiptwin::core {
namespace {

constexpr int kIdxV = kV, kIdxP = kP, kIdxR = kR;
constexpr int kIdxPhi = kPhi, kIdxPsi = kPsi;
constexpr int kIdxDelta = 5, kIdxFin = 6;
constexpr int kIdxRudZ1 = 7, kIdxRudZ2 = 8, kIdxFinZ1 = 9, kIdxFinZ2 = 10;

// Long predictions (a gap) are taken in pieces of at most this, each its own unscented step,
// so the process noise enters along the way.
constexpr double kPredictChunkS = 1.0;

// The prior's standard deviations (docs/estimator.md "Initialisation").
constexpr double kPriorSdV = 1.0;                // m/s
constexpr double kPriorSdP = 3.0 * kDegToRad;    // rad/s
constexpr double kPriorSdR = 1.0 * kDegToRad;    // rad/s
constexpr double kPriorSdPhi = 5.0 * kDegToRad;  // rad
constexpr double kPriorSdPsiMeasured = 30.0 * kDegToRad;
constexpr double kPriorSdPsiUnknown = kPi;
constexpr double kPriorSdDelta = 5.0 * kDegToRad;  // rad, around a measured rudder angle

// Wraps to (-pi, pi].
double WrapInnovation(double a) {
  const double w = WrapPi(a);
  return w == -kPi ? kPi : w;
}

// One RK4 step of h, actuators clamped after it (as the twin integrates).
EstVector Rk4Step(const EstimatorModel& m, const EstVector& x, const Vec2& u, double h) {
  const EstVector k1 = EstimatorDerivative(m, x, u);
  const EstVector k2 = EstimatorDerivative(m, x + (0.5 * h) * k1, u);
  const EstVector k3 = EstimatorDerivative(m, x + (0.5 * h) * k2, u);
  const EstVector k4 = EstimatorDerivative(m, x + h * k3, u);
  EstVector y = x + (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
  y[kIdxDelta] = std::clamp(y[kIdxDelta], -m.rudder.max, m.rudder.max);
  y[kIdxFin] = std::clamp(y[kIdxFin], -m.fin.max, m.fin.max);
  return y;
}

// Stationary covariance of one wave-filter channel (unit-intensity noise on z2):
// var z2 = 1 / (4 lambda w0), var z1 = var z2 / w0^2, uncorrelated.
void WavePrior(const WaveFilterParams& w, EstMatrix& P) {
  const double w0 = std::max(w.omega0_rad_s, 1e-3);
  const double var_z2 = 1.0 / (4.0 * w.lambda * w0);
  const double var_z1 = var_z2 / (w0 * w0);
  P(kIdxRudZ1, kIdxRudZ1) = P(kIdxFinZ1, kIdxFinZ1) = var_z1;
  P(kIdxRudZ2, kIdxRudZ2) = P(kIdxFinZ2, kIdxFinZ2) = var_z2;
}

// The discrete process noise over dt: Van Loan on the model linearised at the straight-course
// operating point, cached by the numbers it depends on.
const EstMatrix& ProcessNoise(const EstimatorModel& m, EstimatorCache& cache, double dt) {
  const EstimatorTuning& t = m.tuning;
  const double key[10] = {dt,
                          m.model->speed_mps(),
                          m.waves.omega0_rad_s,
                          m.waves.lambda,
                          m.waves.kw_rudder,
                          m.waves.kw_fin,
                          m.rudder.time_constant_s,
                          m.fin.time_constant_s,
                          t.q_p + t.q_v + t.q_r + t.q_phi + t.q_psi,
                          t.q_delta + t.q_fin + (m.model->params().variant == ModelVariant::kMss)};
  for (const EstimatorCache::Entry& e : cache.entries) {
    if (e.valid && std::equal(std::begin(key), std::end(key), std::begin(e.key))) return e.Qd;
  }
  EstimatorCache::Entry& e = cache.entries[cache.next];
  cache.next = (cache.next + 1) % 3;
  const EstMatrix A = EstimatorJacobian(m, EstVector::Zero(), Vec2::Zero());
  EstMatrix Phi;
  VanLoan<kEstStates>(A, EstimatorProcessNoise(m, true), dt, Phi, e.Qd);
  std::copy(std::begin(key), std::end(key), std::begin(e.key));
  e.valid = true;
  return e.Qd;
}

// The prior covariance of InitEstimator (channels narrowed by the first update itself).
EstMatrix PriorCovariance(const EstimatorModel& m, const Measurement& first) {
  EstMatrix P = EstMatrix::Zero();
  P(kIdxV, kIdxV) = kPriorSdV * kPriorSdV;
  P(kIdxP, kIdxP) = kPriorSdP * kPriorSdP;
  P(kIdxR, kIdxR) = kPriorSdR * kPriorSdR;
  P(kIdxPhi, kIdxPhi) = kPriorSdPhi * kPriorSdPhi;
  const double sd_psi = std::isfinite(first.psi_rad) ? kPriorSdPsiMeasured : kPriorSdPsiUnknown;
  P(kIdxPsi, kIdxPsi) = sd_psi * sd_psi;
  const double sd_delta =
      std::isfinite(first.delta_rad) ? kPriorSdDelta : std::max(0.5 * m.rudder.max, 1e-3);
  P(kIdxDelta, kIdxDelta) = sd_delta * sd_delta;
  const double sd_fin = std::max(0.5 * m.fin.max, 1.0);
  P(kIdxFin, kIdxFin) = sd_fin * sd_fin;
  WavePrior(m.waves, P);
  return P;
}

void UpdateStatus(const EstimatorModel& m, EstimatorState& s) {
  const EstimatorTuning& t = m.tuning;
  const double sd_phi = std::sqrt(std::max(s.P(kIdxPhi, kIdxPhi), 0.0));
  const double sd_p = std::sqrt(std::max(s.P(kIdxP, kIdxP), 0.0));
  if (s.since_init < static_cast<uint64_t>(std::max(t.converge_updates, 0)) ||
      !(sd_phi <= t.converge_sd_phi_rad) || !(sd_p <= t.converge_sd_p_rad_s)) {
    s.status = TrackingStatus::kConverging;
    return;
  }
  const bool gates_ok = s.gate_fraction <= t.gate_fraction_max;
  if (s.status == TrackingStatus::kTracking) {
    s.status = gates_ok && s.nis_inside >= t.tracking_leave ? TrackingStatus::kTracking
                                                            : TrackingStatus::kDegraded;
  } else {
    s.status = gates_ok && s.nis_inside >= t.tracking_enter ? TrackingStatus::kTracking
                                                            : TrackingStatus::kDegraded;
  }
}

}  // namespace

EstVector EstimatorDerivative(const EstimatorModel& m, const EstVector& x, const Vec2& command) {
  EstVector dx;
  const Vec2 w(m.waves.kw_rudder * x[kIdxRudZ2], m.waves.kw_fin * x[kIdxFinZ2]);
  const Vec2 actuators(x[kIdxDelta], x[kIdxFin]);
  dx.head<5>() = m.model->Derivative(x.head<5>(), actuators + w);
  dx[kIdxDelta] = ActuatorRate(command[kRudder], x[kIdxDelta], m.rudder);
  dx[kIdxFin] = ActuatorRate(command[kFin], x[kIdxFin], m.fin);
  const double w0 = m.waves.omega0_rad_s;
  const double damping = 2.0 * m.waves.lambda * w0;
  for (int base : {kIdxRudZ1, kIdxFinZ1}) {
    dx[base] = x[base + 1];
    dx[base + 1] = -w0 * w0 * x[base] - damping * x[base + 1];
  }
  return dx;
}

EstMatrix EstimatorJacobian(const EstimatorModel& m, const EstVector& x, const Vec2& command) {
  // Steps scaled to each state's natural size; central differences (error O(h^2)).
  const double scale[kEstStates] = {1.0, 0.1, 0.1, 0.1, 1.0, 0.1, std::max(m.fin.max, 1.0),
                                    1.0, 1.0, 1.0, 1.0};
  EstMatrix J;
  for (int i = 0; i < kEstStates; ++i) {
    const double h = 1e-6 * scale[i];
    EstVector xp = x, xm = x;
    xp[i] += h;
    xm[i] -= h;
    J.col(i) =
        (EstimatorDerivative(m, xp, command) - EstimatorDerivative(m, xm, command)) / (2.0 * h);
  }
  return J;
}

EstMatrix EstimatorProcessNoise(const EstimatorModel& m, bool robustness) {
  EstMatrix Qc = EstMatrix::Zero();
  Qc(kIdxRudZ2, kIdxRudZ2) = 1.0;
  Qc(kIdxFinZ2, kIdxFinZ2) = 1.0;
  if (robustness) {
    const EstimatorTuning& t = m.tuning;
    Qc(kIdxV, kIdxV) = t.q_v;
    Qc(kIdxP, kIdxP) = t.q_p;
    Qc(kIdxR, kIdxR) = t.q_r;
    Qc(kIdxPhi, kIdxPhi) = t.q_phi;
    Qc(kIdxPsi, kIdxPsi) = t.q_psi;
    Qc(kIdxDelta, kIdxDelta) = t.q_delta;
    Qc(kIdxFin, kIdxFin) = t.q_fin;
  }
  return Qc;
}

int MeasurementChannels(const EstimatorModel& m, const Measurement& meas,
                        MeasurementChannel (&out)[7]) {
  const SensorConfig& s = m.sensors;
  int n = 0;
  auto add = [&](double value, int state, double scale, double sigma, bool angle,
                 const char* name) {
    if (!std::isfinite(value)) return;
    out[n++] = {state, scale, sigma, value, angle, name};
  };
  add(meas.phi_rad, kIdxPhi, 1.0, s.phi_sigma_rad, false, "phi");
  add(meas.p_rad_s, kIdxP, 1.0, s.p_sigma_rad_s, false, "p");
  add(meas.r_rad_s, kIdxR, 1.0, s.r_sigma_rad_s, false, "r");
  add(meas.psi_rad, kIdxPsi, 1.0, s.psi_sigma_rad, true, "psi");
  add(meas.delta_rad, kIdxDelta, 1.0, s.delta_sigma_rad, false, "delta");
  if (std::isfinite(meas.fin_force_n)) {
    add(meas.fin_force_n, kIdxFin, 1.0, s.fin_force_sigma_n, false, "fin_force");
  } else {
    add(meas.fin_angle_rad, kIdxFin, 1.0 / m.model->FinForcePerRad(), s.fin_angle_sigma_rad, false,
        "fin_angle");
  }
  return n;
}

ChiSquareBand NisBand95(int dof) {
  // Quantiles 0.025 and 0.975 of chi-square with 1-7 degrees of freedom.
  static constexpr ChiSquareBand kBands[] = {{0.0, 0.0},
                                             {0.000982069, 5.023886},
                                             {0.0506356, 7.377759},
                                             {0.2157953, 9.348404},
                                             {0.4844186, 11.143287},
                                             {0.8312116, 12.832502},
                                             {1.2373442, 14.449375},
                                             {1.6898692, 16.012764}};
  return kBands[std::clamp(dof, 0, 7)];
}

EstimatorState InitEstimator(const EstimatorModel& m, const Measurement& first, double t_s) {
  EstimatorState s;
  s.initialised = true;
  s.t_s = t_s;
  s.x.setZero();
  auto centre = [&](double value, int idx, double scale) {
    if (std::isfinite(value)) s.x[idx] = value / scale;
  };
  centre(first.phi_rad, kIdxPhi, 1.0);
  centre(first.p_rad_s, kIdxP, 1.0);
  centre(first.r_rad_s, kIdxR, 1.0);
  centre(first.psi_rad, kIdxPsi, 1.0);
  centre(first.delta_rad, kIdxDelta, 1.0);
  if (std::isfinite(first.fin_force_n)) {
    centre(first.fin_force_n, kIdxFin, 1.0);
  } else {
    centre(first.fin_angle_rad, kIdxFin, 1.0 / m.model->FinForcePerRad());
  }
  s.x[kIdxDelta] = std::clamp(s.x[kIdxDelta], -m.rudder.max, m.rudder.max);
  s.x[kIdxFin] = std::clamp(s.x[kIdxFin], -m.fin.max, m.fin.max);
  s.P = PriorCovariance(m, first);
  s.status = TrackingStatus::kConverging;
  return s;
}

void PredictEstimator(const EstimatorModel& m, EstimatorState& state, double t_s,
                      const Vec2& command) {
  double remaining = t_s - state.t_s;
  state.command = command;
  if (!(remaining > 0)) return;
  const double max_step = m.max_step_s > 0 ? m.max_step_s : 0.02;
  while (remaining > 0) {
    const double dt = remaining > kPredictChunkS * 1.5 ? kPredictChunkS : remaining;
    remaining = remaining > kPredictChunkS * 1.5 ? remaining - kPredictChunkS : 0.0;
    const int steps = std::max(1, static_cast<int>(std::ceil(dt / max_step - 1e-9)));
    const double h = dt / steps;
    auto f = [&](const EstVector& x0) {
      EstVector x = x0;
      for (int i = 0; i < steps; ++i) x = Rk4Step(m, x, command, h);
      return x;
    };
    const EstMatrix& Qd = ProcessNoise(m, state.cache, dt);
    if (!UnscentedPredict<kEstStates>(state.x, state.P, f, Qd, m.tuning.sigma) ||
        !state.x.allFinite() || !state.P.allFinite()) {
      // No square root of P (or a non-finite result): start again from the prior around the
      // last estimate's measured channels.
      Measurement none;
      state.x = state.x.allFinite() ? state.x : EstVector::Zero();
      state.P = PriorCovariance(m, none);
    }
  }
  state.t_s = t_s;
}

UpdateReport UpdateEstimator(const EstimatorModel& m, EstimatorState& state,
                             const Measurement& meas, double t_s, const Vec2& command) {
  UpdateReport report;
  if (!state.initialised || t_s - state.t_s > kMaxPredictGapS) {
    const bool reset = state.initialised;
    EstimatorState fresh = InitEstimator(m, meas, t_s);
    fresh.updates = state.updates;
    fresh.gated = state.gated;
    fresh.resets = state.resets + (reset ? 1 : 0);
    fresh.cache = state.cache;
    fresh.command = command;
    state = fresh;
    report.reinitialised = reset;
  } else {
    PredictEstimator(m, state, t_s, command);
  }

  MeasurementChannel channels[7];
  const int n = MeasurementChannels(m, meas, channels);
  double nis = 0;
  int used = 0, gated = 0;
  for (int i = 0; i < n; ++i) {
    const MeasurementChannel& c = channels[i];
    EstVector h = EstVector::Zero();
    h[c.state] = c.scale;
    const double R = c.sigma * c.sigma;
    double y = c.value - c.scale * state.x[c.state];
    if (c.angle) y = WrapInnovation(y);
    const double S = c.scale * c.scale * state.P(c.state, c.state) + R;
    if (!(std::abs(y) <= m.sensors.gate_sigma * std::sqrt(S))) {
      ++gated;
      continue;
    }
    nis += ScalarUpdate<kEstStates>(state.x, state.P, h, R, y);
    ++used;
  }
  state.x[kIdxDelta] = std::clamp(state.x[kIdxDelta], -m.rudder.max, m.rudder.max);
  state.x[kIdxFin] = std::clamp(state.x[kIdxFin], -m.fin.max, m.fin.max);

  report.channels_used = used;
  report.channels_gated = gated;
  report.nis = used > 0 ? nis : 0.0;
  report.nis_dof = used;
  state.nis = report.nis;
  state.nis_dof = used;
  state.gated += static_cast<uint64_t>(gated);
  ++state.updates;
  ++state.since_init;
  const double a = 1.0 / std::max(m.tuning.nis_memory, 1.0);
  if (used > 0) {
    const ChiSquareBand band = NisBand95(used);
    const double inside = nis >= band.lo && nis <= band.hi ? 1.0 : 0.0;
    state.nis_inside += a * (inside - state.nis_inside);
  }
  if (n > 0) {
    state.gate_fraction += a * (static_cast<double>(gated) / n - state.gate_fraction);
  }
  UpdateStatus(m, state);
  return report;
}

EstVector EstimatorStdDev(const EstimatorState& state) {
  return state.P.diagonal().cwiseMax(0.0).cwiseSqrt();
}

Vec2 EstimatedWaveInput(const EstimatorModel& m, const EstVector& x) {
  return Vec2(m.waves.kw_rudder * x[kIdxRudZ2], m.waves.kw_fin * x[kIdxFinZ2]);
}

}  // namespace shiptwin::core
