#include "rigcast/retarget/rbf_warp.h"

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <Eigen/QR>
#include <cmath>
#include <cstdio>
#include <limits>
#include <string>

namespace rigcast {
namespace {

std::string num(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.6g", v);
  return buf;
}

template <RbfKernel K>
inline double phi(double r, double shape) {
  if constexpr (K == RbfKernel::kLinear) return r;
  if constexpr (K == RbfKernel::kCubic) return r * r * r;
  if constexpr (K == RbfKernel::kGaussian) return std::exp(-(r * r) / (shape * shape));
  if constexpr (K == RbfKernel::kMultiquadric) return std::sqrt(r * r + shape * shape);
}

double phi(RbfKernel k, double r, double shape) {
  switch (k) {
    case RbfKernel::kLinear:
      return phi<RbfKernel::kLinear>(r, shape);
    case RbfKernel::kCubic:
      return phi<RbfKernel::kCubic>(r, shape);
    case RbfKernel::kGaussian:
      return phi<RbfKernel::kGaussian>(r, shape);
    case RbfKernel::kMultiquadric:
      return phi<RbfKernel::kMultiquadric>(r, shape);
  }
  return 0;
}

// +1 when the kernel matrix is positive definite on the side conditions, -1 when negative.
double definiteness(RbfKernel k) {
  return k == RbfKernel::kLinear || k == RbfKernel::kMultiquadric ? -1.0 : 1.0;
}

template <RbfKernel K>
void apply_kernel(const RbfWarp& warp, const Eigen::Matrix3Xd& x, Eigen::Matrix3Xd& out) {
  const int n = warp.size();
  const double* c = warp.centers.data();
  const double shape = warp.shape;
  const auto& aff = warp.affine;
  for (Eigen::Index j = 0; j < x.cols(); ++j) {
    const double x0 = x(0, j), x1 = x(1, j), x2 = x(2, j);
    double f0 = aff(0, 3) + aff(0, 0) * x0 + aff(0, 1) * x1 + aff(0, 2) * x2;
    double f1 = aff(1, 3) + aff(1, 0) * x0 + aff(1, 1) * x1 + aff(1, 2) * x2;
    double f2 = aff(2, 3) + aff(2, 0) * x0 + aff(2, 1) * x1 + aff(2, 2) * x2;
    for (int i = 0; i < n; ++i) {
      const double d0 = x0 - c[3 * i], d1 = x1 - c[3 * i + 1], d2 = x2 - c[3 * i + 2];
      const double p = phi<K>(std::sqrt(d0 * d0 + d1 * d1 + d2 * d2), shape);
      f0 += p * warp.weights(i, 0);
      f1 += p * warp.weights(i, 1);
      f2 += p * warp.weights(i, 2);
    }
    out(0, j) = f0;  // x's column is fully read: aliasing x == out is safe
    out(1, j) = f1;
    out(2, j) = f2;
  }
}

}  // namespace

Expected<RbfWarp> rbf_fit(const Eigen::Matrix3Xd& source, const Eigen::Matrix3Xd& target,
                          const RbfSettings& settings) {
  const Eigen::Index n = source.cols();
  if (target.cols() != n)
    return InvalidInput("rbf: source has " + std::to_string(n) + " points, target has " +
                        std::to_string(target.cols()) + " (expected the same)");
  if (n == 0) return InvalidInput("rbf: source: expected at least 1 point, found 0");
  for (Eigen::Index i = 0; i < n; ++i) {
    if (!source.col(i).allFinite())
      return InvalidInput("rbf: source point " + std::to_string(i) + " is not finite");
    if (!target.col(i).allFinite())
      return InvalidInput("rbf: target point " + std::to_string(i) + " is not finite");
  }
  if (!std::isfinite(settings.lambda) || settings.lambda < 0)
    return InvalidInput("rbf: lambda: expected a finite value >= 0, found " + num(settings.lambda));
  const RbfKernel kernel = settings.kernel;
  const bool uses_shape = kernel == RbfKernel::kGaussian || kernel == RbfKernel::kMultiquadric;
  if (!settings.affine && kernel != RbfKernel::kGaussian)
    return InvalidInput(
        "rbf: affine: expected true for the r, r^3 and multiquadric kernels (only the Gaussian "
        "kernel is definite without the affine part)");
  if (!std::isfinite(settings.shape) || settings.shape < 0)
    return InvalidInput("rbf: shape: expected a finite value > 0 (or 0 = automatic), found " +
                        num(settings.shape));

  // Duplicate centres make the kernel matrix singular; the mean nearest-neighbour distance is
  // the automatic shape.
  const Eigen::Vector3d lo = source.rowwise().minCoeff(), hi = source.rowwise().maxCoeff();
  const double extent = (hi - lo).norm();
  double nn_sum = 0;
  for (Eigen::Index i = 0; i < n; ++i) {
    double nn = std::numeric_limits<double>::infinity();
    for (Eigen::Index j = 0; j < n; ++j) {
      if (j == i) continue;
      const double d = (source.col(i) - source.col(j)).norm();
      if (d <= 1e-9 * extent)
        return InvalidInput("rbf: source points " + std::to_string(std::min(i, j)) + " and " +
                            std::to_string(std::max(i, j)) +
                            " coincide (expected distinct centres)");
      nn = std::min(nn, d);
    }
    if (n > 1) nn_sum += nn;
  }
  RbfWarp warp;
  warp.kernel = kernel;
  warp.centers = source;
  warp.shape = settings.shape;
  if (uses_shape && warp.shape == 0) {
    warp.shape = n > 1 ? nn_sum / static_cast<double>(n) : 1.0;
  }

  Eigen::MatrixXd phi_m(n, n);
  const double sign = definiteness(kernel);
  for (Eigen::Index j = 0; j < n; ++j)
    for (Eigen::Index i = 0; i < n; ++i)
      phi_m(i, j) = phi(kernel, (source.col(i) - source.col(j)).norm(), warp.shape);
  phi_m.diagonal().array() += sign * settings.lambda;
  const Eigen::MatrixXd q = target.transpose();  // N x 3

  if (!settings.affine) {
    Eigen::LLT<Eigen::MatrixXd> llt(phi_m);
    if (llt.info() != Eigen::Success)
      return InvalidInput("rbf: the Gaussian kernel matrix is numerically singular (width " +
                          num(warp.shape) + " mm is too wide for the point spacing)");
    warp.weights = llt.solve(q);
    return warp;
  }

  if (n < 4)
    return InvalidInput("rbf: the affine part needs at least 4 non-coplanar points, found " +
                        std::to_string(n));
  const Eigen::Vector3d mean = source.rowwise().mean();
  const Eigen::Matrix3Xd centred = source.colwise() - mean;
  const double scale = std::sqrt(centred.squaredNorm() / static_cast<double>(n));
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> spread(centred * centred.transpose());
  if (!(spread.eigenvalues()(0) > 1e-16 * spread.eigenvalues()(2)))
    return InvalidInput(
        "rbf: source points are coplanar (expected at least 4 non-coplanar points for the "
        "affine part)");

  // Basis [p~ 1] of the affine side conditions, p~ centred and scaled: P = Q1 R, null(P') = Q2.
  Eigen::MatrixXd basis(n, 4);
  basis.leftCols(3) = (centred / scale).transpose();
  basis.col(3).setOnes();
  Eigen::HouseholderQR<Eigen::MatrixXd> qr(basis);
  const Eigen::MatrixXd qfull = qr.householderQ();
  const Eigen::MatrixXd q1 = qfull.leftCols(4), q2 = qfull.rightCols(n - 4);
  const Eigen::Matrix4d r = qr.matrixQR().topLeftCorner<4, 4>().triangularView<Eigen::Upper>();

  // Weights W = Q2 g with (Q2' Phi Q2) g = Q2' q: definite (sign) for distinct centres.
  Eigen::MatrixXd w = Eigen::MatrixXd::Zero(n, 3);
  if (n > 4) {
    const Eigen::MatrixXd a = sign * (q2.transpose() * phi_m * q2);
    Eigen::LLT<Eigen::MatrixXd> llt(a);
    if (llt.info() != Eigen::Success)
      return InvalidInput("rbf: the kernel system is numerically singular (shape " +
                          num(warp.shape) + " mm; expected well-separated centres)");
    const Eigen::MatrixXd g = llt.solve(sign * (q2.transpose() * q));
    w = q2 * g;
  }
  // Affine coefficients from the remaining equations: R c = Q1' (q - Phi W).
  const Eigen::Matrix<double, 4, 3> c =
      r.triangularView<Eigen::Upper>().solve(q1.transpose() * (q - phi_m * w));
  // c' [(x - mean) / scale; 1] = (c_lin' / scale) x + c_1' - (c_lin' / scale) mean.
  const Eigen::Matrix3d lin = c.topRows<3>().transpose() / scale;
  warp.affine.leftCols<3>() = lin;
  warp.affine.col(3) = c.row(3).transpose() - lin * mean;
  warp.weights = w;
  return warp;
}

void rbf_apply(const RbfWarp& warp, const Eigen::Matrix3Xd& x, Eigen::Matrix3Xd& out) {
  if (out.cols() != x.cols()) out.resize(3, x.cols());
  switch (warp.kernel) {
    case RbfKernel::kLinear:
      return apply_kernel<RbfKernel::kLinear>(warp, x, out);
    case RbfKernel::kCubic:
      return apply_kernel<RbfKernel::kCubic>(warp, x, out);
    case RbfKernel::kGaussian:
      return apply_kernel<RbfKernel::kGaussian>(warp, x, out);
    case RbfKernel::kMultiquadric:
      return apply_kernel<RbfKernel::kMultiquadric>(warp, x, out);
  }
}

}  // namespace rigcast
