#include "core/ship_model.h"

#include <Eigen/LU>
#include <cmath>

#include "core/twin_config.h"

namespace shiptwin::core {

VesselParams ScaledVesselParams(const VesselParams& params, const VesselScale& scale) {
  VesselParams p = params;
  p.k_p *= scale.roll_damping;
  p.k_pp *= scale.roll_damping;
  p.k_up *= scale.roll_damping;
  p.gm_m *= scale.roll_restoring;
  p.k_phiphiphi *= scale.roll_restoring;
  p.ix_kg_m2 *= scale.roll_inertia;
  p.fin_lift_slope_n_per_rad_ref *= scale.fin_effectiveness;
  p.rudder_dcl_dalpha_per_rad *= scale.rudder_lift;
  p.n_ur *= scale.yaw_damping;
  p.n_rr *= scale.yaw_damping;
  return p;
}

bool IsNominalScale(const VesselScale& scale) {
  return scale.roll_damping == 1.0 && scale.roll_restoring == 1.0 && scale.roll_inertia == 1.0 &&
         scale.fin_effectiveness == 1.0 && scale.rudder_lift == 1.0 && scale.yaw_damping == 1.0;
}

ShipModel::ShipModel(const VesselParams& params, double speed_mps)
    : params_(params), speed_(speed_mps) {
  const VesselParams& h = params_;
  const double m = h.MassKg();
  // Total mass matrix, rows/cols (v, p, r): M_RB - M_A (paper eqs. 3, 8; [NV] rows 2-4 of M).
  m3_ << m - h.y_vdot, -m * h.z_g_m - h.y_pdot, m * h.x_g_m - h.y_rdot,  //
      -m * h.z_g_m - h.k_vdot, h.ix_kg_m2 - h.k_pdot, 0.0,               //
      m * h.x_g_m - h.n_vdot, 0.0, h.iz_kg_m2 - h.n_rdot;
  m3_inv_ = m3_.inverse();

  // Rudder lift gamma_rud = 0.5 rho A U^2 dCL/dalpha (paper eq. 10, [DEMO] rudder block).
  gamma_rud_ =
      0.5 * h.rudder_rho_kg_m3 * h.rudder_area_m2 * speed_ * speed_ * h.rudder_dcl_dalpha_per_rad;
  const double s = speed_ / h.fin_reference_speed_mps;
  fin_k_ = h.fin_lift_slope_n_per_rad_ref * s * s;

  // Control columns T_cs: rudder [1; -R_rud; -LCG] gamma (eq. 10), fins
  // [-sin(beta); 2 R_f; F_CG sin(beta)] per newton (eq. 11, paper sign).
  t_cs_.col(kRudder) << gamma_rud_, -h.rudder_roll_arm_m * gamma_rud_, -h.lcg_m * gamma_rud_;
  t_cs_.col(kFin) << -std::sin(h.fin_tilt_rad), 2.0 * h.fin_roll_arm_m,
      h.fin_yaw_arm_m * std::sin(h.fin_tilt_rad);
  g_ = m3_inv_ * t_cs_;

  const double u = speed_;
  const double au = std::abs(u);
  drift_.mass_kg = m;
  drift_.y_uv_au = h.y_uv * au;
  drift_.y_ur_u = h.y_ur * u;
  drift_.k_uv_au = h.k_uv * au;
  drift_.k_ur_u = h.k_ur * u;
  drift_.k_up_au = h.k_up * au;
  drift_.k_phi3_mg = h.k_phiphiphi * m * h.g_m_s2;
  drift_.k_restoring = h.rho_kg_m3 * h.g_m_s2 * h.gm_m * h.volume_m3;
  drift_.n_uv_au = h.n_uv * au;
  drift_.n_ur_au = h.n_ur * au;
  drift_.m_u = m * u;
  drift_.m_zg_u = m * h.z_g_m * u;
  drift_.m_xg_u = m * h.x_g_m * u;
}

Vec3 ShipModel::DriftAccel(const Vec5& x) const {
  const VesselParams& h = params_;
  const DriftFactors& c = drift_;
  const double u = speed_;
  const double v = x[kV], p = x[kP], r = x[kR], phi = x[kPhi];
  const double av = std::abs(v), ar = std::abs(r), ap = std::abs(p);

  // The products keep their original left-to-right order; only speed-only prefixes come from
  // drift_ (see ship_model.h).
  const double y = c.y_uv_au * v + c.y_ur_u * r + h.y_vv * v * av + h.y_vr * v * ar +
                   h.y_rv * r * av + h.y_phiuv * phi * std::abs(u * v) +
                   h.y_phiur * phi * std::abs(u * r) + h.y_phiuu * phi * u * u;
  const double k = c.k_uv_au * v + c.k_ur_u * r + h.k_vv * v * av + h.k_vr * v * ar +
                   h.k_rv * r * av + h.k_phiuv * phi * std::abs(u * v) +
                   h.k_phiur * phi * std::abs(u * r) + h.k_phiuu * phi * u * u + c.k_up_au * p +
                   h.k_pp * p * ap + h.k_p * p + c.k_phi3_mg * phi * phi * phi -
                   c.k_restoring * phi;
  // D1: the paper's N_phi|uv| multiplies phi|U v|; MSS navalvessel.m writes phi|U phi|.
  const double n_phi_uv_arg = h.variant == ModelVariant::kMss ? std::abs(u * phi) : std::abs(u * v);
  const double n = c.n_uv_au * v + c.n_ur_au * r + h.n_vv * v * av + h.n_rr * r * ar +
                   h.n_rv * r * av + h.n_phiuv * phi * n_phi_uv_arg + h.n_phiur * phi * u * ar +
                   h.n_phiuu * phi * u * std::abs(u);

  // Rigid-body centripetal terms on the right-hand side ([NV] Yc, Kc, Nc).
  const Vec3 forces(y - c.m_u * r, k + c.m_zg_u * r, n - c.m_xg_u * r);
  return m3_inv_ * forces;
}

Vec5 ShipModel::Derivative(const Vec5& x, const Vec2& u_total) const {
  const Vec3 acc = DriftAccel(x) + g_ * u_total;
  Vec5 dx;
  dx << acc[0], acc[1], acc[2], x[kP], HeadingRate(x);
  return dx;
}

double ShipModel::RollRestoringMoment(double phi) const {
  return drift_.k_phi3_mg * phi * phi * phi - drift_.k_restoring * phi;
}

double ShipModel::RollDampingMoment(double p) const {
  return drift_.k_up_au * p + params_.k_pp * p * std::abs(p) + params_.k_p * p;
}

double ShipModel::HeadingRate(const Vec5& x) const {
  return params_.variant == ModelVariant::kMss ? x[kR] : x[kR] * std::cos(x[kPhi]);
}

}  // namespace shiptwin::core
