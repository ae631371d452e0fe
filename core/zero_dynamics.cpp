#include "core/zero_dynamics.h"

#include <cmath>

namespace shiptwin::core {

ZeroDynamics ComputeZeroDynamics(const ShipModel& model) {
  const Mat32& g = model.InputGain();
  // [alpha beta 1] spans ker(g^T): the cross product of the two input columns, scaled to
  // gamma = 1 (paper eqs. 25-32; docs/model.md §3).
  const double g11 = g(0, 0), g12 = g(1, 0), g13 = g(2, 0);
  const double g21 = g(0, 1), g22 = g(1, 1), g23 = g(2, 1);
  const double den = g11 * g22 - g12 * g21;
  ZeroDynamics zd;
  zd.alpha = (g12 * g23 - g13 * g22) / den;
  zd.beta = (g13 * g21 - g11 * g23) / den;

  // On the zero dynamics (xi = 0: p = r = phi = 0, v = eta/alpha) only the v-terms survive:
  //   eta_dot = [alpha beta 1] M3^-1 (h1 |U| eta/alpha + h2 eta|eta|/(alpha|alpha|))
  // = -a |eta| eta - b eta   (paper eq. 37).
  const VesselParams& h = model.params();
  const Eigen::RowVector3d w =
      Eigen::RowVector3d(zd.alpha, zd.beta, 1.0) * model.MassMatrixInverse();
  const Vec3 h1(h.y_uv, h.k_uv, h.n_uv);
  const Vec3 h2(h.y_vv, h.k_vv, h.n_vv);
  const double lin = w.dot(h1) * std::abs(model.speed_mps()) / zd.alpha;
  const double quad = w.dot(h2) / (zd.alpha * std::abs(zd.alpha));
  zd.b = -lin;
  zd.a = -quad;
  return zd;
}

}  // namespace shiptwin::core
