// The bone solve on a synthetic skinned face whose hierarchy looks like the Rocketbox glTF
// (a root with scale 0.01 and a -90 degree rotation above the head): known joint motion is
// solved back from the skinned points, with and without smoothing, limits, missing markers.
#include "rigcast/retarget/solve/bone_solve.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "skinned_face.h"

namespace rigcast {
namespace {

using test::kDeg;
using test::make_rig;
using test::Rig;
using test::targets_of;

TEST(BoneSolve, RestPoseReproducesTheNeutralPoints) {
  Rig r = make_rig();
  BoneSolverSettings st;
  st.joints = {{r.c.find_node("jaw")}};
  std::vector<uint8_t> used(r.points.cols(), 1);
  auto bs = bone_precomputation(r.c, 0, r.points, r.skin, used, st);
  ASSERT_TRUE(bs.ok()) << bs.status().message();
  EXPECT_LT(bs->rest_error.cwiseAbs().maxCoeff(), 1e-9);  // bind = rest
  const Eigen::MatrixXd y = targets_of(*bs, Eigen::MatrixXd::Zero(bs->dofs, 1));
  EXPECT_LT((y - Eigen::Map<const Eigen::VectorXd>(r.points.data(), r.points.size()))
                .cwiseAbs()
                .maxCoeff(),
            1e-9);
}

TEST(BoneSolve, JawHingeAnglesAreSolvedBack) {
  Rig r = make_rig();
  BoneSolverSettings st;
  BoneJoint jaw{r.c.find_node("jaw")};
  jaw.hinge = true;
  jaw.axis = Eigen::Vector3d(1, 0.2, 0).normalized();
  jaw.min_rad = -5 * kDeg, jaw.max_rad = 30 * kDeg;
  st.joints = {jaw};
  std::vector<uint8_t> used(r.points.cols(), 1);
  auto bs = bone_precomputation(r.c, 0, r.points, r.skin, used, st);
  ASSERT_TRUE(bs.ok()) << bs.status().message();
  ASSERT_EQ(bs->dofs, 1);
  const int frames = 200;
  Eigen::MatrixXd truth(1, frames);
  for (int t = 0; t < frames; ++t) truth(0, t) = (12 + 12 * std::sin(0.07 * t)) * kDeg;
  const Eigen::MatrixXd y = targets_of(*bs, truth);
  Eigen::MatrixXd dofs;
  BoneSolveReport rep;
  ASSERT_TRUE(bone_solve(*bs, y, nullptr, dofs, false, &rep).ok());
  EXPECT_LT((dofs - truth).cwiseAbs().maxCoeff() / kDeg, 1e-6);  // degrees; the goal is 0.1
  EXPECT_LT(rep.fit_rmse_mm, 1e-8);
  EXPECT_TRUE(rep.converged);
  // The local rotation written out is R0 * R(angle * axis).
  const Eigen::Quaterniond q = bone_local_rotation(*bs, 0, truth.col(17).data());
  const Eigen::Quaterniond expect =
      r.c.nodes[jaw.node].rotation * Eigen::Quaterniond(Eigen::AngleAxisd(truth(0, 17), jaw.axis));
  EXPECT_LT(q.angularDistance(expect), 1e-12);
}

TEST(BoneSolve, HingeLimitsHold) {
  Rig r = make_rig();
  BoneSolverSettings st;
  BoneJoint jaw{r.c.find_node("jaw")};
  jaw.hinge = true;
  jaw.axis = Eigen::Vector3d::UnitX();
  jaw.min_rad = 0, jaw.max_rad = 10 * kDeg;
  st.joints = {jaw};
  std::vector<uint8_t> used(r.points.cols(), 1);
  auto bs = bone_precomputation(r.c, 0, r.points, r.skin, used, st);
  ASSERT_TRUE(bs.ok());
  Eigen::MatrixXd truth(1, 3);
  truth << -8 * kDeg, 5 * kDeg, 25 * kDeg;
  BoneSolverSettings wide = st;
  wide.joints[0].min_rad = -M_PI, wide.joints[0].max_rad = M_PI;
  auto unlimited = bone_precomputation(r.c, 0, r.points, r.skin, used, wide);
  const Eigen::MatrixXd y = targets_of(*unlimited, truth);
  Eigen::MatrixXd dofs;
  BoneSolveReport rep;
  ASSERT_TRUE(bone_solve(*bs, y, nullptr, dofs, false, &rep).ok());
  EXPECT_NEAR(dofs(0, 0), 0.0, 1e-12);
  EXPECT_NEAR(dofs(0, 1), 5 * kDeg, 1e-9);
  EXPECT_NEAR(dofs(0, 2), 10 * kDeg, 1e-12);
  EXPECT_EQ(rep.active_limits, 2);
}

// Several 3-dof joints in a chain (lips under the jaw), a translated brow, 30 % of the markers
// missing in some frames.
TEST(BoneSolve, JointChainWithTranslationAndMissingMarkers) {
  Rig r = make_rig();
  BoneSolverSettings st;
  for (const char* name : {"jaw", "lip_l", "lip_r", "brow"})
    st.joints.push_back({r.c.find_node(name)});
  st.joints[3].translate = true;
  std::vector<uint8_t> used(r.points.cols(), 1);
  auto bs = bone_precomputation(r.c, 0, r.points, r.skin, used, st);
  ASSERT_TRUE(bs.ok()) << bs.status().message();
  ASSERT_EQ(bs->dofs, 15);
  const int frames = 60;
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(-1, 1);
  Eigen::MatrixXd truth(bs->dofs, frames);
  Eigen::VectorXd phase(bs->dofs);
  for (int d = 0; d < bs->dofs; ++d) phase[d] = 3 * u(rng);
  for (int t = 0; t < frames; ++t)
    for (int d = 0; d < bs->dofs; ++d)
      truth(d, t) = (d >= 12 ? 0.5 : 0.25) * std::sin(0.1 * t + phase[d]);
  Eigen::MatrixXd y = targets_of(*bs, truth);
  Eigen::MatrixXd dofs;
  BoneSolveReport rep;
  ASSERT_TRUE(bone_solve(*bs, y, nullptr, dofs, false, &rep).ok());
  EXPECT_LT((dofs - truth).cwiseAbs().maxCoeff(), 1e-7);
  for (int t = 0; t < frames; t += 4)
    for (int i = 0; i < bs->points; ++i)
      if (u(rng) > 0.2) {  // 40 % of the points skinned to the head or blended head/jaw
        bool head_or_band = true;
        for (const SkinInfluence& s : r.skin[i]) head_or_band &= s.joint == 0 || s.joint == 1;
        if (head_or_band && (r.skin[i].size() == 2 || r.skin[i][0].joint == 0))
          y.block<3, 1>(3 * i, t).setConstant(NAN);
      }
  const Status missing = bone_solve(*bs, y, nullptr, dofs, false, &rep);
  ASSERT_TRUE(missing.ok()) << missing.message();
  EXPECT_LT((dofs - truth).cwiseAbs().maxCoeff(), 1e-7);
  EXPECT_GT(rep.missing_markers, 0);
}

TEST(BoneSolve, SmoothingIsNonCausalAndReducesJitter) {
  Rig r = make_rig();
  BoneSolverSettings st;
  st.joints = {{r.c.find_node("jaw")}};
  st.smoothing = 0.5;
  std::vector<uint8_t> used(r.points.cols(), 1);
  auto bs = bone_precomputation(r.c, 0, r.points, r.skin, used, st);
  ASSERT_TRUE(bs.ok());
  const int frames = 120;
  Eigen::MatrixXd truth(3, frames);
  for (int t = 0; t < frames; ++t)
    truth.col(t) << 0.2 * std::sin(0.05 * t), 0.05 * std::cos(0.03 * t), 0.1 * std::sin(0.02 * t);
  Eigen::MatrixXd y = targets_of(*bs, truth);
  std::mt19937 rng(5);
  std::normal_distribution<double> noise(0, 0.05);
  for (Eigen::Index i = 0; i < y.size(); ++i) y.data()[i] += noise(rng);
  Eigen::MatrixXd smooth, rough, reversed;
  BoneSolveReport rs, rr;
  ASSERT_TRUE(bone_solve(*bs, y, nullptr, smooth, false, &rs).ok());
  EXPECT_TRUE(rs.converged);
  BoneSolverSettings st0 = st;
  st0.smoothing = 0;
  auto bs0 = bone_precomputation(r.c, 0, r.points, r.skin, used, st0);
  ASSERT_TRUE(bone_solve(*bs0, y, nullptr, rough, false, &rr).ok());
  EXPECT_LT(rs.jitter, 0.5 * rr.jitter);
  EXPECT_LT((smooth - truth).norm(), (rough - truth).norm());
  // No lag: the time-reversed clip gives the time-reversed solution.
  const Eigen::MatrixXd yr = y.rowwise().reverse();
  ASSERT_TRUE(bone_solve(*bs, yr, nullptr, reversed, false, nullptr).ok());
  EXPECT_LT((reversed.rowwise().reverse() - smooth).cwiseAbs().maxCoeff(), 1e-7);
}

TEST(BoneSolve, ErrorsNameTheProblem) {
  Rig r = make_rig();
  std::vector<uint8_t> used(r.points.cols(), 1);
  BoneSolverSettings st;
  auto none = bone_precomputation(r.c, 0, r.points, r.skin, used, st);
  ASSERT_FALSE(none.ok());
  EXPECT_NE(none.status().message().find("solver.joints"), std::string::npos);
  st.joints = {{r.c.find_node("face")}};  // the mesh node moves no point
  auto wrong = bone_precomputation(r.c, 0, r.points, r.skin, used, st);
  ASSERT_FALSE(wrong.ok());
  EXPECT_NE(wrong.status().message().find("'face'"), std::string::npos) << wrong.status().message();
  // Only head-skinned points in the data term: the jaw is not observed.
  st.joints = {{r.c.find_node("brow")}};
  std::vector<uint8_t> low(r.points.cols(), 0);
  for (int i = 0; i < r.points.cols(); ++i) low[i] = r.points(1, i) < -2;
  auto unobserved = bone_precomputation(r.c, 0, r.points, r.skin, low, st);
  ASSERT_FALSE(unobserved.ok());
  EXPECT_NE(unobserved.status().message().find("'brow'"), std::string::npos)
      << unobserved.status().message();
}

}  // namespace
}  // namespace rigcast
