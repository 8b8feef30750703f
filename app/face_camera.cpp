#include "rigcast/app/face_camera.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cctype>
#include <cmath>
#include <string>

namespace rigcast {

// Outward direction of the face: the mean of the area-weighted vertex normals at the points.
Eigen::Vector3d face_front(const CharacterMesh& mesh, const std::vector<int>& vertices) {
  std::vector<char> want(mesh.neutral.cols(), 0);
  for (int v : vertices)
    if (v >= 0 && v < mesh.neutral.cols()) want[v] = 1;
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  for (Eigen::Index f = 0; f < mesh.triangles.cols(); ++f) {
    const Eigen::Vector3i t = mesh.triangles.col(f);
    if (!(want[t[0]] || want[t[1]] || want[t[2]])) continue;
    const Eigen::Vector3d n = (mesh.neutral.col(t[1]) - mesh.neutral.col(t[0]))
                                  .cross(mesh.neutral.col(t[2]) - mesh.neutral.col(t[0]));
    if (n.allFinite()) sum += n;
  }
  return sum.norm() > 0 ? Eigen::Vector3d(sum.normalized()) : Eigen::Vector3d::UnitZ();
}

// Up on screen: the axis nearest the chin-to-forehead line where the map names them, else +Y
// (+Z for a face looking along Y). The caller levels the front with it.
Eigen::Vector3d face_up(const CorrespondenceMap& map, const Eigen::Matrix3Xd& points,
                        const Eigen::Vector3d& front) {
  auto lower = [](std::string s) {
    for (char& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
    return s;
  };
  Eigen::Vector3d top = Eigen::Vector3d::Zero(), chin = Eigen::Vector3d::Zero();
  int nt = 0, nc = 0;
  for (size_t i = 0; i < map.markers.size() && i < static_cast<size_t>(points.cols()); ++i) {
    const std::string n = lower(map.markers[i].name);
    if (n.find("forehead") != std::string::npos) top += points.col(i), ++nt;
    if (n.find("chin") != std::string::npos) chin += points.col(i), ++nc;
  }
  // Snapped to the file's nearest axis: the chin-to-forehead line leans back with the face,
  // and characters are modelled standing along an axis (glTF: +Y).
  Eigen::Vector3d up =
      std::abs(front.y()) < 0.9 ? Eigen::Vector3d::UnitY() : Eigen::Vector3d::UnitZ();
  if (nt && nc) {
    const Eigen::Vector3d d = top / nt - chin / nc;
    int axis = 0;
    d.cwiseAbs().maxCoeff(&axis);
    up = Eigen::Vector3d::Unit(axis) * (d[axis] < 0 ? -1.0 : 1.0);
  }
  return up;
}

PointStencil point_stencil(const CharacterMesh& mesh, const CorrespondenceMap& map) {
  PointStencil s;
  auto slot = [&](int v) {
    const auto it = std::find(s.vertices.begin(), s.vertices.end(), v);
    if (it != s.vertices.end()) return static_cast<int>(it - s.vertices.begin());
    s.vertices.push_back(v);
    return static_cast<int>(s.vertices.size()) - 1;
  };
  for (const MarkerCorrespondence& mc : map.markers) {
    std::vector<std::pair<int, double>> t;
    if (mc.vertex >= 0) {
      t.emplace_back(slot(mc.vertex), 1.0);
    } else if (mc.triangle >= 0 && mc.triangle < mesh.triangles.cols()) {
      for (int k = 0; k < 3; ++k)
        t.emplace_back(slot(mesh.triangles(k, mc.triangle)), mc.barycentric[k]);
    }
    s.terms.push_back(std::move(t));
  }
  return s;
}

Eigen::Matrix3Xd stencil_points(const PointStencil& s, const Eigen::Matrix3Xd& posed) {
  Eigen::Matrix3Xd p = Eigen::Matrix3Xd::Zero(3, s.terms.size());
  for (size_t i = 0; i < s.terms.size(); ++i) {
    if (s.terms[i].empty()) p.col(i).setConstant(NAN);
    for (const auto& [slot, w] : s.terms[i]) p.col(i) += w * posed.col(slot);
  }
  return p;
}

Camera face_camera(const CharacterMesh& mesh, const CorrespondenceMap& map,
                   const std::vector<int>& vertices, const Eigen::Matrix3Xd& points_mm, int width,
                   int height, double turn_degrees) {
  // Up first (chin to forehead where named), then the front level with it: the mean normal of
  // a face leans towards whichever of brow and jaw carries more of the points.
  Eigen::Vector3d front = face_front(mesh, vertices);
  const Eigen::Vector3d up = face_up(map, points_mm, front);
  Eigen::Vector3d level = front - front.dot(up) * up;
  if (level.norm() < 1e-3) level = up.unitOrthogonal();  // a face looking straight up or down
  front = level.normalized();
  // Characters are modelled facing an axis too (glTF: +Z): snap to it when the face is within
  // 30 degrees of one, so an uneven marker set does not turn the view.
  int axis = 0;
  front.cwiseAbs().maxCoeff(&axis);
  if (std::abs(front[axis]) > std::cos(M_PI / 6) && std::abs(up[axis]) < 1e-9)
    front = Eigen::Vector3d::Unit(axis) * (front[axis] < 0 ? -1.0 : 1.0);
  CameraFit fit;
  fit.width = width;
  fit.height = height;
  fit.up = up;
  fit.front = Eigen::AngleAxisd(turn_degrees * M_PI / 180.0, up) * front;
  fit.fill = 0.9;
  return fit_camera(points_mm, fit);
}

}  // namespace rigcast
