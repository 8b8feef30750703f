#include "rigcast/app/map_preview.h"

#include <algorithm>
#include <cmath>

#include "rigcast/app/face_camera.h"
#include "rigcast/core/atomic_file.h"
#include "rigcast/media/mesh_raster.h"
#include "rigcast/media/png_image.h"
#include "rigcast/retarget/surface_points.h"
#include "rigcast/rig/character_io.h"

namespace rigcast {

Status write_map_preview(const Character& c, const CorrespondenceMap& map, const std::string& path,
                         const MapPreviewOptions& o) {
  auto mesh_index = map_mesh_index(c, map);
  if (!mesh_index.ok()) return mesh_index.status();
  const CharacterMesh& mesh = c.meshes[*mesh_index];
  auto q = surface_points(mesh, map);
  if (!q.ok()) return q.status();
  const double mm = map.mesh_unit_mm;
  const Eigen::Matrix3Xd points = *q * mm;
  const Eigen::Matrix3Xd vertices = mesh.neutral * mm;
  const PointStencil stencil = point_stencil(mesh, map);
  constexpr int kBand = 26, kGap = 6;
  Image sheet(2 * o.view_width + 3 * kGap, o.view_height + kBand + 2 * kGap);
  std::fill(sheet.rgb.begin(), sheet.rgb.end(), 40);
  draw_text(
      sheet, kGap + 4, kGap + 5,
      map.file + ": " + std::to_string(map.markers.size()) + " markers on mesh '" + mesh.name + "'",
      {235, 235, 235}, 2);
  Image view(o.view_width, o.view_height);
  DepthBuffer zb(o.view_width, o.view_height);
  for (int v = 0; v < 2; ++v) {
    const Camera cam =
        face_camera(mesh, map, stencil.vertices, points, o.view_width, o.view_height, v ? 90 : 0);
    std::fill(view.rgb.begin(), view.rgb.end(), 20);
    zb.clear();
    render_mesh(cam, vertices, mesh.triangles, MeshStyle{}, zb, view);
    render_points(cam, points, 3.0, {230, 40, 40}, view);
    // Labels beside their points; the label of a point the face hides (behind the surface) is
    // grey, so a marker snapped to the far side shows.
    for (Eigen::Index i = 0; i < points.cols(); ++i) {
      const Eigen::Vector3d p = project_point(cam, points.col(i));
      if (!(p.z() > 0)) continue;
      if (!(p.x() >= 0 && p.y() >= 0 && p.x() < zb.width && p.y() < zb.height)) continue;
      const int x = static_cast<int>(std::floor(p.x())), y = static_cast<int>(std::floor(p.y()));
      const bool seen = p.z() <= zb.depth[static_cast<size_t>(y) * zb.width + x] * 1.002 + 0.5;
      draw_text(view, x + 5, y - 3, map.markers[i].name,
                seen ? Rgb{255, 240, 120} : Rgb{130, 130, 130}, 1);
    }
    const int ox = kGap + v * (o.view_width + kGap), oy = kGap + kBand;
    for (int y = 0; y < o.view_height; ++y)
      std::copy(view.pixel(0, y), view.pixel(0, y) + 3 * o.view_width, sheet.pixel(ox, oy + y));
  }
  return write_png(sheet, path);
}

Status map_preview(const MapPreviewCommand& o, std::vector<std::string>* log) {
  for (const std::string& in : {o.character, o.map})
    RIGCAST_RETURN_IF_ERROR(check_not_same_file(in, o.out));
  auto c = load_character(o.character, o.neutral);
  if (!c.ok()) return c.status();
  auto map = load_correspondence_map(o.map);
  if (!map.ok()) return map.status();
  RIGCAST_RETURN_IF_ERROR(write_map_preview(*c, *map, o.out));
  if (log)
    log->push_back(o.out + ": " + std::to_string(map->markers.size()) +
                   " map points on the neutral face, front and profile");
  return Status::Ok();
}

}  // namespace rigcast
