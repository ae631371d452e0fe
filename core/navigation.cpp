#include "core/navigation.h"

#include <algorithm>
#include <cmath>

namespace shiptwin::core {

double MeridionalRadius(double lat_rad) {
  const double s = std::sin(lat_rad);
  const double w = 1.0 - kWgs84E2 * s * s;
  return kWgs84A * (1.0 - kWgs84E2) / (w * std::sqrt(w));
}

double PrimeVerticalRadius(double lat_rad) {
  const double s = std::sin(lat_rad);
  return kWgs84A / std::sqrt(1.0 - kWgs84E2 * s * s);
}

Vec2 GroundVelocity(double u_mps, double v_mps, double psi_rad) {
  const double c = std::cos(psi_rad), s = std::sin(psi_rad);
  return Vec2(u_mps * c - v_mps * s, u_mps * s + v_mps * c);
}

GeoPosition MoveBy(const GeoPosition& p, double north_m, double east_m) {
  const double mid = p.lat_rad + 0.5 * north_m / MeridionalRadius(p.lat_rad);
  // MeridionalRadius(mid) and PrimeVerticalRadius(mid) written out on one sin(mid) (the same
  // operations in the same order, so the same bits; one sincos instead of three calls: this
  // runs on every control tick).
  const double s = std::sin(mid), c = std::cos(mid);
  const double w = 1.0 - kWgs84E2 * s * s;
  double lat = p.lat_rad + north_m / (kWgs84A * (1.0 - kWgs84E2) / (w * std::sqrt(w)));
  // The east-west radius shrinks to 0 at a pole; keep the step finite there.
  const double parallel = std::max(kWgs84A / std::sqrt(w) * c, 1e-3);
  double lon = p.lon_rad + east_m / parallel;
  if (lat > kPi / 2) {
    lat = kPi - lat;
    lon += kPi;
  } else if (lat < -kPi / 2) {
    lat = -kPi - lat;
    lon += kPi;
  }
  return {lat, WrapPi(lon)};
}

double CourseOverGround(const Vec2& ground_velocity) {
  const double c = std::atan2(ground_velocity[1], ground_velocity[0]);
  const double wrapped = c < 0 ? c + 2.0 * kPi : c;
  return wrapped < 2.0 * kPi ? wrapped : 0.0;  // -1e-17 + 2 pi rounds to 2 pi
}

double SpeedOverGround(const Vec2& ground_velocity) { return ground_velocity.norm(); }

}  // namespace shiptwin::core
