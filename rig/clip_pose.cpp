#include "rigcast/rig/clip_pose.h"

#include <Eigen/Geometry>
#include <Eigen/LU>
#include <algorithm>
#include <cmath>

namespace rigcast {
namespace {

// Model-space transforms of every node with the clip's channels at `frame` applied.
std::vector<Eigen::Matrix4d> posed_world(const Character& c, const AnimationClip& clip, int frame) {
  std::vector<Eigen::Vector3d> t(c.nodes.size()), s(c.nodes.size());
  std::vector<Eigen::Quaterniond> r(c.nodes.size());
  for (size_t i = 0; i < c.nodes.size(); ++i) {
    t[i] = c.nodes[i].translation;
    r[i] = c.nodes[i].rotation.normalized();
    s[i] = c.nodes[i].scale;
  }
  for (const RotationChannel& ch : clip.rotations)
    if (ch.node >= 0 && ch.node < static_cast<int>(c.nodes.size()) && frame < ch.values.cols()) {
      const Eigen::Vector4d q = ch.values.col(frame);
      r[ch.node] = Eigen::Quaterniond(q[3], q[0], q[1], q[2]).normalized();
    }
  for (const TranslationChannel& ch : clip.translations)
    if (ch.node >= 0 && ch.node < static_cast<int>(c.nodes.size()) && frame < ch.values.cols())
      t[ch.node] = ch.values.col(frame);
  std::vector<Eigen::Matrix4d> world(c.nodes.size());
  std::vector<char> done(c.nodes.size(), 0);
  // Parents before children: nodes are a forest, so a depth-first walk from each root.
  std::vector<int> stack;
  for (size_t i = 0; i < c.nodes.size(); ++i)
    if (c.nodes[i].parent < 0) stack.push_back(static_cast<int>(i));
  while (!stack.empty()) {
    const int n = stack.back();
    stack.pop_back();
    if (done[n]) continue;
    done[n] = 1;
    Eigen::Affine3d local = Eigen::Affine3d::Identity();
    local.translate(t[n]);
    local.rotate(r[n]);
    local.scale(s[n]);
    const int p = c.nodes[n].parent;
    world[n] = p >= 0 && done[p] ? Eigen::Matrix4d(world[p] * local.matrix()) : local.matrix();
    for (int ch : c.nodes[n].children)
      if (ch >= 0 && ch < static_cast<int>(c.nodes.size())) stack.push_back(ch);
  }
  for (size_t i = 0; i < c.nodes.size(); ++i)
    if (!done[i]) world[i] = Eigen::Matrix4d::Identity();
  return world;
}

}  // namespace

ClipPoser::ClipPoser(const Character& c, int mesh, const std::vector<int>* weighed)
    : c_(c), mesh_(mesh) {
  if (mesh < 0 || mesh >= static_cast<int>(c.meshes.size())) {
    mesh_ = -1;
    return;
  }
  const CharacterMesh& m = c.meshes[mesh];
  for (int n : m.nodes)
    if (n >= 0 && n < static_cast<int>(c.nodes.size()) && c.nodes[n].skin >= 0)
      skin_ = c.nodes[n].skin;
  if (skin_ < 0 || m.joints.cols() != m.neutral.cols()) {
    skin_ = -1;
    return;
  }
  // The rest transform of the joint with the most weight on `weighed`: skinned positions go
  // back into mesh space through its inverse.
  const CharacterSkin& sk = c.skins[skin_];
  std::vector<double> total(sk.joints.size(), 0.0);
  auto weigh = [&](Eigen::Index v) {
    if (v < 0 || v >= m.neutral.cols()) return;
    for (int k = 0; k < 4; ++k) {
      const int j = m.joints(k, v);
      if (j >= 0 && j < static_cast<int>(total.size())) total[j] += m.weights(k, v);
    }
  };
  if (weighed)
    for (int v : *weighed) weigh(v);
  else
    for (Eigen::Index v = 0; v < m.neutral.cols(); ++v) weigh(v);
  const int main =
      total.empty()
          ? -1
          : static_cast<int>(std::max_element(total.begin(), total.end()) - total.begin());
  back_ = joint_matrix(posed_world(c, AnimationClip{}, 0), main).inverse();
}

Eigen::Matrix4d ClipPoser::joint_matrix(const std::vector<Eigen::Matrix4d>& world, int j) const {
  const CharacterSkin& sk = c_.skins[skin_];
  if (j < 0 || j >= static_cast<int>(sk.joints.size())) return Eigen::Matrix4d::Identity();
  const int node = sk.joints[j];
  const Eigen::Matrix4d ibm = j < static_cast<int>(sk.inverse_bind.size())
                                  ? sk.inverse_bind[j]
                                  : Eigen::Matrix4d::Identity();
  return node >= 0 && node < static_cast<int>(world.size()) ? Eigen::Matrix4d(world[node] * ibm)
                                                            : ibm;
}

Eigen::Matrix3Xd ClipPoser::pose(const AnimationClip& clip, int frame,
                                 const std::vector<int>* subset) const {
  if (mesh_ < 0) return {};
  const CharacterMesh& mesh = c_.meshes[mesh_];
  frame = std::clamp(frame, 0, std::max(0, clip.frames - 1));
  const Eigen::Index nv = mesh.neutral.cols();
  const Eigen::Index count = subset ? static_cast<Eigen::Index>(subset->size()) : nv;
  auto vertex = [&](Eigen::Index k) { return subset ? (*subset)[k] : static_cast<int>(k); };
  Eigen::Matrix3Xd out(3, count);
  // Morph weights: the clip's channel on a node that instantiates this mesh.
  const WeightChannel* weights = nullptr;
  for (const WeightChannel& ch : clip.weights)
    if (std::find(mesh.nodes.begin(), mesh.nodes.end(), ch.node) != mesh.nodes.end() &&
        frame < ch.values.cols() &&
        ch.values.rows() == static_cast<Eigen::Index>(mesh.targets.size())) {
      weights = &ch;
      break;
    }
  for (Eigen::Index k = 0; k < count; ++k) {
    const int v = vertex(k);
    if (v < 0 || v >= nv) {
      out.col(k).setConstant(NAN);
      continue;
    }
    Eigen::Vector3d p = mesh.neutral.col(v);
    if (weights)
      for (size_t j = 0; j < mesh.targets.size(); ++j)
        if (const double wj = weights->values(j, frame); wj != 0)
          p += wj * mesh.targets[j].deltas.col(v);
    out.col(k) = p;
  }
  // Skinning, when the mesh has a skin and the clip moves nodes.
  if (skin_ < 0 || (clip.rotations.empty() && clip.translations.empty())) return out;
  const std::vector<Eigen::Matrix4d> now = posed_world(c_, clip, frame);
  const size_t joints = c_.skins[skin_].joints.size();
  std::vector<Eigen::Matrix4d> skinning(joints);
  for (size_t j = 0; j < joints; ++j) skinning[j] = back_ * joint_matrix(now, static_cast<int>(j));
  for (Eigen::Index k = 0; k < count; ++k) {
    const int v = vertex(k);
    if (v < 0 || v >= nv) continue;
    const Eigen::Vector4d p(out(0, k), out(1, k), out(2, k), 1.0);
    Eigen::Vector4d q = Eigen::Vector4d::Zero();
    double sum = 0;
    for (int i = 0; i < 4; ++i) {
      const double wt = mesh.weights(i, v);
      const int j = mesh.joints(i, v);
      if (!(wt > 0) || j < 0 || j >= static_cast<int>(skinning.size())) continue;
      q += wt * (skinning[j] * p);
      sum += wt;
    }
    if (sum > 0) out.col(k) = q.head<3>() / sum;
  }
  return out;
}

}  // namespace rigcast
