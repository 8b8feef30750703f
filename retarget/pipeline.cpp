#include "rigcast/retarget/pipeline.h"

#include <algorithm>
#include <cmath>
#include <filesystem>

#include "rigcast/retarget/surface_points.h"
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
  }
  return p;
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
Status range_of_motion(RetargetRig& rig, const StabilizeSettings* head_space);
}  // namespace

Expected<RetargetRig> retarget_rig(std::shared_ptr<const Character> character,
                                   CorrespondenceMap map, const std::string& solver_type,
                                   const StabilizeSettings* head_space) {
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
  if (!m.neutral_take.empty()) {
    const std::string take_path = m.neutral_take_path();
    std::vector<std::string> all = names;
    for (const auto& s : m.stabilize)
      if (std::find(all.begin(), all.end(), s) == all.end()) all.push_back(s);
    Expected<MarkerTake> take = InvalidInput("");
    if (head_space && !head_space->stable_markers.empty()) {
      take = prepared_take(take_path, *head_space, names, {}, nullptr);
    } else {
      take = read_take(take_path);
    }
    if (!take.ok()) return InvalidInput(m.file + ": neutral.take: " + take.status().message());
    auto p = frame_points(*take, m.neutral_frame, names, m.file + ": neutral " + take_path);
    if (!p.ok()) return p.status();
    rig.source_neutral = *p;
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
    if (!m.stabilize.empty() && !head_space)
      return InvalidInput(m.file +
                          ": stabilize: needs a neutral take (inline positions hold only "
                          "the solved markers)");
  }

  auto mesh = map_mesh_index(ch, m);
  if (!mesh.ok()) return mesh.status();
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
  if (m.solver.number("range_mode") > 0) RIGCAST_RETURN_IF_ERROR(range_of_motion(rig, head_space));
  auto solver = make_rig_solver(m.solver_type, rig.binding);
  if (!solver.ok()) return solver.status();
  rig.solver = std::move(*solver);
  return rig;
}

namespace {

// The take stabilised (when the rig says so), in the map's marker order and warped into the
// mesh: 3N x T, mesh space, NaN = missing.
Expected<Eigen::MatrixXd> warped_markers(const RetargetRig& rig, MarkerTake& take,
                                         const std::string& name) {
  if (!rig.stable.empty()) {
    auto r = stabilize(take, rig.stable, rig.stable_reference);
    if (!r.ok()) return InvalidInput(name + ": " + r.status().message());
  }
  std::vector<std::string> names;
  for (const auto& mc : rig.map->markers) names.push_back(mc.name);
  if (Status s = reorder_markers(take, names); !s.ok())
    return InvalidInput(name + ": " + s.message());
  const Eigen::Index n = static_cast<Eigen::Index>(names.size()), t = take.frame_count();
  Eigen::MatrixXd targets(3 * n, t);
  Eigen::Matrix3Xd out(3, n);
  for (Eigen::Index f = 0; f < t; ++f) {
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
// binding: a line's own loudness never changes it.
Status range_of_motion(RetargetRig& rig, const StabilizeSettings* head_space) {
  const CorrespondenceMap& m = *rig.map;
  std::vector<std::string> paths;
  for (const auto& t : m.solver.names("range_takes"))
    paths.push_back(std::filesystem::path(t).is_absolute() || m.file.empty()
                        ? t
                        : (std::filesystem::path(m.file).parent_path() / t).string());
  if (paths.empty() && !m.neutral_take.empty()) paths.push_back(m.neutral_take_path());
  std::vector<Eigen::MatrixXd> parts;
  Eigen::Index frames = 0;
  for (const auto& path : paths) {
    std::vector<std::string> names;
    for (const auto& mc : m.markers) names.push_back(mc.name);
    Expected<MarkerTake> take = InvalidInput("");
    if (head_space && !head_space->stable_markers.empty())
      take = prepared_take(path, *head_space, names, {}, nullptr);
    else
      take = read_take(path);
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

}  // namespace

Status retarget_clip(const RetargetRig& rig, MarkerTake take, const std::string& name,
                     AnimationClip& clip, ClipReport& report, Eigen::MatrixXd* warped) {
  auto warped_take = warped_markers(rig, take, name);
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
  RIGCAST_RETURN_IF_ERROR(rig.solver->solve(targets, clip, report));
  report.frames = static_cast<int>(t);
  if (positions.cols() > 0) report.head_motion_mm = head_motion_mm(rig.source_neutral, positions);
  if (warped) *warped = std::move(targets);
  return Status::Ok();
}

}  // namespace rigcast
