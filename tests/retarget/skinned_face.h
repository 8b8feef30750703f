// A synthetic skinned face for the bone and hybrid solver tests, with a hierarchy like the
// Rocketbox glTF: a root with scale 0.01 and a -90 degree rotation above the head.
#pragma once

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include "rigcast/retarget/solve/bone_solve.h"
#include "rigcast/rig/character.h"

namespace rigcast::test {

inline constexpr double kDeg = M_PI / 180;

// root (scale 0.01, -90 deg about x) > head > jaw, lip_l, lip_r (lips under the jaw) and brow.
// A 10 x 10 sheet in mesh space (cm), bind = rest: IBM_k = G_k^-1 * root world.
struct Rig {
  Character c;
  Eigen::Matrix3Xd points;  // the correspondence points (every 3rd vertex)
  std::vector<std::vector<SkinInfluence>> skin;
  std::vector<int> vertices;  // the points' vertex indices
};

inline int add_node(Character& c, const std::string& name, int parent, const Eigen::Vector3d& t,
                    const Eigen::Quaterniond& r,
                    const Eigen::Vector3d& s = Eigen::Vector3d::Ones()) {
  CharacterNode n;
  n.name = name;
  n.parent = parent;
  n.translation = t;
  n.rotation = r;
  n.scale = s;
  c.nodes.push_back(n);
  const int i = static_cast<int>(c.nodes.size()) - 1;
  if (parent >= 0) c.nodes[parent].children.push_back(i);
  return i;
}

inline Rig make_rig() {
  Rig r;
  Character& c = r.c;
  c.file = "synthetic";
  const int root =
      add_node(c, "root", -1, {0, 0, 0},
               Eigen::Quaterniond(Eigen::AngleAxisd(-90 * kDeg, Eigen::Vector3d::UnitX())),
               Eigen::Vector3d::Constant(0.01));
  const int head = add_node(c, "head", root, {0, 0, 150},
                            Eigen::Quaterniond(Eigen::AngleAxisd(0.3, Eigen::Vector3d::UnitY())));
  const int jaw = add_node(c, "jaw", head, {0, -2, 1},
                           Eigen::Quaterniond(Eigen::AngleAxisd(0.2, Eigen::Vector3d::UnitZ())));
  const int lip_l = add_node(c, "lip_l", jaw, {2, -4, 1}, Eigen::Quaterniond::Identity());
  const int lip_r = add_node(c, "lip_r", jaw, {-2, -4, 1}, Eigen::Quaterniond::Identity());
  const int brow = add_node(c, "brow", head, {0, 4, 1}, Eigen::Quaterniond::Identity(),
                            Eigen::Vector3d(1, 1.2, 0.9));  // a non-uniform scale on purpose
  const int mesh_node = add_node(c, "face", root, {0, 0, 0}, Eigen::Quaterniond::Identity());
  c.nodes[mesh_node].mesh = 0;
  c.nodes[mesh_node].skin = 0;
  CharacterSkin sk;
  sk.joints = {head, jaw, lip_l, lip_r, brow};
  const Eigen::Matrix4d root_world = node_world_transform(c, root).matrix();
  for (int j : sk.joints)
    sk.inverse_bind.push_back(node_world_transform(c, j).matrix().inverse() * root_world);
  c.skins.push_back(sk);
  CharacterMesh m;
  m.name = "face";
  m.nodes = {mesh_node};
  const int n = 10;
  m.neutral.resize(3, n * n);
  m.joints.setZero(4, n * n);
  m.weights.setZero(4, n * n);
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j) {
      const int v = i * n + j;
      const double x = (i - 4.5) * 1.2, y = (j - 4.5) * 1.2;
      m.neutral.col(v) << x, y, 156 - 0.03 * x * x;
      // Jaw below y = -1, blended across the band around it; lips at the mouth corners; brow on
      // top.
      const double jw = std::clamp((-y - 0.5) / 2.0, 0.0, 1.0);
      double lip = 0;
      int lip_joint = 0;
      if (y < -1.5 && y > -4.5 && std::abs(x) > 2) lip = 0.5, lip_joint = x > 0 ? 2 : 3;
      const double bw = y > 2.5 ? 0.7 : 0;
      m.joints.col(v) << 0, 1, lip_joint, 4;
      m.weights.col(v) << (1 - jw) * (1 - bw), jw * (1 - lip), jw * lip, (1 - jw) * bw;
    }
  // Three shapes, for the hybrid solver: smile (mouth corners out and up), browUp, pucker.
  const char* names[] = {"smile", "browUp", "pucker"};
  for (int k = 0; k < 3; ++k) {
    MorphTarget mt;
    mt.name = names[k];
    mt.deltas.resize(3, n * n);
    for (int v = 0; v < n * n; ++v) {
      const double x = m.neutral(0, v), y = m.neutral(1, v);
      if (k == 0) mt.deltas.col(v) << 0.3 * x / 5, 0.5 * std::exp(-(y + 3) * (y + 3) / 4), 0;
      if (k == 1) mt.deltas.col(v) << 0, 0.6 * std::max(0.0, y / 5), 0.1;
      if (k == 2)
        mt.deltas.col(v) << -0.2 * x / 5, 0, 0.7 * std::exp(-(x * x + (y + 3) * (y + 3)) / 6);
    }
    m.targets.push_back(mt);
  }
  m.primitive_offsets = {0};
  m.triangles.resize(3, 0);
  c.meshes.push_back(m);
  for (int v = 0; v < n * n; v += 3) {
    r.vertices.push_back(v);
    r.points.conservativeResize(3, r.points.cols() + 1);
    r.points.col(r.points.cols() - 1) = m.neutral.col(v);
    std::vector<SkinInfluence> infl;
    for (int k = 0; k < 4; ++k)
      if (m.weights(k, v) > 0) infl.push_back({m.joints(k, v), m.weights(k, v)});
    r.skin.push_back(infl);
  }
  return r;
}

// The skinned points for `dofs` (P x T), with optional rest offsets (3N x T): 3N x T.
inline Eigen::MatrixXd targets_of(const BoneSolver& bs, const Eigen::MatrixXd& dofs,
                                  const Eigen::MatrixXd* offsets = nullptr) {
  Eigen::MatrixXd y(3 * bs.points, dofs.cols());
  std::vector<Eigen::Matrix4d> world(bs.nodes.size());
  Eigen::Matrix3Xd p;
  for (Eigen::Index t = 0; t < dofs.cols(); ++t) {
    bone_pose(bs, dofs.col(t).data(), world.data(), offsets ? offsets->col(t).data() : nullptr, &p);
    y.col(t) = Eigen::Map<const Eigen::VectorXd>(p.data(), p.size());
  }
  return y;
}

}  // namespace rigcast::test
