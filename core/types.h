// Fixed-size linear-algebra aliases and angle helpers shared by core/. SI units throughout.
#pragma once

#include <Eigen/Core>
#include <cmath>

namespace shiptwin::core {

inline constexpr double kPi = 3.14159265358979323846;
inline constexpr double kDegToRad = kPi / 180.0;
inline constexpr double kRadToDeg = 180.0 / kPi;

using Vec2 = Eigen::Matrix<double, 2, 1>;
using Vec3 = Eigen::Matrix<double, 3, 1>;
using Vec5 = Eigen::Matrix<double, 5, 1>;
using Mat3 = Eigen::Matrix<double, 3, 3>;
using Mat32 = Eigen::Matrix<double, 3, 2>;
using Mat2 = Eigen::Matrix<double, 2, 2>;

// Plant state indices: x = [v, p, r, phi, psi] (m/s, rad/s, rad/s, rad, rad); psi is absolute
// and unwrapped (the controller forms psi_tilde = wrap(psi - psi_d)).
inline constexpr int kV = 0, kP = 1, kR = 2, kPhi = 3, kPsi = 4;
// Input indices: u = [delta_rud (rad), N_fins (N)].
inline constexpr int kRudder = 0, kFin = 1;

// Wraps an angle to [-pi, pi).
inline double WrapPi(double a) {
  double w = std::fmod(a + kPi, 2.0 * kPi);
  if (w < 0) w += 2.0 * kPi;
  return w - kPi;
}

}  // namespace shiptwin::core
