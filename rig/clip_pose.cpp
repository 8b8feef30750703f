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

Eigen::Matrix3Xd posed_vertices(const Character& c, int mesh_index, const AnimationClip& clip,
                                int frame, const std::vector<int>* subset,
                                const std::vector<int>* weighed) {
  if (mesh_index < 0 || mesh_index >= static_cast<int>(c.meshes.size())) return {};
  const CharacterMesh& mesh = c.meshes[mesh_index];
  frame = std::clamp(frame, 0, std::max(0, clip.frames - 1));
  const Eigen::Index nv = mesh.neutral.cols();
  std::vector<int> all;
  if (!subset) {
    all.resize(nv);
    for (Eigen::Index i = 0; i < nv; ++i) all[i] = static_cast<int>(i);
  }
  const std::vector<int>& idx = subset ? *subset : all;
  Eigen::Matrix3Xd out(3, idx.size());
  // Morph weights: the clip's channel on a node that instantiates this mesh.
  const Eigen::VectorXd* weights = nullptr;
  Eigen::VectorXd w;
  for (const WeightChannel& ch : clip.weights)
    if (std::find(mesh.nodes.begin(), mesh.nodes.end(), ch.node) != mesh.nodes.end() &&
        frame < ch.values.cols() &&
        ch.values.rows() == static_cast<Eigen::Index>(mesh.targets.size())) {
      w = ch.values.col(frame);
      weights = &w;
      break;
    }
  for (size_t k = 0; k < idx.size(); ++k) {
    const int v = idx[k];
    if (v < 0 || v >= nv) {
      out.col(k).setConstant(NAN);
      continue;
    }
    Eigen::Vector3d p = mesh.neutral.col(v);
    if (weights)
      for (size_t j = 0; j < mesh.targets.size(); ++j)
        if ((*weights)[j] != 0) p += (*weights)[j] * mesh.targets[j].deltas.col(v);
    out.col(k) = p;
  }
  // Skinning, when the mesh has a skin and the clip moves nodes.
  int skin = -1;
  for (int n : mesh.nodes)
    if (n >= 0 && n < static_cast<int>(c.nodes.size()) && c.nodes[n].skin >= 0)
      skin = c.nodes[n].skin;
  if (skin < 0 || mesh.joints.cols() != nv || (clip.rotations.empty() && clip.translations.empty()))
    return out;
  const CharacterSkin& sk = c.skins[skin];
  const std::vector<Eigen::Matrix4d> pose = posed_world(c, AnimationClip{}, 0);  // rest
  const std::vector<Eigen::Matrix4d> now = posed_world(c, clip, frame);
  auto joint_matrix = [&](const std::vector<Eigen::Matrix4d>& world, int j) -> Eigen::Matrix4d {
    if (j < 0 || j >= static_cast<int>(sk.joints.size())) return Eigen::Matrix4d::Identity();
    const int node = sk.joints[j];
    const Eigen::Matrix4d ibm = j < static_cast<int>(sk.inverse_bind.size())
                                    ? sk.inverse_bind[j]
                                    : Eigen::Matrix4d::Identity();
    return node >= 0 && node < static_cast<int>(world.size()) ? Eigen::Matrix4d(world[node] * ibm)
                                                              : ibm;
  };
  // The rest transform of the joint with the most weight on `weighed`: skinned positions go
  // back into mesh space through its inverse.
  std::vector<double> total(sk.joints.size(), 0.0);
  auto weigh = [&](Eigen::Index v) {
    if (v < 0 || v >= nv) return;
    for (int k = 0; k < 4; ++k) {
      const int j = mesh.joints(k, v);
      if (j >= 0 && j < static_cast<int>(total.size())) total[j] += mesh.weights(k, v);
    }
  };
  if (weighed)
    for (int v : *weighed) weigh(v);
  else
    for (Eigen::Index v = 0; v < nv; ++v) weigh(v);
  const int main =
      total.empty()
          ? -1
          : static_cast<int>(std::max_element(total.begin(), total.end()) - total.begin());
  const Eigen::Matrix4d back = joint_matrix(pose, main).inverse();
  std::vector<Eigen::Matrix4d> skinning(sk.joints.size());
  for (size_t j = 0; j < sk.joints.size(); ++j)
    skinning[j] = back * joint_matrix(now, static_cast<int>(j));
  for (size_t k = 0; k < idx.size(); ++k) {
    const int v = idx[k];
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
