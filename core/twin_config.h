// A twin's configuration in SI units (the wire form with degrees lives in api/). Every field has
// the API default; ranges are validated at the API edge (api/config_schema, the defaults too).
#pragma once

#include <cstdint>

#include "core/controllers.h"
#include "core/types.h"
#include "core/vessel_params.h"

namespace shiptwin::core {

enum class EncounterMode {
  kFixed,           // the paper: the encounter angle stays as set
  kFollowsHeading,  // angle = wave direction - psi, updated every tick
};

struct SeaConfig {
  int sea_state = 5;    // preset 0-6 (0 = calm)
  bool custom = false;  // hs_m / t1_s given explicitly (override the preset)
  double hs_m = 2.5;    // used only when custom
  double t1_s = 7.5;    // used only when custom
  double encounter_angle_rad = 135.0 * kDegToRad;  // [0, pi]; 0 following, pi head seas
  EncounterMode encounter_mode = EncounterMode::kFixed;
};

struct ActuatorConfig {
  double rudder_max_rad = 40.0 * kDegToRad;
  double rudder_rate_rad_s = 20.0 * kDegToRad;
  double fin_max_rad = 28.8 * kDegToRad;     // fin force limit = K_fin(U) * fin_max
  double fin_rate_rad_s = 23.0 * kDegToRad;  // fin force rate limit = K_fin(U) * fin_rate
  double time_constant_s = 0.1;
};

struct InitialState {
  double v_mps = 0.0;
  double p_rad_s = 0.0;
  double r_rad_s = 0.0;
  double phi_rad = 0.0;
  double psi_rad = 0.0;
};

enum class IntegratorKind { kRk4, kCvode };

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
};

}  // namespace shiptwin::core
