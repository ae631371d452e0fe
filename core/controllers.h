// Controllers (PX4's habit: plain functions of measurement, setpoint and parameters; no stored
// configuration, no hidden state).
//
// MIMO VSC of the paper (§4, eqs. 41-44; docs/model.md §4):
//   xi1 = [phi; psi~],  xi2 = [p; r cos phi],  s = xi2 + Lambda xi1
//   u = G^-1 ( -F - Lambda xi2 - K tanh(eps .* s) )
// with F = [f_p(x); cos phi f_r(x) - p r sin phi], G = [[g12, g22]; [g13 cos phi, g23 cos phi]]
// from the exact model (nominal = true, for reproduction).
//
// Baseline (docs/model.md §7): independent PD heading autopilot on the rudder and PD roll damping
// on the fins:  delta_c = k_psi psi~ + k_r r,   N_c = -k_phi phi - k_p p.
#pragma once

#include "core/ship_model.h"
#include "core/types.h"

namespace shiptwin::core {

enum class ControllerMode { kVsc, kBaseline, kOff };

struct VscGains {  // docs/model.md §4 tuned defaults
  double lambda_roll_per_s = 1.5;
  double k_roll_rad_s2 = 0.2;
  double eps_roll_s_per_rad = 20.0;
  double lambda_yaw_per_s = 0.1;
  double k_yaw_rad_s2 = 0.003;
  double eps_yaw_s_per_rad = 20.0;
};

struct BaselineGains {           // docs/model.md §7
  double k_psi = 1.0;            // rad rudder per rad heading error
  double k_r_s = 4.0;            // rad rudder per rad/s yaw rate
  double k_phi_n_per_rad = 2e5;  // N fin force per rad roll
  double k_p_n_s_per_rad = 5e5;  // N fin force per rad/s roll rate
};

struct ControllerConfig {
  ControllerMode mode = ControllerMode::kVsc;
  VscGains vsc;
  BaselineGains baseline;
};

struct ControlOutput {
  Vec2 u = Vec2::Zero();  // [delta_c (rad), N_c (N)]
  double s1 = 0.0;        // sliding variables (reported for every mode)
  double s2 = 0.0;
};

// Sliding variables s = xi2 + Lambda xi1 for state x and heading setpoint psi_d.
Vec2 SlidingVariables(const Vec5& x, double psi_d_rad, const VscGains& gains, ModelVariant variant);

ControlOutput VscControl(const ShipModel& model, const VscGains& gains, const Vec5& x,
                         double psi_d_rad);
ControlOutput BaselineControl(const BaselineGains& gains, const VscGains& sliding_gains,
                              const Vec5& x, double psi_d_rad, ModelVariant variant);
ControlOutput ComputeControl(const ShipModel& model, const ControllerConfig& config, const Vec5& x,
                             double psi_d_rad);

}  // namespace shiptwin::core
