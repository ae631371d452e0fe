// Internal coordinate and zero dynamics (paper §3, eqs. 25-40; docs/model.md §3).
//   eta = alpha v + beta p + r,  [alpha beta 1] in ker(g^T)
//   eta_dot = -a |eta| eta - b eta on the zero dynamics (xi = 0)
// Computed from the model for the current vessel and speed, never hard-coded.
#pragma once

#include "core/ship_model.h"

namespace shiptwin::core {

struct ZeroDynamics {
  double alpha = 0.0;
  double beta = 0.0;
  double a = 0.0;  // quadratic coefficient [1/(rad/s)]
  double b = 0.0;  // linear coefficient [1/s]
  double Eta(const Vec5& x) const { return alpha * x[kV] + beta * x[kP] + x[kR]; }
};

ZeroDynamics ComputeZeroDynamics(const ShipModel& model);

}  // namespace shiptwin::core
