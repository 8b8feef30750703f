#include "rigcast/app/retarget_command.h"

#include <filesystem>
#include <nlohmann/json.hpp>

#include "rigcast/core/atomic_file.h"
#include "rigcast/pca/basis.h"
#include "rigcast/pca/basis_json.h"
#include "rigcast/pca/param_take.h"
#include "rigcast/rig/animated_gltf.h"
#include "rigcast/take/take_io.h"

namespace rigcast {
namespace {

std::string stem(const std::string& path) { return std::filesystem::path(path).stem().string(); }

}  // namespace

Status retarget(const RetargetOptions& o, std::vector<std::string>* log) {
  if (o.takes.empty() == o.params.empty())
    return InvalidInput(
        "expected option 'markers' TAKE... or option 'params' P.f32... (one of them)");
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
          "option 'params' needs option 'basis' B and option 'speaker' NAME (whose mean "
          "reconstructs them)");
    auto b = load_basis(o.basis);
    if (!b.ok()) return b.status();
    basis = std::move(*b);
    if (!basis->mean_of(o.speaker))
      return InvalidInput(o.basis + ": option 'speaker' '" + o.speaker +
                          "': not a speaker of the basis");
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
    RIGCAST_RETURN_IF_ERROR(write_text_atomic(o.report, text));
  }
  if (log) log->push_back(o.out + ": " + std::to_string(clips.size()) + " animation(s)");
  return Status::Ok();
}

}  // namespace rigcast
