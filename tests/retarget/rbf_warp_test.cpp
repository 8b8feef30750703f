// RBF warp: interpolation of the correspondences, affine reproduction, regularisation, errors.
#include "rigcast/retarget/rbf_warp.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <string>
#include <vector>

namespace rigcast {
namespace {

// N face-sized points (a 120 x 160 x 80 mm box) and a smooth nonlinear warp of them.
Eigen::Matrix3Xd random_points(int n, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-1, 1);
  Eigen::Matrix3Xd p(3, n);
  for (int i = 0; i < n; ++i) p.col(i) << 60 * u(rng), 80 * u(rng), 40 * u(rng);
  return p;
}

Eigen::Matrix3Xd bend(const Eigen::Matrix3Xd& p) {
  Eigen::Matrix3Xd q(3, p.cols());
  for (Eigen::Index i = 0; i < p.cols(); ++i) {
    const double x = p(0, i), y = p(1, i), z = p(2, i);
    q.col(i) << 1.1 * x + 5 * std::sin(y / 30), 0.9 * y + 0.002 * x * x, z + 8 * std::cos(x / 40);
  }
  return q;
}

struct KernelCase {
  RbfKernel kernel;
  double shape;
  const char* name;
};
const std::vector<KernelCase> kKernels = {{RbfKernel::kLinear, 0, "r"},
                                          {RbfKernel::kCubic, 0, "r^3"},
                                          {RbfKernel::kGaussian, 30, "gaussian"},
                                          {RbfKernel::kMultiquadric, 20, "multiquadric"}};

TEST(RbfWarp, ReproducesTheCentresExactlyForEveryKernel) {
  const Eigen::Matrix3Xd p = random_points(40, 1), q = bend(p);
  for (const KernelCase& k : kKernels) {
    RbfSettings s;
    s.kernel = k.kernel;
    s.shape = k.shape;
    auto warp = rbf_fit(p, q, s);
    ASSERT_TRUE(warp.ok()) << k.name << ": " << warp.status().message();
    Eigen::Matrix3Xd out;
    rbf_apply(*warp, p, out);
    EXPECT_LT((out - q).cwiseAbs().maxCoeff(), 1e-9) << k.name;
    // The side conditions hold: sum w_i = 0 and sum w_i p_i' = 0.
    EXPECT_LT(warp->weights.colwise().sum().cwiseAbs().maxCoeff(), 1e-9) << k.name;
    EXPECT_LT((p * warp->weights).cwiseAbs().maxCoeff(), 1e-6) << k.name;
  }
  // The Gaussian kernel without the affine part interpolates too.
  RbfSettings g;
  g.kernel = RbfKernel::kGaussian;
  g.shape = 30;
  g.affine = false;
  auto warp = rbf_fit(p, q, g);
  ASSERT_TRUE(warp.ok()) << warp.status().message();
  Eigen::Matrix3Xd out;
  rbf_apply(*warp, p, out);
  EXPECT_LT((out - q).cwiseAbs().maxCoeff(), 1e-9);
  EXPECT_EQ(warp->affine.cwiseAbs().maxCoeff(), 0.0);
}

TEST(RbfWarp, ReproducesAnAffineMapEverywhere) {
  const Eigen::Matrix3Xd p = random_points(33, 2);
  Eigen::Matrix3d a;
  a << 1.2, 0.1, -0.05, -0.08, 0.9, 0.2, 0.03, -0.1, 1.05;
  const Eigen::Vector3d b(12, -30, 4.5);
  const Eigen::Matrix3Xd q = (a * p).colwise() + b;
  const Eigen::Matrix3Xd x = 1.5 * random_points(500, 3);  // also outside the centres' hull
  const Eigen::Matrix3Xd expect = (a * x).colwise() + b;
  for (const KernelCase& k : kKernels) {
    RbfSettings s;
    s.kernel = k.kernel;
    s.shape = k.shape;
    auto warp = rbf_fit(p, q, s);
    ASSERT_TRUE(warp.ok()) << k.name << ": " << warp.status().message();
    Eigen::Matrix3Xd out;
    rbf_apply(*warp, x, out);
    EXPECT_LT((out - expect).cwiseAbs().maxCoeff(), 1e-9) << k.name;
    EXPECT_LT((warp->affine.leftCols<3>() - a).cwiseAbs().maxCoeff(), 1e-12) << k.name;
    EXPECT_LT((warp->affine.col(3) - b).cwiseAbs().maxCoeff(), 1e-9) << k.name;
  }
  // Exactly 4 non-coplanar points: a pure affine fit.
  auto warp = rbf_fit(p.leftCols(4), q.leftCols(4));
  ASSERT_TRUE(warp.ok()) << warp.status().message();
  Eigen::Matrix3Xd out;
  rbf_apply(*warp, x, out);
  EXPECT_LT((out - expect).cwiseAbs().maxCoeff(), 1e-9);
}

TEST(RbfWarp, RegularisationNoLongerInterpolatesButStaysClose) {
  const Eigen::Matrix3Xd p = random_points(40, 4);
  Eigen::Matrix3Xd q = bend(p);
  std::mt19937 rng(5);
  std::normal_distribution<double> noise(0, 0.5);
  for (Eigen::Index i = 0; i < q.size(); ++i) q.data()[i] += noise(rng);  // 0.5 mm jitter
  // lambda in the kernel's units: ~ phi at the point spacing scale.
  const std::vector<double> lambdas = {5.0, 5e3, 0.05, 5.0};
  for (size_t c = 0; c < kKernels.size(); ++c) {
    RbfSettings s;
    s.kernel = kKernels[c].kernel;
    s.shape = kKernels[c].shape;
    auto exact = rbf_fit(p, q, s);
    s.lambda = lambdas[c];
    auto smooth = rbf_fit(p, q, s);
    ASSERT_TRUE(exact.ok() && smooth.ok()) << kKernels[c].name;
    Eigen::Matrix3Xd out;
    rbf_apply(*smooth, p, out);
    const double max_dev = (out - q).colwise().norm().maxCoeff();
    const double rms_dev = std::sqrt((out - q).colwise().squaredNorm().mean());
    std::cout << kKernels[c].name << " lambda " << s.lambda << ": max deviation " << max_dev
              << " mm, RMS " << rms_dev << " mm\n";
    EXPECT_GT(max_dev, 1e-3) << kKernels[c].name;  // no longer interpolates
    EXPECT_LT(rms_dev, 3.0) << kKernels[c].name;   // but stays close (warp moves ~10 mm)
    // And smoother: smaller RBF weights than the interpolant.
    EXPECT_LT(smooth->weights.norm(), exact->weights.norm()) << kKernels[c].name;
  }
}

TEST(RbfWarp, ApplyReusesTheOutputAndMapsMissingToNan) {
  const Eigen::Matrix3Xd p = random_points(20, 6), q = bend(p);
  auto warp = rbf_fit(p, q);
  ASSERT_TRUE(warp.ok());
  Eigen::Matrix3Xd x = random_points(33, 7), out(3, 33);
  const double* data = out.data();
  rbf_apply(*warp, x, out);
  EXPECT_EQ(out.data(), data);  // no reallocation for a correctly sized output
  Eigen::Matrix3Xd in_place = x;
  rbf_apply(*warp, in_place, in_place);  // aliasing
  EXPECT_EQ((in_place - out).cwiseAbs().maxCoeff(), 0.0);
  x(1, 5) = NAN;
  rbf_apply(*warp, x, out);
  EXPECT_TRUE(std::isnan(out(0, 5)) && std::isnan(out(1, 5)) && std::isnan(out(2, 5)));
  EXPECT_TRUE(out.col(4).allFinite());
}

TEST(RbfWarp, ErrorsNameTheProblem) {
  const Eigen::Matrix3Xd p = random_points(10, 8), q = bend(p);
  auto expect_error = [](const Expected<RbfWarp>& r, const std::string& part) {
    ASSERT_FALSE(r.ok()) << part;
    EXPECT_EQ(r.status().code(), StatusCode::kInvalidInput);
    EXPECT_NE(r.status().message().find(part), std::string::npos) << r.status().message();
  };
  expect_error(rbf_fit(p, q.leftCols(9)), "source has 10 points, target has 9");
  expect_error(rbf_fit(p.leftCols(3), q.leftCols(3)), "at least 4 non-coplanar points, found 3");
  Eigen::Matrix3Xd flat = p;
  flat.row(2) = 0.3 * flat.row(0) - 0.2 * flat.row(1);  // all on one plane
  expect_error(rbf_fit(flat, q), "coplanar");
  Eigen::Matrix3Xd dup = p;
  dup.col(7) = dup.col(2);
  expect_error(rbf_fit(dup, q), "source points 2 and 7 coincide");
  Eigen::Matrix3Xd bad = q;
  bad(1, 4) = NAN;
  expect_error(rbf_fit(p, bad), "target point 4 is not finite");
  bad = p;
  bad(0, 0) = INFINITY;
  expect_error(rbf_fit(bad, q), "source point 0 is not finite");
  RbfSettings s;
  s.lambda = -1;
  expect_error(rbf_fit(p, q, s), "lambda: expected a finite value >= 0");
  s = {};
  s.affine = false;
  expect_error(rbf_fit(p, q, s), "affine: expected true");
  s = {};
  s.kernel = RbfKernel::kGaussian;
  s.shape = -2;
  expect_error(rbf_fit(p, q, s), "shape: expected a finite value > 0");
}

}  // namespace
}  // namespace rigcast
