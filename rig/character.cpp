#include "rigcast/rig/character.h"

#include <Eigen/SVD>
#include <string>
#include <vector>

namespace rigcast {

int Character::find_node(const std::string& name) const {
  for (size_t i = 0; i < nodes.size(); ++i)
    if (nodes[i].name == name) return static_cast<int>(i);
  return -1;
}

int Character::find_mesh(const std::string& name) const {
  for (size_t i = 0; i < meshes.size(); ++i)
    if (meshes[i].name == name) return static_cast<int>(i);
  return -1;
}

namespace {

std::string node_label(const Character& c, size_t i) {
  return "node " + std::to_string(i) +
         (c.nodes[i].name.empty() ? "" : " '" + c.nodes[i].name + "'");
}

}  // namespace

Status Character::Validate() const {
  const int n = static_cast<int>(nodes.size());
  for (size_t i = 0; i < nodes.size(); ++i) {
    const CharacterNode& node = nodes[i];
    if (node.parent < -1 || node.parent >= n || node.parent == static_cast<int>(i))
      return InvalidInput(node_label(*this, i) + ": parent " + std::to_string(node.parent) +
                          " out of range");
    if (node.parent >= 0) {
      const auto& siblings = nodes[node.parent].children;
      int hits = 0;
      for (int ch : siblings) hits += ch == static_cast<int>(i);
      if (hits != 1)
        return InvalidInput(node_label(*this, i) + ": listed " + std::to_string(hits) +
                            " times among its parent's children, expected once");
    }
    for (int ch : node.children) {
      if (ch < 0 || ch >= n)
        return InvalidInput(node_label(*this, i) + ": child " + std::to_string(ch) +
                            " out of range");
      if (nodes[ch].parent != static_cast<int>(i))
        return InvalidInput(node_label(*this, i) + ": child " + std::to_string(ch) +
                            " has parent " + std::to_string(nodes[ch].parent));
    }
    if (node.mesh < -1 || node.mesh >= static_cast<int>(meshes.size()))
      return InvalidInput(node_label(*this, i) + ": mesh " + std::to_string(node.mesh) +
                          " out of range");
    if (node.skin < -1 || node.skin >= static_cast<int>(skins.size()))
      return InvalidInput(node_label(*this, i) + ": skin " + std::to_string(node.skin) +
                          " out of range");
    if (!node.translation.allFinite() || !node.scale.allFinite() ||
        !node.rotation.coeffs().allFinite() || node.rotation.norm() < 1e-12)
      return InvalidInput(node_label(*this, i) + ": non-finite transform or zero rotation");
    if (node.mesh >= 0 && node.skin >= 0) {
      const CharacterMesh& mesh = meshes[node.mesh];
      const Eigen::Index joints = static_cast<Eigen::Index>(skins[node.skin].joints.size());
      if (mesh.joints.size() > 0 && mesh.joints.maxCoeff() >= joints)
        return InvalidInput(node_label(*this, i) + ": mesh joint index " +
                            std::to_string(mesh.joints.maxCoeff()) + " out of range of skin " +
                            std::to_string(node.skin) + " with " + std::to_string(joints) +
                            " joints");
    }
  }
  // Parents agree with children, so each node has at most one parent; a cycle would have no root.
  for (size_t i = 0; i < nodes.size(); ++i) {
    int steps = 0;
    for (int p = static_cast<int>(i); p >= 0; p = nodes[p].parent)
      if (++steps > n) return InvalidInput(node_label(*this, i) + ": its parents form a cycle");
  }
  for (size_t s = 0; s < skins.size(); ++s) {
    const CharacterSkin& skin = skins[s];
    const std::string where = "skin " + std::to_string(s);
    for (int j : skin.joints)
      if (j < 0 || j >= n)
        return InvalidInput(where + ": joint node " + std::to_string(j) + " out of range");
    if (skin.inverse_bind.size() != skin.joints.size())
      return InvalidInput(where + ": expected " + std::to_string(skin.joints.size()) +
                          " inverse bind matrices, found " +
                          std::to_string(skin.inverse_bind.size()));
    if (skin.skeleton < -1 || skin.skeleton >= n)
      return InvalidInput(where + ": skeleton node " + std::to_string(skin.skeleton) +
                          " out of range");
  }
  for (size_t m = 0; m < meshes.size(); ++m) {
    const CharacterMesh& mesh = meshes[m];
    const std::string where = "mesh " + std::to_string(m) + " '" + mesh.name + "'";
    const Eigen::Index v = mesh.neutral.cols();
    if (!mesh.neutral.allFinite()) return InvalidInput(where + ": non-finite vertex");
    int prev = -1;
    for (int off : mesh.primitive_offsets) {
      if (off < 0 || off > v || off < prev)
        return InvalidInput(where + ": primitive offset " + std::to_string(off) +
                            " out of order or range");
      prev = off;
    }
    if (!mesh.primitive_offsets.empty() && mesh.primitive_offsets[0] != 0)
      return InvalidInput(where + ": expected primitive 0 at offset 0, found " +
                          std::to_string(mesh.primitive_offsets[0]));
    if (mesh.triangles.size() > 0 &&
        (mesh.triangles.minCoeff() < 0 || mesh.triangles.maxCoeff() >= v))
      return InvalidInput(where + ": triangle index out of range [0, " + std::to_string(v) + ")");
    for (const MorphTarget& t : mesh.targets) {
      if (t.deltas.cols() != v)
        return InvalidInput(where + ": target '" + t.name + "': expected " + std::to_string(v) +
                            " deltas, found " + std::to_string(t.deltas.cols()));
      if (!t.deltas.allFinite())
        return InvalidInput(where + ": target '" + t.name + "': non-finite delta");
    }
    const bool skinned = mesh.joints.size() > 0 || mesh.weights.size() > 0;
    if (skinned && (mesh.joints.cols() != v || mesh.weights.cols() != v))
      return InvalidInput(where + ": expected joints/weights of 4 x " + std::to_string(v) +
                          ", found " + std::to_string(mesh.joints.cols()) + " / " +
                          std::to_string(mesh.weights.cols()) + " columns");
    if (skinned && mesh.joints.minCoeff() < 0)
      return InvalidInput(where + ": negative joint index");
    if (skinned && !mesh.weights.allFinite())
      return InvalidInput(where + ": non-finite skin weight");
    for (int nd : mesh.nodes)
      if (nd < 0 || nd >= n)
        return InvalidInput(where + ": instancing node " + std::to_string(nd) + " out of range");
  }
  return Status::Ok();
}

Eigen::Affine3d node_world_transform(const Character& c, int n) {
  Eigen::Affine3d world = Eigen::Affine3d::Identity();
  int steps = 0;
  for (int i = n;
       i >= 0 && i < static_cast<int>(c.nodes.size()) && steps <= static_cast<int>(c.nodes.size());
       i = c.nodes[i].parent, ++steps) {
    const CharacterNode& node = c.nodes[i];
    Eigen::Affine3d local = Eigen::Affine3d::Identity();
    local.translate(node.translation);
    local.rotate(node.rotation.normalized());
    local.scale(node.scale);
    world = local * world;
  }
  return world;
}

void set_local_transform(const Eigen::Matrix4d& mat, CharacterNode* node) {
  node->translation = mat.block<3, 1>(0, 3);
  Eigen::Matrix3d lin = mat.block<3, 3>(0, 0);
  Eigen::Vector3d s(lin.col(0).norm(), lin.col(1).norm(), lin.col(2).norm());
  if (lin.determinant() < 0) s.x() = -s.x();
  for (int i = 0; i < 3; ++i)
    if (s[i] != 0) lin.col(i) /= s[i];
  Eigen::JacobiSVD<Eigen::Matrix3d> svd(lin, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix3d rot = svd.matrixU() * svd.matrixV().transpose();
  if (rot.determinant() < 0) rot = Eigen::Matrix3d::Identity();
  node->rotation = Eigen::Quaterniond(rot).normalized();
  node->scale = s;
}

}  // namespace rigcast
