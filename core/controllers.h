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

#include <string_view>

#include "core/fields.h"
#include "core/ship_model.h"
#include "core/types.h"

namespace shiptwin::core {

enum class ControllerMode { kVsc, kBaseline, kOff };
inline constexpr std::string_view kControllerModeNames[] = {"vsc", "baseline", "off"};

struct VscGains {  // docs/model.md §4 tuned defaults
  double lambda_roll_per_s = 1.5;
  double k_roll_rad_s2 = 0.2;
  double eps_roll_s_per_rad = 20.0;
  double lambda_yaw_per_s = 0.1;
  double k_yaw_rad_s2 = 0.003;
  double eps_yaw_s_per_rad = 20.0;

  template <class Self, class V>
  static void Visit(Self& s, V&& v) {
    auto gain = [&](auto& member, std::string_view name, std::string_view description,
                    std::string_view unit) {
      v(member, {.name = name,
                 .description = description,
                 .unit = unit,
                 .min = 0,
                 .min_open = true,
                 .runtime = true});
    };
    gain(s.lambda_roll_per_s, "lambda_roll_per_s", "Roll sliding-surface slope lambda_1", "1/s");
    gain(s.k_roll_rad_s2, "k_roll_rad_s2", "Roll switching gain k_1", "rad/s^2");
    gain(s.eps_roll_s_per_rad, "eps_roll_s_per_rad",
         "Roll boundary-layer sharpness epsilon_1 (tanh)", "s/rad");
    gain(s.lambda_yaw_per_s, "lambda_yaw_per_s", "Yaw sliding-surface slope lambda_2", "1/s");
    gain(s.k_yaw_rad_s2, "k_yaw_rad_s2", "Yaw switching gain k_2", "rad/s^2");
    gain(s.eps_yaw_s_per_rad, "eps_yaw_s_per_rad", "Yaw boundary-layer sharpness epsilon_2 (tanh)",
         "s/rad");
  }
};

struct BaselineGains {           // docs/model.md §7
  double k_psi = 1.0;            // rad rudder per rad heading error
  double k_r_s = 4.0;            // rad rudder per rad/s yaw rate
  double k_phi_n_per_rad = 2e5;  // N fin force per rad roll
  double k_p_n_s_per_rad = 5e5;  // N fin force per rad/s roll rate

  template <class Self, class V>
  static void Visit(Self& s, V&& v) {
    auto gain = [&](auto& member, std::string_view name, std::string_view description,
                    std::string_view unit) {
      v(member,
        {.name = name, .description = description, .unit = unit, .min = 0, .runtime = true});
    };
    gain(s.k_psi, "k_psi", "Rudder per heading error", "rad/rad");
    gain(s.k_r_s, "k_r_s", "Rudder per yaw rate", "s");
    gain(s.k_phi_n_per_rad, "k_phi_n_per_rad", "Fin force per roll angle", "N/rad");
    gain(s.k_p_n_s_per_rad, "k_p_n_s_per_rad", "Fin force per roll rate", "N s/rad");
  }
};

struct ControllerConfig {
  ControllerMode mode = ControllerMode::kVsc;
  VscGains vsc;
  BaselineGains baseline;

  template <class Self, class V>
  static void Visit(Self& s, V&& v) {
    v(s.mode, {.name = "mode",
               .description = "vsc: the paper's MIMO sliding-mode controller; baseline: PD "
                              "autopilot + PD fin roll damping; off: actuators commanded to zero",
               .runtime = true,
               .enum_names = kControllerModeNames});
    v(s.vsc,
      {.name = "vsc", .description = "VSC gains (docs/model.md section 4)", .runtime = true});
    v(s.baseline, {.name = "baseline",
                   .description = "Baseline PD gains (docs/model.md section 7)",
                   .runtime = true});
  }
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
