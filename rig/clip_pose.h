// A character posed by one frame of an animation clip, as a player of the written glTF would
// show it: the mesh's morph weights first, then linear-blend skinning with the clip's joint
// rotations and translations (nodes without a channel stay at rest).
#pragma once

#include <Eigen/Core>
#include <vector>

#include "rigcast/rig/animation_clip.h"
#include "rigcast/rig/character.h"

namespace rigcast {

// Vertices of mesh `mesh` at frame `frame` of `clip` (frame clamped to the clip), 3 x V in the
// mesh's own space (file units), or only the vertices in `subset` (3 x subset.size(), in that
// order) when it is given. For a skinned mesh the skinned positions are taken back into mesh
// space through the rest transform of the joint with the most weight on `weighed` (default:
// every vertex; the bone solver weighs its correspondence points), so the bones' motion shows
// as motion of the mesh; where the file's bind pose is its rest pose, the rest pose gives the
// neutral vertices. Out-of-range indices in `subset` give NaN columns.
Eigen::Matrix3Xd posed_vertices(const Character& c, int mesh, const AnimationClip& clip, int frame,
                                const std::vector<int>* subset = nullptr,
                                const std::vector<int>* weighed = nullptr);

}  // namespace rigcast
