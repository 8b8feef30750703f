// The bone and hybrid RigSolvers through the registry, on the synthetic skinned face: clips made
// from known jaw angles (and known weights) are solved back, channels come out per node.
#include <gtest/gtest.h>

#include <cmath>

#include "rigcast/retarget/rig_solver.h"
#include "skinned_face.h"

namespace rigcast {
namespace {

using test::kDeg;

struct Bound {
  test::Rig rig = test::make_rig();
  CorrespondenceMap map;
  RigBinding binding;
};

void bind(Bound& b, const std::string& type) {
  b.map.file = "map.json";
  b.map.solver_type = type;
  for (size_t i = 0; i < b.rig.vertices.size(); ++i)
    b.map.markers.push_back({"m" + std::to_string(i), b.rig.vertices[i]});
  JointCorrespondence jaw;
  jaw.name = "jaw";
  jaw.hinge = true;
  jaw.axis = Eigen::Vector3d(1, 0.1, 0).normalized();
  jaw.min_deg = -10, jaw.max_deg = 40;
  b.map.solver.set_joints("joints", {jaw});
  b.binding.character = &b.rig.c;
  b.binding.map = &b.map;
  b.binding.mesh = 0;
  b.binding.points = b.rig.points;
}

// A hinge-only bone solver, to generate data with the same forward model the solvers use.
BoneSolver generator(const test::Rig& r) {
  BoneSolverSettings st;
  BoneJoint jaw{r.c.find_node("jaw")};
  jaw.hinge = true;
  jaw.axis = Eigen::Vector3d(1, 0.1, 0).normalized();
  st.joints = {jaw};
  std::vector<uint8_t> used(r.points.cols(), 1);
  return *bone_precomputation(r.c, 0, r.points, r.skin, used, st);
}

double max_angle_error_deg(const RotationChannel& rc, const Eigen::Quaterniond& r0,
                           const Eigen::Vector3d& axis, const Eigen::RowVectorXd& angles) {
  double worst = 0;
  for (Eigen::Index t = 0; t < angles.size(); ++t) {
    const Eigen::Quaterniond q(rc.values(3, t), rc.values(0, t), rc.values(1, t), rc.values(2, t));
    const Eigen::Quaterniond e = r0 * Eigen::Quaterniond(Eigen::AngleAxisd(angles[t], axis));
    worst = std::max(worst, q.angularDistance(e) / kDeg);
  }
  return worst;
}

TEST(BoneRigSolver, KnownJawAnglesAreSolvedBack) {
  Bound b;
  bind(b, "bone");
  auto solver = make_rig_solver("bone", b.binding);
  ASSERT_TRUE(solver.ok()) << solver.status().message();
  EXPECT_STREQ((*solver)->type(), "bone");
  const BoneSolver gen = generator(b.rig);
  const int frames = 90;
  Eigen::MatrixXd angles(1, frames);
  for (int t = 0; t < frames; ++t) angles(0, t) = (15 + 14 * std::sin(0.11 * t)) * kDeg;
  const Eigen::MatrixXd y = test::targets_of(gen, angles);
  AnimationClip clip;
  ClipReport rep;
  ASSERT_TRUE((*solver)->solve(y, clip, rep).ok());
  ASSERT_EQ(clip.rotations.size(), 1u);
  EXPECT_EQ(clip.rotations[0].node, b.rig.c.find_node("jaw"));
  EXPECT_TRUE(clip.weights.empty());
  const int jaw = b.rig.c.find_node("jaw");
  const double err = max_angle_error_deg(clip.rotations[0], b.rig.c.nodes[jaw].rotation,
                                         gen.settings.joints[0].axis, angles.row(0));
  std::cout << "bone: largest jaw angle error " << err << " degrees\n";
  EXPECT_LT(err, 1e-6);  // the goal is 0.1 degrees
  EXPECT_LT(rep.fit_rmse_mm, 1e-8);
}

TEST(HybridRigSolver, KnownWeightsAndJawAngleAreSolvedBack) {
  Bound b;
  bind(b, "hybrid");
  auto solver = make_rig_solver("hybrid", b.binding);
  ASSERT_TRUE(solver.ok()) << solver.status().message();
  const BoneSolver gen = generator(b.rig);
  const int frames = 80, n = static_cast<int>(b.rig.points.cols());
  Eigen::MatrixXd angles(1, frames), w(3, frames);
  for (int t = 0; t < frames; ++t) {
    angles(0, t) = (12 + 10 * std::sin(0.09 * t)) * kDeg;
    w.col(t) << std::clamp(0.5 + 0.6 * std::sin(0.05 * t), 0.0, 1.0),
        0.4 + 0.3 * std::cos(0.07 * t), std::clamp(0.6 * std::sin(0.13 * t + 1), 0.0, 1.0);
  }
  // Offsets D w at the points, then skinning: the shapes ride on the jaw.
  Eigen::MatrixXd offsets(3 * n, frames);
  const CharacterMesh& m = b.rig.c.meshes[0];
  for (int t = 0; t < frames; ++t)
    for (int i = 0; i < n; ++i) {
      Eigen::Vector3d d = Eigen::Vector3d::Zero();
      for (int k = 0; k < 3; ++k) d += w(k, t) * m.targets[k].deltas.col(b.rig.vertices[i]);
      offsets.block<3, 1>(3 * i, t) = d;
    }
  const Eigen::MatrixXd y = test::targets_of(gen, angles, &offsets);
  AnimationClip clip;
  ClipReport rep;
  ASSERT_TRUE((*solver)->solve(y, clip, rep).ok());
  ASSERT_EQ(clip.rotations.size(), 1u);
  ASSERT_EQ(clip.weights.size(), 1u);
  const int jaw = b.rig.c.find_node("jaw");
  const double err = max_angle_error_deg(clip.rotations[0], b.rig.c.nodes[jaw].rotation,
                                         gen.settings.joints[0].axis, angles.row(0));
  const double werr = (clip.weights[0].values - w).cwiseAbs().maxCoeff();
  std::cout << "hybrid: largest jaw angle error " << err << " degrees, weight error " << werr
            << "\n";
  EXPECT_LT(err, 0.1);
  EXPECT_LT(werr, 1e-3);
  EXPECT_LT(rep.fit_rmse_mm, 1e-6);
}

TEST(RigSolverRegistry, ListsTheThreeSolvers) {
  std::vector<std::string> types;
  for (const auto& e : rig_solver_registry()) types.push_back(e.type);
  EXPECT_EQ(types, (std::vector<std::string>{"blendshape", "bone", "hybrid"}));
  Bound b;
  bind(b, "bone");
  auto bad = make_rig_solver("muscle", b.binding);
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.status().message().find("blendshape, bone, hybrid"), std::string::npos);
  b.map.solver.set_joints("joints", {});
  auto none = make_rig_solver("bone", b.binding);
  ASSERT_FALSE(none.ok());
  EXPECT_NE(none.status().message().find("map.json: solver.joints"), std::string::npos);
}

}  // namespace
}  // namespace rigcast
