// What one control tick costs on this machine, by integrator, so that admission (--max-sim-load,
// the forecast limits) weighs a twin or a forecast by the CPU it will take rather than by its
// tick count alone: a CVODE tick costs one to three hundred RK4 ticks.
//
// The priors come from Calibrate() (run once at start-up: a few hundred ticks of an RK4 twin and
// a few dozen of a CVODE twin in sea state 5, a few milliseconds). The simulation workers then
// report each twin's cheapest tick of every one-second window (Observe): the minimum is what the
// tick itself costs, unaffected by preemption, and an exponential average of those minima per
// integrator follows the machine. Weight() is a twin's cost relative to an RK4 tick: the unit of
// --max-sim-load is "RK4 ticks per second", so an RK4-only fleet is admitted exactly as before.
#pragma once

#include <array>
#include <atomic>

#include "core/twin_config.h"

namespace shiptwin::server {

class CostModel {
 public:
  CostModel();

  // Measures both integrators on this machine and sets the priors (a few ms of CPU).
  void Calibrate();
  // A measured tick cost of a running twin (its cheapest tick of a window), ns.
  void Observe(core::IntegratorKind kind, double tick_ns);
  // The current estimate of one tick's cost, ns.
  double TickCostNs(core::IntegratorKind kind) const;
  // Cost of a tick of `kind` in RK4 ticks (1 for RK4).
  double Weight(core::IntegratorKind kind) const;
  // CPU seconds a run of `ticks` ticks of `kind` takes (forecasts).
  double CpuSeconds(core::IntegratorKind kind, double ticks) const;

 private:
  static size_t Index(core::IntegratorKind kind) {
    return kind == core::IntegratorKind::kCvode ? 1 : 0;
  }
  std::array<std::atomic<double>, 2> cost_ns_;
};

}  // namespace shiptwin::server
