// A twin's configuration in SI units, with its field declarations (core/fields.h): the member
// initialisers are the defaults, the Visit lists give ranges, units and descriptions. The wire
// form (degrees, the identity, the cross-field rules) is derived in api/.
#pragma once

#include <cstdint>
#include <string>
#include <string_view>

#include "core/controllers.h"
#include "core/fields.h"
#include "core/navigation.h"
#include "core/types.h"
#include "core/vessel_params.h"

namespace shiptwin::core {

enum class EncounterMode {
  kFixed,           // the paper: the encounter angle stays as set
  kFollowsHeading,  // angle = wave direction - psi, updated every tick
};
inline constexpr std::string_view kEncounterModeNames[] = {"fixed", "follows_heading"};
enum class WaveModel { kFilteredNoise };
inline constexpr std::string_view kWaveModelNames[] = {"filtered_noise"};
inline constexpr std::string_view kModelVariantNames[] = {"paper", "mss"};

struct SeaConfig {
  int sea_state = 5;                      // preset 0-6 (0 = calm)
  bool custom = false;                    // hs_m / t1_s given explicitly (override the preset)
  double hs_m = 2.5;                      // used only when custom
  double t1_s = 7.5;                      // used only when custom
  double encounter_angle_rad = Deg(135);  // [0, pi]; 0 following, pi head seas
  EncounterMode encounter_mode = EncounterMode::kFixed;
  WaveModel model = WaveModel::kFilteredNoise;

  template <class Self, class V>
  static void Visit(Self& s, V&& v) {
    v(s.sea_state, {.name = "sea_state",
                    .description = "Sea-state preset, 0 calm (no waves) to 6; each preset's Hs "
                                   "and T1: GET /api/v1/sea-states",
                    .min = 0,
                    .max = 6,
                    .runtime = true});
    v(s.hs_m,
      {.name = "hs_m",
       .description = "Significant wave height; with t1_s (both or neither) overrides the preset",
       .unit = "m",
       .min = 0,
       .max = 14,
       .min_open = true,
       .runtime = true,
       .default_note = "the preset's"},
      s.custom);
    v(s.t1_s,
      {.name = "t1_s",
       .description = "Mean wave period T1; with hs_m (both or neither) overrides the preset",
       .unit = "s",
       .min = 2,
       .max = 20,
       .runtime = true,
       .default_note = "the preset's"},
      s.custom);
    v(s.encounter_angle_rad,
      {.name = "encounter_angle_rad",
       .description = "Encounter angle chi between the heading and the wave direction: 0 "
                      "following seas, 180 head seas",
       .unit = "rad",
       .min = 0,
       .max = Deg(180),
       .runtime = true});
    v(s.encounter_mode, {.name = "encounter_mode",
                         .description = "fixed: the angle stays as set (the paper); "
                                        "follows_heading: angle = wave direction - psi",
                         .runtime = true,
                         .enum_names = kEncounterModeNames});
    v(s.model, {.name = "model",
                .description = "Wave disturbance model (v1 accepts only filtered_noise)",
                .enum_names = kWaveModelNames});
  }
};

struct ActuatorConfig {
  double rudder_max_rad = Deg(40);
  double rudder_rate_rad_s = Deg(20);
  double fin_max_rad = Deg(28.8);     // fin force limit = K_fin(U) * fin_max
  double fin_rate_rad_s = Deg(23.0);  // fin force rate limit = K_fin(U) * fin_rate
  double time_constant_s = 0.1;       // the rudder's, and the fins' unless fin_time_constant_s
  bool fin_time_constant_given = false;
  double fin_time_constant_s = 0.1;  // used only when given

  template <class Self, class V>
  static void Visit(Self& s, V&& v) {
    v(s.rudder_max_rad, {.name = "rudder_max_rad",
                         .description = "Rudder angle limit",
                         .unit = "rad",
                         .min = 0,
                         .max = Deg(45),
                         .min_open = true});
    v(s.rudder_rate_rad_s, {.name = "rudder_rate_rad_s",
                            .description = "Rudder rate limit",
                            .unit = "rad/s",
                            .min = 0,
                            .max = Deg(30),
                            .min_open = true});
    v(s.fin_max_rad, {.name = "fin_max_rad",
                      .description = "Fin angle limit (force limit = K_fin(U) x fin_max)",
                      .unit = "rad",
                      .min = 0,
                      .max = Deg(35),
                      .min_open = true});
    v(s.fin_rate_rad_s, {.name = "fin_rate_rad_s",
                         .description = "Fin rate limit (force rate limit = K_fin(U) x fin_rate)",
                         .unit = "rad/s",
                         .min = 0,
                         .max = Deg(30),
                         .min_open = true});
    v(s.time_constant_s,
      {.name = "time_constant_s",
       .description = "Rudder servo time constant (and the fins', unless fin_time_constant_s)",
       .unit = "s",
       .min = 0.01,
       .max = 1});
    v(s.fin_time_constant_s,
      {.name = "fin_time_constant_s",
       .description = "Fin servo time constant",
       .unit = "s",
       .min = 0.01,
       .max = 1,
       .default_note = "time_constant_s"},
      s.fin_time_constant_given);
  }
};

struct InitialState {
  double v_mps = 0.0;
  double p_rad_s = 0.0;
  double r_rad_s = 0.0;
  double phi_rad = 0.0;
  double psi_rad = 0.0;

  template <class Self, class V>
  static void Visit(Self& s, V&& v) {
    v(s.v_mps, {.name = "v_mps", .description = "Sway velocity v (finite)", .unit = "m/s"});
    v(s.p_rad_s, {.name = "p_rad_s", .description = "Roll rate p (finite)", .unit = "rad/s"});
    v(s.r_rad_s, {.name = "r_rad_s", .description = "Yaw rate r (finite)", .unit = "rad/s"});
    v(s.phi_rad, {.name = "phi_rad",
                  .description = "Roll angle phi",
                  .unit = "rad",
                  .min = Deg(-60),
                  .max = Deg(60),
                  .min_open = true,
                  .max_open = true});
    v(s.psi_rad, {.name = "psi_rad", .description = "Heading psi (finite)", .unit = "rad"});
  }
};

// Where a twin's motion comes from: its own waves (simulated) or a ship's measurements
// (measured: core/estimator.h; docs/estimator.md).
enum class TwinSource { kSimulated, kMeasured };
inline constexpr std::string_view kTwinSourceNames[] = {"simulated", "measured"};

// A measured twin's sensors: the noise of each channel (1 sigma, white), the outlier gate and
// the timing rules. Only a measured twin has them.
struct SensorConfig {
  double phi_sigma_rad = Deg(0.05);
  double p_sigma_rad_s = Deg(0.05);
  double r_sigma_rad_s = Deg(0.05);
  double psi_sigma_rad = Deg(0.1);
  double delta_sigma_rad = Deg(0.1);
  double fin_angle_sigma_rad = Deg(0.1);
  double fin_force_sigma_n = 2000.0;
  double speed_sigma_mps = 0.05;
  // A channel whose innovation exceeds gate_sigma of its predicted standard deviation is an
  // outlier: left out of the update and counted.
  double gate_sigma = 5.0;
  // No measurement for this long (on the server's clock) makes the tracking status `stale`.
  double stale_after_s = 2.0;
  // NMEA 0183 lines carry no sample time: each is stamped with its arrival time minus this.
  double nmea_latency_s = 0.0;

  template <class Self, class V>
  static void Visit(Self& s, V&& v) {
    auto sigma = [&](auto& member, std::string_view name, std::string_view description,
                     std::string_view unit, double max) {
      v(member, {.name = name,
                 .description = description,
                 .unit = unit,
                 .min = 0,
                 .max = max,
                 .min_open = true,
                 .runtime = true});
    };
    sigma(s.phi_sigma_rad, "phi_sigma_rad", "Roll angle sensor noise (1 sigma)", "rad", Deg(10));
    sigma(s.p_sigma_rad_s, "p_sigma_rad_s", "Roll rate gyro noise (1 sigma)", "rad/s", Deg(10));
    sigma(s.r_sigma_rad_s, "r_sigma_rad_s", "Yaw rate gyro noise (1 sigma)", "rad/s", Deg(10));
    sigma(s.psi_sigma_rad, "psi_sigma_rad", "Heading sensor noise (1 sigma)", "rad", Deg(10));
    sigma(s.delta_sigma_rad, "delta_sigma_rad", "Rudder angle sensor noise (1 sigma)", "rad",
          Deg(10));
    sigma(s.fin_angle_sigma_rad, "fin_angle_sigma_rad", "Fin angle sensor noise (1 sigma)", "rad",
          Deg(10));
    sigma(s.fin_force_sigma_n, "fin_force_sigma_n", "Fin force sensor noise (1 sigma)", "N", 1e6);
    sigma(s.speed_sigma_mps, "speed_sigma_mps", "Speed log noise (1 sigma)", "m/s", 5);
    v(s.gate_sigma, {.name = "gate_sigma",
                     .description = "Outlier gate: a channel whose innovation exceeds this many "
                                    "predicted standard deviations is left out and counted",
                     .min = 2,
                     .max = 100,
                     .runtime = true});
    v(s.stale_after_s, {.name = "stale_after_s",
                        .description = "No measurement for this long (server clock) makes the "
                                       "tracking status stale",
                        .unit = "s",
                        .min = 0.1,
                        .max = 3600,
                        .runtime = true});
    v(s.nmea_latency_s, {.name = "nmea_latency_s",
                         .description = "NMEA 0183 lines are stamped with their arrival time "
                                        "minus this latency",
                         .unit = "s",
                         .min = 0,
                         .max = 10,
                         .runtime = true});
  }
};

// Model mismatch for experiments: factors on hydrodynamic coefficients of a simulated twin's
// plant. The controller (and a measured twin's estimator) keeps the nominal model, as a real
// controller does not know the true ship. docs/physics.md "Model mismatch" lists the
// coefficients each factor multiplies.
struct VesselScale {
  double roll_damping = 1.0;       // K_p, K_|p|p, K_up
  double roll_restoring = 1.0;     // GM (rho g GM V) and K_phiphiphi
  double roll_inertia = 1.0;       // I_x
  double fin_effectiveness = 1.0;  // fin lift slope
  double rudder_lift = 1.0;        // rudder dCL/dalpha
  double yaw_damping = 1.0;        // N_ur, N_|r|r

  template <class Self, class V>
  static void Visit(Self& s, V&& v) {
    auto factor = [&](auto& member, std::string_view name, std::string_view description) {
      v(member, {.name = name, .description = description, .min = 0.5, .max = 2.0});
    };
    factor(s.roll_damping, "roll_damping", "Factor on the roll damping K_p, K_|p|p, K_up");
    factor(s.roll_restoring, "roll_restoring", "Factor on the roll restoring GM, K_phiphiphi");
    factor(s.roll_inertia, "roll_inertia", "Factor on the roll inertia I_x");
    factor(s.fin_effectiveness, "fin_effectiveness", "Factor on the fins' lift slope");
    factor(s.rudder_lift, "rudder_lift", "Factor on the rudder's lift slope dCL/dalpha");
    factor(s.yaw_damping, "yaw_damping", "Factor on the yaw damping N_ur, N_|r|r");
  }
};

// A measured twin's sea estimation (core/estimator.h SeaTuning, docs/estimator.md "The sea"):
// the wave filter's centre frequency and both channel gains estimated with the state, the
// configured sea being their prior; roll_mode adds the roll restoring and damping scales.
struct SeaEstimationConfig {
  bool enabled = true;
  bool roll_mode = false;

  template <class Self, class V>
  static void Visit(Self& s, V&& v) {
    v(s.enabled, {.name = "enabled",
                  .description = "Estimate the sea (omega0, K_w,fin, K_w,rud) with the state; "
                                 "the configured sea is the prior"});
    v(s.roll_mode, {.name = "roll_mode",
                    .description = "Also estimate the roll mode's restoring and damping scales "
                                   "(mean-reverting to the nominal model; docs/estimator.md says "
                                   "why this is off by default)"});
  }
};

enum class IntegratorKind { kRk4, kCvode };
inline constexpr std::string_view kIntegratorNames[] = {"rk4", "cvode"};

struct IntegratorOptions {
  double rk4_max_step_s = 0.02;  // whole RK4 steps of at most this inside each control tick
  double cvode_rtol = 1e-8;      // CVODE BDF/Newton, dense direct solver
  double cvode_atol = 1e-10;
};

struct TwinConfig {
  double speed_mps = 7.0;  // [3, 10]
  VesselParams vessel;     // includes the model variant
  SeaConfig sea;
  double heading_setpoint_rad = 0.0;  // psi_d
  ControllerConfig controller;
  ActuatorConfig actuators;
  IntegratorKind integrator = IntegratorKind::kRk4;
  IntegratorOptions integrator_options;
  double control_hz = 50.0;    // [10, 100]
  double telemetry_hz = 10.0;  // divides control_hz
  double time_scale = 1.0;     // used by the scheduler, not by the physics
  uint64_t seed = 0;
  InitialState initial_state;
  double metrics_window_s = 60.0;  // simulated seconds of the sliding metrics window
  // Open water in the Tyrrhenian Sea, about 100 km off the Italian coast (40.5 N, 12.5 E).
  GeoPosition position = {Deg(40.5), Deg(12.5)};
  TwinSource source = TwinSource::kSimulated;
  SensorConfig sensors;  // measured twins only
  // Measured twins only: the id of a twin on this server to follow ("": fed by the API).
  std::string feed_from;
  SeaEstimationConfig sea_estimation;  // measured twins only
  VesselScale vessel_scale;            // simulated twins only: the plant's mismatch factors

  // The wire form's order. Vessel coefficients and integrator options are the build's model
  // (only the variant is chosen), so they are not fields.
  template <class Self, class V>
  static void Visit(Self& s, V&& v) {
    v(s.speed_mps, {.name = "speed_mps",
                    .description = "Forward speed U (surge is frozen)",
                    .unit = "m/s",
                    .min = 3,
                    .max = 10,
                    .runtime = true});
    v(s.vessel.variant, {.name = "model_variant",
                         .description = "paper: psi_dot = r cos(phi), N_phi|uv| on phi|U v| (the "
                                        "paper); mss: MSS navalvessel.m",
                         .enum_names = kModelVariantNames});
    v(s.sea, {.name = "sea", .description = "Sea state and wave encounter", .runtime = true});
    v.Group({.name = "heading", .description = "Heading autopilot", .runtime = true}, [&](auto& g) {
      g(s.heading_setpoint_rad, {.name = "setpoint_rad",
                                 .description = "Heading setpoint psi_d",
                                 .unit = "rad",
                                 .min = Deg(-180),
                                 .max = Deg(180),
                                 .max_open = true,
                                 .runtime = true});
    });
    v(s.controller,
      {.name = "controller", .description = "Fins-rudder controller", .runtime = true});
    v(s.actuators, {.name = "actuators",
                    .description = "Rudder and fin machinery (rate-limited first-order servos)"});
    v(s.integrator, {.name = "integrator",
                     .description = "rk4: fixed-step RK4 (default); cvode: SUNDIALS CVODE BDF",
                     .enum_names = kIntegratorNames});
    v(s.control_hz, {.name = "control_hz",
                     .description = "Control rate (zero-order hold period 1/control_hz)",
                     .unit = "Hz",
                     .min = 10,
                     .max = 100});
    v(s.telemetry_hz, {.name = "telemetry_hz",
                       .description = "Telemetry frame rate; at most control_hz and dividing it",
                       .unit = "Hz",
                       .min = 1,
                       .max = 100,
                       .runtime = true});
    v(s.time_scale, {.name = "time_scale",
                     .description = "Simulated seconds per wall-clock second (from 0.001: at the "
                                    "slowest, one 10 Hz tick every 100 s of wall time)",
                     .min = 0.001,
                     .max = 100,
                     .runtime = true});
    v(s.seed, {.name = "seed",
               .description = "Seed of the twin's mt19937_64 wave-noise generator",
               .min = 0,
               .max = 9007199254740991.0,
               .default_note = "drawn by the server, echoed back"});
    v(s.metrics_window_s, {.name = "metrics_window_s",
                           .description = "Length of the sliding metrics window (simulated time)",
                           .unit = "s",
                           .min = 10,
                           .max = 3600});
    v(s.initial_state,
      {.name = "initial_state", .description = "Initial plant state (after reset too)"});
    v(s.position, {.name = "position",
                   .description = "Start position (WGS84), dead-reckoned from there; a reset "
                                  "starts here again"});
    v(s.source, {.name = "source",
                 .description = "simulated: the twin makes its own waves; measured: it follows "
                                "a ship's measurements (POST .../measurements) with an estimator",
                 .enum_names = kTwinSourceNames});
    v(s.sensors, {.name = "sensors",
                  .description = "A measured twin's sensor noise, outlier gate and timing "
                                 "(measured twins only)",
                  .runtime = true});
    v(s.feed_from, {.name = "feed_from",
                    .description = "The id of a twin on this server whose motion, with the "
                                   "sensors' noise, feeds this measured twin (measured twins "
                                   "only; it must not be the twin itself)",
                    .default_note = "none: fed through the API"});
    v(s.sea_estimation, {.name = "sea_estimation",
                         .description = "A measured twin's estimate of the sea it meets and, "
                                        "optionally, of its roll mode (measured twins only)"});
    v.Group({.name = "vessel", .description = "The plant's hull (simulated twins only)"},
            [&](auto& g) {
              g(s.vessel_scale, {.name = "scale",
                                 .description = "Model mismatch: factors on the plant's "
                                                "hydrodynamic coefficients; the controller "
                                                "keeps the nominal model"});
            });
  }
};

}  // namespace shiptwin::core
