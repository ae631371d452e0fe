// The nonlinear 3-DOF sway-roll-yaw model (paper eqs. 2-15; docs/model.md §1-§2).
//
//   M3 [v_dot p_dot r_dot]^T = tau_hyd(x) + tau_coriolis(x) + T_cs (u + w_H)
//   phi_dot = p,   psi_dot = r cos(phi)   (kPaper)   |   psi_dot = r   (kMss)
//
// The model holds no state (Drake's habit): it is built from VesselParams and the forward speed U
// and computes derivatives from a state passed in. All speed-dependent constants (M3^-1, the
// control-surface columns, g = M3^-1 T_cs, actuator force limits) are computed once here.
#pragma once

#include "core/types.h"
#include "core/vessel_params.h"

namespace shiptwin::core {

struct VesselScale;  // core/twin_config.h

// The vessel with its hydrodynamic coefficients multiplied by the mismatch factors: roll damping
// (k_p, k_pp, k_up), roll restoring (gm_m, k_phiphiphi), roll inertia (ix_kg_m2), fin
// effectiveness (fin_lift_slope_n_per_rad_ref), rudder lift (rudder_dcl_dalpha_per_rad), yaw
// damping (n_ur, n_rr). docs/physics.md "Model mismatch". Factors of 1 return `params` exactly.
VesselParams ScaledVesselParams(const VesselParams& params, const VesselScale& scale);
// Whether every factor is exactly 1 (the plant is the nominal model).
bool IsNominalScale(const VesselScale& scale);

class ShipModel {
 public:
  ShipModel(const VesselParams& params, double speed_mps);

  const VesselParams& params() const { return params_; }
  double speed_mps() const { return speed_; }

  // x_dot for plant state x and the total input seen by the hull u_total = x_actuator + w_H.
  Vec5 Derivative(const Vec5& x, const Vec2& u_total) const;
  // psi_dot, the rate of turn of the heading: r cos(phi) in the paper's kinematics, r in MSS's.
  double HeadingRate(const Vec5& x) const;

  // f(x) of eq. 1 restricted to [v, p, r]: M3^-1 (tau_hyd + tau_coriolis) with u = w = 0.
  Vec3 DriftAccel(const Vec5& x) const;

  // g = M3^-1 T_cs (rows v, p, r; columns rudder [1/rad], fins [1/N]).
  const Mat32& InputGain() const { return g_; }
  const Mat3& MassMatrix() const { return m3_; }
  const Mat3& MassMatrixInverse() const { return m3_inv_; }
  // tau*_rud per rad and tau*_fins per N (columns of T_cs, rows Y, K, N).
  const Mat32& ControlColumns() const { return t_cs_; }

  // gamma_rud(U) = 0.5 rho A U^2 dCL/dalpha [N/rad] (docs/model.md §2.1; 2.345935e5 at 7 m/s).
  double RudderLiftPerRad() const { return gamma_rud_; }
  // Fin normal force per rad of fin angle at this speed: K_fin (U/U_ref)^2 (docs/model.md §2.2).
  double FinForcePerRad() const { return fin_k_; }
  // The roll moment's restoring part K_phiphiphi m g phi^3 - rho g GM V phi and damping part
  // (K_up |U| + K_p) p + K_pp p |p| [N m], as DriftAccel sums them: the parts a mismatch of
  // roll restoring and roll damping scales (ScaledVesselParams), which the estimator's roll-mode
  // corrections scale too (core/estimator.h).
  double RollRestoringMoment(double phi) const;
  double RollDampingMoment(double p) const;

 private:
  VesselParams params_;
  double speed_;
  double gamma_rud_;
  double fin_k_;
  Mat3 m3_;
  Mat3 m3_inv_;
  Mat32 t_cs_;
  Mat32 g_;
  // DriftAccel's leading speed-only factors, computed once per speed. Each is the left-most
  // part of its product as DriftAccel evaluated it left to right, so results are unchanged
  // bit for bit: e.g. (y_uv |U|) v is the same expression as y_uv * |U| * v.
  struct DriftFactors {
    double mass_kg;      // rho V
    double y_uv_au;      // Y_uv |U|
    double y_ur_u;       // Y_ur U
    double k_uv_au;      // K_uv |U|
    double k_ur_u;       // K_ur U
    double k_up_au;      // K_up |U|
    double k_phi3_mg;    // K_phiphiphi m g
    double k_restoring;  // rho g GM V
    double n_uv_au;      // N_uv |U|
    double n_ur_au;      // N_ur |U|
    double m_u;          // m U
    double m_zg_u;       // m z_G U
    double m_xg_u;       // m x_G U
  } drift_;
};

}  // namespace shiptwin::core
