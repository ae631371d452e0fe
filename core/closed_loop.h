// The ODE a twin integrates: plant, actuator machinery, the two wave filters and the shadow
// (uncontrolled) plant in one 16-state vector, so that the filters are integrated with the plant
// and the shadow sees exactly the same continuous wave signal.
//
//   X = [ x (5) | x_a = [delta, N_fins] (2) | z_rud (2) | z_fin (2) | x_shadow (5) ]
//   x_dot        = f(x) + g (x_a + w_H)           (ShipModel::Derivative)
//   x_a_dot      = sat_rate((u_c - x_a)/t_c)      (actuators.h)
//   z_dot        = [z2; -w0^2 z1 - 2 lambda w0 z2 + n],  w_H = K_w z2   (waves.h)
//   x_shadow_dot = f(x_s) + g w_H
// Inputs u_c (command) and n (noise) are held over the control tick (zero-order hold).
#pragma once

#include <string_view>

#include <Eigen/Core>

#include "core/actuators.h"
#include "core/ship_model.h"
#include "core/waves.h"

namespace shiptwin::core {

inline constexpr int kTwinStates = 16;
using TwinVector = Eigen::Matrix<double, kTwinStates, 1>;

inline constexpr int kPlant = 0;  // 5 states
inline constexpr int kActRudder = 5;
inline constexpr int kActFin = 6;
inline constexpr int kWaveRud = 7;  // z1, z2
inline constexpr int kWaveFin = 9;  // z1, z2
inline constexpr int kShadow = 11;  // 5 states
// The states' names, by index (snapshots store the vector by name). The wave filter states are
// z1 and z2 of docs/model.md §5 (w_H = K_w z2).
inline constexpr std::string_view kTwinStateNames[kTwinStates] = {
    "v_mps",          "p_rad_s",        "r_rad_s",        "phi_rad",
    "psi_rad",        "delta_rad",      "fin_force_n",    "wave_rudder_z1",
    "wave_rudder_z2", "wave_fin_z1",    "wave_fin_z2",    "shadow_v_mps",
    "shadow_p_rad_s", "shadow_r_rad_s", "shadow_phi_rad", "shadow_psi_rad"};

struct ClosedLoopSystem {
  const ShipModel* model = nullptr;
  ActuatorLimits rudder;
  ActuatorLimits fin;
  WaveFilterParams waves;
  Vec2 command = Vec2::Zero();  // held u_c
  Vec2 noise = Vec2::Zero();    // held n_k (already divided by sqrt(dt))
  // Model mismatch (docs/physics.md "Model mismatch"): `model` is the plant's hull, the hull
  // feels the actuator positions times actuator_gain and the wave input times wave_gain. A
  // plant whose rudder lift or fin lift slope differs from the controller's model takes the
  // same rudder angle (gain 1) but a fin force of K_fin,plant / K_fin,nominal times the
  // nominal force the fin angle was set for; the waves' rudder-channel input, an equivalent
  // nominal rudder angle, is gamma_nominal / gamma_plant of a plant rudder angle. Ones: the
  // nominal model.
  Vec2 actuator_gain = Vec2::Ones();
  Vec2 wave_gain = Vec2::Ones();

  TwinVector Derivative(const TwinVector& x) const;
  // Wave filter outputs w_H = [K_w,rud z2_rud, K_w,fin z2_fin].
  Vec2 WaveOutput(const TwinVector& x) const;
  // Clamp the actuator states to their magnitude limits (after each step).
  void ClampActuators(TwinVector& x) const;
};

}  // namespace shiptwin::core
