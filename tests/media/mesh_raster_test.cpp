// The mesh rasteriser against analytic cases: which pixels a triangle covers, which surface is
// in front, which side is the front, and the label font.
#include "rigcast/media/mesh_raster.h"

#include <gtest/gtest.h>

#include <cmath>

namespace rigcast {
namespace {

// A camera at z = 1000 looking down -z, 200 x 200 pixels, 1000 px per unit of x / depth: at
// depth 1000 one scene unit is one pixel, and (0, 0) projects to the centre (100, 100).
Camera front_camera() {
  Camera c;
  c.eye = Eigen::Vector3d(0, 0, 1000);
  c.focal_px = 1000;
  c.width = c.height = 200;
  return c;
}

int64_t count_colour(const Image& img, const Rgb& c) {
  int64_t n = 0;
  for (int y = 0; y < img.height; ++y)
    for (int x = 0; x < img.width; ++x) {
      const uint8_t* p = img.pixel(x, y);
      n += p[0] == c[0] && p[1] == c[1] && p[2] == c[2];
    }
  return n;
}

TEST(MeshRaster, ATriangleCoversThePixelCentresInsideIt) {
  const Camera cam = front_camera();
  // A right triangle with legs of 40 units at depth 1000 (z = 0): 40 x 40 pixels on screen,
  // legs on pixel edges (x = -20..20 -> u = 80..120, y = -20..20 -> v = 80..120).
  Eigen::Matrix3Xd v(3, 3);
  v << -20, 20, -20, -20, -20, 20, 0, 0, 0;
  Eigen::Matrix3Xi t(3, 1);
  t << 0, 1, 2;
  Image img(200, 200);
  DepthBuffer zb(200, 200);
  MeshStyle style;
  style.ambient = 1.0;  // flat colour: every covered pixel is style.colour
  const int64_t written = render_mesh(cam, v, t, style, zb, img);
  // Centres (x + 0.5, y + 0.5) with u in [80, 120], v in [80, 120] and u - 80 <= 120 - v.
  int64_t expected = 0;
  for (int y = 0; y < 200; ++y)
    for (int x = 0; x < 200; ++x) {
      const double u = x + 0.5, w = y + 0.5;
      expected += u >= 80 && w <= 120 && (u - 80) <= (w - 80);
    }
  EXPECT_EQ(written, expected);
  EXPECT_EQ(count_colour(img, style.colour), expected);
  EXPECT_NEAR(static_cast<double>(expected), 0.5 * 40 * 40, 40.0);  // area, within an edge
  // The corner pixels: inside at the right angle (bottom left on screen), outside beyond the
  // hypotenuse.
  EXPECT_NE(img.pixel(81, 118)[0], 0);
  EXPECT_EQ(img.pixel(118, 81)[0], 0);
}

TEST(MeshRaster, TheNearerSurfaceWinsInEitherDrawingOrder) {
  const Camera cam = front_camera();
  // Two squares (two triangles each) overlapping at the centre: near at z = 100, far at z = 0.
  auto square = [](double cx, double z) {
    Eigen::Matrix3Xd v(3, 4);
    v << cx - 30, cx + 30, cx + 30, cx - 30, -30, -30, 30, 30, z, z, z, z;
    return v;
  };
  Eigen::Matrix3Xi t(3, 2);
  t << 0, 0, 1, 2, 2, 3;
  MeshStyle near_style, far_style;
  near_style.ambient = far_style.ambient = 1.0;
  near_style.colour = {255, 0, 0};
  far_style.colour = {0, 0, 255};
  for (bool near_first : {true, false}) {
    Image img(200, 200);
    DepthBuffer zb(200, 200);
    if (near_first) render_mesh(cam, square(-10, 100), t, near_style, zb, img);
    render_mesh(cam, square(10, 0), t, far_style, zb, img);
    if (!near_first) render_mesh(cam, square(-10, 100), t, near_style, zb, img);
    // The centre is covered by both: red.
    EXPECT_EQ(img.pixel(100, 100)[0], 255) << near_first;
    EXPECT_EQ(img.pixel(100, 100)[2], 0) << near_first;
    // Right of the near square (it ends at x = 20 * 1000 / 900 ~ 22 px right of centre) only the
    // far one: blue.
    EXPECT_EQ(img.pixel(135, 100)[2], 255) << near_first;
  }
}

TEST(MeshRaster, BackFacesAreCulledOnlyWhenAsked) {
  const Camera cam = front_camera();
  Eigen::Matrix3Xd v(3, 3);
  v << -20, 20, -20, -20, -20, 20, 0, 0, 0;
  Eigen::Matrix3Xi front(3, 1), back(3, 1);
  front << 0, 1, 2;  // counter-clockwise seen from the camera (+z): the front
  back << 0, 2, 1;
  MeshStyle cull;
  cull.cull_back_faces = true;
  for (const auto& [tri, drawn] : {std::pair{front, true}, std::pair{back, false}}) {
    Image img(200, 200);
    DepthBuffer zb(200, 200);
    EXPECT_EQ(render_mesh(cam, v, tri, cull, zb, img) > 0, drawn);
    DepthBuffer zb2(200, 200);
    EXPECT_GT(render_mesh(cam, v, tri, MeshStyle{}, zb2, img), 0);  // two-sided by default
  }
}

TEST(MeshRaster, ShadingFollowsTheAngleToTheCamera) {
  const Camera cam = front_camera();
  MeshStyle style;
  style.colour = {200, 200, 200};
  style.ambient = 0.0;
  // Facing the camera: full colour; tilted by 60 degrees about y: cos 60 = half.
  Eigen::Matrix3Xi t(3, 1);
  t << 0, 1, 2;
  Eigen::Matrix3Xd facing(3, 3), tilted(3, 3);
  facing << -20, 20, -20, -20, -20, 20, 0, 0, 0;
  const double c = std::cos(M_PI / 3), s = std::sin(M_PI / 3);
  tilted << -20 * c, 20 * c, -20 * c, -20, -20, 20, 20 * s, -20 * s, 20 * s;
  Image a(200, 200), b(200, 200);
  DepthBuffer za(200, 200), zb(200, 200);
  render_mesh(cam, facing, t, style, za, a);
  render_mesh(cam, tilted, t, style, zb, b);
  EXPECT_NEAR(a.pixel(90, 110)[0], 200, 1);
  EXPECT_NEAR(b.pixel(97, 110)[0], 100, 3);  // the headlight is not quite parallel off-axis
}

TEST(MeshRaster, PointsAndLabels) {
  const Camera cam = front_camera();
  Image img(200, 200);
  Eigen::Matrix3Xd p(3, 2);
  p << 0, NAN, 0, 0, 0, 0;
  render_points(cam, p, 5.0, {0, 255, 0}, img);
  EXPECT_NEAR(static_cast<double>(count_colour(img, {0, 255, 0})), M_PI * 25, 8.0);
  // '1' has 1 + 2 + 1 + 1 + 1 + 1 + 3 = 10 pixels (a flag, a stem and a foot); at scale 2 each
  // is 4.
  Image txt(40, 20);
  EXPECT_EQ(draw_text(txt, 0, 0, "1", {255, 255, 255}, 2), 10);
  EXPECT_EQ(count_colour(txt, {255, 255, 255}), 40);
  EXPECT_EQ(text_width("frame 12", 2), 8 * 12 - 2);
}

}  // namespace
}  // namespace rigcast
