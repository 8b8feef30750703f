// Software rasterisation of triangle meshes, points and labels, for pictures a person looks at
// (retarget contact sheets, map previews) on machines with no GPU and no display. Triangles are
// filled by edge functions at pixel centres with a depth buffer, shaded by how squarely they
// face a light at the camera (Lambert, flat per triangle).
#pragma once

#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "rigcast/media/image.h"
#include "rigcast/media/marker_render.h"

namespace rigcast {

using Rgb = std::array<uint8_t, 3>;

// A depth buffer for one camera viewport: distance in front of the camera per pixel (scene
// units), +inf where nothing is drawn yet.
struct DepthBuffer {
  int width = 0, height = 0;
  std::vector<float> depth;  // row-major, width * height
  DepthBuffer() = default;
  DepthBuffer(int w, int h);
  void clear();
};

struct MeshStyle {
  Rgb colour = {205, 180, 160};  // lit colour of a surface facing the camera
  double ambient = 0.25;         // fraction of the colour a surface at grazing light keeps
  bool cull_back_faces = false;  // true: triangles facing away (by winding) are not drawn
};

// Draws triangles (3 x F vertex indices into `vertices`, 3 x V, scene units) seen by `camera`
// into `image` at horizontal offset x0, nearer surfaces over farther ones through `depth` (the
// camera's width x height). A triangle with a vertex behind the camera, an index out of range or
// a non-finite vertex is skipped. Returns the number of pixel writes that passed the depth test
// (a pixel drawn over counts again).
int64_t render_mesh(const Camera& camera, const Eigen::Matrix3Xd& vertices,
                    const Eigen::Matrix3Xi& triangles, const MeshStyle& style, DepthBuffer& depth,
                    Image& image, int x0 = 0);

// Filled discs of `radius_px` at `points` (3 x N, scene units; NaN columns skipped), drawn over
// everything (markers must stay visible on the face).
void render_points(const Camera& camera, const Eigen::Matrix3Xd& points, double radius_px,
                   const Rgb& colour, Image& image, int x0 = 0);

// `text` in a 5 x 7 pixel font scaled by `scale` (letters, digits, space and . , : ; - _ / ( ) =
// + # % ' " < >; lower case is drawn as upper case, other characters as a box), top-left corner at
// (x, y). Returns the width drawn, in pixels.
int draw_text(Image& image, int x, int y, const std::string& text, const Rgb& colour,
              int scale = 2);

// Width in pixels draw_text would take.
int text_width(const std::string& text, int scale = 2);

}  // namespace rigcast
