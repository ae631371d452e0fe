// Integrators of the closed-loop ODE over one control tick (docs/physics.md "Control tick"):
// fixed-step RK4 (the default; whole steps inside the tick) and CVODE (SUNDIALS 6.4, BDF with a
// dense direct solver, stopped and re-initialised at every tick, since the held inputs change
// there). CVODE is hidden behind CvodeIntegrator: no other file sees SUNDIALS.
#pragma once

#include <memory>
#include <string>

#include "core/closed_loop.h"

namespace shiptwin::core {

struct IntegrationStatus {
  bool ok = true;
  std::string error;  // set when !ok
};

// n_steps RK4 steps of dt_s / n_steps each, inputs held; actuators clamped after every step.
IntegrationStatus IntegrateRk4(const ClosedLoopSystem& sys, TwinVector& x, double dt_s,
                               int n_steps);

// RAII owner of a CVODE instance sized for TwinVector. Holds no simulation state between ticks
// (it is re-initialised at each), so copying a twin gives the copy a fresh instance.
class CvodeIntegrator {
 public:
  CvodeIntegrator(double rtol, double atol);
  ~CvodeIntegrator();
  CvodeIntegrator(const CvodeIntegrator&) = delete;
  CvodeIntegrator& operator=(const CvodeIntegrator&) = delete;

  IntegrationStatus Integrate(const ClosedLoopSystem& sys, TwinVector& x, double dt_s);
  long rhs_evaluations() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace shiptwin::core
