// The state estimator of a measured twin: an unscented Kalman filter (Julier and Uhlmann 1997;
// the scaled sigma points of Wan and van der Merwe 2000) over the 11 states
//
//   x = [ v, p, r, phi, psi | delta, N_fins | z1_rud, z2_rud | z1_fin, z2_fin ]
//
// laid out as the first 11 entries of the twin's TwinVector (core/closed_loop.h): the plant,
// the actuator machinery and both wave-filter channels, propagated with the nominal model
// (ShipModel, the servo model of core/actuators.h and the wave filters of core/waves.h). The
// process noise is the wave model's own white noise n entering z2 of each channel, so the
// filter separates the wave motion from the ship's response and reconstructs sway and the wave
// inputs w_H = K_w z2. Measured rudder and fin values update the actuator states; the command
// that drives the servo model between samples is the one the owner passes (a measured twin
// passes the actuator positions measured up to the previous item, and its controller's advice
// for a channel never measured). docs/estimator.md states the tuning, what the filter cannot
// observe (a fin force that is not measured and the fin-channel wave input enter the hull
// through the same column) and the signs.
//
// Plain functions of a copyable state (PX4's habit): no I/O, no clocks, no threads.
#pragma once

#include <cstdint>
#include <memory>
#include <string_view>

#include <Eigen/Core>

#include "core/actuators.h"
#include "core/fields.h"
#include "core/measurement.h"
#include "core/ship_model.h"
#include "core/twin_config.h"
#include "core/ukf.h"
#include "core/waves.h"

namespace shiptwin::core {

inline constexpr int kEstStates = 11;
using EstVector = Eigen::Matrix<double, kEstStates, 1>;
using EstMatrix = Eigen::Matrix<double, kEstStates, kEstStates>;

// The sea and the roll mode, estimated with the state when EstimatorModel::sea.enabled
// (docs/estimator.md "The sea"): five parameters augment the 11 states,
//
//   theta = [ ln(w0 / w0_prior), ln(K_w,fin / prior), ln(K_w,rud / prior), ln s_c, ln s_d ]
//
// w0 the wave filters' centre (encounter) frequency, K_w the two channels' gains (the prior:
// EstimatorModel::waves), and s_c, s_d the roll mode's scales: the nominal model's roll
// restoring moment times s_c and its roll damping moment times s_d, as a plant with those
// coefficients scaled (core/ship_model.h ScaledVesselParams) would have. Logarithms keep every
// one positive (a roll mode without damping cannot explain the roll without waves). Each is a
// random walk of its own small density. Two more, b_rud [rad] and b_fin [N], are the steady
// inputs the waves' filters cannot hold (their response is 0 at frequency 0): constant offsets
// added to the rudder and fin inputs beside the waves' — a steady yaw and roll moment (wind,
// current, a list) or a biased rudder or fin sensor, which act alike. Without them the only way
// the filter had to explain a steady moment was a slower sea: a rudder sensor off by 0.05 deg
// lowered w0 by 3.6 % on average in the twin experiment's offline replica (Fossen 2011, ch.
// 11, gives wave-filter observers the same bias states for the slowly varying environment).
// A state written with the first five (api/snapshot.cpp) restores with the offsets at their
// prior.
inline constexpr int kSeaParams = 7;
inline constexpr int kSeaParamsBeforeOffsets = 5;
enum SeaParam {
  kSeaLnOmega0 = 0,
  kSeaLnKwFin,
  kSeaLnKwRudder,
  kSeaRollRestoring,
  kSeaRollDamping,
  kSeaRudderOffset,
  kSeaFinOffset
};
inline constexpr std::string_view kSeaParamNames[] = {
    "ln_omega0",       "ln_kw_fin",     "ln_kw_rudder",    "ln_roll_restoring",
    "ln_roll_damping", "rudder_offset", "fin_force_offset"};
inline constexpr int kJointStates = kEstStates + kSeaParams;
using SeaVector = Eigen::Matrix<double, kSeaParams, 1>;
using SeaMatrix = Eigen::Matrix<double, kSeaParams, kSeaParams>;
using SeaCross = Eigen::Matrix<double, kEstStates, kSeaParams>;
using JointVector = Eigen::Matrix<double, kJointStates, 1>;
using JointMatrix = Eigen::Matrix<double, kJointStates, kJointStates>;

// The sea estimate's prior and drift. A prior standard deviation of 0 keeps that parameter at
// its prior: the roll-mode scales are frozen (the nominal model's roll mode taken as known)
// unless a twin's sea_estimation.roll_mode sets them (RollModeSeaTuning).
struct SeaTuning {
  bool enabled = false;
  double prior_sd_ln_omega0 = 0.3;
  double prior_sd_ln_kw_fin = 0.7;
  double prior_sd_ln_kw_rudder = 0.7;
  double prior_sd_roll_restoring = 0;
  double prior_sd_roll_damping = 0;
  double prior_sd_rudder_offset_rad = 2.0 * kDegToRad;
  double prior_sd_fin_offset_n = 10000.0;
  // Random-walk densities [1/s]: 1e-5 lets a parameter drift by about 8 % in 10 minutes. With
  // 1e-6 the twin experiment (docs/estimator.md) found the reported spreads too small by 1.6x
  // (RMS of error / sd over 36 trials), the sensors' biases and time-stamp errors being what
  // the model leaves out; 1e-5 costs nothing in accuracy in sea_estimation_test.
  double q_ln_omega0 = 1e-5;
  double q_ln_kw = 1e-5;
  double q_roll = 1e-7;
  // The offsets drift by about 0.05 deg and 500 N in 10 minutes.
  double q_rudder_offset = 1.3e-9;  // rad^2 / s
  double q_fin_offset = 400.0;      // N^2 / s
  // > 0: the roll-mode scales are instead mean-reverting (time constant [s], stationary spread
  // their prior's), so the information that pins them to the nominal model does not fade.
  double roll_revert_s = 0;
  // The reported K_w,fin by variance matching, fed by the filter (docs/estimator.md "K_w,fin
  // by variance matching"): the filter's own estimate of the fin-channel wave state gives
  // E[w^2] = E[w_hat^2] + P_ww, and the wave filter's stationary variance K^2 / (4 lambda w0)
  // then gives K. The UKF's own K (which the filter runs with) learns a gain that scales the
  // process noise only through the filter's correlations; the twin experiment's offline
  // replica measured it 7 % high on average (RMS error 10.8 %), this rule 0.2 % low (RMS 9 %).
  // An exponential memory of this many seconds.
  bool kw_fin_by_variance = true;
  double kw_fin_memory_s = 900;
  // ... whose record starts once the UKF's own sd of ln K_w,fin is below this.
  double kw_fin_settled_sd = 0.12;
};
// The roll mode estimated as docs/estimator.md "The roll mode" measured it to hold: scales of
// prior spread 0.2 reverting to the nominal model in 100 s (with a random walk instead they run
// away along a near-degenerate direction under the VSC).
SeaTuning RollModeSeaTuning(SeaTuning t);
// Data pinned a parameter when its posterior spread is below half its prior's (the rudder
// channel's gain is reported "observable" by this rule).
inline constexpr double kObservableSdFraction = 0.5;

// none: a simulated twin. converging: since the first measurement, until the covariance has
// settled; tracking: the normalised innovations are consistent with the model; degraded: they
// are not (a bias, a mismatch, outliers); stale: no measurement for sensors.stale_after_s.
enum class TrackingStatus { kNone, kConverging, kTracking, kDegraded, kStale };
inline constexpr std::string_view kTrackingStatusNames[] = {"none", "converging", "tracking",
                                                            "degraded", "stale"};

// The filter's tuning (docs/estimator.md "Tuning"). The defaults are the documented ones.
struct EstimatorTuning {
  // Spectral densities [unit^2 / s] of a small white noise on the rate of each plant and
  // actuator state, for robustness against what the nominal model leaves out (a model
  // mismatch, a servo command that changes between samples). The wave filters' own noise
  // (intensity 1 on z2 of each channel) is always there; set these to zero for the wave
  // model's noise alone.
  double q_v = 1e-8;        // (m/s^2)^2 s
  double q_p = 1e-8;        // (rad/s^2)^2 s
  double q_r = 1e-9;        // (rad/s^2)^2 s
  double q_phi = 1e-10;     // (rad/s)^2 s
  double q_psi = 1e-9;      // (rad/s)^2 s
  double q_delta = 1.5e-3;  // (rad/s)^2 s
  double q_fin = 1.5e9;     // (N/s)^2 s
  SigmaParams sigma;        // alpha = 1, beta = 2, kappa = 0
  // converging -> tracking/degraded: at least this many updates since the (re)initialisation
  // and the roll block settled (standard deviations of phi and p below these).
  int converge_updates = 50;
  double converge_sd_phi_rad = 0.5 * kDegToRad;
  double converge_sd_p_rad_s = 1.0 * kDegToRad;
  double nis_memory = 50;          // updates of memory of the EWMA nis_inside and gate_fraction
  double tracking_enter = 0.8;     // nis_inside at or above: tracking
  double tracking_leave = 0.7;     // nis_inside below: degraded (hysteresis)
  double gate_fraction_max = 0.1;  // a larger EWMA fraction of gated channels: degraded
  // The innovations' mean: an EWMA of each channel's normalised innovation y / sqrt(S) with
  // this memory (updates); a consistent filter keeps it near 0 (its standard deviation is
  // about sqrt(1 / (2 memory - 1)) = 0.07 for white innovations), a sensor bias the model
  // cannot explain drives it away: beyond innovation_mean_max, degraded.
  double innovation_memory = 100;
  double innovation_mean_max = 0.5;
};

// Everything constant between configuration changes (speed, sea, sensors).
struct EstimatorModel {
  const ShipModel* model = nullptr;  // the nominal model at the measured (or configured) speed
  ActuatorLimits rudder;
  ActuatorLimits fin;
  WaveFilterParams waves;  // the assumed sea: process noise and filter dynamics
  SensorConfig sensors;
  double max_step_s = 0.02;  // RK4 sub-steps of the prediction
  EstimatorTuning tuning;
  SeaTuning sea;  // `waves` is the sea's prior when sea.enabled
};

// Why one item of a measurement was not applied (each reason is counted by the server).
enum class MeasureReject { kNone, kOutOfOrder, kDuplicate };
inline constexpr std::string_view kMeasureRejectNames[] = {"none", "out_of_order", "duplicate"};

// Derived from the model, not part of the filter's state (a snapshot need not store it): the
// discrete process noise of the last few prediction steps, keyed by everything it depends on.
struct EstimatorCache {
  struct Entry {
    double key[10] = {};
    EstMatrix Qd = EstMatrix::Zero();
    bool valid = false;
  };
  Entry entries[3];
  int next = 0;
  // The same for the joint (state + sea) filter, keyed also by the sea parameters rounded to
  // 0.05 (the process noise is computed with the rounded values).
  static constexpr int kJointKeys = 15;
  struct JointEntry {
    double key[kJointKeys] = {};
    JointMatrix Qd = JointMatrix::Zero();
    bool valid = false;
  };
  JointEntry joint[2];
  int joint_next = 0;
};

// The cache, on the heap and only once a filter runs: ~7 KB that a simulated twin (which
// carries an EstimatorState it never updates) should not hold. Copies copy the contents.
class EstimatorCacheBox {
 public:
  EstimatorCacheBox() = default;
  EstimatorCacheBox(const EstimatorCacheBox& o)
      : p_(o.p_ ? std::make_unique<EstimatorCache>(*o.p_) : nullptr) {}
  EstimatorCacheBox(EstimatorCacheBox&&) noexcept = default;
  EstimatorCacheBox& operator=(const EstimatorCacheBox& o) {
    if (this != &o) p_ = o.p_ ? std::make_unique<EstimatorCache>(*o.p_) : nullptr;
    return *this;
  }
  EstimatorCacheBox& operator=(EstimatorCacheBox&&) noexcept = default;
  EstimatorCache& get() {
    if (!p_) p_ = std::make_unique<EstimatorCache>();
    return *p_;
  }
  bool allocated() const { return p_ != nullptr; }

 private:
  std::unique_ptr<EstimatorCache> p_;
};

// The filter's state: copy it to snapshot or fork. Times are the twin's (ship time minus the
// origin set by the first item).
struct EstimatorState {
  bool initialised = false;
  double t_s = 0;  // time of the estimate
  EstVector x = EstVector::Zero();
  EstMatrix P = EstMatrix::Zero();
  Vec2 command = Vec2::Zero();  // the servo command held since the last update
  double nis = 0;               // normalised innovation squared of the last update
  int nis_dof = 0;              // its degrees of freedom (channels used)
  // Exponentially weighted fraction of recent updates whose NIS lay inside the 95 % chi-square
  // band of its dof; drives converging/tracking/degraded.
  double nis_inside = 1.0;
  TrackingStatus status = TrackingStatus::kConverging;
  uint64_t updates = 0;     // measurements applied
  uint64_t gated = 0;       // channels left out by the gate
  uint64_t resets = 0;      // re-initialisations after a gap too long to predict across
  uint64_t since_init = 0;  // measurements applied since the last (re)initialisation
  // Exponentially weighted fraction of recent channels the gate left out.
  double gate_fraction = 0.0;
  // EWMA of the normalised innovation y / sqrt(S) of the channel measuring each state (the
  // fin angle and fin force channels share x6).
  EstVector innovation_mean = EstVector::Zero();
  // The sea estimate (EstimatorModel::sea.enabled): its mean, covariance and cross-covariance
  // with x. It outlives a re-initialisation after a gap (the sea did not change with it); the
  // cross-covariance starts again from 0.
  bool sea_initialised = false;
  SeaVector sea = SeaVector::Zero();
  SeaMatrix sea_P = SeaMatrix::Zero();
  SeaCross sea_cross = SeaCross::Zero();
  // Variance matching of K_w,fin (SeaTuning::kw_fin_by_variance): exponentially weighted sums
  // over the updates of w dt (weight), w^2 dt (for the effective record length) and w dt r,
  // r = 4 lambda w0 K^2 (z2_hat^2 + P_z2z2) / K_prior^2 (mean, the ratio K^2 / K_prior^2).
  // Negative: a state written before variance matching (the sums are then seeded from the
  // UKF's estimate); InitSea starts them at 0.
  double kw_weight_s = -1;
  double kw_weight2_s = 0;
  double kw_ratio_sum_s = 0;
  // Its estimate of ln(K_w,fin / prior) and variance (0: none yet, the UKF's is reported).
  double kw_theta = 0;
  double kw_var = 0;
  EstimatorCacheBox cache;  // not visited: recomputed when absent

  template <class Self, class V>
  static void Visit(Self& s, V&& v) {
    v(s.initialised, {.name = "initialised"});
    v(s.t_s, {.name = "t_s", .unit = "s"});
    v(s.x, {.name = "x", .description = "the 11 states (the first 11 of kTwinStateNames)"});
    v(s.P, {.name = "P", .description = "covariance, row-major"});
    v(s.command, {.name = "command", .description = "[rad, N]"});
    v(s.nis, {.name = "nis"});
    v(s.nis_dof, {.name = "nis_dof"});
    v(s.nis_inside, {.name = "nis_inside"});
    v(s.status, {.name = "status", .enum_names = kTrackingStatusNames});
    v(s.updates, {.name = "updates"});
    v(s.gated, {.name = "gated"});
    v(s.resets, {.name = "resets"});
    v(s.since_init, {.name = "since_init"});
    v(s.gate_fraction, {.name = "gate_fraction"});
    v(s.innovation_mean, {.name = "innovation_mean",
                          .description = "EWMA of the normalised innovation, by state measured"});
    v(s.sea_initialised, {.name = "sea_initialised", .added_later = true});
    v(s.sea, {.name = "sea", .description = "theta, named by kSeaParamNames", .added_later = true});
    v(s.sea_P, {.name = "sea_P", .description = "its covariance, row-major", .added_later = true});
    v(s.sea_cross, {.name = "sea_cross",
                    .description = "cross-covariance of x and theta, row-major",
                    .added_later = true});
    v(s.kw_weight_s, {.name = "kw_weight_s",
                      .description = "variance matching of K_w,fin: the sum of weights",
                      .unit = "s",
                      .added_later = true});
    v(s.kw_weight2_s, {.name = "kw_weight2_s",
                       .description = "the sum of squared weights",
                       .unit = "s",
                       .added_later = true});
    v(s.kw_ratio_sum_s, {.name = "kw_ratio_sum_s",
                         .description = "the weighted sum of (K_w,fin / prior)^2",
                         .unit = "s",
                         .added_later = true});
    v(s.kw_theta,
      {.name = "kw_theta", .description = "its ln(K_w,fin / prior)", .added_later = true});
    v(s.kw_var, {.name = "kw_var", .description = "its variance", .added_later = true});
  }
};

// What one update did.
struct UpdateReport {
  int channels_used = 0;   // channels that entered the update
  int channels_gated = 0;  // channels left out as outliers
  double nis = 0;
  int nis_dof = 0;
  bool reinitialised = false;  // the gap since the last update was too long to predict across
};

// The stationary prior: the wave filters' stationary covariance, the plant at rest with a
// spread from the sea, initialised from the first measurement's channels.
EstimatorState InitEstimator(const EstimatorModel& m, const Measurement& first, double t_s);

// Propagates the estimate to t_s (>= state.t_s) with `command` held (sigma points through the
// nominal model, RK4 sub-steps of at most max_step_s; process noise integrated over the step).
void PredictEstimator(const EstimatorModel& m, EstimatorState& state, double t_s,
                      const Vec2& command);

// Predicts to t_s with `command` held over the interval since the last update (a measured twin
// passes the actuator positions measured up to that update, or the advice it computed after it
// for a channel not measured), then updates with the channels present in
// `meas` (sequentially gated), and updates NIS and the tracking status. A gap longer than
// kMaxPredictGapS re-initialises from this measurement. t_s must be >= state.t_s (the owner
// rejects out-of-order items; t_s == state.t_s, after a PredictEstimator to the sample time,
// updates without predicting).
UpdateReport UpdateEstimator(const EstimatorModel& m, EstimatorState& state,
                             const Measurement& meas, double t_s, const Vec2& command);
inline constexpr double kMaxPredictGapS = 30.0;

// The nominal model's derivative of the 11 states: plant f(x) + g (x_a + w_H), the servo
// model toward the held command, the wave filters without their noise.
EstVector EstimatorDerivative(const EstimatorModel& m, const EstVector& x, const Vec2& command);
// Its Jacobian by central differences (the linear filter of core/linear_kf.h uses the same).
EstMatrix EstimatorJacobian(const EstimatorModel& m, const EstVector& x, const Vec2& command);
// The continuous process-noise density Qc: 1 on z2 of each wave channel, plus the tuning's
// robustness densities when `robustness`.
EstMatrix EstimatorProcessNoise(const EstimatorModel& m, bool robustness = true);

// One measured channel as a linear row: z = scale * x[state] + v, v ~ N(0, sigma^2).
struct MeasurementChannel {
  int state = 0;
  double scale = 1.0;
  double sigma = 0.0;
  double value = 0.0;
  bool angle = false;  // innovation wrapped to (-pi, pi]
  const char* name = "";
};
// The channels present in `meas` (speed is not a state and is left out), in update order:
// phi, p, r, psi, delta, fin angle or fin force. Returns how many were written (at most 7).
int MeasurementChannels(const EstimatorModel& m, const Measurement& meas,
                        MeasurementChannel (&out)[7]);

// The two-sided 95 % chi-square band [lo, hi] of a NIS with `dof` degrees of freedom (1-7).
struct ChiSquareBand {
  double lo = 0, hi = 0;
};
ChiSquareBand NisBand95(int dof);

// Standard deviations sqrt(diag(P)).
EstVector EstimatorStdDev(const EstimatorState& state);

// The sea and roll mode an estimate stands for (the prior when the sea is not estimated).
struct SeaReading {
  WaveFilterParams waves;  // the prior's, with w0 and both K_w (and sigmas) estimated
  SeaVector theta = SeaVector::Zero();
  SeaVector sd = SeaVector::Zero();  // standard deviations of theta
  double roll_restoring_scale = 1;   // 1 + c
  double roll_damping_scale = 1;     // 1 + d
};
SeaReading ReadSea(const EstimatorModel& m, const EstimatorState& state);
// The same for given parameters (an ensemble member's draw) and their standard deviations.
SeaReading ReadSea(const EstimatorModel& m, const SeaVector& theta, const SeaVector& sd);
// The sea's posterior as reported and forecast with: the joint filter's theta, covariance and
// cross-covariance, with K_w,fin the variance matching's (its mean and variance, uncorrelated)
// once it has one (SeaTuning::kw_fin_by_variance).
struct SeaPosterior {
  SeaVector theta;
  SeaMatrix P;
  SeaCross cross;
};
SeaPosterior ReportedSea(const EstimatorState& state);
// The roll mode of the model with roll restoring and damping scaled (ReadSea's scales): the
// natural frequency sqrt(-a_phi) and damping ratio -a_p / (2 w_n) of the roll rate's
// linearisation p_dot = a_p p + a_phi phi + ... about the upright ship at the model's speed
// (sway and yaw held at 0; NaN when the linearisation is not oscillatory).
struct RollMode {
  double natural_frequency_rad_s = 0;
  double damping_ratio = 0;
};
RollMode RollModeOf(const ShipModel& model, double restoring_scale, double damping_scale);
// The filter's model with the sea's mean: the wave filter of ReadSea (the roll-mode
// corrections stay in the joint filter).
WaveFilterParams EstimatedWaveFilter(const EstimatorModel& m, const EstimatorState& state);

// The wave outputs w_H = [K_w,rud z2_rud, K_w,fin z2_fin] of an estimate.
Vec2 EstimatedWaveInput(const EstimatorModel& m, const EstVector& x);

}  // namespace shiptwin::core
