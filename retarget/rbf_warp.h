// Radial-basis-function warp from the source face's neutral markers into the character's space
// and proportions, fitted on neutral correspondences (marker p_i -> character surface point q_i):
//
//   f(x) = sum_i w_i phi(|x - p_i|) + A x + b
//
// with sum_i w_i = 0 and sum_i w_i p_i' = 0 (the polynomial side conditions), so that f
// reproduces every correspondence exactly (lambda = 0) and any affine map exactly everywhere.
// Fit once per actor/character pair (rbf_fit), then apply to every frame (rbf_apply).
#pragma once

#include <Eigen/Core>

#include "rigcast/core/status.h"

namespace rigcast {

enum class RbfKernel {
  // phi(r) = r: the 3D biharmonic ("thin-plate") spline, the fundamental solution of the
  // biharmonic operator in 3D; minimises bending energy. Conditionally negative definite.
  kLinear,
  // phi(r) = r^3: the 3D triharmonic (polyharmonic order 3) spline; smoother, less local.
  kCubic,
  // phi(r) = exp(-(r / shape)^2), shape = width in mm. Positive definite; local.
  kGaussian,
  // phi(r) = sqrt(r^2 + shape^2), shape = c in mm. Conditionally negative definite.
  kMultiquadric,
};

struct RbfSettings {
  RbfKernel kernel = RbfKernel::kLinear;
  // Gaussian width / multiquadric c (mm); 0 = the mean distance from a centre to its nearest
  // neighbour. Unused by kLinear and kCubic.
  double shape = 0.0;
  // Regularisation: lambda (in the kernel's units) is added to the kernel matrix's diagonal with
  // the sign that keeps it definite on the side conditions (+ for kCubic and kGaussian, - for
  // kLinear and kMultiquadric), so lambda > 0 always trades exact interpolation for smoothness.
  double lambda = 0.0;
  // The affine part A x + b. kLinear and kCubic need it (they are only conditionally definite),
  // as does kMultiquadric here; kGaussian may drop it, then f decays to 0 far from the centres.
  bool affine = true;
};

struct RbfWarp {
  RbfKernel kernel = RbfKernel::kLinear;
  double shape = 0.0;        // resolved width / c (mm), as used
  Eigen::Matrix3Xd centers;  // 3 x N, mm, source (marker) space: the p_i
  Eigen::MatrixX3d weights;  // N x 3: w_i' in row i (mm per kernel unit)
  Eigen::Matrix<double, 3, 4> affine = Eigen::Matrix<double, 3, 4>::Zero();  // [A | b], mm

  int size() const { return static_cast<int>(centers.cols()); }
};

// source, target: 3 x N (mm): source neutral markers p_i and the character points q_i.
// The (N + 4) x (N + 4) saddle system is solved on the orthogonal complement of the affine side
// conditions (QR of [p_i' 1]), where the kernel matrix is definite: a Cholesky solve of
// (N - 4) x (N - 4), with the points centred and scaled for conditioning.
// Errors: shapes differ; a non-finite coordinate or setting; lambda < 0; shape <= 0 given for a
// kernel that uses it; fewer than 4 points, or all points coplanar, with the affine part; two
// centres closer than 1e-9 of the point set's extent; an affine part switched off for a kernel
// that needs it.
Expected<RbfWarp> rbf_fit(const Eigen::Matrix3Xd& source, const Eigen::Matrix3Xd& target,
                          const RbfSettings& settings = {});

// out = f(x) for each column of x (3 x M, mm, source space -> character space). out is resized
// only when its shape differs, so with a reused output this does not allocate. A NaN point (a
// missing marker) maps to NaN. x and out may be the same matrix.
void rbf_apply(const RbfWarp& warp, const Eigen::Matrix3Xd& x, Eigen::Matrix3Xd& out);

}  // namespace rigcast
