// A digital twin: plant + waves + actuators + controller + a shadow uncontrolled plant on the
// same wave realisation, advanced one control period per Step().
//
// The whole mutable state (TwinState) is a copyable value: copying a Twin forks it, and
// Twin::FromState() restores a snapshot. Events (heading, sea, controller, speed) are applied
// between ticks by the owner. A non-finite state or an integrator failure sets the faulted
// status with a reason; nothing aborts. No I/O, threads or clocks here.
#pragma once

#include <cstdint>
#include <limits>
#include <memory>
#include <optional>
#include <random>
#include <string>
#include <string_view>

#include "core/closed_loop.h"
#include "core/controllers.h"
#include "core/estimator.h"
#include "core/integrator.h"
#include "core/lazy_box.h"
#include "core/measurement.h"
#include "core/metrics.h"
#include "core/navigation.h"
#include "core/ship_model.h"
#include "core/twin_config.h"
#include "core/waves.h"
#include "core/zero_dynamics.h"

namespace shiptwin::core {

enum class TwinStatus { kRunning, kPaused, kFaulted };
inline constexpr std::string_view kTwinStatusNames[] = {"running", "paused", "faulted"};

// Latest values, SI. The server adds identity and wall-clock fields.
struct TelemetrySample {
  uint64_t seq = 0;
  double t_s = 0;
  double v_mps = 0, p_rad_s = 0, r_rad_s = 0, phi_rad = 0, psi_rad = 0;  // psi unwrapped
  double psi_d_rad = 0;
  double delta_cmd_rad = 0, delta_rad = 0;
  double fin_force_cmd_n = 0, fin_force_n = 0, fin_angle_rad = 0;
  double w_rudder_rad = 0, w_fin_n = 0;
  double s1 = 0, s2 = 0, eta = 0;
  double phi_shadow_rad = 0;
  double rsr_roll_pct = 0, rsr_roll_rate_pct = 0;  // over the metrics window
  double rot_rad_s = 0;                            // psi_dot (ShipModel::HeadingRate)
  double u_mps = 0;                                // forward speed U
  double lat_rad = 0, lon_rad = 0;                 // dead-reckoned (core/navigation.h)
  double cog_rad = 0, sog_mps = 0;
  // A measured twin's estimator (core/estimator.h): the last update's NIS, the estimate's
  // standard deviations, the latest measured roll and heading (NaN: never measured, and on a
  // simulated twin) and the controller's advice. A simulated twin: tracking none, zeros, NaN
  // measurements, advice = the command.
  double nis = 0;
  double sd_v_mps = 0, sd_p_rad_s = 0, sd_r_rad_s = 0, sd_phi_rad = 0, sd_psi_rad = 0;
  double phi_meas_rad = kAbsent, psi_meas_rad = kAbsent;
  double advised_delta_rad = 0, advised_fin_force_n = 0;
  int nis_dof = 0;
  TrackingStatus tracking = TrackingStatus::kNone;
  TwinStatus status = TwinStatus::kRunning;

  // The fields in the order of a telemetry frame (core/fields.h; docs/api.md "WebSocket").
  template <class Self, class V>
  static constexpr void Visit(Self& s, V&& v) {
    v(s.seq,
      {.name = "seq", .description = "Telemetry frame number, +1 per frame at telemetry_hz"});
    v(s.t_s, {.name = "t_s", .description = "Simulated time since reset", .unit = "s"});
    v(s.phi_rad, {.name = "phi_rad", .description = "Roll angle phi", .unit = "rad"});
    v(s.p_rad_s, {.name = "p_rad_s", .description = "Roll rate p", .unit = "rad/s"});
    v(s.psi_rad, {.name = "psi_rad", .description = "Heading psi, unwrapped", .unit = "rad"});
    v(s.r_rad_s, {.name = "r_rad_s", .description = "Yaw rate r", .unit = "rad/s"});
    v(s.v_mps, {.name = "v_mps", .description = "Sway velocity v", .unit = "m/s"});
    v(s.psi_d_rad, {.name = "psi_d_rad", .description = "Heading setpoint psi_d", .unit = "rad"});
    v(s.delta_cmd_rad,
      {.name = "delta_cmd_rad", .description = "Rudder angle commanded", .unit = "rad"});
    v(s.delta_rad, {.name = "delta_rad", .description = "Rudder angle delta", .unit = "rad"});
    v(s.fin_force_cmd_n,
      {.name = "fin_force_cmd_n", .description = "Fin force commanded", .unit = "N"});
    v(s.fin_force_n, {.name = "fin_force_n", .description = "Fin force", .unit = "N"});
    v(s.fin_angle_rad,
      {.name = "fin_angle_rad", .description = "Fin angle (fin force / K_fin(U))", .unit = "rad"});
    v(s.w_rudder_rad,
      {.name = "w_rudder_rad", .description = "Wave disturbance, rudder channel", .unit = "rad"});
    v(s.w_fin_n, {.name = "w_fin_n", .description = "Wave disturbance, fin channel", .unit = "N"});
    v(s.s1, {.name = "s1", .description = "Roll sliding variable s1 of the VSC law"});
    v(s.s2, {.name = "s2", .description = "Yaw sliding variable s2 of the VSC law"});
    v(s.eta, {.name = "eta", .description = "Zero-dynamics variable eta = alpha v + beta p + r"});
    v(s.phi_shadow_rad, {.name = "phi_shadow_rad",
                         .description = "Roll of the uncontrolled shadow plant",
                         .unit = "rad"});
    v(s.rsr_roll_pct, {.name = "rsr_roll_pct",
                       .description = "Roll reduction over the metrics window",
                       .unit = "%"});
    v(s.rsr_roll_rate_pct, {.name = "rsr_roll_rate_pct",
                            .description = "Roll-rate reduction over the metrics window",
                            .unit = "%"});
    v(s.rot_rad_s, {.name = "rot_rad_s",
                    .description = "Rate of turn psi_dot (r cos(phi) in the paper variant, r in "
                                   "mss), positive to starboard",
                    .unit = "rad/s"});
    v(s.u_mps, {.name = "u_mps",
                .description = "Forward speed U through the water (speed_mps)",
                .unit = "m/s"});
    v(s.lat_rad, {.name = "lat_rad",
                  .description = "Latitude (WGS84), dead-reckoned, positive north",
                  .unit = "rad"});
    v(s.lon_rad, {.name = "lon_rad",
                  .description = "Longitude (WGS84), dead-reckoned, positive east, [-180, 180)",
                  .unit = "rad"});
    v(s.cog_rad, {.name = "cog_rad",
                  .description = "Course over ground, true, [0, 360) (no current: through the "
                                 "water, U and v)",
                  .unit = "rad"});
    v(s.sog_mps,
      {.name = "sog_mps", .description = "Speed over ground sqrt(U^2 + v^2)", .unit = "m/s"});
    v(s.nis, {.name = "nis",
              .description = "Normalised innovation squared of the estimator's last update "
                             "(measured twins; 0 on a simulated twin)"});
    v(s.sd_v_mps, {.name = "sd_v_mps",
                   .description = "Standard deviation of the sway estimate",
                   .unit = "m/s"});
    v(s.sd_p_rad_s, {.name = "sd_p_rad_s",
                     .description = "Standard deviation of the roll-rate estimate",
                     .unit = "rad/s"});
    v(s.sd_r_rad_s, {.name = "sd_r_rad_s",
                     .description = "Standard deviation of the yaw-rate estimate",
                     .unit = "rad/s"});
    v(s.sd_phi_rad, {.name = "sd_phi_rad",
                     .description = "Standard deviation of the roll estimate",
                     .unit = "rad"});
    v(s.sd_psi_rad, {.name = "sd_psi_rad",
                     .description = "Standard deviation of the heading estimate",
                     .unit = "rad"});
    v(s.phi_meas_rad, {.name = "phi_meas_rad",
                       .description = "Latest measured roll (null: never measured, simulated)",
                       .unit = "rad"});
    v(s.psi_meas_rad, {.name = "psi_meas_rad",
                       .description = "Latest measured heading (null: never measured, simulated)",
                       .unit = "rad"});
    v(s.advised_delta_rad, {.name = "advised_delta_rad",
                            .description = "Rudder angle the controller advises (a simulated "
                                           "twin: its command)",
                            .unit = "rad"});
    v(s.advised_fin_force_n, {.name = "advised_fin_force_n",
                              .description = "Fin force the controller advises (a simulated "
                                             "twin: its command)",
                              .unit = "N"});
    v(s.nis_dof,
      {.name = "nis_dof", .description = "Degrees of freedom of nis (channels in the update)"});
    v(s.tracking, {.name = "tracking",
                   .description = "Estimator status: none (simulated), converging, tracking, "
                                  "degraded, stale",
                   .enum_names = kTrackingStatusNames});
    v(s.status, {.name = "status", .description = "Twin status", .enum_names = kTwinStatusNames});
  }
};

struct MetricsReport {
  MetricsBlock since_reset;
  MetricsBlock window;
};

// Bumpless transfer: after a controller change the command slews from the actuators' actual
// position toward the new law's output at the actuator rate limits.
struct BumplessState {
  bool active = false;
  Vec2 last_command = Vec2::Zero();

  template <class Self, class V>
  static void Visit(Self& s, V&& v) {
    v(s.active, {.name = "active"});
    v(s.last_command, {.name = "last_command", .description = "[rad, N]"});
  }
};

// Everything that changes while a twin runs. Copy it to snapshot, fork or replay. Visit names
// every member (core/fields.h) for the snapshot codec; the engine and the metrics tracker are
// leaves the codec stores by their own means (the engine's words, the tracker's Contents).
struct TwinState {
  double t_s = 0.0;
  uint64_t tick = 0;  // control ticks since reset
  uint64_t seq = 0;   // telemetry frames emitted (continues across reset/restore)
  TwinVector x = TwinVector::Zero();
  Vec2 command = Vec2::Zero();  // u_c held over the current tick
  Vec2 noise = Vec2::Zero();    // n_k held over the current tick
  ControlOutput last_control;   // s1, s2 and the raw law output of the last tick
  BumplessState bumpless;
  std::mt19937_64 rng;
  MetricsTracker metrics;
  double wave_direction_rad = 0;  // absolute wave direction for kFollowsHeading
  // The heading the wave filter in force was derived from: kFollowsHeading derives it at the
  // start of every tick, so between ticks this is the heading one tick ago, not x's.
  double wave_filter_psi_rad = 0;
  TwinStatus status = TwinStatus::kRunning;
  std::string fault_reason;
  // Dead-reckoned (core/navigation.h). NaN until positioned: Twin sets it from the
  // configuration at reset, and at restore when the state file predates positions.
  GeoPosition position = {std::numeric_limits<double>::quiet_NaN(),
                          std::numeric_limits<double>::quiet_NaN()};
  // A measured twin (config.source = measured): the estimator's state, whose 11 states x[0..10]
  // mirror; the ship time of t_s = 0 and of the last applied item (NaN before the first); the
  // latest value of each measured channel; the controller's advice held as the servo command.
  // The estimator's ~2 KB and the latest values are on the heap once a measured twin writes
  // them: a simulated twin reads the defaults (docs/performance.md, memory per twin).
  LazyBox<EstimatorState> estimator;
  double time_origin_s = kAbsent;
  double last_ship_t_s = kAbsent;
  LazyBox<Measurement> last;
  Vec2 advice = Vec2::Zero();

  template <class Self, class V>
  static void Visit(Self& s, V&& v) {
    v(s.t_s, {.name = "t_s", .unit = "s"});
    v(s.tick, {.name = "tick", .description = "control ticks since reset"});
    v(s.seq, {.name = "seq", .description = "telemetry frames emitted"});
    v(s.x, {.name = "x", .description = "the 16 states, named by kTwinStateNames"});
    v(s.command, {.name = "command", .description = "u_c held over the tick [rad, N]"});
    v(s.noise, {.name = "noise", .description = "n_k held over the tick"});
    v.Group({.name = "last_control", .description = "the last tick's law output"}, [&](auto& g) {
      g(s.last_control.u, {.name = "u", .description = "[rad, N]"});
      g(s.last_control.s1, {.name = "s1"});
      g(s.last_control.s2, {.name = "s2"});
    });
    v(s.bumpless, {.name = "bumpless"});
    v(s.rng, {.name = "rng", .description = "mt19937_64, the words of its text form"});
    v(s.metrics, {.name = "metrics"});
    v(s.wave_direction_rad, {.name = "wave_direction_rad", .unit = "rad"});
    v(s.wave_filter_psi_rad, {.name = "wave_filter_psi_rad", .unit = "rad"});
    v(s.status, {.name = "status", .enum_names = kTwinStatusNames});
    v(s.fault_reason, {.name = "fault_reason"});
    v(s.position, {.name = "position", .added_later = true});
    v(s.estimator, {.name = "estimator", .added_later = true});
    v(s.time_origin_s, {.name = "time_origin_s",
                        .description = "ship time of t_s = 0 (NaN before the first item)",
                        .unit = "s",
                        .added_later = true});
    v(s.last_ship_t_s, {.name = "last_ship_t_s",
                        .description = "ship time of the last applied item",
                        .unit = "s",
                        .added_later = true});
    v(s.last, {.name = "last",
               .description = "the latest value of each measured channel",
               .added_later = true});
    v(s.advice, {.name = "advice", .description = "[rad, N]", .added_later = true});
  }
};

struct StepResult {
  bool advanced = false;       // a tick was taken (false when paused or faulted)
  bool telemetry_due = false;  // a telemetry frame (new seq) is due at the new time
  bool faulted = false;        // the twin faulted during this tick
  // The tick's metrics sample (when advanced): what the twin's own tracker added, so a caller
  // can gather statistics over an interval of its choosing (polar cells, forecast horizons).
  MetricsSample sample{};
};

// What Twin::Measure did with one item. `applied`: the item entered the estimator (false when
// rejected, and when the twin is not a running measured twin).
struct MeasureResult {
  MeasureReject reject = MeasureReject::kNone;
  UpdateReport report;
  bool telemetry_due = false;  // a telemetry frame (new seq) is due at the new time
  bool applied = false;
};

// A measured twin's nominal model follows the measured speed, clamped to the model's range, and
// is rebuilt when it moves by more than kSpeedRebuildMps.
inline constexpr double kMeasuredSpeedMinMps = 3.0;
inline constexpr double kMeasuredSpeedMaxMps = 10.0;
inline constexpr double kSpeedRebuildMps = 0.05;

class Twin {
 public:
  explicit Twin(const TwinConfig& config);
  // Restores a snapshot taken with state(); config is the effective configuration at that time.
  static Twin FromState(const TwinConfig& config, const TwinState& state);

  Twin(const Twin& other);
  Twin& operator=(const Twin& other);
  Twin(Twin&&) noexcept;
  Twin& operator=(Twin&&) noexcept;
  ~Twin();

  // One control tick of a simulated twin. A measured twin does not advance on the clock:
  // {advanced = false, telemetry_due = false}.
  StepResult Step();
  // A hint only (no effect on results): asks the CPU to bring the memory Step() reads first
  // into the cache (the hull model, the closed loop, the state's head, the metrics totals, ~2 KB).
  // A host stepping many twins in turn calls it for the next one while stepping this one, so
  // that one twin's cache misses overlap another's arithmetic.
  void PrefetchForStep() const;

  // A measured twin (config.source = measured; docs/physics.md "Measured twins").
  bool measured() const { return config_.source == TwinSource::kMeasured; }
  // Applies one item (m.t_s is the ship's time; the first applied item sets the origin). An
  // item not later than the last applied one is rejected (equal: duplicate, earlier:
  // out_of_order) and changes nothing. Only a running measured twin applies items.
  MeasureResult Measure(const Measurement& m);
  // Set by the owner from its clock when no item arrived for sensors.stale_after_s; the next
  // applied item (or SetStale(false)) clears it.
  void SetStale(bool stale);
  void SetSensors(const SensorConfig& sensors);  // runtime change of config.sensors
  // A simulated twin continuing from the estimate: source simulated, no sensors or feed,
  // x[0..10] = the estimate, the shadow = the plant, t_s / seq / position / metrics continue,
  // the wave noise from `seed`; the controller takes over bumplessly from the actuators.
  Twin ForkSimulated(uint64_t seed) const;
  // The same from another estimated state (an ensemble member's draw from the posterior,
  // core/ensemble.h): x[0..10] = start, the shadow = its plant.
  Twin ForkSimulated(uint64_t seed, const EstVector& start) const;
  // With the sea estimated (config.sea_estimation), a fork's sea is the estimate's: `theta`
  // (the estimate's mean, or a member's draw) as the custom Hs and T1 of core::InvertSea's
  // chosen branch, whose calibrated wave filter has theta's omega0 and K_w,fin; with the roll
  // mode estimated, its scales as the plant's vessel_scale (within [0.5, 2]). Without sea
  // estimation the configured sea.
  Twin ForkSimulated(uint64_t seed, const EstVector& start, const SeaVector& theta) const;
  // Ship time of t_s = 0 (NaN before the first item, and on a simulated twin).
  double time_origin_s() const { return state_.time_origin_s; }
  // The estimator's model for the twin's current configuration (nominal model, limits, the
  // configured sea's wave filter, sensors); it points into this twin.
  EstimatorModel estimator_model() const;

  // Events, applied between ticks. Each updates the effective configuration.
  void SetHeadingSetpoint(double psi_d_rad);
  void SetSea(const SeaConfig& sea);
  void SetController(const ControllerConfig& controller);  // bumpless
  void SetSpeed(double speed_mps);
  // Restarts the wave-noise generator from `seed` (config.seed becomes it): from the next tick
  // the waves are that seed's realisation; the state, the wave filters' states included, is kept.
  void Reseed(uint64_t seed);
  void SetTelemetryHz(double hz);
  void SetTimeScale(double time_scale);
  void SetPaused(bool paused);  // no effect on a faulted twin
  // t = 0, the initial state and the same seed; metrics and fault cleared; seq keeps counting.
  void Reset();
  // Marks the twin faulted (used by the owner for faults it detects, and by test injectors).
  void Fault(const std::string& reason);

  const TwinConfig& config() const { return config_; }
  const TwinState& state() const { return state_; }
  // The controller's (nominal) model; plant_model() is the hull the twin integrates, the
  // nominal one unless config.vessel_scale sets a mismatch.
  const ShipModel& model() const { return model_; }
  const ShipModel& plant_model() const { return *system_.model; }
  const ZeroDynamics& zero_dynamics() const { return zero_dynamics_; }
  const WaveFilterParams& wave_filter() const { return system_.waves; }
  double control_period_s() const { return 1.0 / config_.control_hz; }
  // Control ticks per telemetry frame (control_hz / telemetry_hz).
  uint64_t telemetry_stride() const { return telemetry_stride_; }

  TelemetrySample Telemetry() const;
  MetricsReport Metrics() const;

 private:
  void Rebuild();  // model, limits, wave filter from config_ and the current state
  // The wave filter for the current heading (recorded in wave_filter_psi_rad).
  void UpdateWaveFilter();
  // The wave filter for the heading wave_filter_psi_rad.
  void DeriveWaveFilter();
  void InitState();
  void ApplyControl();

  TwinConfig config_;
  ShipModel model_;
  // The scaled hull (model mismatch), when not nominal; on the heap, so that a nominal twin
  // does not carry the empty 0.8 KB.
  std::unique_ptr<ShipModel> plant_model_;
  ZeroDynamics zero_dynamics_;
  ClosedLoopSystem system_;
  uint64_t telemetry_stride_ = 5;
  int rk4_steps_ = 1;
  TwinState state_;
  std::unique_ptr<CvodeIntegrator> cvode_;  // created on first use; never copied
  // The ground velocity at the end of the last tick and what it was computed from (not state:
  // Step() recomputes it whenever the inputs differ).
  struct GroundCache {
    bool valid = false;
    double u_mps = 0, v_mps = 0, psi_rad = 0;
    Vec2 velocity = Vec2::Zero();
  };
  GroundCache ground_cache_;
};

const char* ToString(TwinStatus status);

}  // namespace shiptwin::core
