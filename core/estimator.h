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
// passes its controller's advice). docs/estimator.md states the tuning, what the filter cannot
// observe (a fin force that is not measured and the fin-channel wave input enter the hull
// through the same column) and the signs.
//
// Plain functions of a copyable state (PX4's habit): no I/O, no clocks, no threads.
#pragma once

#include <cstdint>
#include <string_view>

#include <Eigen/Core>

#include "core/actuators.h"
#include "core/fields.h"
#include "core/measurement.h"
#include "core/ship_model.h"
#include "core/twin_config.h"
#include "core/waves.h"

namespace shiptwin::core {

inline constexpr int kEstStates = 11;
using EstVector = Eigen::Matrix<double, kEstStates, 1>;
using EstMatrix = Eigen::Matrix<double, kEstStates, kEstStates>;

// none: a simulated twin. converging: since the first measurement, until the covariance has
// settled; tracking: the normalised innovations are consistent with the model; degraded: they
// are not (a bias, a mismatch, outliers); stale: no measurement for sensors.stale_after_s.
enum class TrackingStatus { kNone, kConverging, kTracking, kDegraded, kStale };
inline constexpr std::string_view kTrackingStatusNames[] = {"none", "converging", "tracking",
                                                            "degraded", "stale"};

// Everything constant between configuration changes (speed, sea, sensors).
struct EstimatorModel {
  const ShipModel* model = nullptr;  // the nominal model at the measured (or configured) speed
  ActuatorLimits rudder;
  ActuatorLimits fin;
  WaveFilterParams waves;  // the assumed sea: process noise and filter dynamics
  SensorConfig sensors;
  double max_step_s = 0.02;  // RK4 sub-steps of the prediction
};

// Why one item of a measurement was not applied (each reason is counted by the server).
enum class MeasureReject { kNone, kOutOfOrder, kDuplicate };
inline constexpr std::string_view kMeasureRejectNames[] = {"none", "out_of_order", "duplicate"};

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
  uint64_t updates = 0;  // measurements applied
  uint64_t gated = 0;    // channels left out by the gate
  uint64_t resets = 0;   // re-initialisations after a gap too long to predict across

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

// Predicts to t_s, then updates with the channels present in `meas` (sequentially gated), and
// updates NIS and the tracking status. A gap longer than kMaxPredictGapS re-initialises from
// this measurement. t_s must be > state.t_s (the owner rejects out-of-order items).
UpdateReport UpdateEstimator(const EstimatorModel& m, EstimatorState& state,
                             const Measurement& meas, double t_s, const Vec2& command);
inline constexpr double kMaxPredictGapS = 30.0;

// Standard deviations sqrt(diag(P)).
EstVector EstimatorStdDev(const EstimatorState& state);

// The wave outputs w_H = [K_w,rud z2_rud, K_w,fin z2_fin] of an estimate.
Vec2 EstimatedWaveInput(const EstimatorModel& m, const EstVector& x);

}  // namespace shiptwin::core
