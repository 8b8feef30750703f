// Software rendering of marker motion as the paper's Fig. 1 (bottom) shows it: a white cube
// per marker at its 3D position, on black. No GPU: the cubes' faces are projected with a
// pinhole camera and filled by edge functions at pixel centres, far cubes first (painter's
// algorithm), each face shaded by how squarely it faces the camera.
#pragma once

#include <Eigen/Core>
#include <vector>

#include "rigcast/media/image.h"

namespace rigcast {

// A pinhole camera. Pixel (u, v): u to the right, v down, pixel centres at integer + 0.5.
struct Camera {
  Eigen::Vector3d eye = Eigen::Vector3d::Zero();  // mm, scene space
  Eigen::Vector3d right = Eigen::Vector3d::UnitX(), up = Eigen::Vector3d::UnitY(),
                  back = Eigen::Vector3d::UnitZ();  // orthonormal; the camera looks along -back
  double focal_px = 500;                            // pixels per unit of x/depth
  int width = 480, height = 480;
};

struct CameraFit {
  int width = 480, height = 480;  // pixels of one view
  // Unit directions in scene space: `front` points from the face toward the camera, `up` is
  // up on screen (the AnimFace takes: front +z, up +y).
  Eigen::Vector3d front = Eigen::Vector3d::UnitZ(), up = Eigen::Vector3d::UnitY();
  double fill = 0.85;  // fraction of the smaller image side the points' bounding sphere spans
};

// A fixed camera that sees all `points` (3 x n, mm; NaN columns ignored): aimed at the centre
// of their bounding box from distance 4 r along `front` (r = bounding-box half diagonal).
Camera fit_camera(const Eigen::Matrix3Xd& points, const CameraFit& fit);

// (u, v, depth): pixel position and distance in front of the camera (mm); depth <= 0 = behind.
Eigen::Vector3d project_point(const Camera& camera, const Eigen::Vector3d& p);

// Draws one frame's cubes into `image` at horizontal offset `x0` (the camera's width x height
// viewport). `frame` is 3M (x1 y1 z1 x2 ...), mm; markers with `visible[m]` false or NaN
// coordinates are skipped. Cubes are axis-aligned, `cube_mm` wide.
void render_cubes(const Camera& camera, const Eigen::VectorXd& frame,
                  const std::vector<bool>& visible, double cube_mm, Image& image, int x0 = 0);

}  // namespace rigcast
