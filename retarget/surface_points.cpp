#include "rigcast/retarget/surface_points.h"

#include <limits>

namespace rigcast {
namespace {

// Barycentric weights of the point of triangle (a, b, c) closest to p (Ericson, Real-Time
// Collision Detection, 5.1.5).
Eigen::Vector3d closest_on_triangle(const Eigen::Vector3d& p, const Eigen::Vector3d& a,
                                    const Eigen::Vector3d& b, const Eigen::Vector3d& c) {
  const Eigen::Vector3d ab = b - a, ac = c - a, ap = p - a;
  const double d1 = ab.dot(ap), d2 = ac.dot(ap);
  if (d1 <= 0 && d2 <= 0) return {1, 0, 0};
  const Eigen::Vector3d bp = p - b;
  const double d3 = ab.dot(bp), d4 = ac.dot(bp);
  if (d3 >= 0 && d4 <= d3) return {0, 1, 0};
  const double vc = d1 * d4 - d3 * d2;
  if (vc <= 0 && d1 >= 0 && d3 <= 0) {
    const double v = d1 / (d1 - d3);
    return {1 - v, v, 0};
  }
  const Eigen::Vector3d cp = p - c;
  const double d5 = ab.dot(cp), d6 = ac.dot(cp);
  if (d6 >= 0 && d5 <= d6) return {0, 0, 1};
  const double vb = d5 * d2 - d1 * d6;
  if (vb <= 0 && d2 >= 0 && d6 <= 0) {
    const double w = d2 / (d2 - d6);
    return {1 - w, 0, w};
  }
  const double va = d3 * d6 - d5 * d4;
  if (va <= 0 && (d4 - d3) >= 0 && (d5 - d6) >= 0) {
    const double w = (d4 - d3) / ((d4 - d3) + (d5 - d6));
    return {0, 1 - w, w};
  }
  const double denom = 1 / (va + vb + vc);
  const double v = vb * denom, w = vc * denom;
  return {1 - v - w, v, w};
}

}  // namespace

Expected<int> map_mesh_index(const Character& c, const CorrespondenceMap& map) {
  if (c.meshes.empty()) return InvalidInput(c.file + ": meshes: expected at least one mesh");
  if (map.mesh.empty()) {
    int best = 0;
    for (size_t i = 1; i < c.meshes.size(); ++i)
      if (c.meshes[i].targets.size() > c.meshes[best].targets.size()) best = static_cast<int>(i);
    return best;
  }
  const int by_name = c.find_mesh(map.mesh);
  if (by_name >= 0) return by_name;
  if (map.mesh.find_first_not_of("0123456789") == std::string::npos && map.mesh.size() < 9) {
    const int i = std::stoi(map.mesh);
    if (i < static_cast<int>(c.meshes.size())) return i;
  }
  std::string names;
  for (const auto& m : c.meshes) names += (names.empty() ? "" : ", ") + m.name;
  return InvalidInput(map.file + ": mesh: expected one of the character's meshes (" + names +
                      "), found '" + map.mesh + "'");
}

Expected<Eigen::Matrix3Xd> surface_points(const CharacterMesh& mesh, const CorrespondenceMap& map) {
  Eigen::Matrix3Xd q(3, map.markers.size());
  const int nv = static_cast<int>(mesh.neutral.cols()),
            nt = static_cast<int>(mesh.triangles.cols());
  for (size_t i = 0; i < map.markers.size(); ++i) {
    const MarkerCorrespondence& c = map.markers[i];
    const std::string f = map.file + ": markers[" + std::to_string(i) + "] (" + c.name + ")";
    if (c.vertex >= 0) {
      if (c.vertex >= nv)
        return InvalidInput(f + ".vertex: expected < " + std::to_string(nv) + " (mesh '" +
                            mesh.name + "'), found " + std::to_string(c.vertex));
      q.col(i) = mesh.neutral.col(c.vertex);
    } else {
      if (c.triangle >= nt)
        return InvalidInput(f + ".triangle: expected < " + std::to_string(nt) + " (mesh '" +
                            mesh.name + "'), found " + std::to_string(c.triangle));
      q.col(i).setZero();
      for (int k = 0; k < 3; ++k)
        q.col(i) += c.barycentric[k] * mesh.neutral.col(mesh.triangles(k, c.triangle));
    }
  }
  return q;
}

Eigen::MatrixXd surface_deltas(const CharacterMesh& mesh, const CorrespondenceMap& map) {
  const Eigen::Index n = static_cast<Eigen::Index>(map.markers.size());
  Eigen::MatrixXd d(3 * n, mesh.targets.size());
  for (size_t k = 0; k < mesh.targets.size(); ++k)
    for (Eigen::Index i = 0; i < n; ++i) {
      const MarkerCorrespondence& c = map.markers[i];
      Eigen::Vector3d v = Eigen::Vector3d::Zero();
      if (c.vertex >= 0) {
        v = mesh.targets[k].deltas.col(c.vertex);
      } else {
        for (int t = 0; t < 3; ++t)
          v += c.barycentric[t] * mesh.targets[k].deltas.col(mesh.triangles(t, c.triangle));
      }
      d.block<3, 1>(3 * i, k) = v;
    }
  return d;
}

SurfaceHit closest_surface_point(const CharacterMesh& mesh, const Eigen::Vector3d& p) {
  SurfaceHit best;
  best.distance = std::numeric_limits<double>::infinity();
  for (Eigen::Index f = 0; f < mesh.triangles.cols(); ++f) {
    const Eigen::Vector3d a = mesh.neutral.col(mesh.triangles(0, f));
    const Eigen::Vector3d b = mesh.neutral.col(mesh.triangles(1, f));
    const Eigen::Vector3d c = mesh.neutral.col(mesh.triangles(2, f));
    const Eigen::Vector3d w = closest_on_triangle(p, a, b, c);
    const Eigen::Vector3d x = w[0] * a + w[1] * b + w[2] * c;
    const double dist = (x - p).norm();
    if (dist < best.distance) best = {static_cast<int>(f), w, x, dist};
  }
  return best;
}

}  // namespace rigcast
