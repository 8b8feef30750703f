#include "rigcast/app/map_init.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <filesystem>
#include <regex>

#include "rigcast/app/face_camera.h"
#include "rigcast/app/map_preview.h"
#include "rigcast/core/atomic_file.h"
#include "rigcast/retarget/rbf_warp.h"
#include "rigcast/retarget/similarity_fit.h"
#include "rigcast/retarget/surface_points.h"
#include "rigcast/rig/character_io.h"
#include "rigcast/take/neutral_frame.h"
#include "rigcast/take/stable_markers.h"
#include "rigcast/take/take_io.h"

namespace rigcast {

namespace {

// Markers that move in speech, by name (when a take's names say it): never stable.
bool moves_in_speech(std::string name) {
  for (char& c : name) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  for (const char* part : {"brow", "lid", "eye", "cheek", "lip", "mouth", "jaw", "chin"})
    if (name.find(part) != std::string::npos) return true;
  return false;
}

// The stable markers map init records when none are given: those on the rigid upper face
// (10 mm or more above the nose tip, the map's most forward point, and not named as a part that
// moves in speech) whose pairwise distances change least over the take.
Expected<std::vector<std::string>> choose_stable_markers(const MarkerTake& take,
                                                         const std::string& file,
                                                         const CharacterMesh& mesh,
                                                         const CorrespondenceMap& map,
                                                         std::vector<std::string>* log) {
  auto q = surface_points(mesh, map);
  if (!q.ok()) return q.status();
  const Eigen::Vector3d front = face_front(mesh, point_stencil(mesh, map).vertices);
  Eigen::Vector3d up = face_up(map, *q, front);
  up = (up - up.dot(front) * front).normalized();
  Eigen::Index tip = 0;
  (front.transpose() * *q).maxCoeff(&tip);
  const double above = 10.0 / map.mesh_unit_mm;
  std::vector<std::string> candidates;
  for (size_t i = 0; i < map.markers.size(); ++i)
    if (up.dot(q->col(i) - q->col(tip)) >= above && !moves_in_speech(map.markers[i].name))
      candidates.push_back(map.markers[i].name);
  if (candidates.size() < 3) {
    if (log)
      log->push_back(
          "warning: fewer than 3 markers sit on the rigid upper face (forehead, nose "
          "bridge); the map stabilises nothing (name them with option 'stabilize')");
    return std::vector<std::string>{};
  }
  if (take.frame_count() < 2) {
    if (log)
      log->push_back("warning: " + file +
                     ": one frame, so no marker can be judged rigid; the map stabilises "
                     "nothing (name stable markers with option 'stabilize')");
    return std::vector<std::string>{};
  }
  auto chosen = stable_markers(take, candidates);
  if (!chosen.ok()) return Status(chosen.status().code(), file + ": " + chosen.status().message());
  if (log) {
    std::string list;
    double worst = 0;
    for (size_t i = 0; i < chosen->markers.size(); ++i) {
      list += (i ? ", " : "") + chosen->markers[i];
      worst = std::max(worst, chosen->distance_change_mm[i]);
    }
    char buf[64];
    std::snprintf(buf, sizeof buf, "%.2f", worst);
    if (worst > 2.0)
      log->push_back("warning: " + file + ": the most rigid upper-face markers still change " +
                     "their distances by " + buf + " mm RMS; check them (map preview)");
    log->push_back("stabilize: " + list + " (on the upper face; their distances change by " + buf +
                   " mm RMS over the take at most)");
  }
  return chosen->markers;
}

// The landmark residuals (target - placed, 3 x L) as a Gaussian RBF without an affine part:
// exact at the landmarks, fading away from them.
Expected<RbfWarp> landmark_correction(const Eigen::Matrix3Xd& placed,
                                      const Eigen::Matrix3Xd& target) {
  const Eigen::Index l = placed.cols();
  double spacing = 0;
  int pairs = 0;
  for (Eigen::Index a = 0; a < l; ++a)
    for (Eigen::Index b = a + 1; b < l; ++b)
      spacing += (placed.col(a) - placed.col(b)).norm(), ++pairs;
  RbfSettings rs;
  rs.kernel = RbfKernel::kGaussian;
  rs.affine = false;
  rs.shape = pairs && spacing > 0 ? 0.5 * spacing / pairs : 1.0;
  return rbf_fit(placed, target - placed, rs);
}

// Every snapped marker's distance to the surface in mm, largest first, and a warning for those
// far beyond the others (over 3 mm and 3x the median): misplaced landmarks, or a marker the
// character's face has no place for.
void report_snaps(std::vector<std::pair<double, std::string>> snaps, double mm,
                  std::vector<std::string>* log) {
  if (!log || snaps.empty()) return;
  std::sort(snaps.begin(), snaps.end(),
            [](const auto& a, const auto& b) { return a.first > b.first; });
  const double median = snaps[snaps.size() / 2].first * mm;
  std::string line = "snap distances (mm):";
  std::vector<std::string> far;
  for (const auto& [d, name] : snaps) {
    char buf[32];
    std::snprintf(buf, sizeof buf, " %.1f", d * mm);
    line += " " + name + buf;
    if (d * mm > 3.0 && d * mm > 3.0 * median) far.push_back(name + buf);
  }
  log->push_back(line);
  if (!far.empty()) {
    std::string list;
    for (const auto& f : far) list += (list.empty() ? "" : ",") + f;
    log->push_back("warning: markers far from the face after the fit (mm):" + list +
                   "; check the landmarks (map preview)");
  }
}

// Millimetres per mesh unit: in the scene's units, the decade nearest to the fitted scale
// (faces differ in size, units come in decades), times the mesh node's scale. That scale is
// 1 for most files; quantised glTF (gltfpack) stores integer positions under a scale node
// (0.000114 m per unit on the Rocketbox file), and an armature's 0.01 turns cm into m.
double mesh_unit_mm(const Character& character, const CharacterMesh& mesh, double fit_scale) {
  double node_scale = 1;
  if (!mesh.nodes.empty()) {
    const double det =
        std::abs(node_world_transform(character, mesh.nodes[0]).linear().determinant());
    if (std::isfinite(det) && det > 0) node_scale = std::cbrt(det);
    // A decade stored in float (1.0 after a float rotation) is that decade.
    const double decade = std::round(std::log10(node_scale));
    if (std::abs(std::log10(node_scale) - decade) < 1e-5) node_scale = std::pow(10.0, decade);
  }
  return node_scale * std::pow(10.0, std::round(std::log10(1.0 / (fit_scale * node_scale))));
}

// The jaw, when the mesh's skin has a joint named so: what the bone and hybrid solvers drive
// (rotation only; a hinge and limits are the user's to add).
std::vector<JointCorrespondence> jaw_joints(const Character& character, const CharacterMesh& mesh) {
  std::vector<JointCorrespondence> jaws;
  for (int n : mesh.nodes) {
    const int skin = character.nodes[n].skin;
    if (skin < 0) continue;
    for (int j : character.skins[skin].joints) {
      const std::string& name = character.nodes[j].name;
      std::string lower = name;
      for (char& ch : lower) ch = static_cast<char>(std::tolower(static_cast<unsigned char>(ch)));
      if (lower.find("jaw") == std::string::npos) continue;
      if (std::any_of(jaws.begin(), jaws.end(),
                      [&](const JointCorrespondence& jc) { return jc.name == name; }))
        continue;
      JointCorrespondence jc;
      jc.name = name;
      jaws.push_back(jc);
    }
  }
  return jaws;
}

// The map and, when asked, its preview. The preview first: should either file fail, neither
// is left.
Status write_map_outputs(const MapInitOptions& o, const Character& character,
                         const CorrespondenceMap& map) {
  if (!o.preview.empty()) {
    for (const std::string& in : {o.markers, o.character, o.out})
      RIGCAST_RETURN_IF_ERROR(check_not_same_file(in, o.preview));
    RIGCAST_RETURN_IF_ERROR(write_map_preview(character, map, o.preview));
  }
  if (Status s = save_correspondence_map(map, o.out); !s.ok()) {
    std::error_code ec;
    if (!o.preview.empty()) std::filesystem::remove(o.preview, ec);
    return s;
  }
  return Status::Ok();
}

// A neutral frame that holds an expression reads it into every other frame (the bundled speech
// take's frame 0 has the right mouth corner 3.2 mm up); say when another is clearly nearer the
// take's median pose.
void note_neutral_frame(const MarkerTake& take, const std::string& file, int frame,
                        std::vector<std::string>* log) {
  auto n = neutral_frame(take, file, frame);
  if (!log || !n.ok() || n->frame == frame) return;
  if (n->asked_distance_mm >= 0 &&
      (n->asked_distance_mm < 1.5 * n->distance_mm || n->asked_distance_mm - n->distance_mm < 0.3))
    return;
  char asked[48] = "which lacks markers";
  if (n->asked_distance_mm >= 0)
    std::snprintf(asked, sizeof asked, "%.2f mm", n->asked_distance_mm);
  char buf[320];
  std::snprintf(buf, sizeof buf,
                "note: frame %d is nearer the take's median pose (%.2f mm RMS, head motion "
                "aside) than neutral frame %d (%s); if the take is mostly at rest, option "
                "'frame' %d makes it the neutral one",
                n->frame, n->distance_mm, frame, asked, n->frame);
  log->push_back(buf);
}

}  // namespace

Status map_init(const MapInitOptions& o, std::vector<std::string>* log) {
  if (o.landmarks.size() < 3)
    return InvalidInput("option 'landmark': expected at least 3 MARKER=VERTEX pairs, found " +
                        std::to_string(o.landmarks.size()));
  RIGCAST_RETURN_IF_ERROR(check_not_same_file(o.markers, o.out));
  RIGCAST_RETURN_IF_ERROR(check_not_same_file(o.character, o.out));
  auto take = read_take(o.markers);
  if (!take.ok()) return take.status();
  if (o.frame < 0 || o.frame >= take->frame_count())
    return InvalidInput(o.markers + ": option 'frame': expected 0.." +
                        std::to_string(take->frame_count() - 1) + ", found " +
                        std::to_string(o.frame));
  note_neutral_frame(*take, o.markers, o.frame, log);
  auto character = load_character(o.character, o.neutral);
  if (!character.ok()) return character.status();
  CorrespondenceMap map;
  map.mesh = o.mesh;
  auto mesh_index = map_mesh_index(*character, map);
  if (!mesh_index.ok()) return mesh_index.status();
  const CharacterMesh& mesh = character->meshes[*mesh_index];
  map.mesh = mesh.name.empty() ? std::to_string(*mesh_index) : mesh.name;

  auto marker_index = [&](const std::string& name) -> Expected<int> {
    const auto it = std::find(take->names.begin(), take->names.end(), name);
    if (it == take->names.end())
      return InvalidInput(o.markers + ": marker '" + name + "': expected in the take, not found");
    const int m = static_cast<int>(it - take->names.begin());
    if (!take->valid(m, o.frame))
      return InvalidInput(o.markers + ": marker '" + name + "' frame " + std::to_string(o.frame) +
                          ": expected a valid position, found a gap");
    return m;
  };
  Eigen::Matrix3Xd src(3, o.landmarks.size()), dst(3, o.landmarks.size());
  for (size_t i = 0; i < o.landmarks.size(); ++i) {
    auto m = marker_index(o.landmarks[i].first);
    if (!m.ok()) return m.status();
    const int v = o.landmarks[i].second;
    if (v < 0 || v >= mesh.neutral.cols())
      return InvalidInput("option 'landmark' " + o.landmarks[i].first + "=" + std::to_string(v) +
                          ": expected a vertex below " + std::to_string(mesh.neutral.cols()) +
                          " (mesh '" + mesh.name + "')");
    src.col(i) = take->positions.block<3, 1>(3 * *m, o.frame);
    dst.col(i) = mesh.neutral.col(v);
  }
  auto fit = similarity_fit(src, dst);
  if (!fit.ok()) return InvalidInput("option 'landmark': " + fit.status().message());
  // The non-rigid part: what the similarity leaves at the landmarks, spread to their
  // neighbourhood by Gaussians (half the mean distance between landmarks wide) and fading to
  // nothing away from them, so every landmark lands on its vertex and the markers around it
  // follow before they are drawn onto the surface.
  const Eigen::Matrix3Xd placed = (fit->scale * fit->rotation * src).colwise() + fit->translation;
  auto correction = landmark_correction(placed, dst);
  if (!correction.ok()) return InvalidInput("option 'landmark': " + correction.status().message());

  std::regex drop;
  if (!o.drop.empty()) {
    try {
      drop = std::regex(o.drop, std::regex::ECMAScript);
    } catch (const std::regex_error&) {
      return InvalidInput("option 'drop' '" + o.drop + "': not a valid regular expression");
    }
  }
  double snap_sum = 0, snap_max = 0;
  std::vector<std::pair<double, std::string>> snaps;  // (distance, marker), mesh units
  for (int m = 0; m < take->marker_count(); ++m) {
    const std::string& name = take->names[m];
    if (!o.drop.empty() && std::regex_match(name, drop)) continue;
    if (!take->valid(m, o.frame)) {
      if (log)
        log->push_back("warning: marker '" + name +
                       "' has no position in the neutral frame; left out");
      continue;
    }
    MarkerCorrespondence c;
    c.name = name;
    const auto lm = std::find_if(o.landmarks.begin(), o.landmarks.end(),
                                 [&](const auto& l) { return l.first == name; });
    if (lm != o.landmarks.end()) {
      c.vertex = lm->second;
    } else {
      const Eigen::Vector3d similar =
          fit->scale * fit->rotation * take->positions.block<3, 1>(3 * m, o.frame) +
          fit->translation;
      Eigen::Matrix3Xd x = similar;
      Eigen::Matrix3Xd corrected(3, 1);
      rbf_apply(*correction, x, corrected);
      const SurfaceHit hit = closest_surface_point(mesh, similar + corrected.col(0));
      if (hit.triangle < 0)
        return InvalidInput(o.character + ": mesh '" + mesh.name + "' has no triangles");
      int corner = -1;
      hit.barycentric.maxCoeff(&corner);
      if (hit.barycentric[corner] > 1 - 1e-9) {
        c.vertex = mesh.triangles(corner, hit.triangle);
      } else {
        c.triangle = hit.triangle;
        c.barycentric = hit.barycentric;
      }
      snap_sum += hit.distance * hit.distance;
      snap_max = std::max(snap_max, hit.distance);
      snaps.emplace_back(hit.distance, name);
    }
    map.markers.push_back(c);
  }
  if (map.markers.size() < 3)
    return InvalidInput(o.markers + ": expected at least 3 markers in the map, found " +
                        std::to_string(map.markers.size()) +
                        " (option 'drop' or gaps in the neutral frame left the others out)");
  map.mesh_unit_mm = mesh_unit_mm(*character, mesh, fit->scale);
  map.made_for = map_origin(o.character, mesh.neutral);
  report_snaps(snaps, map.mesh_unit_mm, log);
  std::error_code ec;
  const auto map_dir = std::filesystem::absolute(o.out).parent_path();
  auto rel = std::filesystem::relative(std::filesystem::absolute(o.markers), map_dir, ec);
  map.neutral_take =
      ec || rel.empty() ? std::filesystem::absolute(o.markers).string() : rel.string();
  map.neutral_frame = o.frame;
  const bool no_stabilize = o.stabilize.size() == 1 && o.stabilize[0] == "none";
  if (!no_stabilize) map.stabilize = o.stabilize;
  // A ridge for targets that overlap at the markers (scaled with the rig, blendshape_solve.h):
  // on bench_transfer 1e-2 beats 1e-3 onto every other rig and keeps self-retargets >= 0.97.
  map.solver.set_number("l2", 1e-2);
  std::vector<JointCorrespondence> jaws = jaw_joints(*character, mesh);
  if (!jaws.empty()) {
    if (log)
      log->push_back("solver.joints: " + jaws[0].name + (jaws.size() > 1 ? " and others" : "") +
                     " (the jaw, for the bone and hybrid solvers)");
    map.solver.set_joints("joints", std::move(jaws));
  }
  map.file = o.out;
  if (o.stabilize.empty()) {
    auto chosen = choose_stable_markers(*take, o.markers, mesh, map, log);
    if (!chosen.ok()) return chosen.status();
    map.stabilize = *chosen;
  }
  RIGCAST_RETURN_IF_ERROR(write_map_outputs(o, *character, map));
  if (log && !o.preview.empty())
    log->push_back(o.preview + ": the map's points on the neutral face");
  if (log) {
    char buf[256];
    std::snprintf(buf, sizeof buf,
                  "%s: %zu markers on mesh '%s'; similarity scale %.5g (mesh unit = %g mm), "
                  "landmark RMS %.4g, snap distance RMS %.4g max %.4g (mesh units)",
                  o.out.c_str(), map.markers.size(), map.mesh.c_str(), fit->scale, map.mesh_unit_mm,
                  fit->rms, std::sqrt(snap_sum / std::max<size_t>(1, map.markers.size())),
                  snap_max);
    log->push_back(buf);
  }
  return Status::Ok();
}

}  // namespace rigcast
