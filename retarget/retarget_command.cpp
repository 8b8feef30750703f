#include "rigcast/retarget/retarget_command.h"

#include <chrono>
#include <cmath>
#include <filesystem>
#include <nlohmann/json.hpp>

#include "rigcast/io/animated_gltf.h"
#include "rigcast/io/atomic_file.h"
#include "rigcast/io/character_io.h"
#include "rigcast/io/take_io.h"
#include "rigcast/pca/basis.h"
#include "rigcast/pca/basis_json.h"
#include "rigcast/pca/corpus.h"
#include "rigcast/pca/pca_commands.h"
#include "rigcast/retarget/surface_points.h"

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

std::string stem(const std::string& path) { return std::filesystem::path(path).stem().string(); }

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
                     AnimationClip& clip, ClipReport& report) {
  if (!rig.stable.empty()) {
    auto r = stabilize(take, rig.stable, rig.stable_reference);
    if (!r.ok()) return InvalidInput(name + ": " + r.status().message());
  }
  std::vector<std::string> names;
  for (const auto& mc : rig.map->markers) names.push_back(mc.name);
  if (Status s = reorder_markers(take, names); !s.ok())
    return InvalidInput(name + ": " + s.message());
  if (!(take.rate_hz > 0))
    return InvalidInput(name + ": frame rate unknown: pass --rate (the animation needs one)");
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
  return Status::Ok();
}

Status retarget(const RetargetOptions& o, std::vector<std::string>* log) {
  if (o.takes.empty() == o.params.empty())
    return InvalidInput("expected --markers TAKE... or --params P.f32... (one of them)");
  std::vector<std::string> inputs = o.takes;
  inputs.insert(inputs.end(), o.params.begin(), o.params.end());
  inputs.push_back(o.character);
  inputs.push_back(o.map);
  for (const auto& in : inputs) {
    RIGCAST_RETURN_IF_ERROR(check_not_same_file(in, o.out));
    if (!o.report.empty()) RIGCAST_RETURN_IF_ERROR(check_not_same_file(in, o.report));
  }
  std::optional<PcaBasis> basis;
  if (!o.params.empty()) {
    if (o.basis.empty() || o.speaker.empty())
      return InvalidInput(
          "--params needs --basis B and --speaker NAME (whose mean reconstructs them)");
    auto b = load_basis(o.basis);
    if (!b.ok()) return b.status();
    basis = std::move(*b);
    if (!basis->mean_of(o.speaker))
      return InvalidInput(o.basis + ": --speaker '" + o.speaker + "': not a speaker of the basis");
  }
  auto rig = retarget_rig(o.character, o.neutral, o.map, o.solver,
                          basis ? &basis->stabilization : nullptr);
  if (!rig.ok()) return rig.status();

  std::vector<AnimationClip> clips;
  std::vector<ClipReport> reports;
  auto run = [&](MarkerTake take, const std::string& name) -> Status {
    AnimationClip clip;
    ClipReport report;
    RIGCAST_RETURN_IF_ERROR(retarget_clip(*rig, std::move(take), name, clip, report));
    clips.push_back(std::move(clip));
    reports.push_back(report);
    return Status::Ok();
  };
  for (const auto& path : o.takes) {
    std::vector<std::string> warnings;
    auto take = read_take(path, o.read, &warnings);
    if (!take.ok()) return take.status();
    if (log)
      for (const auto& w : warnings) log->push_back("warning: " + w);
    if (Status s = run(std::move(*take), stem(path)); !s.ok())
      return InvalidInput(path + ": " + s.message());
  }
  for (const auto& path : o.params) {
    ParamTakeOptions po;
    po.static_only = o.static_only;
    po.rate_hz = o.read.rate_hz;
    auto take = params_take(*basis, o.basis, path, *basis->mean_of(o.speaker), po, log);
    if (!take.ok()) return take.status();
    if (Status s = run(std::move(*take), stem(path)); !s.ok())
      return InvalidInput(path + ": " + s.message());
  }
  RIGCAST_RETURN_IF_ERROR(write_animated_gltf(*rig->character, clips, o.out));
  nlohmann::json rep;
  rep["character"] = o.character;
  rep["map"] = o.map;
  rep["solver"] = rig->solver->type();
  rep["clips"] = nlohmann::json::array();
  for (const ClipReport& r : reports) {
    rep["clips"].push_back({{"name", r.name},
                            {"frames", r.frames},
                            {"fit_rmse_mm", r.fit_rmse_mm},
                            {"max_error_mm", r.max_error_mm},
                            {"jitter", r.jitter},
                            {"solve_seconds", r.solve_seconds}});
    if (log) {
      char buf[256];
      std::snprintf(
          buf, sizeof buf, "%s: %d frames, fit RMSE %.3f mm (max %.3f), jitter %.2e, solve %.4f s",
          r.name.c_str(), r.frames, r.fit_rmse_mm, r.max_error_mm, r.jitter, r.solve_seconds);
      log->push_back(buf);
    }
  }
  if (!o.report.empty()) {
    const std::string text = rep.dump(2) + "\n";
    RIGCAST_RETURN_IF_ERROR(write_file_atomic(o.report, [&](std::FILE* f) -> Status {
      return std::fwrite(text.data(), 1, text.size(), f) == text.size()
                 ? Status::Ok()
                 : IoError(o.report + ": write failed");
    }));
  }
  if (log) log->push_back(o.out + ": " + std::to_string(clips.size()) + " animation(s)");
  return Status::Ok();
}

}  // namespace rigcast
