#include "rigcast/app/retarget_preview.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cctype>
#include <cmath>
#include <set>

#include "rigcast/app/face_camera.h"
#include "rigcast/media/mesh_raster.h"
#include "rigcast/media/png_image.h"
#include "rigcast/rig/clip_pose.h"

namespace rigcast {
namespace {

constexpr int kLabelBand = 26;  // pixels above each cell's views
constexpr int kGap = 6;

// Index of the largest finite entry, -1 when there is none.
int arg_max(const Eigen::VectorXd& v, bool smallest = false) {
  int best = -1;
  for (Eigen::Index i = 0; i < v.size(); ++i) {
    if (!std::isfinite(v[i])) continue;
    if (best < 0 || (smallest ? v[i] < v[best] : v[i] > v[best])) best = static_cast<int>(i);
  }
  return best;
}

std::string frame_label(const PreviewFrame& f, double fit_mm) {
  std::string s = "FRAME " + std::to_string(f.frame);
  if (!f.label.empty()) s += "  " + f.label;
  if (std::isfinite(fit_mm)) {
    char buf[48];
    std::snprintf(buf, sizeof buf, "  FIT %.1f MM", fit_mm);
    s += buf;
  }
  return s;
}

}  // namespace

std::vector<PreviewFrame> preview_frames(const Eigen::VectorXd& displacement,
                                         const Eigen::VectorXd& fit_error, int count) {
  const int t = static_cast<int>(displacement.size());
  std::vector<PreviewFrame> out;
  std::set<int> taken;
  auto add = [&](int f, const char* label) {
    if (f < 0 || f >= t || taken.count(f)) return;
    taken.insert(f);
    out.push_back({f, label});
  };
  add(arg_max(displacement, true), "neutral");
  add(arg_max(displacement), "widest");
  if (fit_error.size() == t) add(arg_max(fit_error), "worst fit");
  const int want = std::min(t, std::max(count, static_cast<int>(out.size())));
  // Evenly spaced over the clip, away from frames already shown (a third of the spacing);
  // finer grids fill what is left.
  const int apart = std::max(1, t / (3 * std::max(1, want)));
  auto near_taken = [&](int f) {
    const auto it = taken.lower_bound(f - apart + 1);
    return it != taken.end() && *it < f + apart;
  };
  for (int grid = want - static_cast<int>(out.size()); static_cast<int>(out.size()) < want;
       grid *= 2) {
    for (int k = 0; k < grid && static_cast<int>(out.size()) < want; ++k) {
      const int f = static_cast<int>(std::lround((k + 0.5) * t / grid - 0.5));
      if (!near_taken(f)) add(f, "");
    }
    if (grid > 2 * t) break;
  }
  for (int f = 0; static_cast<int>(out.size()) < want && f < t; ++f) add(f, "");
  std::sort(out.begin(), out.end(),
            [](const PreviewFrame& a, const PreviewFrame& b) { return a.frame < b.frame; });
  return out;
}

Expected<PreviewReport> write_retarget_preview(const RetargetRig& rig, const AnimationClip& clip,
                                               const Eigen::MatrixXd& targets,
                                               const std::string& path, const PreviewOptions& o) {
  const Character& c = *rig.character;
  const CorrespondenceMap& map = *rig.map;
  const int mesh_index = rig.binding.mesh;
  if (mesh_index < 0 || mesh_index >= static_cast<int>(c.meshes.size()))
    return InvalidInput(path + ": preview: the rig has no bound mesh");
  const CharacterMesh& mesh = c.meshes[mesh_index];
  const Eigen::Matrix3Xd& q0 = rig.binding.points;  // neutral points, mesh space
  const Eigen::Index n = q0.cols(), t = targets.cols();
  if (targets.rows() != 3 * n || t == 0 || t != clip.frames || o.view_width < 16 ||
      o.view_height < 16)
    return InvalidInput(path + ": preview: expected 3N x T warped markers for the clip's " +
                        std::to_string(clip.frames) + " frames and views >= 16 px");

  // Per frame: how far the markers are from neutral, and how far the posed face's points are
  // from the markers (mm).
  const PointStencil stencil = point_stencil(mesh, map);
  const ClipPoser poser(c, mesh_index, &stencil.vertices);
  Eigen::VectorXd displacement(t), fit(t);
  for (Eigen::Index f = 0; f < t; ++f) {
    const Eigen::Matrix3Xd posed =
        stencil_points(stencil, poser.pose(clip, static_cast<int>(f), &stencil.vertices));
    double sd = 0, se = 0;
    int nd = 0, ne = 0;
    for (Eigen::Index i = 0; i < n; ++i) {
      const Eigen::Vector3d y = targets.block<3, 1>(3 * i, f);
      if (!y.allFinite()) continue;
      sd += (y - q0.col(i)).squaredNorm();
      if (posed.col(i).allFinite()) se += (y - posed.col(i)).squaredNorm(), ++ne;
      ++nd;
    }
    displacement[f] = nd ? std::sqrt(sd / nd) * map.mesh_unit_mm : NAN;
    fit[f] = ne ? std::sqrt(se / ne) * map.mesh_unit_mm : NAN;
  }
  PreviewReport rep;
  rep.frames = preview_frames(displacement, fit, o.frames);

  // In mm: the cameras' framing assumes millimetre-sized scenes. Front and three-quarter.
  const double mm = map.mesh_unit_mm;
  const Eigen::Matrix3Xd q0_mm = q0 * mm;
  const Camera cams[2] = {
      face_camera(mesh, map, stencil.vertices, q0_mm, o.view_width, o.view_height, 0.0),
      face_camera(mesh, map, stencil.vertices, q0_mm, o.view_width, o.view_height, 35.0)};

  const int cell_w = 2 * o.view_width + kGap, cell_h = kLabelBand + o.view_height;
  const int cols = 2, rows = (static_cast<int>(rep.frames.size()) + cols - 1) / cols;
  rep.width = cols * cell_w + (cols + 1) * kGap;
  rep.height = rows * cell_h + (rows + 1) * kGap;
  Image sheet(rep.width, rep.height);
  std::fill(sheet.rgb.begin(), sheet.rgb.end(), 40);
  Image view(o.view_width, o.view_height);
  DepthBuffer zb(o.view_width, o.view_height);
  MeshStyle style;
  for (size_t k = 0; k < rep.frames.size(); ++k) {
    const PreviewFrame& pf = rep.frames[k];
    const Eigen::Matrix3Xd posed = poser.pose(clip, pf.frame) * mm;
    Eigen::Matrix3Xd markers(3, n);
    for (Eigen::Index i = 0; i < n; ++i) markers.col(i) = targets.block<3, 1>(3 * i, pf.frame) * mm;
    const Eigen::Matrix3Xd points = stencil_points(stencil, posed(Eigen::all, stencil.vertices));
    const int cx = kGap + static_cast<int>(k % cols) * (cell_w + kGap);
    const int cy = kGap + static_cast<int>(k / cols) * (cell_h + kGap);
    draw_text(sheet, cx + 4, cy + 5, frame_label(pf, fit[pf.frame]), {235, 235, 235}, 2);
    for (int v = 0; v < 2; ++v) {
      std::fill(view.rgb.begin(), view.rgb.end(), 20);
      zb.clear();
      render_mesh(cams[v], posed, mesh.triangles, style, zb, view);
      render_points(cams[v], points, 2.5, {230, 40, 40}, view);
      render_points(cams[v], markers, 2.0, {40, 230, 60}, view);
      const int ox = cx + v * (o.view_width + kGap), oy = cy + kLabelBand;
      for (int y = 0; y < o.view_height; ++y)
        std::copy(view.pixel(0, y), view.pixel(0, y) + 3 * o.view_width, sheet.pixel(ox, oy + y));
    }
  }
  RIGCAST_RETURN_IF_ERROR(write_png(sheet, path));
  return rep;
}

}  // namespace rigcast
