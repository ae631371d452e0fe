// One telemetry sample with a distinct value in every field (degrees that are not round in
// radians, an unwrapped heading above 2 pi, a paused status), shared by the tests of the JSON
// frame (views_test) and of the binary frame (telemetry_binary_test).
#pragma once

#include "api/units.h"
#include "core/twin.h"

namespace shiptwin::test_fixture {

inline core::TelemetrySample TelemetrySampleWithEveryField() {
  core::TelemetrySample s;
  s.seq = 42;
  s.t_s = 12.5;
  s.v_mps = 0.25;
  s.p_rad_s = 0.01;
  s.r_rad_s = -0.002;
  s.phi_rad = 0.1;
  s.psi_rad = 7.0;  // unwrapped, > 2 pi
  s.psi_d_rad = api::DegToRad(10);
  s.delta_cmd_rad = 0.05;
  s.delta_rad = 0.04;
  s.fin_force_cmd_n = 1.5e4;
  s.fin_force_n = 1.25e4;
  s.fin_angle_rad = 0.2;
  s.w_rudder_rad = 0.001;
  s.w_fin_n = -300.5;
  s.s1 = 0.3;
  s.s2 = -0.4;
  s.eta = 1e-3;
  s.phi_shadow_rad = 0.3;
  s.rsr_roll_pct = 91.5;
  s.rsr_roll_rate_pct = 88.25;
  s.rot_rad_s = -0.0019;
  s.u_mps = 7.5;
  s.lat_rad = api::DegToRad(-33.85);
  s.lon_rad = api::DegToRad(151.25);
  s.cog_rad = 6.2;
  s.sog_mps = 7.25;
  s.tracking = core::TrackingStatus::kDegraded;
  s.nis = 3.75;
  s.nis_dof = 3;
  s.sd_v_mps = 0.02;
  s.sd_p_rad_s = 0.0015;
  s.sd_r_rad_s = 0.0007;
  s.sd_phi_rad = 0.0006;
  s.sd_psi_rad = 0.0011;
  s.phi_meas_rad = 0.11;
  s.psi_meas_rad = 6.9;
  s.advised_delta_rad = -0.03;
  s.advised_fin_force_n = 2.5e3;
  s.status = core::TwinStatus::kPaused;
  return s;
}

}  // namespace shiptwin::test_fixture
