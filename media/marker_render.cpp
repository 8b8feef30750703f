#include "rigcast/media/marker_render.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <array>
#include <cmath>

namespace rigcast {

Camera fit_camera(const Eigen::Matrix3Xd& points, const CameraFit& fit) {
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(INFINITY), hi = -lo;
  for (Eigen::Index i = 0; i < points.cols(); ++i) {
    if (!points.col(i).allFinite()) continue;
    lo = lo.cwiseMin(points.col(i));
    hi = hi.cwiseMax(points.col(i));
  }
  if (!(lo.array() <= hi.array()).all()) lo = hi = Eigen::Vector3d::Zero();
  const Eigen::Vector3d center = 0.5 * (lo + hi);
  const double r = std::max(0.5 * (hi - lo).norm(), 1.0);
  Camera c;
  c.width = fit.width;
  c.height = fit.height;
  c.back = fit.front.normalized();
  c.right = fit.up.cross(c.back).normalized();
  c.up = c.back.cross(c.right);
  const double distance = 4.0 * r;
  c.eye = center + distance * c.back;
  // The sphere of radius r at `distance` subtends tan = r / sqrt(d^2 - r^2).
  const double half = 0.5 * fit.fill * std::min(fit.width, fit.height);
  c.focal_px = half * std::sqrt(distance * distance - r * r) / r;
  return c;
}

Eigen::Vector3d project_point(const Camera& c, const Eigen::Vector3d& p) {
  const Eigen::Vector3d q = p - c.eye;
  const double depth = -q.dot(c.back);
  const double u = 0.5 * c.width + c.focal_px * q.dot(c.right) / depth;
  const double v = 0.5 * c.height - c.focal_px * q.dot(c.up) / depth;
  return {u, v, depth};
}

namespace {

// Fills the convex polygon `pts` (pixel coordinates, either winding) with `value`.
void fill_convex(const std::array<Eigen::Vector2d, 4>& pts, uint8_t value, Image& img, int x0,
                 int w, int h) {
  double minx = INFINITY, maxx = -INFINITY, miny = INFINITY, maxy = -INFINITY;
  for (const auto& p : pts) {
    minx = std::min(minx, p.x());
    maxx = std::max(maxx, p.x());
    miny = std::min(miny, p.y());
    maxy = std::max(maxy, p.y());
  }
  const int xa = std::max(0, static_cast<int>(std::floor(minx))),
            xb = std::min(w - 1, static_cast<int>(std::ceil(maxx))),
            ya = std::max(0, static_cast<int>(std::floor(miny))),
            yb = std::min(h - 1, static_cast<int>(std::ceil(maxy)));
  double area = 0;
  for (int i = 0; i < 4; ++i) {
    const auto& a = pts[i];
    const auto& b = pts[(i + 1) % 4];
    area += a.x() * b.y() - b.x() * a.y();
  }
  const double sign = area >= 0 ? 1.0 : -1.0;
  for (int y = ya; y <= yb; ++y)
    for (int x = xa; x <= xb; ++x) {
      const double px = x + 0.5, py = y + 0.5;
      bool inside = true;
      for (int i = 0; i < 4 && inside; ++i) {
        const auto& a = pts[i];
        const auto& b = pts[(i + 1) % 4];
        const double e = (b.x() - a.x()) * (py - a.y()) - (b.y() - a.y()) * (px - a.x());
        inside = sign * e >= 0;
      }
      if (!inside) continue;
      uint8_t* o = img.pixel(x0 + x, y);
      o[0] = o[1] = o[2] = value;
    }
}

}  // namespace

void render_cubes(const Camera& c, const Eigen::VectorXd& frame, const std::vector<bool>& visible,
                  double cube_mm, Image& img, int x0) {
  const int m = static_cast<int>(frame.size() / 3);
  std::vector<std::pair<double, int>> order;  // (depth, marker), far first
  for (int i = 0; i < m; ++i) {
    if (i < static_cast<int>(visible.size()) && !visible[i]) continue;
    const Eigen::Vector3d p = frame.segment<3>(3 * i);
    if (!p.allFinite()) continue;
    const double depth = -(p - c.eye).dot(c.back);
    if (depth <= cube_mm) continue;  // at or behind the camera
    order.emplace_back(depth, i);
  }
  std::stable_sort(order.begin(), order.end(),
                   [](const auto& a, const auto& b) { return a.first > b.first; });
  const double s = 0.5 * cube_mm;
  // Faces as (axis, sign); corners in order around the face.
  for (const auto& [depth, i] : order) {
    const Eigen::Vector3d p = frame.segment<3>(3 * i);
    for (int axis = 0; axis < 3; ++axis)
      for (int sign : {-1, 1}) {
        Eigen::Vector3d n = Eigen::Vector3d::Zero();
        n(axis) = sign;
        const Eigen::Vector3d fc = p + s * n;
        const Eigen::Vector3d to_eye = c.eye - fc;
        const double facing = n.dot(to_eye) / to_eye.norm();
        if (facing <= 0) continue;  // back face
        const int a1 = (axis + 1) % 3, a2 = (axis + 2) % 3;
        const double du[4] = {-1, 1, 1, -1}, dv[4] = {-1, -1, 1, 1};
        std::array<Eigen::Vector2d, 4> pts;
        for (int k = 0; k < 4; ++k) {
          Eigen::Vector3d v = fc;
          v(a1) += s * du[k];
          v(a2) += s * dv[k];
          const Eigen::Vector3d q = project_point(c, v);
          pts[k] = q.head<2>();
        }
        const auto value = static_cast<uint8_t>(std::lround(150.0 + 105.0 * facing));
        fill_convex(pts, value, img, x0, c.width, c.height);
      }
  }
}

}  // namespace rigcast
