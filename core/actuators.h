// Fin/rudder machinery (docs/model.md §2.3, [LIB] "Fin/Rudder Machinery", Van Amerongen):
//   x_a_dot = sat_{+-rate}((u_c - x_a) / t_c),   x_a <- sat_{+-max}(x_a)
// The wave disturbance is added after the actuator: the hull sees T_cs (x_a + w_H).
#pragma once

#include <algorithm>

namespace shiptwin::core {

struct ActuatorLimits {
  double max = 0.0;   // magnitude limit (rad for the rudder, N for the fins)
  double rate = 0.0;  // rate limit (per second)
  double time_constant_s = 0.1;
};

// Rate of the actuator position x toward the command cmd. At the magnitude limit the outward
// rate is zero.
inline double ActuatorRate(double cmd, double x, const ActuatorLimits& lim) {
  double rate = std::clamp((cmd - x) / lim.time_constant_s, -lim.rate, lim.rate);
  if ((x >= lim.max && rate > 0) || (x <= -lim.max && rate < 0)) rate = 0.0;
  return rate;
}

// True when the machinery runs at its rate limit for this command and position.
inline bool ActuatorRateLimited(double cmd, double x, const ActuatorLimits& lim) {
  return std::abs(cmd - x) / lim.time_constant_s > lim.rate;
}

}  // namespace shiptwin::core
