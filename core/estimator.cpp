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

// The wave filter and roll mode a state vector stands for: the model's (the prior) for the 11
// states, with the joint filter's parameters applied for the 18.
struct SeaValues {
  double w0, kw_rudder, kw_fin, c, d;
  Vec2 offset;  // [rad, N] added to the rudder and fin inputs
};
template <int N>
SeaValues SeaOf(const EstimatorModel& m, const ColumnVector<N>& x) {
  SeaValues q{m.waves.omega0_rad_s, m.waves.kw_rudder, m.waves.kw_fin, 0.0, 0.0, Vec2::Zero()};
  if constexpr (N == kJointStates) {
    q.w0 *= std::exp(x[kEstStates + kSeaLnOmega0]);
    q.kw_fin *= std::exp(x[kEstStates + kSeaLnKwFin]);
    q.kw_rudder *= std::exp(x[kEstStates + kSeaLnKwRudder]);
    q.c = std::expm1(x[kEstStates + kSeaRollRestoring]);
    q.d = std::expm1(x[kEstStates + kSeaRollDamping]);
    q.offset = Vec2(x[kEstStates + kSeaRudderOffset], x[kEstStates + kSeaFinOffset]);
  }
  return q;
}

// The derivative of the 11 states (EstimatorDerivative) or of the 18 (the parameters are
// constant between updates; their random walk is process noise).
// `q` is SeaOf(m, x): the parameters' exponentials, which an RK4 step takes once from its start
// (w0 and both K_w are constant over the step; the roll-mode scales, when they revert, move by
// h / roll_revert_s ~ 2e-4 of themselves over it).
template <int N>
ColumnVector<N> DerivativeOf(const EstimatorModel& m, const ColumnVector<N>& x, const Vec2& command,
                             const SeaValues& q) {
  ColumnVector<N> dx;
  const Vec2 w = Vec2(q.kw_rudder * x[kIdxRudZ2], q.kw_fin * x[kIdxFinZ2]) + q.offset;
  const Vec2 actuators(x[kIdxDelta], x[kIdxFin]);
  const Vec5 plant = x.template head<5>();
  dx.template head<5>() = m.model->Derivative(plant, actuators + w);
  if constexpr (N == kJointStates) {
    const double extra =
        q.c * m.model->RollRestoringMoment(x[kIdxPhi]) + q.d * m.model->RollDampingMoment(x[kIdxP]);
    dx.template head<3>() += m.model->MassMatrixInverse().col(1) * extra;
    dx.template tail<kSeaParams>().setZero();
    // The roll mode's scales revert to the nominal model with time constant roll_revert_s
    // (an Ornstein-Uhlenbeck process whose stationary spread is their prior's).
    if (m.sea.roll_revert_s > 0) {
      dx[kEstStates + kSeaRollRestoring] = -x[kEstStates + kSeaRollRestoring] / m.sea.roll_revert_s;
      dx[kEstStates + kSeaRollDamping] = -x[kEstStates + kSeaRollDamping] / m.sea.roll_revert_s;
    }
  }
  dx[kIdxDelta] = ActuatorRate(command[kRudder], x[kIdxDelta], m.rudder);
  dx[kIdxFin] = ActuatorRate(command[kFin], x[kIdxFin], m.fin);
  const double w0 = q.w0;
  const double damping = 2.0 * m.waves.lambda * w0;
  for (int base : {kIdxRudZ1, kIdxFinZ1}) {
    dx[base] = x[base + 1];
    dx[base + 1] = -w0 * w0 * x[base] - damping * x[base + 1];
  }
  return dx;
}

template <int N>
ColumnVector<N> DerivativeOf(const EstimatorModel& m, const ColumnVector<N>& x,
                             const Vec2& command) {
  return DerivativeOf<N>(m, x, command, SeaOf<N>(m, x));
}

// One RK4 step of h, actuators clamped after it (as the twin integrates).
template <int N>
ColumnVector<N> Rk4Step(const EstimatorModel& m, const ColumnVector<N>& x, const Vec2& u,
                        double h) {
  const SeaValues q = SeaOf<N>(m, x);
  const ColumnVector<N> k1 = DerivativeOf<N>(m, x, u, q);
  const ColumnVector<N> k2 = DerivativeOf<N>(m, x + (0.5 * h) * k1, u, q);
  const ColumnVector<N> k3 = DerivativeOf<N>(m, x + (0.5 * h) * k2, u, q);
  const ColumnVector<N> k4 = DerivativeOf<N>(m, x + h * k3, u, q);
  ColumnVector<N> y = x + (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
  y[kIdxDelta] = std::clamp(y[kIdxDelta], -m.rudder.max, m.rudder.max);
  y[kIdxFin] = std::clamp(y[kIdxFin], -m.fin.max, m.fin.max);
  return y;
}

// Central-difference Jacobian, steps scaled to each state's natural size (error O(h^2)).
template <int N>
SquareMatrix<N> JacobianOf(const EstimatorModel& m, const ColumnVector<N>& x, const Vec2& command) {
  const double scale[kJointStates] = {
      1.0, 0.1, 0.1, 0.1, 1.0, 0.1, std::max(m.fin.max, 1.0), 1.0, 1.0, 1.0, 1.0,
      1.0, 1.0, 1.0, 1.0, 1.0, 0.1, std::max(m.fin.max, 1.0)};
  SquareMatrix<N> J;
  for (int i = 0; i < N; ++i) {
    const double h = 1e-6 * scale[i];
    ColumnVector<N> xp = x, xm = x;
    xp[i] += h;
    xm[i] -= h;
    J.col(i) = (DerivativeOf<N>(m, xp, command) - DerivativeOf<N>(m, xm, command)) / (2.0 * h);
  }
  return J;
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

// The joint filter's: the same, linearised with the sea parameters rounded to 0.05 (so a
// slowly moving estimate reuses it: rounded to 0.01 the Van Loan exponential was recomputed so
// often while the sea converged that it took a third of the update's cost; the estimates of
// tests/unit/core/sea_estimation_test.cpp agree to 0.1 % either way), the parameters' random
// walk beside it.
const JointMatrix& JointProcessNoise(const EstimatorModel& m, EstimatorCache& cache, double dt,
                                     const SeaVector& theta) {
  const EstimatorTuning& t = m.tuning;
  SeaVector rounded;
  for (int i = 0; i < kSeaParams; ++i) rounded[i] = std::round(theta[i] * 20.0) / 20.0;
  // Linearised without the offsets (additive inputs; their drift is its own block below).
  rounded[kSeaRudderOffset] = rounded[kSeaFinOffset] = 0;
  const double key[EstimatorCache::kJointKeys] = {
      dt,
      m.model->speed_mps(),
      m.waves.omega0_rad_s,
      m.waves.lambda,
      m.waves.kw_rudder,
      m.waves.kw_fin,
      m.rudder.time_constant_s + 1e3 * m.fin.time_constant_s,
      t.q_p + t.q_v + t.q_r + t.q_phi + t.q_psi,
      t.q_delta + t.q_fin + (m.model->params().variant == ModelVariant::kMss),
      m.sea.q_ln_omega0 + 1e3 * m.sea.q_ln_kw + 1e6 * m.sea.q_roll + 1e9 * m.sea.q_rudder_offset +
          1e-6 * m.sea.q_fin_offset,
      rounded[0],
      rounded[1],
      rounded[2],
      rounded[3],
      rounded[4]};
  for (const EstimatorCache::JointEntry& e : cache.joint) {
    if (e.valid && std::equal(std::begin(key), std::end(key), std::begin(e.key))) return e.Qd;
  }
  EstimatorCache::JointEntry& e = cache.joint[cache.joint_next];
  cache.joint_next = (cache.joint_next + 1) % 2;
  JointVector x0 = JointVector::Zero();
  x0.tail<kSeaParams>() = rounded;
  // At the operating point (every state 0) the states' rates do not depend on the parameters
  // (they multiply z, phi and p), so the exact Van Loan integral is block diagonal: the 11
  // states' block from their own Jacobian (with the parameters' values) and the parameters'
  // random walk q dt.
  const EstMatrix A =
      JacobianOf<kJointStates>(m, x0, Vec2::Zero()).topLeftCorner<kEstStates, kEstStates>();
  EstMatrix Phi, Qd;
  VanLoan<kEstStates>(A, EstimatorProcessNoise(m, true), dt, Phi, Qd);
  e.Qd.setZero();
  e.Qd.topLeftCorner<kEstStates, kEstStates>() = Qd;
  const double q_restoring = m.sea.roll_revert_s > 0
                                 ? 2.0 * m.sea.prior_sd_roll_restoring *
                                       m.sea.prior_sd_roll_restoring / m.sea.roll_revert_s
                                 : m.sea.q_roll;
  const double q_damping =
      m.sea.roll_revert_s > 0
          ? 2.0 * m.sea.prior_sd_roll_damping * m.sea.prior_sd_roll_damping / m.sea.roll_revert_s
          : m.sea.q_roll;
  const double q[kSeaParams] = {m.sea.q_ln_omega0, m.sea.q_ln_kw, m.sea.q_ln_kw,
                                q_restoring,       q_damping,     m.sea.q_rudder_offset,
                                m.sea.q_fin_offset};
  for (int i = 0; i < kSeaParams; ++i) e.Qd(kEstStates + i, kEstStates + i) = q[i] * dt;
  std::copy(std::begin(key), std::end(key), std::begin(e.key));
  e.valid = true;
  return e.Qd;
}

// A parameter whose prior standard deviation is 0 stays at its prior: its variance is held at
// this (positive, so the covariance keeps a Cholesky factor) and its correlations at 0.
constexpr double kFrozenVariance = 1e-18;

double SeaPriorSd(const SeaTuning& t, int i) {
  switch (i) {
    case kSeaLnOmega0:
      return t.prior_sd_ln_omega0;
    case kSeaLnKwFin:
      return t.prior_sd_ln_kw_fin;
    case kSeaLnKwRudder:
      return t.prior_sd_ln_kw_rudder;
    case kSeaRollRestoring:
      return t.prior_sd_roll_restoring;
    case kSeaRollDamping:
      return t.prior_sd_roll_damping;
    case kSeaRudderOffset:
      return t.prior_sd_rudder_offset_rad;
    default:
      return t.prior_sd_fin_offset_n;
  }
}

void FreezeSea(const SeaTuning& t, JointVector& x, JointMatrix& P) {
  for (int i = 0; i < kSeaParams; ++i) {
    if (SeaPriorSd(t, i) > 0) continue;
    const int k = kEstStates + i;
    x[k] = 0;
    P.row(k).setZero();
    P.col(k).setZero();
    P(k, k) = kFrozenVariance;
  }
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
  const bool gates_ok = s.gate_fraction <= t.gate_fraction_max &&
                        s.innovation_mean.cwiseAbs().maxCoeff() <= t.innovation_mean_max;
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
  return DerivativeOf<kEstStates>(m, x, command);
}

EstMatrix EstimatorJacobian(const EstimatorModel& m, const EstVector& x, const Vec2& command) {
  return JacobianOf<kEstStates>(m, x, command);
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

namespace {

// The joint filter's vector and covariance from a state's parts, and back.
void Join(const EstimatorState& s, JointVector& x, JointMatrix& P) {
  x.head<kEstStates>() = s.x;
  x.tail<kSeaParams>() = s.sea;
  P.topLeftCorner<kEstStates, kEstStates>() = s.P;
  P.topRightCorner<kEstStates, kSeaParams>() = s.sea_cross;
  P.bottomLeftCorner<kSeaParams, kEstStates>() = s.sea_cross.transpose();
  P.bottomRightCorner<kSeaParams, kSeaParams>() = s.sea_P;
}

void Split(const JointVector& x, const JointMatrix& P, EstimatorState& s) {
  s.x = x.head<kEstStates>();
  s.sea = x.tail<kSeaParams>();
  s.P = P.topLeftCorner<kEstStates, kEstStates>();
  s.sea_cross = P.topRightCorner<kEstStates, kSeaParams>();
  s.sea_P = P.bottomRightCorner<kSeaParams, kSeaParams>();
}

void InitSea(const SeaTuning& t, EstimatorState& s) {
  s.sea_initialised = true;
  s.kw_weight_s = s.kw_weight2_s = s.kw_ratio_sum_s = 0;
  s.kw_theta = s.kw_var = 0;
  s.sea.setZero();
  s.sea_P.setZero();
  s.sea_cross.setZero();
  for (int i = 0; i < kSeaParams; ++i) {
    const double sd = SeaPriorSd(t, i);
    s.sea_P(i, i) = sd > 0 ? sd * sd : kFrozenVariance;
  }
}

// Starts the sea estimate, or gives a parameter a state written before it existed (its
// variance 0: the steady offsets of a state with kSeaParamsBeforeOffsets) its prior.
void EnsureSea(const SeaTuning& t, EstimatorState& s) {
  if (!s.sea_initialised) {
    InitSea(t, s);
    return;
  }
  for (int i = 0; i < kSeaParams; ++i) {
    if (s.sea_P(i, i) != 0) continue;
    const double sd = SeaPriorSd(t, i);
    s.sea[i] = 0;
    s.sea_P.row(i).setZero();
    s.sea_P.col(i).setZero();
    s.sea_cross.col(i).setZero();
    s.sea_P(i, i) = sd > 0 ? sd * sd : kFrozenVariance;
  }
}

// Unscented prediction over `remaining` seconds in chunks of at most kPredictChunkS, for the
// 11 states or the 18. False when a step found no square root of P or a non-finite result.
template <int N>
bool PredictOver(const EstimatorModel& m, EstimatorCache& cache, ColumnVector<N>& x,
                 SquareMatrix<N>& P, double remaining, const Vec2& command) {
  const double max_step = m.max_step_s > 0 ? m.max_step_s : 0.02;
  while (remaining > 0) {
    const double dt = remaining > kPredictChunkS * 1.5 ? kPredictChunkS : remaining;
    remaining = remaining > kPredictChunkS * 1.5 ? remaining - kPredictChunkS : 0.0;
    const int steps = std::max(1, static_cast<int>(std::ceil(dt / max_step - 1e-9)));
    const double h = dt / steps;
    auto f = [&](const ColumnVector<N>& x0) {
      ColumnVector<N> y = x0;
      for (int i = 0; i < steps; ++i) y = Rk4Step<N>(m, y, command, h);
      return y;
    };
    bool ok;
    if constexpr (N == kJointStates) {
      // kappa lowered by the parameters' count: the sigma points spread as far as the 11-state
      // filter's (sqrt(n + lambda) = sqrt(11) with alpha 1), so that the sea's parameters do not
      // change how the states' own nonlinearities (the servos' rate limits) are sampled; with
      // the parameters frozen the joint filter is the 11-state one (the central weight turns
      // negative, the covariance weights stay positive).
      SigmaParams sigma = m.tuning.sigma;
      sigma.kappa -= kSeaParams;
      const JointMatrix& Qd = JointProcessNoise(m, cache, dt, x.template tail<kSeaParams>());
      ok = UnscentedPredict<N>(x, P, f, Qd, sigma);
      FreezeSea(m.sea, x, P);
    } else {
      ok = UnscentedPredict<N>(x, P, f, ProcessNoise(m, cache, dt), m.tuning.sigma);
    }
    if (!ok || !x.allFinite() || !P.allFinite()) return false;
  }
  return true;
}

// The sequential gated updates of the channels present in `meas`; returns the NIS and counts
// the channels used and gated.
template <int N>
double UpdateChannels(const EstimatorModel& m, EstimatorState& state, ColumnVector<N>& x,
                      SquareMatrix<N>& P, const Measurement& meas, int& present, int& used,
                      int& gated) {
  MeasurementChannel channels[7];
  present = MeasurementChannels(m, meas, channels);
  double nis = 0;
  used = gated = 0;
  for (int i = 0; i < present; ++i) {
    const MeasurementChannel& c = channels[i];
    ColumnVector<N> h = ColumnVector<N>::Zero();
    h[c.state] = c.scale;
    const double R = c.sigma * c.sigma;
    double y = c.value - c.scale * x[c.state];
    if (c.angle) y = WrapInnovation(y);
    const double S = c.scale * c.scale * P(c.state, c.state) + R;
    if (!(std::abs(y) <= m.sensors.gate_sigma * std::sqrt(S))) {
      ++gated;
      continue;
    }
    nis += ScalarUpdate<N>(x, P, h, R, y);
    ++used;
    const double b = 1.0 / std::max(m.tuning.innovation_memory, 1.0);
    state.innovation_mean[c.state] += b * (y / std::sqrt(S) - state.innovation_mean[c.state]);
  }
  if constexpr (N == kJointStates) FreezeSea(m.sea, x, P);
  x[kIdxDelta] = std::clamp(x[kIdxDelta], -m.rudder.max, m.rudder.max);
  x[kIdxFin] = std::clamp(x[kIdxFin], -m.fin.max, m.fin.max);
  return nis;
}

// K_w,fin by variance matching (SeaTuning::kw_fin_by_variance), after an update of the joint
// filter that used a channel. The fin channel's wave output w = K z2 has the stationary
// variance K^2 / (4 lambda w0); the filter's posterior gives E[w^2] = K^2 (z2_hat^2 + P_z2z2)
// with the K it runs with (its own estimate), so each update adds the ratio
// r = 4 lambda w0 (K / K_prior)^2 (z2_hat^2 + P_z2z2) to an exponentially weighted mean over
// the record. The sample variance of this process over an effective length
// T = (sum w dt)^2 / sum w^2 dt is uncertain by var(ln s^2) = 1 / (lambda w0 T): its
// autocorrelation e^{-a|t|} (cos bt - (a/b) sin b|t|), a = lambda w0, b = w0 sqrt(1 -
// lambda^2), integrates in square to exactly 1 / (2a). So ln(K / K_prior) = ln(mean r) / 2
// with variance 1 / (4 lambda w0 T), combined with the prior by inverse variances. The filter
// itself keeps running with its own K; this one is what is reported and forecast with
// (ReportedSea).
void MatchKwFinVariance(const EstimatorModel& m, EstimatorState& state, double dt) {
  const double prior_sd = m.sea.prior_sd_ln_kw_fin;
  if (!m.sea.kw_fin_by_variance || !(prior_sd > 0)) return;
  const double lambda = m.waves.lambda;
  const double w0 = m.waves.omega0_rad_s * std::exp(state.sea[kSeaLnOmega0]);
  // The record starts once the filter's own K has settled: with a K far off, the filter
  // attributes the motion to the waves in proportion to it (at a low signal-to-noise ratio
  // most of all), and those ratios would pull the mean toward the prior.
  const double settled = m.sea.kw_fin_settled_sd;
  if (dt > 0 && state.sea_P(kSeaLnKwFin, kSeaLnKwFin) < settled * settled) {
    const double decay = std::exp(-dt / std::max(m.sea.kw_fin_memory_s, 1.0));
    const double z2 = state.x[kIdxFinZ2];
    const double r = 4.0 * lambda * w0 * std::exp(2.0 * state.sea[kSeaLnKwFin]) *
                     (z2 * z2 + state.P(kIdxFinZ2, kIdxFinZ2));
    if (!std::isfinite(r)) return;
    state.kw_weight_s = decay * state.kw_weight_s + dt;
    state.kw_weight2_s = decay * decay * state.kw_weight2_s + dt;
    state.kw_ratio_sum_s = decay * state.kw_ratio_sum_s + dt * r;
  }
  if (!(state.kw_weight_s > 0 && state.kw_weight2_s > 0 && state.kw_ratio_sum_s > 0)) return;
  const double prior_var = prior_sd * prior_sd;
  const double t_eff = state.kw_weight_s * state.kw_weight_s / state.kw_weight2_s;
  const double var_data = 1.0 / (4.0 * lambda * w0 * t_eff);
  const double theta_data = 0.5 * std::log(state.kw_ratio_sum_s / state.kw_weight_s);
  const double var = 1.0 / (1.0 / prior_var + 1.0 / var_data);
  const double theta = var * theta_data / var_data;
  if (!std::isfinite(theta) || !(var > 0)) return;
  state.kw_theta = theta;
  state.kw_var = var;
}

// A state written before variance matching (its sums absent) whose K_w,fin the UKF had already
// narrowed: the sums start as a uniform record of the length that gives the UKF's variance, at
// its mean, so that the restored estimate is continued rather than restarted from the prior.
void SeedKwFinVariance(const EstimatorModel& m, EstimatorState& state) {
  const double prior_sd = m.sea.prior_sd_ln_kw_fin;
  if (!state.sea_initialised || state.kw_weight_s >= 0) return;
  state.kw_weight_s = state.kw_weight2_s = state.kw_ratio_sum_s = 0;
  const double var = state.sea_P(kSeaLnKwFin, kSeaLnKwFin);
  const double settled = m.sea.kw_fin_settled_sd;
  if (!m.sea.kw_fin_by_variance || !(prior_sd > 0) || !(var > 0) || !(var < settled * settled) ||
      !(settled < prior_sd)) {
    return;
  }
  const double w0 = m.waves.omega0_rad_s * std::exp(state.sea[kSeaLnOmega0]);
  const double data_var = 1.0 / (1.0 / var - 1.0 / (prior_sd * prior_sd));
  const double t = 1.0 / (4.0 * m.waves.lambda * w0 * data_var);
  if (!std::isfinite(t) || !(t > 0)) return;
  state.kw_weight_s = state.kw_weight2_s = t;
  // The mean that, combined with the prior, gives the stored theta.
  state.kw_ratio_sum_s = t * std::exp(2.0 * state.sea[kSeaLnKwFin] * data_var / var);
}

// The model a re-initialisation starts from: with the sea estimated, its estimate's waves.
EstimatorModel WithEstimatedSea(const EstimatorModel& m, const EstimatorState& s) {
  EstimatorModel out = m;
  if (m.sea.enabled && s.sea_initialised) out.waves = EstimatedWaveFilter(m, s);
  return out;
}

}  // namespace

void PredictEstimator(const EstimatorModel& m, EstimatorState& state, double t_s,
                      const Vec2& command) {
  const double remaining = t_s - state.t_s;
  state.command = command;
  if (!(remaining > 0)) return;
  bool ok;
  if (m.sea.enabled) {
    EnsureSea(m.sea, state);
    JointVector x;
    JointMatrix P;
    Join(state, x, P);
    ok = PredictOver<kJointStates>(m, state.cache.get(), x, P, remaining, command);
    if (ok) Split(x, P, state);
  } else {
    ok = PredictOver<kEstStates>(m, state.cache.get(), state.x, state.P, remaining, command);
  }
  if (!ok) {
    // No square root of P (or a non-finite result): start again from the prior around the
    // last estimate's measured channels (the sea estimate keeps its mean and spread).
    Measurement none;
    state.x = state.x.allFinite() ? state.x : EstVector::Zero();
    state.P = PriorCovariance(WithEstimatedSea(m, state), none);
    state.sea_cross.setZero();
    if (m.sea.enabled && !(state.sea.allFinite() && state.sea_P.allFinite())) {
      InitSea(m.sea, state);
    }
  }
  state.t_s = t_s;
}

UpdateReport UpdateEstimator(const EstimatorModel& m, EstimatorState& state,
                             const Measurement& meas, double t_s, const Vec2& command) {
  UpdateReport report;
  // The interval this update stands for in the variance matching of K_w,fin (at most a second:
  // across a gap the record resumes, it is not stretched).
  const double since_last = state.initialised ? std::clamp(t_s - state.t_s, 0.0, 1.0) : 0.0;
  if (!state.initialised || t_s - state.t_s > kMaxPredictGapS) {
    const bool reset = state.initialised;
    EstimatorState fresh = InitEstimator(WithEstimatedSea(m, state), meas, t_s);
    fresh.updates = state.updates;
    fresh.gated = state.gated;
    fresh.resets = state.resets + (reset ? 1 : 0);
    fresh.cache = state.cache;
    fresh.command = command;
    // The sea did not change with the gap: its estimate stays, uncorrelated with the new state.
    fresh.sea_initialised = state.sea_initialised;
    fresh.sea = state.sea;
    fresh.sea_P = state.sea_P;
    fresh.kw_weight_s = state.kw_weight_s;
    fresh.kw_weight2_s = state.kw_weight2_s;
    fresh.kw_ratio_sum_s = state.kw_ratio_sum_s;
    fresh.kw_theta = state.kw_theta;
    fresh.kw_var = state.kw_var;
    state = fresh;
    report.reinitialised = reset;
  } else {
    PredictEstimator(m, state, t_s, command);
  }
  if (m.sea.enabled) EnsureSea(m.sea, state);

  int present = 0, used = 0, gated = 0;
  double nis;
  if (m.sea.enabled) {
    SeedKwFinVariance(m, state);
    JointVector x;
    JointMatrix P;
    Join(state, x, P);
    nis = UpdateChannels<kJointStates>(m, state, x, P, meas, present, used, gated);
    Split(x, P, state);
    MatchKwFinVariance(m, state, used > 0 ? since_last : 0.0);
  } else {
    nis = UpdateChannels<kEstStates>(m, state, state.x, state.P, meas, present, used, gated);
  }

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
  if (present > 0) {
    state.gate_fraction += a * (static_cast<double>(gated) / present - state.gate_fraction);
  }
  UpdateStatus(m, state);
  return report;
}

SeaPosterior ReportedSea(const EstimatorState& state) {
  SeaPosterior p{state.sea, state.sea_P, state.sea_cross};
  if (state.kw_var > 0 && std::isfinite(state.kw_theta)) {
    p.theta[kSeaLnKwFin] = state.kw_theta;
    p.P.row(kSeaLnKwFin).setZero();
    p.P.col(kSeaLnKwFin).setZero();
    p.P(kSeaLnKwFin, kSeaLnKwFin) = state.kw_var;
    p.cross.col(kSeaLnKwFin).setZero();
  }
  return p;
}

SeaTuning RollModeSeaTuning(SeaTuning t) {
  t.prior_sd_roll_restoring = 0.2;
  t.prior_sd_roll_damping = 0.2;
  t.roll_revert_s = 100;
  return t;
}

SeaReading ReadSea(const EstimatorModel& m, const EstimatorState& state) {
  if (!m.sea.enabled || !state.sea_initialised) {
    SeaReading r;
    r.waves = m.waves;
    return r;
  }
  const SeaPosterior post = ReportedSea(state);
  return ReadSea(m, post.theta, post.P.diagonal().cwiseMax(0.0).cwiseSqrt());
}

SeaReading ReadSea(const EstimatorModel& m, const SeaVector& theta, const SeaVector& sd) {
  SeaReading r;
  r.waves = m.waves;
  r.theta = theta;
  r.sd = sd;
  JointVector x = JointVector::Zero();
  x.tail<kSeaParams>() = theta;
  const SeaValues q = SeaOf<kJointStates>(m, x);
  r.waves.omega0_rad_s = q.w0;
  r.waves.kw_fin = q.kw_fin;
  r.waves.kw_rudder = q.kw_rudder;
  // Stationary RMS of a channel's output K_w z2: K_w / (2 sqrt(lambda w0)).
  const double root = 2.0 * std::sqrt(m.waves.lambda * q.w0);
  r.waves.sigma_fin_n = q.kw_fin / root;
  r.waves.sigma_rudder_rad = q.kw_rudder / root;
  r.roll_restoring_scale = 1.0 + q.c;
  r.roll_damping_scale = 1.0 + q.d;
  return r;
}

RollMode RollModeOf(const ShipModel& model, double restoring_scale, double damping_scale) {
  // Central differences of the roll rate's derivative in phi and p, with the scaled parts'
  // extra moment as DerivativeOf adds it.
  const auto roll_accel = [&](double phi, double p) {
    Vec5 x = Vec5::Zero();
    x[kIdxPhi] = phi;
    x[kIdxP] = p;
    const double extra = (restoring_scale - 1.0) * model.RollRestoringMoment(phi) +
                         (damping_scale - 1.0) * model.RollDampingMoment(p);
    return model.Derivative(x, Vec2::Zero())[kIdxP] + model.MassMatrixInverse()(1, 1) * extra;
  };
  const double h = 1e-6;
  const double a_phi = (roll_accel(h, 0) - roll_accel(-h, 0)) / (2 * h);
  const double a_p = (roll_accel(0, h) - roll_accel(0, -h)) / (2 * h);
  RollMode r;
  if (!(a_phi < 0)) return {NAN, NAN};
  r.natural_frequency_rad_s = std::sqrt(-a_phi);
  r.damping_ratio = -a_p / (2.0 * r.natural_frequency_rad_s);
  return r;
}

WaveFilterParams EstimatedWaveFilter(const EstimatorModel& m, const EstimatorState& state) {
  return ReadSea(m, state).waves;
}

EstVector EstimatorStdDev(const EstimatorState& state) {
  return state.P.diagonal().cwiseMax(0.0).cwiseSqrt();
}

Vec2 EstimatedWaveInput(const EstimatorModel& m, const EstVector& x) {
  return Vec2(m.waves.kw_rudder * x[kIdxRudZ2], m.waves.kw_fin * x[kIdxFinZ2]);
}

}  // namespace shiptwin::core
