#include "rigcast/take/rigid_fit.h"

#include <gtest/gtest.h>

#include <Eigen/Dense>

#include "pca/pca_test_util.h"

namespace rigcast {
namespace {

TEST(RigidFit, RecoversKnownRotationAndTranslation) {
  std::mt19937_64 rng(7);
  for (int trial = 0; trial < 20; ++trial) {
    const Eigen::Matrix3Xd src = test::gaussian(rng, 3, 6, 50.0);  // mm-sized head
    const Eigen::Matrix3d r = test::random_rotation(rng);
    const Eigen::Vector3d t(120.0, -840.0, 35.0);
    const Eigen::Matrix3Xd dst = (r * src).colwise() + t;
    auto fit = rigid_fit(src, dst);
    ASSERT_TRUE(fit.ok()) << fit.status().message();
    EXPECT_LT((fit->rotation - r).cwiseAbs().maxCoeff(), 1e-12);
    EXPECT_LT((fit->translation - t).cwiseAbs().maxCoeff(), 1e-12);
    EXPECT_LT((fit->translation - t).norm() / t.norm(), 1e-12);
    EXPECT_LT(fit->rms_mm, 1e-11);
    EXPECT_NEAR(fit->rotation.determinant(), 1.0, 1e-14);
  }
}

TEST(RigidFit, WeightsSelectThePointsThatCount) {
  std::mt19937_64 rng(8);
  Eigen::Matrix3Xd src = test::gaussian(rng, 3, 5, 40.0);
  const Eigen::Matrix3d r = test::random_rotation(rng);
  Eigen::Matrix3Xd dst = r * src;
  dst.col(4) += Eigen::Vector3d(30, -20, 10);  // an outlier, weighted out
  Eigen::VectorXd w = Eigen::VectorXd::Ones(5);
  w(4) = 0;
  auto fit = rigid_fit(src, dst, w);
  ASSERT_TRUE(fit.ok());
  EXPECT_LT((fit->rotation - r).cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_LT(fit->translation.norm(), 1e-11);
}

TEST(RigidFit, ReflectionStaysAProperRotation) {
  std::mt19937_64 rng(9);
  const Eigen::Matrix3Xd src = test::gaussian(rng, 3, 8, 30.0);
  // The target is a mirror image: the best orthogonal map is a reflection (det -1).
  Eigen::Matrix3d mirror = Eigen::Matrix3d::Identity();
  mirror(0, 0) = -1;
  const Eigen::Matrix3Xd dst = test::random_rotation(rng) * mirror * src;
  auto fit = rigid_fit(src, dst);
  ASSERT_TRUE(fit.ok());
  EXPECT_NEAR(fit->rotation.determinant(), 1.0, 1e-12);
  EXPECT_LT((fit->rotation.transpose() * fit->rotation - Eigen::Matrix3d::Identity())
                .cwiseAbs()
                .maxCoeff(),
            1e-12);
  EXPECT_GT(fit->rms_mm, 1.0);  // a mirror image cannot be matched by a rotation

  // The proper rotation is the best one: no small perturbation of it does better.
  auto cost = [&](const Eigen::Matrix3d& r, const Eigen::Vector3d& t) {
    return ((r * src).colwise() + t - dst).squaredNorm();
  };
  const double best = cost(fit->rotation, fit->translation);
  for (int i = 0; i < 50; ++i) {
    const Eigen::Matrix3d dr = test::random_rotation(rng, 0.01);
    EXPECT_GE(cost(dr * fit->rotation, fit->translation), best * (1 - 1e-12));
  }
}

TEST(RigidFit, Errors) {
  Eigen::Matrix3Xd two(3, 2);
  two << 0, 1, 0, 0, 0, 0;
  EXPECT_FALSE(rigid_fit(two, two).ok());  // fewer than 3 points
  Eigen::Matrix3Xd line(3, 4);
  line << 0, 1, 2, 3, 0, 2, 4, 6, 0, 0, 0, 0;
  auto collinear = rigid_fit(line, line);
  ASSERT_FALSE(collinear.ok());
  EXPECT_NE(collinear.status().message().find("collinear"), std::string::npos);
  Eigen::Matrix3Xd three = Eigen::Matrix3Xd::Identity(3, 3);
  EXPECT_FALSE(rigid_fit(three, line).ok());  // shape mismatch
  Eigen::Matrix3Xd bad = three;
  bad(0, 0) = std::numeric_limits<double>::quiet_NaN();
  EXPECT_FALSE(rigid_fit(bad, three).ok());
  EXPECT_FALSE(rigid_fit(three, three, Eigen::Vector3d(1, -1, 1)).ok());
  EXPECT_FALSE(rigid_fit(three, three, Eigen::Vector3d(1, 0, 1)).ok());  // 2 positive weights
}

}  // namespace
}  // namespace rigcast
