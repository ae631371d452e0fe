// One sample of a ship's sensors, SI, with its sample time: the input of a measured twin
// (core/estimator.h). Every channel but the time is optional; an absent channel is NaN.
//
// Signs are the model's (docs/physics.md "Signs"): phi positive to starboard side down, p its
// rate, r and psi clockwise seen from above (psi from north, unwrapped or not: the estimator
// unwraps it against its own estimate), delta positive as the model's rudder input (the NMEA
// and Signal K rudder angle is -delta), fin angle and fin force positive as the model's fin
// input (a positive fin force rolls the ship to starboard). The wire forms (degrees, NMEA, CSV,
// Signal K) are read in api/.
#pragma once

#include <limits>

#include "core/fields.h"
#include "core/types.h"

namespace shiptwin::core {

inline constexpr double kAbsent = std::numeric_limits<double>::quiet_NaN();

struct Measurement {
  double t_s = kAbsent;  // the ship's clock, s (required)
  double phi_rad = kAbsent;
  double p_rad_s = kAbsent;
  double r_rad_s = kAbsent;
  double psi_rad = kAbsent;
  double delta_rad = kAbsent;
  double fin_angle_rad = kAbsent;  // at most one of fin angle and fin force
  double fin_force_n = kAbsent;
  double speed_mps = kAbsent;

  // The wire item's fields (api/ derives `*_deg` names for angles, the ranges and the OpenAPI
  // schema from this list). A value outside its range is rejected, never clamped.
  template <class Self, class V>
  static void Visit(Self& s, V&& v) {
    v(s.t_s, {.name = "t_s",
              .description = "Sample time on the ship's clock (the first item sets the twin's "
                             "time origin)",
              .unit = "s",
              .min = 0,
              .max = 1e10});
    v(s.phi_rad, {.name = "phi_rad",
                  .description = "Roll angle phi, positive starboard side down",
                  .unit = "rad",
                  .min = Deg(-60),
                  .max = Deg(60)});
    v(s.p_rad_s, {.name = "p_rad_s",
                  .description = "Roll rate p (a roll-rate gyro)",
                  .unit = "rad/s",
                  .min = Deg(-90),
                  .max = Deg(90)});
    v(s.r_rad_s, {.name = "r_rad_s",
                  .description = "Yaw rate r, positive turning to starboard",
                  .unit = "rad/s",
                  .min = Deg(-30),
                  .max = Deg(30)});
    v(s.psi_rad, {.name = "psi_rad",
                  .description = "Heading psi (true), clockwise from north",
                  .unit = "rad",
                  .min = Deg(-360),
                  .max = Deg(720)});
    v(s.delta_rad, {.name = "delta_rad",
                    .description = "Rudder angle delta in the model's sign (NMEA/Signal K "
                                   "rudder angle = -delta)",
                    .unit = "rad",
                    .min = Deg(-45),
                    .max = Deg(45)});
    v(s.fin_angle_rad, {.name = "fin_angle_rad",
                        .description = "Fin angle (force = K_fin(U) x angle); not with "
                                       "fin_force_n",
                        .unit = "rad",
                        .min = Deg(-35),
                        .max = Deg(35)});
    v(s.fin_force_n, {.name = "fin_force_n",
                      .description = "Fin normal force; not with fin_angle_deg",
                      .unit = "N",
                      .min = -1e7,
                      .max = 1e7});
    v(s.speed_mps, {.name = "speed_mps",
                    .description = "Forward speed U through the water",
                    .unit = "m/s",
                    .min = 0,
                    .max = 15});
  }
};

}  // namespace shiptwin::core
