#include <cmath>

#include "core/integrator.h"

namespace shiptwin::core {

IntegrationStatus IntegrateRk4(const ClosedLoopSystem& sys, TwinVector& x, double dt_s,
                               int n_steps) {
  const double h = dt_s / n_steps;
  for (int i = 0; i < n_steps; ++i) {
    const TwinVector k1 = sys.Derivative(x);
    const TwinVector k2 = sys.Derivative(x + (0.5 * h) * k1);
    const TwinVector k3 = sys.Derivative(x + (0.5 * h) * k2);
    const TwinVector k4 = sys.Derivative(x + h * k3);
    x += (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
    sys.ClampActuators(x);
  }
  if (!x.allFinite()) return {false, "non-finite state after an RK4 step"};
  return {};
}

}  // namespace shiptwin::core
