#include "rigcast/media/mesh_raster.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cctype>
#include <cmath>
#include <limits>

namespace rigcast {
namespace {

// 5 x 7 glyphs, one byte per row, bit 4 = the leftmost pixel.
struct Glyph {
  char c;
  uint8_t rows[7];
};
constexpr Glyph kFont[] = {
    {'A', {0x0E, 0x11, 0x11, 0x1F, 0x11, 0x11, 0x11}},
    {'B', {0x1E, 0x11, 0x11, 0x1E, 0x11, 0x11, 0x1E}},
    {'C', {0x0E, 0x11, 0x10, 0x10, 0x10, 0x11, 0x0E}},
    {'D', {0x1E, 0x11, 0x11, 0x11, 0x11, 0x11, 0x1E}},
    {'E', {0x1F, 0x10, 0x10, 0x1E, 0x10, 0x10, 0x1F}},
    {'F', {0x1F, 0x10, 0x10, 0x1E, 0x10, 0x10, 0x10}},
    {'G', {0x0E, 0x11, 0x10, 0x17, 0x11, 0x11, 0x0F}},
    {'H', {0x11, 0x11, 0x11, 0x1F, 0x11, 0x11, 0x11}},
    {'I', {0x0E, 0x04, 0x04, 0x04, 0x04, 0x04, 0x0E}},
    {'J', {0x07, 0x02, 0x02, 0x02, 0x02, 0x12, 0x0C}},
    {'K', {0x11, 0x12, 0x14, 0x18, 0x14, 0x12, 0x11}},
    {'L', {0x10, 0x10, 0x10, 0x10, 0x10, 0x10, 0x1F}},
    {'M', {0x11, 0x1B, 0x15, 0x15, 0x11, 0x11, 0x11}},
    {'N', {0x11, 0x11, 0x19, 0x15, 0x13, 0x11, 0x11}},
    {'O', {0x0E, 0x11, 0x11, 0x11, 0x11, 0x11, 0x0E}},
    {'P', {0x1E, 0x11, 0x11, 0x1E, 0x10, 0x10, 0x10}},
    {'Q', {0x0E, 0x11, 0x11, 0x11, 0x15, 0x12, 0x0D}},
    {'R', {0x1E, 0x11, 0x11, 0x1E, 0x14, 0x12, 0x11}},
    {'S', {0x0F, 0x10, 0x10, 0x0E, 0x01, 0x01, 0x1E}},
    {'T', {0x1F, 0x04, 0x04, 0x04, 0x04, 0x04, 0x04}},
    {'U', {0x11, 0x11, 0x11, 0x11, 0x11, 0x11, 0x0E}},
    {'V', {0x11, 0x11, 0x11, 0x11, 0x11, 0x0A, 0x04}},
    {'W', {0x11, 0x11, 0x11, 0x15, 0x15, 0x15, 0x0A}},
    {'X', {0x11, 0x11, 0x0A, 0x04, 0x0A, 0x11, 0x11}},
    {'Y', {0x11, 0x11, 0x0A, 0x04, 0x04, 0x04, 0x04}},
    {'Z', {0x1F, 0x01, 0x02, 0x04, 0x08, 0x10, 0x1F}},
    {'0', {0x0E, 0x11, 0x13, 0x15, 0x19, 0x11, 0x0E}},
    {'1', {0x04, 0x0C, 0x04, 0x04, 0x04, 0x04, 0x0E}},
    {'2', {0x0E, 0x11, 0x01, 0x02, 0x04, 0x08, 0x1F}},
    {'3', {0x1F, 0x02, 0x04, 0x02, 0x01, 0x11, 0x0E}},
    {'4', {0x02, 0x06, 0x0A, 0x12, 0x1F, 0x02, 0x02}},
    {'5', {0x1F, 0x10, 0x1E, 0x01, 0x01, 0x11, 0x0E}},
    {'6', {0x06, 0x08, 0x10, 0x1E, 0x11, 0x11, 0x0E}},
    {'7', {0x1F, 0x01, 0x02, 0x04, 0x08, 0x08, 0x08}},
    {'8', {0x0E, 0x11, 0x11, 0x0E, 0x11, 0x11, 0x0E}},
    {'9', {0x0E, 0x11, 0x11, 0x0F, 0x01, 0x02, 0x0C}},
    {' ', {0, 0, 0, 0, 0, 0, 0}},
    {'.', {0, 0, 0, 0, 0, 0x0C, 0x0C}},
    {',', {0, 0, 0, 0, 0x0C, 0x04, 0x08}},
    {':', {0, 0x0C, 0x0C, 0, 0x0C, 0x0C, 0}},
    {';', {0, 0x0C, 0x0C, 0, 0x0C, 0x04, 0x08}},
    {'-', {0, 0, 0, 0x1F, 0, 0, 0}},
    {'_', {0, 0, 0, 0, 0, 0, 0x1F}},
    {'/', {0x01, 0x01, 0x02, 0x04, 0x08, 0x10, 0x10}},
    {'(', {0x02, 0x04, 0x08, 0x08, 0x08, 0x04, 0x02}},
    {')', {0x08, 0x04, 0x02, 0x02, 0x02, 0x04, 0x08}},
    {'=', {0, 0, 0x1F, 0, 0x1F, 0, 0}},
    {'+', {0, 0x04, 0x04, 0x1F, 0x04, 0x04, 0}},
    {'#', {0x0A, 0x0A, 0x1F, 0x0A, 0x1F, 0x0A, 0x0A}},
    {'%', {0x18, 0x19, 0x02, 0x04, 0x08, 0x13, 0x03}},
    {'\'', {0x04, 0x04, 0x08, 0, 0, 0, 0}},
    {'"', {0x0A, 0x0A, 0, 0, 0, 0, 0}},
    {'<', {0x02, 0x04, 0x08, 0x10, 0x08, 0x04, 0x02}},
    {'>', {0x08, 0x04, 0x02, 0x01, 0x02, 0x04, 0x08}},
};
constexpr uint8_t kBox[7] = {0x1F, 0x11, 0x11, 0x11, 0x11, 0x11, 0x1F};

const uint8_t* glyph(char c) {
  const char u = static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
  for (const Glyph& g : kFont)
    if (g.c == u) return g.rows;
  return kBox;
}

void put(Image& img, int x, int y, const Rgb& c) {
  if (x < 0 || y < 0 || x >= img.width || y >= img.height) return;
  uint8_t* p = img.pixel(x, y);
  p[0] = c[0], p[1] = c[1], p[2] = c[2];
}

}  // namespace

DepthBuffer::DepthBuffer(int w, int h)
    : width(w), height(h), depth(static_cast<size_t>(w) * h, INFINITY) {}

void DepthBuffer::clear() { std::fill(depth.begin(), depth.end(), INFINITY); }

int64_t render_mesh(const Camera& cam, const Eigen::Matrix3Xd& vertices,
                    const Eigen::Matrix3Xi& triangles, const MeshStyle& style, DepthBuffer& zb,
                    Image& img, int x0) {
  const Eigen::Index nv = vertices.cols();
  // Every vertex projected once: (u, v, depth).
  Eigen::Matrix3Xd proj(3, nv);
  for (Eigen::Index i = 0; i < nv; ++i)
    proj.col(i) = vertices.col(i).allFinite() ? project_point(cam, vertices.col(i))
                                              : Eigen::Vector3d::Constant(NAN);
  const int w = std::min(cam.width, zb.width), h = std::min(cam.height, zb.height);
  int64_t written = 0;
  for (Eigen::Index f = 0; f < triangles.cols(); ++f) {
    const Eigen::Vector3i t = triangles.col(f);
    if ((t.array() < 0).any() || (t.array() >= nv).any()) continue;
    const Eigen::Vector3d a = proj.col(t[0]), b = proj.col(t[1]), c = proj.col(t[2]);
    if (!(a.z() > 0 && b.z() > 0 && c.z() > 0)) continue;  // behind the camera, or NaN
    // Screen-space area with v pointing down: < 0 for a triangle that winds counter-clockwise
    // as seen (a glTF front face), > 0 for a back face.
    const double area = (b.x() - a.x()) * (c.y() - a.y()) - (b.y() - a.y()) * (c.x() - a.x());
    if (area == 0) continue;
    if (style.cull_back_faces && area > 0) continue;  // glTF front faces wind CCW seen from front
    // Lambert with a headlight: the light comes from the camera.
    const Eigen::Vector3d p0 = vertices.col(t[0]), p1 = vertices.col(t[1]), p2 = vertices.col(t[2]);
    Eigen::Vector3d n = (p1 - p0).cross(p2 - p0);
    const Eigen::Vector3d centre = (p0 + p1 + p2) / 3.0;
    const Eigen::Vector3d to_eye = (cam.eye - centre).normalized();
    const double nn = n.norm();
    const double lambert = nn > 0 ? std::abs(n.dot(to_eye)) / nn : 0.0;
    const double k = std::clamp(style.ambient + (1.0 - style.ambient) * lambert, 0.0, 1.0);
    const Rgb col = {static_cast<uint8_t>(std::lround(style.colour[0] * k)),
                     static_cast<uint8_t>(std::lround(style.colour[1] * k)),
                     static_cast<uint8_t>(std::lround(style.colour[2] * k))};
    // Clamped in double before the casts: a vertex just in front of the camera projects far out.
    auto span = [](double lo, double hi, int size, int& first, int& last) {
      first = static_cast<int>(std::clamp(std::floor(lo), 0.0, static_cast<double>(size)));
      last = static_cast<int>(std::clamp(std::ceil(hi), -1.0, static_cast<double>(size - 1)));
    };
    int xa, xb, ya, yb;
    span(std::min({a.x(), b.x(), c.x()}), std::max({a.x(), b.x(), c.x()}), w, xa, xb);
    span(std::min({a.y(), b.y(), c.y()}), std::max({a.y(), b.y(), c.y()}), h, ya, yb);
    const double inv = 1.0 / area;
    for (int y = ya; y <= yb; ++y)
      for (int x = xa; x <= xb; ++x) {
        const double px = x + 0.5, py = y + 0.5;
        // Barycentric weights from the edge functions; a pixel centre on an edge counts.
        const double wa = ((b.x() - px) * (c.y() - py) - (b.y() - py) * (c.x() - px)) * inv;
        const double wb = ((c.x() - px) * (a.y() - py) - (c.y() - py) * (a.x() - px)) * inv;
        const double wc = 1.0 - wa - wb;
        if (wa < 0 || wb < 0 || wc < 0) continue;
        // Perspective-correct depth: 1/z interpolates linearly on screen.
        const double z = 1.0 / (wa / a.z() + wb / b.z() + wc / c.z());
        float& d = zb.depth[static_cast<size_t>(y) * zb.width + x];
        if (!(z < d)) continue;
        d = static_cast<float>(z);
        put(img, x0 + x, y, col);
        ++written;
      }
  }
  return written;
}

void render_points(const Camera& cam, const Eigen::Matrix3Xd& points, double r, const Rgb& colour,
                   Image& img, int x0) {
  for (Eigen::Index i = 0; i < points.cols(); ++i) {
    if (!points.col(i).allFinite()) continue;
    const Eigen::Vector3d q = project_point(cam, points.col(i));
    if (!(q.z() > 0)) continue;
    if (!(q.x() > -r && q.y() > -r && q.x() < cam.width + r && q.y() < cam.height + r)) continue;
    const int xa = std::max(0, static_cast<int>(std::floor(q.x() - r)));
    const int xb = std::min(cam.width - 1, static_cast<int>(std::ceil(q.x() + r)));
    const int ya = std::max(0, static_cast<int>(std::floor(q.y() - r)));
    const int yb = std::min(cam.height - 1, static_cast<int>(std::ceil(q.y() + r)));
    for (int y = ya; y <= yb; ++y)
      for (int x = xa; x <= xb; ++x) {
        const double dx = x + 0.5 - q.x(), dy = y + 0.5 - q.y();
        if (dx * dx + dy * dy <= r * r) put(img, x0 + x, y, colour);
      }
  }
}

int text_width(const std::string& text, int scale) {
  return text.empty() ? 0 : static_cast<int>(text.size()) * 6 * scale - scale;
}

int draw_text(Image& img, int x, int y, const std::string& text, const Rgb& colour, int scale) {
  int cx = x;
  for (char ch : text) {
    const uint8_t* rows = glyph(ch);
    for (int r = 0; r < 7; ++r)
      for (int col = 0; col < 5; ++col)
        if (rows[r] & (0x10 >> col))
          for (int sy = 0; sy < scale; ++sy)
            for (int sx = 0; sx < scale; ++sx)
              put(img, cx + col * scale + sx, y + r * scale + sy, colour);
    cx += 6 * scale;
  }
  return text_width(text, scale);
}

}  // namespace rigcast
