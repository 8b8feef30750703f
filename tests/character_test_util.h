// Shared by tests that look at skinned characters.
#pragma once

#include <Eigen/Core>

#include "rigcast/rig/character.h"

namespace rigcast::test {

// Rest-pose skinned positions: sum_k w_k * world(joint_k) * inverse_bind_k * v (glTF ignores the
// skinned mesh node's own transform).
inline Eigen::Matrix3Xd skinned_rest(const Character& c) {
  const CharacterMesh& m = c.meshes[0];
  const CharacterSkin& s = c.skins[c.nodes[m.nodes.at(0)].skin];
  std::vector<Eigen::Matrix4d> joint(s.joints.size());
  for (size_t j = 0; j < s.joints.size(); ++j)
    joint[j] = node_world_transform(c, s.joints[j]).matrix() * s.inverse_bind[j];
  Eigen::Matrix3Xd out(3, m.neutral.cols());
  for (Eigen::Index v = 0; v < m.neutral.cols(); ++v) {
    Eigen::Vector4d p = Eigen::Vector4d::Zero();
    for (int k = 0; k < 4; ++k)
      p += m.weights(k, v) * (joint[m.joints(k, v)] * m.neutral.col(v).homogeneous());
    out.col(v) = p.head<3>();
  }
  return out;
}

}  // namespace rigcast::test
