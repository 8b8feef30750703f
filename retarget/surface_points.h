// Correspondence points on a character mesh: the neutral positions q_i and, per morph target,
// the deltas at those points, for a map's markers (vertices or barycentric surface points).
#pragma once

#include <Eigen/Core>
#include <vector>

#include "rigcast/core/status.h"
#include "rigcast/retarget/correspondence_map.h"
#include "rigcast/rig/character.h"

namespace rigcast {

// Index of the map's mesh in the character: by name, by decimal index, or (empty) the mesh
// with the most morph targets.
Expected<int> map_mesh_index(const Character& character, const CorrespondenceMap& map);

// 3 x N, mesh space (file units): the map's markers on the neutral mesh.
Expected<Eigen::Matrix3Xd> surface_points(const CharacterMesh& mesh, const CorrespondenceMap& map);

// 3N x K, mesh space: the deltas of every target of `mesh` at the map's points (D of the solve);
// column k belongs to mesh.targets[k].
Eigen::MatrixXd surface_deltas(const CharacterMesh& mesh, const CorrespondenceMap& map);

// A point on the mesh surface nearest to p (mesh space): triangle and barycentric weights.
struct SurfaceHit {
  int triangle = -1;
  Eigen::Vector3d barycentric = Eigen::Vector3d::Zero();
  Eigen::Vector3d point = Eigen::Vector3d::Zero();
  double distance = 0;
};
SurfaceHit closest_surface_point(const CharacterMesh& mesh, const Eigen::Vector3d& p);

}  // namespace rigcast
