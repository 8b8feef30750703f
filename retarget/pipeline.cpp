#include "rigcast/retarget/pipeline.h"

#include <cmath>

#include "rigcast/retarget/surface_points.h"
#include "rigcast/rig/character_io.h"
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

Expected<RetargetRig> retarget_rig(std::shared_ptr<const Character> character,
                                   CorrespondenceMap map, const std::string& solver_type,
                                   const StabilizeSettings* head_space) {
  RetargetRig rig;
  rig.character = std::move(character);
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
  auto solver = make_rig_solver(solver_type.empty() ? m.solver_type : solver_type, rig.binding);
  if (!solver.ok()) return solver.status();
  rig.solver = std::move(*solver);
  return rig;
}

Status retarget_clip(const RetargetRig& rig, MarkerTake take, const std::string& name,
                     AnimationClip& clip, ClipReport& report, Eigen::MatrixXd* warped) {
  if (!rig.stable.empty()) {
    auto r = stabilize(take, rig.stable, rig.stable_reference);
    if (!r.ok()) return InvalidInput(name + ": " + r.status().message());
  }
  std::vector<std::string> names;
  for (const auto& mc : rig.map->markers) names.push_back(mc.name);
  if (Status s = reorder_markers(take, names); !s.ok())
    return InvalidInput(name + ": " + s.message());
  if (!(take.rate_hz > 0))
    return InvalidInput(name +
                        ": frame rate unknown: pass option 'rate' (the animation needs one)");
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
  clip = AnimationClip{};
  clip.name = name;
  clip.rate_hz = take.rate_hz;
  clip.frames = static_cast<int>(t);
  take = MarkerTake{};  // the targets hold what the solve needs: keep peak memory down
  report = ClipReport{};
  report.name = name;
  RIGCAST_RETURN_IF_ERROR(rig.solver->solve(targets, clip, report));
  report.frames = static_cast<int>(t);
  if (warped) *warped = std::move(targets);
  return Status::Ok();
}

}  // namespace rigcast
