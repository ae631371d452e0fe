#include "core/controllers.h"

#include <Eigen/LU>
#include <cmath>

namespace shiptwin::core {
namespace {

// xi2 = [p; d(psi~)/dt]: r cos(phi) with the paper's kinematics, r with MSS's.
double YawRateTerm(const Vec5& x, ModelVariant variant) {
  return variant == ModelVariant::kMss ? x[kR] : x[kR] * std::cos(x[kPhi]);
}

}  // namespace

Vec2 SlidingVariables(const Vec5& x, double psi_d_rad, const VscGains& gains,
                      ModelVariant variant) {
  const double psi_tilde = WrapPi(x[kPsi] - psi_d_rad);
  return Vec2(x[kP] + gains.lambda_roll_per_s * x[kPhi],
              YawRateTerm(x, variant) + gains.lambda_yaw_per_s * psi_tilde);
}

ControlOutput VscControl(const ShipModel& model, const VscGains& gains, const Vec5& x,
                         double psi_d_rad) {
  const ModelVariant variant = model.params().variant;
  const bool mss = variant == ModelVariant::kMss;
  const double c = mss ? 1.0 : std::cos(x[kPhi]);
  const double sn = mss ? 0.0 : std::sin(x[kPhi]);
  const Vec3 f = model.DriftAccel(x);
  const Mat32& g = model.InputGain();

  // Second derivatives of the outputs: y'' = F + G u (relative degree {2, 2}).
  const Vec2 big_f(f[kP], c * f[kR] - x[kP] * x[kR] * sn);
  Mat2 big_g;
  big_g << g(kP, kRudder), g(kP, kFin), c * g(kR, kRudder), c * g(kR, kFin);

  const Vec2 xi2(x[kP], YawRateTerm(x, variant));
  const Vec2 lambda(gains.lambda_roll_per_s, gains.lambda_yaw_per_s);
  const Vec2 s = SlidingVariables(x, psi_d_rad, gains, variant);
  const Vec2 reaching(gains.k_roll_rad_s2 * std::tanh(gains.eps_roll_s_per_rad * s[0]),
                      gains.k_yaw_rad_s2 * std::tanh(gains.eps_yaw_s_per_rad * s[1]));

  ControlOutput out;
  // Eq. 44 with tanh(eps s) for sgn(s): s_dot = -K tanh(eps s).
  out.u = big_g.inverse() * (-big_f - lambda.cwiseProduct(xi2) - reaching);
  out.s1 = s[0];
  out.s2 = s[1];
  return out;
}

ControlOutput BaselineControl(const BaselineGains& gains, const VscGains& sliding_gains,
                              const Vec5& x, double psi_d_rad, ModelVariant variant) {
  const double psi_tilde = WrapPi(x[kPsi] - psi_d_rad);
  ControlOutput out;
  out.u[kRudder] = gains.k_psi * psi_tilde + gains.k_r_s * x[kR];
  out.u[kFin] = -gains.k_phi_n_per_rad * x[kPhi] - gains.k_p_n_s_per_rad * x[kP];
  const Vec2 s = SlidingVariables(x, psi_d_rad, sliding_gains, variant);
  out.s1 = s[0];
  out.s2 = s[1];
  return out;
}

ControlOutput ComputeControl(const ShipModel& model, const ControllerConfig& config, const Vec5& x,
                             double psi_d_rad) {
  switch (config.mode) {
    case ControllerMode::kVsc:
      return VscControl(model, config.vsc, x, psi_d_rad);
    case ControllerMode::kBaseline:
      return BaselineControl(config.baseline, config.vsc, x, psi_d_rad, model.params().variant);
    case ControllerMode::kOff:
      break;
  }
  ControlOutput out;
  const Vec2 s = SlidingVariables(x, psi_d_rad, config.vsc, model.params().variant);
  out.s1 = s[0];
  out.s2 = s[1];
  return out;
}

}  // namespace shiptwin::core
