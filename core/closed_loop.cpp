#include "core/closed_loop.h"

#include <algorithm>

namespace shiptwin::core {

Vec2 ClosedLoopSystem::WaveOutput(const TwinVector& x) const {
  return Vec2(waves.kw_rudder * x[kWaveRud + 1], waves.kw_fin * x[kWaveFin + 1]);
}

TwinVector ClosedLoopSystem::Derivative(const TwinVector& x) const {
  TwinVector dx;
  const Vec2 w = WaveOutput(x).cwiseProduct(wave_gain);
  const Vec2 actuators = Vec2(x[kActRudder], x[kActFin]).cwiseProduct(actuator_gain);
  dx.segment<5>(kPlant) = model->Derivative(x.segment<5>(kPlant), actuators + w);
  dx[kActRudder] = ActuatorRate(command[kRudder], x[kActRudder], rudder);
  dx[kActFin] = ActuatorRate(command[kFin], x[kActFin], fin);
  const double w0 = waves.omega0_rad_s;
  const double damping = 2.0 * waves.lambda * w0;
  for (int base : {kWaveRud, kWaveFin}) {
    const double n = noise[base == kWaveRud ? 0 : 1];
    dx[base] = x[base + 1];
    dx[base + 1] = -w0 * w0 * x[base] - damping * x[base + 1] + n;
  }
  dx.segment<5>(kShadow) = model->Derivative(x.segment<5>(kShadow), w);
  return dx;
}

void ClosedLoopSystem::ClampActuators(TwinVector& x) const {
  x[kActRudder] = std::clamp(x[kActRudder], -rudder.max, rudder.max);
  x[kActFin] = std::clamp(x[kActFin], -fin.max, fin.max);
}

}  // namespace shiptwin::core
