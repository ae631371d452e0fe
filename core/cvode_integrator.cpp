// The only file that sees SUNDIALS (CVODE 6.4).
#include <cvode/cvode.h>
#include <nvector/nvector_serial.h>
#include <sundials/sundials_context.h>
#include <sunlinsol/sunlinsol_dense.h>
#include <sunmatrix/sunmatrix_dense.h>

#include <cstdlib>
#include <cstring>
#include <string>

#include "core/integrator.h"

namespace shiptwin::core {

struct CvodeIntegrator::Impl {
  SUNContext ctx = nullptr;
  N_Vector y = nullptr;
  SUNMatrix a = nullptr;
  SUNLinearSolver ls = nullptr;
  void* mem = nullptr;
  const ClosedLoopSystem* sys = nullptr;
  bool initialised = false;
  double rtol;
  double atol;
  std::string setup_error;

  // RHS contract: 0 ok, < 0 unrecoverable (a non-finite derivative faults the twin).
  static int Rhs(sunrealtype /*t*/, N_Vector y_in, N_Vector ydot, void* user) {
    const auto* self = static_cast<const Impl*>(user);
    Eigen::Map<const TwinVector> x(N_VGetArrayPointer(y_in));
    Eigen::Map<TwinVector> dx(N_VGetArrayPointer(ydot));
    dx = self->sys->Derivative(x);
    return dx.allFinite() ? 0 : -1;
  }

  bool Check(int flag, const char* what) {
    if (flag >= 0) return true;
    setup_error = std::string(what) + " failed with flag " + std::to_string(flag);
    return false;
  }

  bool Setup() {
    if (SUNContext_Create(nullptr, &ctx) != 0) {
      setup_error = "SUNContext_Create failed";
      return false;
    }
    y = N_VNew_Serial(kTwinStates, ctx);
    a = SUNDenseMatrix(kTwinStates, kTwinStates, ctx);
    mem = CVodeCreate(CV_BDF, ctx);
    if (y == nullptr || a == nullptr || mem == nullptr) {
      setup_error = "CVODE allocation failed";
      return false;
    }
    N_VConst(0.0, y);
    ls = SUNLinSol_Dense(y, a, ctx);
    if (ls == nullptr) {
      setup_error = "SUNLinSol_Dense failed";
      return false;
    }
    return Check(CVodeInit(mem, &Impl::Rhs, 0.0, y), "CVodeInit") &&
           Check(CVodeSStolerances(mem, rtol, atol), "CVodeSStolerances") &&
           Check(CVodeSetLinearSolver(mem, ls, a), "CVodeSetLinearSolver") &&
           Check(CVodeSetUserData(mem, this), "CVodeSetUserData") &&
           Check(CVodeSetMaxNumSteps(mem, 20000), "CVodeSetMaxNumSteps") &&
           // Failures are returned as a status that faults one twin; nothing is printed.
           Check(CVodeSetErrFile(mem, nullptr), "CVodeSetErrFile");
  }

  ~Impl() {
    if (mem != nullptr) CVodeFree(&mem);
    if (ls != nullptr) SUNLinSolFree(ls);
    if (a != nullptr) SUNMatDestroy(a);
    if (y != nullptr) N_VDestroy(y);
    if (ctx != nullptr) SUNContext_Free(&ctx);
  }
};

CvodeIntegrator::CvodeIntegrator(double rtol, double atol) : impl_(std::make_unique<Impl>()) {
  impl_->rtol = rtol;
  impl_->atol = atol;
  impl_->initialised = impl_->Setup();
}

CvodeIntegrator::~CvodeIntegrator() = default;

IntegrationStatus CvodeIntegrator::Integrate(const ClosedLoopSystem& sys, TwinVector& x,
                                             double dt_s) {
  Impl& s = *impl_;
  if (!s.initialised) return {false, "CVODE setup: " + s.setup_error};
  s.sys = &sys;
  std::memcpy(N_VGetArrayPointer(s.y), x.data(), sizeof(double) * kTwinStates);
  // The held inputs change at every tick: stop there and re-initialise (CVODE guide, "Usage").
  int flag = CVodeReInit(s.mem, 0.0, s.y);
  if (flag == CV_SUCCESS) flag = CVodeSetStopTime(s.mem, dt_s);
  sunrealtype t_reached = 0.0;
  if (flag == CV_SUCCESS) flag = CVode(s.mem, dt_s, s.y, &t_reached, CV_NORMAL);
  s.sys = nullptr;
  if (flag < 0) {
    char* name = CVodeGetReturnFlagName(flag);  // malloc'ed by SUNDIALS
    std::string reason = std::string("CVODE failed: ") + (name != nullptr ? name : "?");
    std::free(name);
    return {false, reason};
  }
  std::memcpy(x.data(), N_VGetArrayPointer(s.y), sizeof(double) * kTwinStates);
  sys.ClampActuators(x);
  if (!x.allFinite()) return {false, "non-finite state after a CVODE step"};
  return {};
}

long CvodeIntegrator::rhs_evaluations() const {
  long n = 0;
  if (impl_->initialised) CVodeGetNumRhsEvals(impl_->mem, &n);
  return n;
}

}  // namespace shiptwin::core
