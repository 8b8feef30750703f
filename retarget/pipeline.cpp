#include "rigcast/retarget/pipeline.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <optional>

#include "rigcast/retarget/similarity_fit.h"
#include "rigcast/retarget/solvers/rig_bindings.h"
#include "rigcast/retarget/surface_points.h"
#include "rigcast/rig/arkit_names.h"
#include "rigcast/rig/character_io.h"
#include "rigcast/take/rigid_fit.h"
#include "rigcast/take/take_io.h"
#include "rigcast/take/take_prepare.h"

namespace rigcast {
namespace {

RbfKernel kernel_of(const std::string& name) {
  if (name == "cubic") return RbfKernel::kCubic;
  if (name == "gaussian") return RbfKernel::kGaussian;
  if (name == "multiquadric") return RbfKernel::kMultiquadric;
  return RbfKernel::kLinear;  // "linear" / "thin-plate"
}

// 3 x names.size(), mm: the named markers in frame `frame`; an error names a missing one.
Expected<Eigen::Matrix3Xd> frame_points(const MarkerTake& take, int frame,
                                        const std::vector<std::string>& names,
                                        const std::string& what) {
  if (frame < 0 || frame >= take.frame_count())
    return InvalidInput(what + ": frame: expected 0.." + std::to_string(take.frame_count() - 1) +
                        ", found " + std::to_string(frame));
  Eigen::Matrix3Xd p(3, names.size());
  for (size_t i = 0; i < names.size(); ++i) {
    const auto it = std::find(take.names.begin(), take.names.end(), names[i]);
    if (it == take.names.end())
      return InvalidInput(what + ": marker '" + names[i] + "': expected in the take, not found");
    const int m = static_cast<int>(it - take.names.begin());
    if (!take.valid(m, frame))
      return InvalidInput(what + ": marker '" + names[i] + "' frame " + std::to_string(frame) +
                          ": expected a valid neutral position, found a gap");
    p.col(i) = take.positions.block<3, 1>(3 * m, frame);
    if (p.col(i).cwiseAbs().maxCoeff() > 1e6) {
      char buf[96];
      std::snprintf(buf, sizeof buf, "[%.6g, %.6g, %.6g]", p(0, i), p(1, i), p(2, i));
      return InvalidInput(what + ": marker '" + names[i] + "' frame " + std::to_string(frame) +
                          ": expected a position within 1e6 mm of the origin (a face, in mm), "
                          "found " +
                          buf);
    }
  }
  return p;
}

// Two markers at one neutral position cannot be told apart by the warp: say which.
Status distinct_neutral(const Eigen::Matrix3Xd& p, const std::vector<std::string>& names,
                        const std::string& what) {
  for (Eigen::Index i = 0; i < p.cols(); ++i)
    for (Eigen::Index j = i + 1; j < p.cols(); ++j)
      if ((p.col(i) - p.col(j)).norm() < 1e-6)
        return InvalidInput(what + ": markers '" + names[i] + "' and '" + names[j] +
                            "' sit at the same neutral position; expected distinct positions "
                            "(a copy-paste, or one marker recorded twice?)");
  return Status::Ok();
}

// Frames of `take` (its markers in the map's order) for head_motion_mm: up to `count` spread
// over the clip, side by side (3 x n per frame, NaN where missing).
Eigen::Matrix3Xd head_motion_sample(const MarkerTake& take, int count) {
  const Eigen::Index n = take.marker_count(), t = take.frame_count();
  const Eigen::Index frames = std::min<Eigen::Index>(t, count);
  Eigen::Matrix3Xd out(3, n * frames);
  for (Eigen::Index k = 0; k < frames; ++k) {
    const Eigen::Index f = frames > 1 ? k * (t - 1) / (frames - 1) : 0;
    for (Eigen::Index i = 0; i < n; ++i)
      out.col(k * n + i) = take.valid(i, f) ? Eigen::Vector3d(take.positions.block<3, 1>(3 * i, f))
                                            : Eigen::Vector3d::Constant(NAN);
  }
  return out;
}

// How far the head moves within the take: the largest RMS distance, over the sampled frames,
// between where each frame's rigid fit and the first frame's put the neutral markers (3 x n,
// mm). The fit is reweighted so that the markers the face moves (lips, jaw, brows) drop out.
double head_motion_mm(const Eigen::Matrix3Xd& neutral, const Eigen::Matrix3Xd& frames) {
  const Eigen::Index n = neutral.cols();
  if (n < 3 || frames.cols() % n != 0) return 0;
  double worst = 0;
  Eigen::Matrix3Xd first;
  for (Eigen::Index k = 0; k < frames.cols() / n; ++k) {
    Eigen::VectorXd w(n);
    Eigen::Matrix3Xd target = frames.middleCols(k * n, n);
    for (Eigen::Index i = 0; i < n; ++i) {
      w[i] = target.col(i).allFinite() ? 1.0 : 0.0;
      if (!w[i]) target.col(i) = neutral.col(i);
    }
    // Reweighted (Cauchy, 1 mm): the markers the face moves drop out, the rigid ones hold it.
    Expected<RigidFit> fit = rigid_fit(neutral, target, w);
    for (int it = 0; it < 4 && fit.ok(); ++it) {
      const Eigen::Matrix3Xd r = fit->apply(neutral) - target;
      Eigen::VectorXd wr = w;
      for (Eigen::Index i = 0; i < n; ++i) wr[i] *= 1.0 / (1.0 + r.col(i).squaredNorm());
      auto next = rigid_fit(neutral, target, wr);
      if (!next.ok()) break;
      fit = std::move(next);
    }
    if (!fit.ok()) continue;
    const Eigen::Matrix3Xd placed = fit->apply(neutral);
    if (first.cols() == 0) first = placed;
    worst = std::max(worst, std::sqrt((placed - first).colwise().squaredNorm().mean()));
  }
  return worst;
}

}  // namespace

Expected<RetargetRig> retarget_rig(const std::string& character, const std::string& neutral,
                                   const std::string& map_path, const std::string& solver_type,
                                   const StabilizeSettings* head_space) {
  auto c = load_character(character, neutral);
  if (!c.ok()) return c.status();
  auto map = load_correspondence_map(map_path);
  if (!map.ok()) return map.status();
  return retarget_rig(std::make_shared<const Character>(std::move(*c)), std::move(*map),
                      solver_type, head_space);
}

namespace {
// An actor take as the binding sees it: in a PCA basis's head space when there is one.
Expected<MarkerTake> read_actor_take(const std::string& path, const std::vector<std::string>& names,
                                     const StabilizeSettings* head_space) {
  if (head_space && !head_space->stable_markers.empty())
    return prepared_take(path, *head_space, names, {}, nullptr);
  return read_take(path);
}
Status range_of_motion(RetargetRig& rig, const StabilizeSettings* head_space,
                       const MarkerTake* neutral);
Status bind_reference(RetargetRig& rig, const StabilizeSettings* head_space, ReferenceShare* share);
Status copy_from_reference(const RetargetRig& rig, MarkerTake take, const std::string& name,
                           const Eigen::MatrixXd& targets, AnimationClip& clip, ClipReport& report,
                           ReferenceShare* share);
}  // namespace

Expected<RetargetRig> retarget_rig(std::shared_ptr<const Character> character,
                                   CorrespondenceMap map, const std::string& solver_type,
                                   const StabilizeSettings* head_space, ReferenceShare* share) {
  RetargetRig rig;
  rig.head_space = head_space && !head_space->stable_markers.empty();
  rig.character = std::move(character);
  if (!solver_type.empty()) map.solver_type = solver_type;  // so messages name the one in use
  rig.map = std::make_shared<const CorrespondenceMap>(std::move(map));
  const CorrespondenceMap& m = *rig.map;
  const Character& ch = *rig.character;
  std::vector<std::string> names;
  for (const auto& mc : m.markers) names.push_back(mc.name);

  // Source neutral pose.
  std::optional<MarkerTake> neutral;
  if (!m.neutral_take.empty()) {
    const std::string take_path = m.neutral_take_path();
    std::vector<std::string> all = names;
    for (const auto& s : m.stabilize)
      if (std::find(all.begin(), all.end(), s) == all.end()) all.push_back(s);
    Expected<MarkerTake> take = read_actor_take(take_path, names, head_space);
    if (!take.ok()) {
      // A relative path is the map's folder's: say so, since a copied map keeps its old one.
      std::string where;
      std::error_code ec;
      if (!std::filesystem::path(m.neutral_take).is_absolute() &&
          !std::filesystem::exists(take_path, ec))
        where = " (\"" + m.neutral_take + "\" is relative to the map's folder, " +
                std::filesystem::absolute(m.file, ec).parent_path().string() +
                "; fix the path or move the map back)";
      return InvalidInput(m.file + ": neutral.take: " + take.status().message() + where);
    }
    // The default range of motion is this take: keep it rather than read it again.
    if (m.reference.empty() && m.solver.number("range_mode") > 0 &&
        m.solver.names("range_takes").empty())
      neutral = *take;
    auto p = frame_points(*take, m.neutral_frame, names, m.file + ": neutral " + take_path);
    if (!p.ok()) return p.status();
    rig.source_neutral = *p;
    RIGCAST_RETURN_IF_ERROR(
        distinct_neutral(rig.source_neutral, names, m.file + ": neutral " + take_path));
    if (!head_space && !m.stabilize.empty()) {
      auto s = frame_points(*take, m.neutral_frame, m.stabilize, m.file + ": stabilize");
      if (!s.ok()) return s.status();
      rig.stable_reference = *s;
      rig.stable = m.stabilize;
    }
  } else {
    rig.source_neutral.resize(3, names.size());
    for (size_t i = 0; i < names.size(); ++i)
      rig.source_neutral.col(i) = m.neutral_positions.at(names[i]);
    RIGCAST_RETURN_IF_ERROR(
        distinct_neutral(rig.source_neutral, names, m.file + ": neutral.positions"));
    if (!m.stabilize.empty() && !head_space)
      return InvalidInput(m.file +
                          ": stabilize: needs a neutral take (inline positions hold only "
                          "the solved markers)");
  }

  if (m.markers.size() < 4)
    return InvalidInput(m.file +
                        ": markers: expected at least 4 (the warp needs 4 points not in "
                        "one plane), found " +
                        std::to_string(m.markers.size()));
  auto mesh = map_mesh_index(ch, m);
  if (!mesh.ok()) return mesh.status();
  if (!m.any_character)
    RIGCAST_RETURN_IF_ERROR(check_map_origin(m.made_for, ch.meshes[*mesh].neutral, m.mesh_unit_mm,
                                             m.file, ch.file, ch.meshes[*mesh].name));
  auto q = surface_points(ch.meshes[*mesh], m);
  if (!q.ok()) return q.status();
  RbfSettings rs;
  rs.kernel = kernel_of(m.rbf_kernel);
  rs.shape = m.rbf_shape;
  rs.lambda = m.rbf_lambda;
  auto warp = rbf_fit(rig.source_neutral, *q, rs);
  if (!warp.ok()) return InvalidInput(m.file + ": " + warp.status().message());
  rig.warp = std::move(*warp);
  rig.binding.character = rig.character.get();
  rig.binding.map = rig.map.get();
  rig.binding.mesh = *mesh;
  rig.binding.points = *q;
  if (!m.reference.empty()) {
    RIGCAST_RETURN_IF_ERROR(bind_reference(rig, head_space, share));
    return rig;
  }
  if (m.solver.number("range_mode") > 0)
    RIGCAST_RETURN_IF_ERROR(range_of_motion(rig, head_space, neutral ? &*neutral : nullptr));
  auto solver = make_rig_solver(m.solver_type, rig.binding);
  if (!solver.ok()) {
    // An unknown type can only come from the caller (the map's is checked when it is read).
    if (solver.status().message().rfind("solver type:", 0) == 0)
      return InvalidInput("option 'solver': " + solver.status().message().substr(13));
    return solver.status();
  }
  rig.solver = std::move(*solver);
  return rig;
}

namespace {

// The take stabilised (when the rig says so), in the map's marker order and warped into the
// mesh: 3N x T, mesh space, NaN = missing.
// With `head`, the head's rotation per frame that the stabilisation took out, in mesh space
// (empty without stabilisation).
Expected<Eigen::MatrixXd> warped_markers(const RetargetRig& rig, MarkerTake& take,
                                         const std::string& name,
                                         std::vector<Eigen::Quaterniond>* head = nullptr,
                                         const ClipProgress* progress = nullptr) {
  if (!rig.stable.empty()) {
    auto r = stabilize(take, rig.stable, rig.stable_reference);
    if (!r.ok()) return InvalidInput(name + ": " + r.status().message());
    if (head) {
      // Capture space to mesh space: the rotation of the similarity that best maps the neutral
      // markers onto their points (the warp's overall turn).
      auto sim = similarity_fit(rig.source_neutral, rig.binding.points);
      const Eigen::Quaterniond q(sim.ok() ? sim->rotation : Eigen::Matrix3d::Identity());
      head->resize(r->head.size());
      for (size_t f = 0; f < r->head.size(); ++f) (*head)[f] = (q * r->head[f] * q.inverse());
    }
  }
  std::vector<std::string> names;
  for (const auto& mc : rig.map->markers) names.push_back(mc.name);
  if (Status s = reorder_markers(take, names); !s.ok())
    return InvalidInput(name + ": " + s.message());
  const Eigen::Index n = static_cast<Eigen::Index>(names.size()), t = take.frame_count();
  Eigen::MatrixXd targets(3 * n, t);
  Eigen::Matrix3Xd out(3, n);
  for (Eigen::Index f = 0; f < t; ++f) {
    if (progress && *progress && f % 8192 == 0) (*progress)("warping", f / 2, t);
    const Eigen::Map<const Eigen::Matrix3Xd> x(take.positions.col(f).data(), 3, n);
    rbf_apply(rig.warp, x, out);
    for (Eigen::Index i = 0; i < n; ++i)
      targets.block<3, 1>(3 * i, f) =
          take.valid(i, f) ? Eigen::Vector3d(out.col(i)) : Eigen::Vector3d::Constant(std::nan(""));
  }
  return targets;
}

// The actor's range of motion for the binding: every frame of the map's solver.range_takes
// (paths relative to the map), or of its neutral take when it names none, warped. Read once per
// binding: a line's own loudness never changes it. `neutral`: the neutral take already read,
// used when the map names no range takes.
Status range_of_motion(RetargetRig& rig, const StabilizeSettings* head_space,
                       const MarkerTake* neutral) {
  const CorrespondenceMap& m = *rig.map;
  std::vector<std::string> paths;
  for (const auto& t : m.solver.names("range_takes")) paths.push_back(m.resolve(t));
  if (paths.empty() && !m.neutral_take.empty()) paths.push_back(m.neutral_take_path());
  std::vector<std::string> names;
  for (const auto& mc : m.markers) names.push_back(mc.name);
  std::vector<Eigen::MatrixXd> parts;
  Eigen::Index frames = 0;
  for (const auto& path : paths) {
    Expected<MarkerTake> take =
        neutral && paths.size() == 1 && m.solver.names("range_takes").empty()
            ? Expected<MarkerTake>(*neutral)
            : read_actor_take(path, names, head_space);
    if (!take.ok())
      return InvalidInput(m.file + ": solver.range_takes: " + take.status().message());
    auto w = warped_markers(rig, *take, path);
    if (!w.ok()) return InvalidInput(m.file + ": solver.range_takes: " + w.status().message());
    frames += w->cols();
    parts.push_back(std::move(*w));
  }
  if (parts.empty()) return Status::Ok();
  rig.binding.range.resize(parts[0].rows(), frames);
  Eigen::Index at = 0;
  for (const auto& p : parts) rig.binding.range.middleCols(at, p.cols()) = p, at += p.cols();
  return Status::Ok();
}

// Semantic transfer: the map's reference character bound to the reference map (a blendshape
// solve; a reference of its own is refused), and which ARKit shape each target copies.
Status bind_reference(RetargetRig& rig, const StabilizeSettings* head_space,
                      ReferenceShare* share) {
  const CorrespondenceMap& m = *rig.map;
  const std::string char_path = m.resolve(m.reference.character);
  const std::string map_path = m.resolve(m.reference.map);
  auto bind = [&]() -> Expected<RetargetRig> {
    auto ref_char = load_character(char_path);
    if (!ref_char.ok())
      return InvalidInput(m.file + ": reference.character: " + ref_char.status().message());
    auto ref_map = load_correspondence_map(map_path);
    if (!ref_map.ok())
      return InvalidInput(m.file + ": reference.map: " + ref_map.status().message());
    if (!ref_map->reference.empty())
      return InvalidInput(m.file + ": reference.map: expected a map without a reference of its " +
                          "own, found " + map_path + " naming " + ref_map->reference.character);
    auto ref = retarget_rig(std::make_shared<const Character>(std::move(*ref_char)),
                            std::move(*ref_map), "blendshape", head_space);
    if (!ref.ok()) return InvalidInput(m.file + ": reference: " + ref.status().message());
    return std::move(*ref);
  };
  if (share) {
    auto shared = share->rig(char_path, map_path, head_space, bind);
    if (!shared.ok()) return shared.status();
    rig.reference = *shared;
  } else {
    auto ref = bind();
    if (!ref.ok()) return ref.status();
    rig.reference = std::make_shared<const RetargetRig>(std::move(*ref));
  }
  const CharacterMesh& mesh = rig.character->meshes[rig.binding.mesh];
  const int k = static_cast<int>(mesh.targets.size());
  rig.copy_shape.assign(k, -1);
  rig.copy_multiplier = Eigen::VectorXd::Ones(k);
  rig.copy_offset = Eigen::VectorXd::Zero(k);
  auto by_shape = [](const std::map<std::string, double>& by_name, int shape, double otherwise) {
    for (const auto& [name, v] : by_name)
      if (arkit_match(name).index == shape) return v;
    return otherwise;
  };
  int copied = 0;
  for (int i = 0; i < k; ++i) {
    const int a = arkit_match(m.mesh_target(mesh.targets[i].name)).index;
    rig.copy_shape[i] = a;
    if (a < 0) continue;
    ++copied;
    rig.copy_multiplier[i] = by_shape(m.reference.multipliers, a, 1.0);
    rig.copy_offset[i] = by_shape(m.reference.offsets, a, 0.0);
  }
  if (copied == 0)
    return InvalidInput(m.file + ": reference: expected ARKit targets on mesh '" + mesh.name +
                        "' to copy the reference's weights to, found none");
  rig.copy_deltas = surface_deltas(mesh, m);
  std::vector<int> all(k);
  for (int i = 0; i < k; ++i) all[i] = i;
  rig.copy_semantics = target_semantics(mesh, rig.copy_deltas, all, false);
  return Status::Ok();
}

// A solved clip's weights as the 52 ARKit curves (52 x T; NaN rows where the reference has no
// such shape): the bound mesh's channel, the sides of split shapes averaged.
Eigen::MatrixXd arkit_curves(const RetargetRig& ref, const AnimationClip& clip) {
  const CharacterMesh& mesh = ref.character->meshes[ref.binding.mesh];
  Eigen::MatrixXd w = Eigen::MatrixXd::Zero(mesh.targets.size(), clip.frames);
  for (const auto& ch : clip.weights)
    if (std::find(mesh.nodes.begin(), mesh.nodes.end(), ch.node) != mesh.nodes.end()) {
      w = ch.values;
      break;
    }
  Eigen::MatrixXd out = Eigen::MatrixXd::Zero(kArkitShapes, clip.frames);
  Eigen::VectorXi count = Eigen::VectorXi::Zero(kArkitShapes);
  for (size_t i = 0; i < mesh.targets.size(); ++i) {
    const int a = arkit_match(ref.map->mesh_target(mesh.targets[i].name)).index;
    if (a < 0) continue;
    out.row(a) += w.row(i);
    ++count[a];
  }
  for (int a = 0; a < kArkitShapes; ++a) {
    if (count[a] > 1) out.row(a) /= count[a];
    if (count[a] == 0) out.row(a).setConstant(std::nan(""));
  }
  return out;
}

// The clip through the reference, copied onto rig's targets; fit and weight statistics against
// `targets` (rig's own warped markers).
Status copy_from_reference(const RetargetRig& rig, MarkerTake take, const std::string& name,
                           const Eigen::MatrixXd& targets, AnimationClip& clip, ClipReport& report,
                           ReferenceShare* share) {
  auto solve = [&]() -> Expected<ReferenceShare::Clip> {
    AnimationClip ref_clip;
    ReferenceShare::Clip out;
    RIGCAST_RETURN_IF_ERROR(
        retarget_clip(*rig.reference, std::move(take), name, ref_clip, out.report));
    out.curves = arkit_curves(*rig.reference, ref_clip);
    return out;
  };
  std::shared_ptr<const ReferenceShare::Clip> solved;
  if (share) {
    auto c = share->clip(rig.reference.get(), name, solve);
    if (!c.ok()) return c.status();
    solved = *c;
  } else {
    auto c = solve();
    if (!c.ok()) return c.status();
    solved = std::make_shared<const ReferenceShare::Clip>(std::move(*c));
  }
  const auto t0 = std::chrono::steady_clock::now();
  const Eigen::MatrixXd& curves = solved->curves;
  const ClipReport& ref_report = solved->report;
  const Eigen::Index k = static_cast<Eigen::Index>(rig.copy_shape.size()), t = curves.cols();
  Eigen::MatrixXd w = Eigen::MatrixXd::Zero(k, t);
  for (Eigen::Index i = 0; i < k; ++i) {
    const int a = rig.copy_shape[i];
    if (a < 0 || t == 0 || !std::isfinite(curves(a, 0))) continue;
    w.row(i) = (rig.copy_multiplier[i] * curves.row(a).array() + rig.copy_offset[i])
                   .cwiseMax(0.0)
                   .cwiseMin(1.0)
                   .matrix();
  }
  const Eigen::Map<const Eigen::VectorXd> y0(rig.binding.points.data(), rig.binding.points.size());
  shape_fit(y0, rig.copy_deltas, w, targets, rig.map->mesh_unit_mm, report);
  report.jitter = ref_report.jitter;
  weight_statistics(rig.copy_semantics, w, report);
  weight_channels(rig.binding, std::move(w), clip);
  report.solve_seconds =
      ref_report.solve_seconds +
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return Status::Ok();
}

}  // namespace

Status retarget_clip(const RetargetRig& rig, MarkerTake take, const std::string& name,
                     AnimationClip& clip, ClipReport& report, Eigen::MatrixXd* warped,
                     ReferenceShare* share, const ClipProgress& progress) {
  MarkerTake original;  // semantic transfer: the reference stabilises and orders its own
  if (rig.reference) original = take;
  std::vector<Eigen::Quaterniond> head;
  auto warped_take = warped_markers(rig, take, name, &head, &progress);
  if (!warped_take.ok()) return warped_take.status();
  Eigen::MatrixXd targets = std::move(*warped_take);
  if (!(take.rate_hz > 0))
    return InvalidInput(name +
                        ": frame rate unknown: pass option 'rate' (the animation needs one)");
  const Eigen::Index t = take.frame_count();
  clip = AnimationClip{};
  clip.name = name;
  clip.rate_hz = take.rate_hz;
  clip.frames = static_cast<int>(t);
  // Head motion is judged on up to 400 frames spread over the clip, before the take goes.
  Eigen::Matrix3Xd positions;
  if (rig.stable.empty() && !rig.head_space) positions = head_motion_sample(take, 400);
  take = MarkerTake{};  // the targets hold what the solve needs: keep peak memory down
  report = ClipReport{};
  report.name = name;
  if (progress) progress("solving", t / 2, t);
  if (rig.reference)
    RIGCAST_RETURN_IF_ERROR(
        copy_from_reference(rig, std::move(original), name, targets, clip, report, share));
  else
    RIGCAST_RETURN_IF_ERROR(rig.solver->solve(targets, clip, report));
  report.frames = static_cast<int>(t);
  if (progress) progress("solved", t, t);
  report.head_rotation = std::move(head);
  if (positions.cols() > 0) report.head_motion_mm = head_motion_mm(rig.source_neutral, positions);
  if (warped) *warped = std::move(targets);
  return Status::Ok();
}

}  // namespace rigcast

namespace rigcast {

struct ReferenceShare::Pending {
  std::mutex mu;
  bool done = false;
  Expected<std::shared_ptr<const RetargetRig>> rig = InvalidInput("not bound");
  Expected<std::shared_ptr<const Clip>> clip = InvalidInput("not solved");
};

// The table's entry for `key`, made on first use; its own mutex then guards the work, so
// different keys are bound and solved in parallel.
std::shared_ptr<ReferenceShare::Pending> ReferenceShare::slot(
    std::map<std::string, std::shared_ptr<Pending>>& table, const std::string& key) {
  std::lock_guard<std::mutex> lock(mu_);
  auto& p = table[key];
  if (!p) p = std::make_shared<Pending>();
  return p;
}

namespace {

// Runs `work` once for the entry (under its mutex) and keeps its result as a shared const
// value, or its error; every later caller gets the same.
template <class T, class Work>
void once(std::mutex& mu, bool& done, Expected<std::shared_ptr<const T>>& result,
          std::atomic<int>* counter, const Work& work) {
  std::lock_guard<std::mutex> lock(mu);
  if (done) return;
  auto r = work();
  if (counter) ++*counter;
  if (r.ok())
    result = std::shared_ptr<const T>(std::make_shared<T>(std::move(*r)));
  else
    result = r.status();
  done = true;
}

std::string pointer_text(const void* p) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%p", p);
  return buf;
}

}  // namespace

Expected<std::shared_ptr<const RetargetRig>> ReferenceShare::rig(
    const std::string& character, const std::string& map, const StabilizeSettings* head_space,
    const std::function<Expected<RetargetRig>()>& bind) {
  const std::shared_ptr<Pending> p =
      slot(rigs_, character + "\n" + map + "\n" + pointer_text(head_space));
  once(p->mu, p->done, p->rig, nullptr, bind);
  std::lock_guard<std::mutex> lock(p->mu);
  return p->rig;
}

Expected<std::shared_ptr<const ReferenceShare::Clip>> ReferenceShare::clip(
    const RetargetRig* reference, const std::string& name,
    const std::function<Expected<Clip>()>& solve) {
  const std::shared_ptr<Pending> p = slot(clips_, name + "\n" + pointer_text(reference));
  once(p->mu, p->done, p->clip, &clips_solved_, solve);
  std::lock_guard<std::mutex> lock(p->mu);
  return p->clip;
}

void ReferenceShare::forget(const std::string& name) {
  std::lock_guard<std::mutex> lock(mu_);
  for (auto it = clips_.begin(); it != clips_.end();)
    it = it->first.compare(0, name.size() + 1, name + "\n") == 0 ? clips_.erase(it) : std::next(it);
}

}  // namespace rigcast
