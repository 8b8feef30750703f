// The sweep inverse of small SPD blocks: against Eigen's LLT inverse, odd and even sizes, an
// ill-conditioned block, the strict upper triangle left alone, and non-SPD input refused.
#include "rigcast/retarget/solve/spd_sweep.h"

#include <gtest/gtest.h>

#include <Eigen/Cholesky>
#include <Eigen/Core>
#include <Eigen/LU>
#include <Eigen/QR>
#include <cmath>
#include <random>
#include <vector>

namespace rigcast {
namespace {

// A random SPD matrix whose eigenvalues run from 1 to `condition` (log-spaced).
Eigen::MatrixXd random_spd(int n, double condition, unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> normal(0, 1);
  Eigen::MatrixXd x(n, n);
  for (Eigen::Index i = 0; i < x.size(); ++i) x.data()[i] = normal(rng);
  const Eigen::MatrixXd q = Eigen::HouseholderQR<Eigen::MatrixXd>(x).householderQ();
  Eigen::VectorXd lambda(n);
  for (int i = 0; i < n; ++i) lambda(i) = std::pow(condition, n > 1 ? double(i) / (n - 1) : 0.0);
  return q * lambda.asDiagonal() * q.transpose();
}

// The lower triangle of a after spd_sweep, as a full symmetric matrix (expected: -A^-1).
Eigen::MatrixXd swept(const Eigen::MatrixXd& a, bool* ok) {
  const int n = static_cast<int>(a.rows());
  Eigen::MatrixXd m = a;
  std::vector<double> scratch(2 * static_cast<size_t>(n) + 1);
  *ok = spd_sweep(m.data(), n, scratch.data());
  Eigen::MatrixXd full = m.triangularView<Eigen::Lower>();
  full.triangularView<Eigen::StrictlyUpper>() = full.transpose();
  return full;
}

TEST(SpdSweep, EqualsMinusTheInverseForOddAndEvenSizes) {
  for (int n : {1, 2, 3, 4, 7, 30, 67}) {
    const Eigen::MatrixXd a = random_spd(n, 100.0, 10u + n);
    const Eigen::MatrixXd inv = a.llt().solve(Eigen::MatrixXd::Identity(n, n));
    bool ok = false;
    const Eigen::MatrixXd got = swept(a, &ok);
    ASSERT_TRUE(ok) << "n = " << n;
    EXPECT_LT((got + inv).norm(), 1e-13 * inv.norm()) << "n = " << n;
  }
}

TEST(SpdSweep, IllConditionedBlockKeepsTheResidualSmall) {
  // The banded clip solve's blocks on real rigs reach condition numbers near 1e6.
  const int n = 40;
  const Eigen::MatrixXd a = random_spd(n, 1e6, 3);
  bool ok = false;
  const Eigen::MatrixXd got = swept(a, &ok);
  ASSERT_TRUE(ok);
  EXPECT_LT((a * (-got) - Eigen::MatrixXd::Identity(n, n)).norm(), 1e-9);
}

TEST(SpdSweep, StrictUpperTriangleIsNeitherReadNorWritten) {
  const int n = 9;
  const Eigen::MatrixXd a = random_spd(n, 10.0, 4);
  Eigen::MatrixXd m = a;
  m.triangularView<Eigen::StrictlyUpper>().setConstant(NAN);  // would poison any read
  std::vector<double> scratch(2 * n);
  ASSERT_TRUE(spd_sweep(m.data(), n, scratch.data()));
  for (int j = 1; j < n; ++j)
    for (int i = 0; i < j; ++i) EXPECT_TRUE(std::isnan(m(i, j))) << i << ", " << j;
  const Eigen::MatrixXd inv = a.inverse();
  for (int j = 0; j < n; ++j)
    for (int i = j; i < n; ++i) EXPECT_NEAR(m(i, j), -inv(i, j), 1e-12) << i << ", " << j;
}

TEST(SpdSweep, RefusesMatricesThatAreNotPositiveDefinite) {
  std::vector<double> scratch(16);
  // Indefinite: eigenvalues 3 and -1 (caught in the first 2 x 2 pivot block).
  Eigen::Matrix2d indefinite;
  indefinite << 1, 2, 2, 1;
  EXPECT_FALSE(spd_sweep(indefinite.data(), 2, scratch.data()));
  // Singular in its last (odd) pivot: rank 2 of 3.
  Eigen::Matrix3d singular = Eigen::Matrix3d::Zero();
  singular.topLeftCorner<2, 2>() << 2, 1, 1, 2;
  EXPECT_FALSE(spd_sweep(singular.data(), 3, scratch.data()));
  // A negative diagonal, and a NaN.
  Eigen::Matrix3d negative = Eigen::Matrix3d::Identity();
  negative(2, 2) = -1;
  EXPECT_FALSE(spd_sweep(negative.data(), 3, scratch.data()));
  Eigen::Matrix3d nan = Eigen::Matrix3d::Identity();
  nan(1, 0) = NAN;
  EXPECT_FALSE(spd_sweep(nan.data(), 3, scratch.data()));
  // n = 0 is a valid, empty inverse.
  EXPECT_TRUE(spd_sweep(nullptr, 0, scratch.data()));
}

TEST(SpdSweep, Avx2BuildGivesBitwiseThePortableResult) {
  if (!spd_sweep_avx2_available()) GTEST_SKIP() << "no AVX2 build of the sweep, or no AVX2 here";
  for (int n : {1, 2, 5, 8, 31, 67}) {
    const Eigen::MatrixXd a = random_spd(n, 1e4, 20u + n);
    Eigen::MatrixXd p = a, v = a;
    std::vector<double> scratch(2 * static_cast<size_t>(n));
    ASSERT_TRUE(spd_sweep_portable(p.data(), n, scratch.data()));
    ASSERT_TRUE(spd_sweep_avx2(v.data(), n, scratch.data()));
    for (int j = 0; j < n; ++j)
      for (int i = j; i < n; ++i)
        ASSERT_EQ(p(i, j), v(i, j)) << "n = " << n << ", entry " << i << ", " << j;
  }
}

}  // namespace
}  // namespace rigcast
