// Cameras that look at a character's face: aimed along the face's outward normal (the mean
// normal at the map's points), up from the chin to the forehead where the map names them, framed
// on the points. Shared by the retarget contact sheets and the map previews.
#pragma once

#include <Eigen/Core>
#include <utility>
#include <vector>

#include "rigcast/media/marker_render.h"
#include "rigcast/retarget/correspondence_map.h"
#include "rigcast/rig/character.h"

namespace rigcast {

// The mesh vertices the map's points are made of, and per point its (vertex slot, weight)
// terms: the points of a posed mesh without posing all of it.
struct PointStencil {
  std::vector<int> vertices;
  std::vector<std::vector<std::pair<int, double>>> terms;  // one per marker
};
PointStencil point_stencil(const CharacterMesh& mesh, const CorrespondenceMap& map);

// 3 x N: the points, from `posed` (3 x stencil.vertices.size(), the stencil's vertices posed).
Eigen::Matrix3Xd stencil_points(const PointStencil& stencil, const Eigen::Matrix3Xd& posed);

// Outward direction of the face: the mean of the area-weighted normals of the triangles at
// `vertices` (+Z when there are none).
Eigen::Vector3d face_front(const CharacterMesh& mesh, const std::vector<int>& vertices);

// Up: the file's axis nearest the chin-to-forehead line where the map's marker names say which
// points those are (`points`: 3 x N, the map's points, any units), else +Y (+Z for a face looking
// along Y). Not made perpendicular to `front`.
Eigen::Vector3d face_up(const CorrespondenceMap& map, const Eigen::Matrix3Xd& points,
                        const Eigen::Vector3d& front);

// A width x height camera on the face, turned by `turn_degrees` about the face's up axis (0 =
// front, 35 = three quarters, 90 = profile). `vertices`: the mesh vertices the map's points are
// made of; `points_mm`: 3 x N, the points in mm (mesh space times map.mesh_unit_mm).
Camera face_camera(const CharacterMesh& mesh, const CorrespondenceMap& map,
                   const std::vector<int>& vertices, const Eigen::Matrix3Xd& points_mm, int width,
                   int height, double turn_degrees);

}  // namespace rigcast
