// Generic pieces of an unscented Kalman filter, independent of the ship (testable on any f):
//
//   - the scaled sigma points of Wan and van der Merwe (2000) around a mean and covariance
//     (Julier and Uhlmann 1997): chi_0 = x, chi_{+-i} = x +- sqrt(n + lambda) L_i with L L' = P,
//     lambda = alpha^2 (n + kappa) - n; weights Wm_0 = lambda / (n + lambda),
//     Wc_0 = Wm_0 + 1 - alpha^2 + beta, Wm_i = Wc_i = 1 / (2 (n + lambda));
//   - the unscented transform of those points through an arbitrary function (mean, covariance
//     and cross-covariance);
//   - the matrix exponential (scaling and squaring of a Taylor series) and Van Loan's (1978)
//     discretisation of a linear system with white process noise:
//       Phi = e^{A dt},  Qd = int_0^dt e^{A s} Qc e^{A' s} ds
//     from exp([[-A, Qc], [0, A']] dt) = [[., Phi^-1 Qd], [0, Phi']];
//   - a scalar (one channel) Kalman update in Joseph form, the form of a sequential update
//     with a linear measurement row h (Simon 2006, §7.1 and §10.5).
// Header-only templates over fixed-size Eigen matrices, no allocation.
#pragma once

#include <Eigen/Cholesky>
#include <Eigen/Core>
#include <cmath>

namespace shiptwin::core {

struct SigmaParams {
  double alpha = 1.0;  // spread of the points around the mean
  double beta = 2.0;   // prior knowledge of the distribution (2: Gaussian)
  double kappa = 0.0;  // secondary scaling
};

struct SigmaWeights {
  double lambda = 0;
  double spread = 0;  // sqrt(n + lambda)
  double wm0 = 0, wc0 = 0, wi = 0;
};

inline SigmaWeights MakeSigmaWeights(int n, const SigmaParams& p) {
  SigmaWeights w;
  w.lambda = p.alpha * p.alpha * (n + p.kappa) - n;
  w.spread = std::sqrt(n + w.lambda);
  w.wm0 = w.lambda / (n + w.lambda);
  w.wc0 = w.wm0 + 1.0 - p.alpha * p.alpha + p.beta;
  w.wi = 0.5 / (n + w.lambda);
  return w;
}

template <int N>
using SquareMatrix = Eigen::Matrix<double, N, N>;
template <int N>
using ColumnVector = Eigen::Matrix<double, N, 1>;

// Makes P symmetric in place.
template <int N>
void Symmetrise(SquareMatrix<N>& P) {
  const SquareMatrix<N> t = P.transpose();
  P = 0.5 * (P + t);
}

// A lower-triangular L with L L' = P. When P is not numerically positive definite, a jitter
// growing from 1e-12 of its largest diagonal entry is added to the diagonal until it is.
// Returns false only when no jitter up to the diagonal's own size helps (P not finite).
template <int N>
bool CholeskyFactor(const SquareMatrix<N>& P, SquareMatrix<N>& L) {
  Eigen::LLT<SquareMatrix<N>> llt(P);
  if (llt.info() == Eigen::Success) {
    L = llt.matrixL();
    return true;
  }
  const double scale = std::max(P.diagonal().cwiseAbs().maxCoeff(), 1e-300);
  for (double jitter = 1e-12; jitter <= 1.0; jitter *= 10.0) {
    SquareMatrix<N> Q = P;
    Q.diagonal().array() += jitter * scale;
    llt.compute(Q);
    if (llt.info() == Eigen::Success) {
      L = llt.matrixL();
      return true;
    }
  }
  return false;
}

// The 2N+1 sigma points of (x, P) as the columns of a matrix.
template <int N>
bool SigmaPoints(const ColumnVector<N>& x, const SquareMatrix<N>& P, const SigmaWeights& w,
                 Eigen::Matrix<double, N, 2 * N + 1>& points) {
  SquareMatrix<N> L;
  if (!CholeskyFactor<N>(P, L)) return false;
  points.col(0) = x;
  for (int i = 0; i < N; ++i) {
    points.col(1 + i) = x + w.spread * L.col(i);
    points.col(1 + N + i) = x - w.spread * L.col(i);
  }
  return true;
}

// The weighted mean and covariance of transformed points (columns), and the cross-covariance
// with the original points' deviations.
template <int N, int M>
struct UnscentedResult {
  ColumnVector<M> mean;
  SquareMatrix<M> cov;
  Eigen::Matrix<double, N, M> cross;
  bool ok = true;
};

// Transforms (x, P) through y = f(x), f: R^N -> R^M.
template <int N, int M, class F>
UnscentedResult<N, M> UnscentedTransform(const ColumnVector<N>& x, const SquareMatrix<N>& P, F&& f,
                                         const SigmaParams& params = {}) {
  const SigmaWeights w = MakeSigmaWeights(N, params);
  UnscentedResult<N, M> r;
  Eigen::Matrix<double, N, 2 * N + 1> chi;
  if (!SigmaPoints<N>(x, P, w, chi)) {
    r.ok = false;
    return r;
  }
  Eigen::Matrix<double, M, 2 * N + 1> y;
  for (int i = 0; i < 2 * N + 1; ++i) y.col(i) = f(ColumnVector<N>(chi.col(i)));
  r.mean = w.wm0 * y.col(0);
  for (int i = 1; i < 2 * N + 1; ++i) r.mean += w.wi * y.col(i);
  const ColumnVector<M> dy0 = y.col(0) - r.mean;
  const ColumnVector<N> dx0 = chi.col(0) - x;
  r.cov = w.wc0 * dy0 * dy0.transpose();
  r.cross = w.wc0 * dx0 * dy0.transpose();
  for (int i = 1; i < 2 * N + 1; ++i) {
    const ColumnVector<M> dy = y.col(i) - r.mean;
    const ColumnVector<N> dx = chi.col(i) - x;
    r.cov += w.wi * dy * dy.transpose();
    r.cross += w.wi * dx * dy.transpose();
  }
  Symmetrise<M>(r.cov);
  return r;
}

// The prediction step of a UKF with additive discrete process noise Qd: x <- E[f(x)],
// P <- Cov[f(x)] + Qd. Returns false (x, P unchanged) when P has no square root.
template <int N, class F>
bool UnscentedPredict(ColumnVector<N>& x, SquareMatrix<N>& P, F&& f, const SquareMatrix<N>& Qd,
                      const SigmaParams& params = {}) {
  const UnscentedResult<N, N> r = UnscentedTransform<N, N>(x, P, f, params);
  if (!r.ok) return false;
  x = r.mean;
  P = r.cov + Qd;
  Symmetrise<N>(P);
  return true;
}

// One scalar measurement z = h' x + v, v ~ N(0, R), in Joseph form (stays symmetric positive
// semi-definite under rounding). The innovation y is passed in (so the caller can wrap angles);
// S = h' P h + R is returned through s_out. Returns the normalised innovation y^2 / S.
template <int N>
double ScalarUpdate(ColumnVector<N>& x, SquareMatrix<N>& P, const ColumnVector<N>& h, double R,
                    double y, double* s_out = nullptr) {
  const ColumnVector<N> ph = P * h;
  const double S = h.dot(ph) + R;
  const ColumnVector<N> k = ph / S;
  x += k * y;
  // (I - k h') P (I - k h')' + k R k' = P - k ph' - ph k' + k (h' P h) k' + k R k'
  P += -k * ph.transpose() - ph * k.transpose() + (S * k) * k.transpose();
  Symmetrise<N>(P);
  if (s_out) *s_out = S;
  return y * y / S;
}

// e^A by scaling and squaring: A / 2^s has 1-norm <= 1/2, its Taylor series to order 16
// (truncation below 1e-20), then s squarings.
template <class Derived>
typename Derived::PlainObject MatrixExponential(const Eigen::MatrixBase<Derived>& A_in) {
  using Matrix = typename Derived::PlainObject;
  const Matrix A = A_in;
  const double norm = A.cwiseAbs().colwise().sum().maxCoeff();
  int s = 0;
  if (norm > 0.5) s = static_cast<int>(std::ceil(std::log2(norm / 0.5)));
  const Matrix B = A * std::ldexp(1.0, -s);
  Matrix term = Matrix::Identity(A.rows(), A.cols());
  Matrix sum = term;
  for (int k = 1; k <= 16; ++k) {
    term = (term * B) / static_cast<double>(k);
    sum += term;
  }
  for (int i = 0; i < s; ++i) sum = sum * sum;
  return sum;
}

// Van Loan's discretisation of x_dot = A x + w, E[w w'] = Qc delta(t), over dt.
template <int N>
void VanLoan(const SquareMatrix<N>& A, const SquareMatrix<N>& Qc, double dt, SquareMatrix<N>& Phi,
             SquareMatrix<N>& Qd) {
  Eigen::Matrix<double, 2 * N, 2 * N> M = Eigen::Matrix<double, 2 * N, 2 * N>::Zero();
  M.template topLeftCorner<N, N>() = -A * dt;
  M.template topRightCorner<N, N>() = Qc * dt;
  M.template bottomRightCorner<N, N>() = A.transpose() * dt;
  const Eigen::Matrix<double, 2 * N, 2 * N> E = MatrixExponential(M);
  Phi = E.template bottomRightCorner<N, N>().transpose();
  Qd = Phi * E.template topRightCorner<N, N>();
  Symmetrise<N>(Qd);
}

}  // namespace shiptwin::core
