// Dead reckoning: the twin's geographic position from its speed, sway and heading.
//
// The ground velocity in the local north-east tangent plane (no current, so over ground =
// through the water):
//   x_dot (north) = U cos(psi) - v sin(psi),   y_dot (east) = U sin(psi) + v cos(psi)
// with U the forward speed, v the sway velocity (positive to starboard) and psi the heading
// (clockwise from north). Each control tick moves the position by the trapezoid of the velocity
// at the tick's start and end, converted to latitude and longitude with the WGS84 meridional
// and prime-vertical radii of curvature at the tick's mid latitude (the tangent plane is the
// current position's, so long passages do not accumulate the error of one fixed plane). WGS84:
// a = 6378137 m, f = 1/298.257223563 (NIMA TR8350.2, 3rd ed., 2000, table 3.1). Across a pole
// the latitude is reflected and the longitude turned by 180 degrees.
#pragma once

#include "core/fields.h"
#include "core/types.h"

namespace shiptwin::core {

// A WGS84 latitude and longitude, radians. Longitude in [-pi, pi).
struct GeoPosition {
  double lat_rad = 0;
  double lon_rad = 0;

  template <class Self, class V>
  static void Visit(Self& s, V&& v) {
    v(s.lat_rad, {.name = "lat_rad",
                  .description = "Latitude, positive north",
                  .unit = "rad",
                  .min = Deg(-90),
                  .max = Deg(90)});
    v(s.lon_rad, {.name = "lon_rad",
                  .description = "Longitude, positive east",
                  .unit = "rad",
                  .min = Deg(-180),
                  .max = Deg(180),
                  .max_open = true});
  }
};

inline constexpr double kWgs84A = 6378137.0;
inline constexpr double kWgs84F = 1.0 / 298.257223563;
inline constexpr double kWgs84E2 = kWgs84F * (2.0 - kWgs84F);  // first eccentricity squared

// Meridional (north-south) and prime-vertical (east-west) radii of curvature at `lat_rad`, m.
double MeridionalRadius(double lat_rad);
double PrimeVerticalRadius(double lat_rad);

// North and east ground velocity, m/s.
Vec2 GroundVelocity(double u_mps, double v_mps, double psi_rad);

// The position after moving `north_m`, `east_m` (small: one tick) from `p`.
GeoPosition MoveBy(const GeoPosition& p, double north_m, double east_m);

// Course over ground in [0, 2 pi) and speed over ground of a ground velocity.
double CourseOverGround(const Vec2& ground_velocity);
double SpeedOverGround(const Vec2& ground_velocity);

}  // namespace shiptwin::core
