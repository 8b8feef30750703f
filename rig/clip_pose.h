// A character posed by one frame of an animation clip, as a player of the written glTF would
// show it: the mesh's morph weights first, then linear-blend skinning with the clip's joint
// rotations and translations (nodes without a channel stay at rest).
#pragma once

#include <Eigen/Core>
#include <vector>

#include "rigcast/rig/animation_clip.h"
#include "rigcast/rig/character.h"

namespace rigcast {

// Poses one mesh of a character, frame by frame. Built once per mesh: the skin and the rest
// transform skinned positions are taken back through are found then, not per frame.
class ClipPoser {
 public:
  // For a skinned mesh, skinned positions go back into mesh space through the rest transform
  // of the joint with the most weight on `weighed` (default: every vertex; the bone solver
  // weighs its correspondence points), so the bones' motion shows as motion of the mesh; where
  // the file's bind pose is its rest pose, the rest pose gives the neutral vertices.
  ClipPoser(const Character& character, int mesh, const std::vector<int>* weighed = nullptr);

  // Vertices of the mesh at frame `frame` of `clip` (clamped to the clip), 3 x V in the mesh's
  // own space (file units), or only the vertices in `subset` (3 x subset.size(), in that
  // order). Out-of-range indices in `subset` give NaN columns; a bad mesh index gives 3 x 0.
  Eigen::Matrix3Xd pose(const AnimationClip& clip, int frame,
                        const std::vector<int>* subset = nullptr) const;

 private:
  Eigen::Matrix4d joint_matrix(const std::vector<Eigen::Matrix4d>& world, int joint) const;

  const Character& c_;
  int mesh_ = -1;
  int skin_ = -1;                                       // -1: not skinned
  Eigen::Matrix4d back_ = Eigen::Matrix4d::Identity();  // skinned -> mesh space
};

}  // namespace rigcast
