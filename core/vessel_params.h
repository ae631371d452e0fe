// Vessel parameters of the 51.5 m naval vessel (docs/model.md §1-§2; [NV], [DEMO], [LIB], [P]).
// Plain data: every coefficient in SI, dimensional, as in MSS navalvessel.m. Speed-dependent
// quantities (rudder lift, fin force limits) are derived from these in ShipModel.
#pragma once

namespace shiptwin::core {

// `paper`: psi_dot = r cos(phi) and N_phi|uv| multiplies phi|U v| (the paper's eqs.).
// `mss`: exactly MSS navalvessel.m with surge frozen: psi_dot = r and N_phi|uv| multiplies phi|U
// phi|.
enum class ModelVariant { kPaper, kMss };

struct VesselParams {
  // --- Rigid body [NV] ---
  double rho_kg_m3 = 1014.0;  // hull water density [NV] const.rho_water
  double g_m_s2 = 9.81;
  double volume_m3 = 357.0;  // displacement; m = rho * volume = 361 998 kg
  double ix_kg_m2 = 2.3763e6;
  double iz_kg_m2 = 47.934e6;
  double gm_m = 1.10;    // metacentric height
  double x_g_m = -3.38;  // CG from the PMM origin
  double z_g_m = -1.06;  // -(VCG - D)
  double lcg_m = 20.41;  // rudder stock to CG (docs/model.md §2.1 default)
  double vcg_m = 3.36;

  // --- Added mass [NV] (M_A as in paper eq. 8) ---
  double y_vdot = -3.93e5, y_pdot = -2.96e5, y_rdot = -1.40e6;
  double k_vdot = 2.96e5, k_pdot = -7.74e5;
  double n_vdot = 5.38e5, n_rdot = -3.87e7;

  // --- Sway force [NV] ---
  double y_uv = -1.18e4, y_ur = 1.31e5, y_vv = -3.7e3, y_vr = -7.94e5, y_rv = -1.82e5;
  double y_phiuv = 1.08e4, y_phiur = 2.51e5, y_phiuu = -74.0;
  // --- Roll moment [NV] ---
  double k_uv = 9.26e3, k_ur = -1.02e5, k_vv = 2.93e4, k_vr = 6.21e5, k_rv = 1.42e5;
  double k_phiuv = -8.4e3, k_phiur = -1.96e5, k_phiuu = -1.18e3;
  double k_up = -1.55e4, k_pp = -4.16e5, k_p = -5.0e5;
  double k_phiphiphi = -0.325;  // times m*g: K_phiphiphi = -0.325 m g [NV]
  // --- Yaw moment [NV] ---
  double n_uv = -9.2e4, n_ur = -4.71e6, n_rr = -2.02e8, n_rv = -1.56e7;
  double n_vv = 0.0;  // N_v|v| = 0 in [NV] (D5); kept so the zero dynamics read it from here
  double n_phiuv = -2.14e5, n_phiur = -4.98e6, n_phiuu = -8.0e3;

  // --- Rudder [DEMO]/[LIB] (docs/model.md §2.1) ---
  double rudder_rho_kg_m3 = 1025.0;  // [DEMO] rudder block
  double rudder_area_m2 = 3.0;       // 2 x 1.5 m^2
  double rudder_dcl_dalpha_per_rad = 1.25 / (23.0 * 3.14159265358979323846 / 180.0);
  double rudder_roll_arm_m = 2.61;  // R_rud = VCG - span/2 [LIB]

  // --- Fins [ASSUMED]/[INFERRED] (docs/model.md §2.2) ---
  double fin_roll_arm_m = 4.0;                                  // R_fins
  double fin_yaw_arm_m = 2.0;                                   // F_CG (> 0 forward of CG)
  double fin_tilt_rad = 20.0 * 3.14159265358979323846 / 180.0;  // beta_tilt
  // dN/d(alpha) per fin at the reference speed: 1.5e5 N/s / (23 deg/s) [INFERRED]; scales with U^2.
  double fin_lift_slope_n_per_rad_ref = 1.5e5 / (23.0 * 3.14159265358979323846 / 180.0);
  double fin_reference_speed_mps = 7.0;

  ModelVariant variant = ModelVariant::kPaper;

  double MassKg() const { return rho_kg_m3 * volume_m3; }
};

}  // namespace shiptwin::core
