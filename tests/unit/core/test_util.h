// Helpers shared by the core tests: an independent fixed-step RK4 over the bare plant, used to
// apply inputs straight to the hull (docs/model.md §8 bypasses the actuator machinery).
#pragma once

#include "core/ship_model.h"

namespace shiptwin::core::testing {

inline Vec5 SimulatePlant(const ShipModel& model, Vec5 x, const Vec2& u, double t_end,
                          double h = 0.01) {
  const int n = static_cast<int>(t_end / h + 0.5);
  for (int i = 0; i < n; ++i) {
    const Vec5 k1 = model.Derivative(x, u);
    const Vec5 k2 = model.Derivative(x + 0.5 * h * k1, u);
    const Vec5 k3 = model.Derivative(x + 0.5 * h * k2, u);
    const Vec5 k4 = model.Derivative(x + h * k3, u);
    x += h / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4);
  }
  return x;
}

// |got - want| within the last printed digit of `want` (half a unit of that digit).
inline double PrintedTolerance(double want, int significant_digits) {
  if (want == 0) return 1e-12;
  const double mag = std::floor(std::log10(std::abs(want)));
  return 0.5 * std::pow(10.0, mag - (significant_digits - 1));
}

}  // namespace shiptwin::core::testing
