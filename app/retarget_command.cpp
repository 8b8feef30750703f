#include "rigcast/app/retarget_command.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <filesystem>
#include <map>
#include <nlohmann/json.hpp>

#include "rigcast/app/face_camera.h"
#include "rigcast/app/head_joint.h"
#include "rigcast/app/retarget_preview.h"
#include "rigcast/core/atomic_file.h"
#include "rigcast/core/closest_name.h"
#include "rigcast/media/svg_chart.h"
#include "rigcast/pca/basis.h"
#include "rigcast/pca/basis_json.h"
#include "rigcast/pca/param_take.h"
#include "rigcast/rig/animated_gltf.h"
#include "rigcast/rig/character_io.h"
#include "rigcast/rig/live_link_csv.h"
#include "rigcast/take/take_io.h"

namespace rigcast {
namespace {

std::string stem(const std::string& path) { return std::filesystem::path(path).stem().string(); }

// The report as a page a person reads: per clip its numbers and, with previews, its sheet.
std::string retarget_report_html(const RetargetOptions& o, const std::string& solver,
                                 const std::vector<ClipReport>& reports,
                                 const std::vector<std::string>& previews) {
  const std::filesystem::path dir = std::filesystem::absolute(o.report).parent_path();
  std::string h =
      "<!DOCTYPE html>\n<html><head><meta charset=\"utf-8\"><title>rigcast retarget</title>"
      "<style>body{font-family:sans-serif;margin:2em}table{border-collapse:collapse}"
      "td,th{border:1px solid #ccc;padding:2px 8px}td.n{text-align:right}"
      "img{max-width:100%;border:1px solid #ccc}</style></head><body>\n<h1>rigcast retarget</h1>\n"
      "<p>" +
      xml_escape(o.character) + " with " + xml_escape(o.map) + ", solver " + xml_escape(solver) +
      ".</p>\n<table><tr><th>clip</th><th>frames</th><th>fit RMSE (mm)</th>"
      "<th>max error (mm)</th><th>jitter</th><th>solve (s)</th><th>active / frame</th>"
      "<th>at bound / frame (max)</th><th>antagonists</th><th>compound share</th></tr>\n";
  for (const ClipReport& r : reports) {
    char nums[256];
    std::snprintf(nums, sizeof nums,
                  "<td class=n>%d</td><td class=n>%.3f</td><td class=n>%.3f</td>"
                  "<td class=n>%.2e</td><td class=n>%.4f</td>",
                  r.frames, r.fit_rmse_mm, r.max_error_mm, r.jitter, r.solve_seconds);
    char weights[256] = "<td></td><td></td><td></td><td></td>";
    if (std::isfinite(r.active_per_frame))
      std::snprintf(
          weights, sizeof weights,
          "<td class=n>%.1f</td><td class=n>%.2f (%d)</td><td class=n>%.2f</td>"
          "<td class=n>%s</td>",
          r.active_per_frame, r.at_bound_per_frame, r.at_bound_max, r.antagonists,
          std::isfinite(r.compound_share)
              ? (std::to_string(static_cast<int>(std::lround(100 * r.compound_share))) + "%")
                    .c_str()
              : "");
    h += "<tr><td>" + xml_escape(r.name) + "</td>" + nums + weights + "</tr>\n";
  }
  h += "</table>\n";
  for (size_t i = 0; i < previews.size() && i < reports.size(); ++i) {
    if (previews[i].empty()) continue;
    std::error_code ec;
    const auto rel = std::filesystem::relative(std::filesystem::absolute(previews[i]), dir, ec);
    h += "<h2>" + xml_escape(reports[i].name) + "</h2>\n<p>Green: the warped markers; red: " +
         "where the posed face puts them.</p>\n<img src=\"" +
         xml_escape(ec ? previews[i] : rel.generic_string()) + "\" alt=\"" +
         xml_escape(reports[i].name) + "\">\n";
  }
  return h + "</body></html>\n";
}

// What the weights of a clip say beyond sane limits: the fit alone cannot tell a wrong answer.
std::vector<std::string> weight_warnings(const ClipReport& r) {
  std::vector<std::string> out;
  if (!std::isfinite(r.active_per_frame)) return out;
  char buf[256];
  if (r.at_bound_per_frame > 1.0) {
    std::snprintf(buf, sizeof buf,
                  "%s: %.1f weights a frame pinned at 1 (at most %d): the character's shapes "
                  "move the markers less than the actor's face does (solver.range_mode 1 "
                  "rescales them; look at the contact sheet)",
                  r.name.c_str(), r.at_bound_per_frame, r.at_bound_max);
    out.push_back(buf);
  }
  if (r.antagonists > 0.05) {
    std::snprintf(buf, sizeof buf,
                  "%s: antagonist shapes both on (up to %.2f): set solver.antagonists to 1",
                  r.name.c_str(), r.antagonists);
    out.push_back(buf);
  }
  if (r.compound_share > 0.1) {
    std::snprintf(buf, sizeof buf,
                  "%s: %.0f%% of the weight is on shapes that are not ARKit (visemes, FACS) on a "
                  "rig that has the ARKit base: set solver.hold_compounds to 1",
                  r.name.c_str(), 100 * r.compound_share);
    out.push_back(buf);
  }
  // Speech on an ARKit rig keeps 10 to 20 shapes above 0.05; beyond 25 the motion is smeared.
  if (r.active_per_frame > 25) {
    std::snprintf(buf, sizeof buf,
                  "%s: %.0f shapes active in an average frame: the solve spreads the motion; "
                  "raise solver.l1",
                  r.name.c_str(), r.active_per_frame);
    out.push_back(buf);
  }
  return out;
}

bool is_csv(const std::string& path) {
  std::string ext = std::filesystem::path(path).extension().string();
  for (char& c : ext) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return ext == ".csv";
}

// The animations as glTF (.glb/.gltf: the character with its clips), or as Live Link Face CSV
// (.csv: one file per clip; several clips get <stem>_<clip>.csv). `starts` (seconds) are the
// clips' first frames' times, for the timecodes.
// The head's yaw, pitch and roll (radians; R = Ry(yaw) Rx(pitch) Rz(roll) about the face's up,
// left and forward axes, right-handed) for each rotation (mesh space); `axes` columns are the
// face's left, up and forward in mesh space.
Eigen::MatrixXd head_angles(const std::vector<Eigen::Quaterniond>& head,
                            const Eigen::Matrix3d& axes) {
  Eigen::MatrixXd out(3, head.size());
  for (size_t f = 0; f < head.size(); ++f) {
    const Eigen::Matrix3d r = axes.transpose() * head[f].toRotationMatrix() * axes;
    out(0, f) = std::atan2(r(0, 2), r(2, 2));
    out(1, f) = std::asin(std::clamp(-r(1, 2), -1.0, 1.0));
    out(2, f) = std::atan2(r(1, 0), r(1, 1));
  }
  return out;
}

// The face's left, up and forward axes in the bound mesh's space (columns), orthonormal.
Eigen::Matrix3d face_axes(const RetargetRig& rig) {
  const CharacterMesh& mesh = rig.character->meshes[rig.binding.mesh];
  const Eigen::Vector3d front = face_front(mesh, point_stencil(mesh, *rig.map).vertices);
  Eigen::Vector3d up = face_up(*rig.map, rig.binding.points, front);
  up = (up - up.dot(front) * front).normalized();
  Eigen::Matrix3d axes;
  axes << up.cross(front), up, front;
  return axes;
}

Status write_animations(const Character& character, const std::vector<AnimationClip>& clips,
                        const std::vector<double>& starts,
                        const std::map<std::string, std::string>& target_names,
                        const std::string& out, const std::vector<std::string>& inputs,
                        std::vector<std::string>* written,
                        const std::vector<Eigen::MatrixXd>* head = nullptr) {
  if (!is_csv(out)) {
    RIGCAST_RETURN_IF_ERROR(write_animated_gltf(character, clips, out));
    written->push_back(out);
    return Status::Ok();
  }
  std::vector<std::pair<std::string, ArkitCurves>> files;
  const std::filesystem::path base(out);
  for (size_t i = 0; i < clips.size(); ++i) {
    auto curves = arkit_curves(character, clips[i], target_names);
    if (!curves.ok()) return InvalidInput(out + ": " + curves.status().message());
    curves->start_seconds = i < starts.size() ? std::max(0.0, starts[i]) : 0.0;
    if (head && i < head->size() && (*head)[i].cols() == curves->head.cols())
      curves->head = (*head)[i];
    std::string path = out;
    if (clips.size() > 1) {
      const std::string s = base.stem().string() + "_" + clips[i].name;
      path = (base.parent_path() / (s + ".csv")).string();
      for (int k = 2;
           std::any_of(files.begin(), files.end(), [&](const auto& f) { return f.first == path; });
           ++k)
        path = (base.parent_path() / (s + "_" + std::to_string(k) + ".csv")).string();
    }
    for (const auto& in : inputs) RIGCAST_RETURN_IF_ERROR(check_not_same_file(in, path));
    files.emplace_back(path, std::move(*curves));
  }
  // All clips' files or none: a failure on the last leaves the earlier ones unwritten too.
  std::vector<std::string> paths;
  for (const auto& file : files) paths.push_back(file.first);
  RIGCAST_RETURN_IF_ERROR(write_files_atomic(paths, [&](size_t i, std::FILE* f) {
    return write_live_link_csv(files[i].second, f, files[i].first);
  }));
  written->insert(written->end(), paths.begin(), paths.end());
  return Status::Ok();
}

// retarget --weights: ARKit curves (Live Link Face CSV) onto the character by ARKit name; no
// solve, and a map only for its target_names.
Status retarget_weights(const RetargetOptions& o, std::vector<std::string>* log) {
  if (!o.takes.empty() || !o.params.empty())
    return InvalidInput(
        "option 'weights' drives the rig directly: give it without option "
        "'markers' or option 'params'");
  auto character = load_character(o.character, o.neutral);
  if (!character.ok()) return character.status();
  std::map<std::string, std::string> target_names;
  if (!o.map.empty()) {
    auto map = load_correspondence_map(o.map);
    if (!map.ok()) return map.status();
    target_names = map->target_names;
  }
  std::vector<AnimationClip> clips;
  std::vector<double> starts;
  std::vector<std::string> inputs = o.weights;
  inputs.insert(inputs.end(), {o.character, o.map});
  for (const auto& in : inputs) RIGCAST_RETURN_IF_ERROR(check_not_same_file(in, o.out));
  for (const auto& path : o.weights) {
    auto curves = read_live_link_csv(path, o.read.rate_hz);
    if (!curves.ok()) return curves.status();
    auto clip = arkit_clip(*character, *curves, stem(path), target_names);
    if (!clip.ok()) return clip.status();
    if (log) {
      char buf[160];
      std::snprintf(buf, sizeof buf, "%s: %d frames at %g Hz", clip->name.c_str(), clip->frames,
                    clip->rate_hz);
      log->push_back(buf);
    }
    clips.push_back(std::move(*clip));
    starts.push_back(curves->start_seconds);
  }
  std::vector<std::string> written;
  RIGCAST_RETURN_IF_ERROR(
      write_animations(*character, clips, starts, target_names, o.out, inputs, &written));
  for (const auto& w : written)
    if (log) log->push_back(w + ": " + std::to_string(clips.size()) + " animation(s)");
  return Status::Ok();
}

// The clips' numbers: log lines and warnings, and with option 'report' the JSON and its HTML
// page.
Status report_clips(const RetargetOptions& o, const std::string& solver,
                    const std::vector<ClipReport>& reports,
                    const std::vector<std::string>& previews,
                    const std::vector<std::string>& inputs, std::vector<std::string>* log) {
  nlohmann::json rep;
  rep["character"] = o.character;
  rep["map"] = o.map;
  rep["solver"] = solver;
  rep["clips"] = nlohmann::json::array();
  for (const ClipReport& r : reports) {
    rep["clips"].push_back({{"name", r.name},
                            {"frames", r.frames},
                            {"fit_rmse_mm", r.fit_rmse_mm},
                            {"max_error_mm", r.max_error_mm},
                            {"jitter", r.jitter},
                            {"solve_seconds", r.solve_seconds}});
    if (r.keys.keys_before > 0)
      rep["clips"].back()["keys"] = {{"before", r.keys.keys_before},
                                     {"after", r.keys.keys_after},
                                     {"max_weight_error", r.keys.weight_error},
                                     {"max_rotation_error_deg", r.keys.degrees_error},
                                     {"max_translation_error_mm", r.keys.mm_error}};
    if (std::isfinite(r.active_per_frame)) {
      auto& c = rep["clips"].back();
      c["active_per_frame"] = r.active_per_frame;
      c["at_bound_per_frame"] = r.at_bound_per_frame;
      c["at_bound_max"] = r.at_bound_max;
      c["antagonists"] = r.antagonists;
      if (std::isfinite(r.compound_share)) c["compound_share"] = r.compound_share;
    }
    if (log)
      for (const auto& w : weight_warnings(r)) log->push_back("warning: " + w);
    if (log) {
      char buf[256];
      std::snprintf(
          buf, sizeof buf, "%s: %d frames, fit RMSE %.3f mm (max %.3f), jitter %.2e, solve %.4f s",
          r.name.c_str(), r.frames, r.fit_rmse_mm, r.max_error_mm, r.jitter, r.solve_seconds);
      log->push_back(buf);
      if (r.keys.keys_before > 0) {
        std::snprintf(buf, sizeof buf,
                      "%s: keys %lld -> %lld (%.1f%%) within %g; largest deviation measured: "
                      "%.3g weight, %.3g deg, %.3g mm",
                      r.name.c_str(), static_cast<long long>(r.keys.keys_before),
                      static_cast<long long>(r.keys.keys_after),
                      100.0 * r.keys.keys_after / r.keys.keys_before, o.max_error,
                      r.keys.weight_error, r.keys.degrees_error, r.keys.mm_error);
        log->push_back(buf);
      }
    }
  }
  if (!o.report.empty()) {
    const std::string text =
        rep.dump(2, ' ', false, nlohmann::json::error_handler_t::replace) + "\n";
    RIGCAST_RETURN_IF_ERROR(write_text_atomic(o.report, text));
    const std::string html = std::filesystem::path(o.report).replace_extension(".html").string();
    for (const auto& in : inputs) RIGCAST_RETURN_IF_ERROR(check_not_same_file(in, html));
    RIGCAST_RETURN_IF_ERROR(
        write_text_atomic(html, retarget_report_html(o, solver, reports, previews)));
  }
  return Status::Ok();
}

// --max-error: the keys each clip's channels need within the bound (glTF outputs; the report
// gets what was kept and the deviation measured).
void reduce_clip_keys(double max_error, double mm_per_unit, std::vector<AnimationClip>& clips,
                      std::vector<ClipReport>& reports) {
  for (size_t i = 0; i < clips.size(); ++i)
    reports[i].keys = reduce_keys(clips[i], KeyTolerance::uniform(max_error, mm_per_unit));
}

// The character bound to the map (with the caller's leave to use a map made for another).
Expected<RetargetRig> bind_rig(const RetargetOptions& o, const StabilizeSettings* head_space) {
  auto character = load_character(o.character, o.neutral);
  if (!character.ok()) return character.status();
  auto map = load_correspondence_map(o.map);
  if (!map.ok()) return map.status();
  map->any_character = o.any_character;
  return retarget_rig(std::make_shared<const Character>(std::move(*character)), std::move(*map),
                      o.solver, head_space);
}

}  // namespace

Status retarget(const RetargetOptions& o, std::vector<std::string>* log) {
  if (!o.weights.empty()) return retarget_weights(o, log);
  if (o.takes.empty() == o.params.empty())
    return InvalidInput(
        "expected option 'markers' TAKE..., option 'params' P.f32... or option 'weights' "
        "CAPTURE.csv... (one of them)");
  if (o.map.empty()) return InvalidInput("option 'map': expected a correspondence map");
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
  auto rig = bind_rig(o, basis ? &basis->stabilization : nullptr);
  if (!rig.ok()) return rig.status();
  if (log)
    for (const auto& w : rig->map->warnings) log->push_back("warning: " + w);

  std::vector<AnimationClip> clips;
  std::vector<ClipReport> reports;
  std::vector<std::string> previews;          // per clip, the sheet's path (empty without previews)
  std::vector<Eigen::MatrixXd> warped_clips;  // with previews: what each clip's solve fitted
  std::vector<double> starts;                 // per clip, its first frame's time (s): CSV timecodes
  auto run = [&](MarkerTake take, const std::string& name) -> Status {
    const double first_seconds = take.rate_hz > 0 ? take.first_frame / take.rate_hz : 0.0;
    AnimationClip clip;
    ClipReport report;
    Eigen::MatrixXd warped;
    ClipProgress progress;
    if (o.progress) {
      const std::string which = std::to_string(clips.size() + 1) + "/" +
                                std::to_string(o.takes.size() + o.params.size()) + " " + name;
      progress = [&o, which](const char* stage, int64_t done, int64_t total) {
        o.progress(which + ": " + stage, done, total);
      };
    }
    RIGCAST_RETURN_IF_ERROR(retarget_clip(*rig, std::move(take), name, clip, report,
                                          o.preview_dir.empty() ? nullptr : &warped, nullptr,
                                          progress));
    std::string sheet;
    if (!o.preview_dir.empty()) {
      // Two takes with one stem make two clips of one name: number the later sheets.
      std::string stem_name = name;
      for (int k = 2;
           std::find(previews.begin(), previews.end(),
                     (std::filesystem::path(o.preview_dir) / (stem_name + ".png")).string()) !=
           previews.end();
           ++k)
        stem_name = name + "_" + std::to_string(k);
      sheet = (std::filesystem::path(o.preview_dir) / (stem_name + ".png")).string();
      for (const auto& in : inputs) RIGCAST_RETURN_IF_ERROR(check_not_same_file(in, sheet));
      warped_clips.push_back(std::move(warped));
    }
    if (log && report.head_motion_mm > 2.0) {
      char buf[64];
      std::snprintf(buf, sizeof buf, "%.1f", report.head_motion_mm);
      log->push_back("warning: " + name + ": the head moves by up to " + buf +
                     " mm in this take and the map stabilises nothing: name stable markers "
                     "(forehead, nose bridge) in its \"stabilize\", or the solve explains head "
                     "motion as expressions");
    }
    clips.push_back(std::move(clip));
    starts.push_back(first_seconds);
    reports.push_back(report);
    previews.push_back(sheet);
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
    auto take = params_take(*basis, o.basis, path, *basis->mean_of(o.speaker), po);
    if (!take.ok()) return take.status();
    if (Status s = run(std::move(*take), stem(path)); !s.ok())
      return InvalidInput(path + ": " + s.message());
  }
  // The preview folder once every clip is solved, before anything is written: a failed run
  // leaves neither the folder nor the animation; the sheets follow the animation.
  if (!o.preview_dir.empty()) {
    std::error_code ec;
    std::filesystem::create_directories(o.preview_dir, ec);
    if (ec) return IoError(o.preview_dir + ": cannot create the preview folder: " + ec.message());
  }
  // The head joint turns in the written animation only: the preview draws the face in the
  // stabilised space its markers are in.
  std::vector<AnimationClip> with_head;
  if (const std::string joint = o.head_joint.empty() ? rig->map->head_joint : o.head_joint;
      !joint.empty()) {
    const std::string field =
        o.head_joint.empty() ? rig->map->file + ": head_joint" : "option 'head_joint'";
    with_head = clips;
    for (size_t i = 0; i < clips.size(); ++i)
      RIGCAST_RETURN_IF_ERROR(add_head_channel(*rig, joint, field, reports[i], with_head[i]));
  }
  std::vector<Eigen::MatrixXd> head;  // per clip, 3 x T yaw, pitch, roll (stabilised takes)
  const Eigen::Matrix3d axes = face_axes(*rig);
  for (const ClipReport& r : reports) head.push_back(head_angles(r.head_rotation, axes));
  if (o.max_error > 0 && !is_csv(o.out))
    reduce_clip_keys(o.max_error, rig->map->mesh_unit_mm, with_head.empty() ? clips : with_head,
                     reports);
  std::vector<std::string> written;
  if (o.progress) o.progress("writing " + o.out, 1, 1);
  RIGCAST_RETURN_IF_ERROR(write_animations(*rig->character, with_head.empty() ? clips : with_head,
                                           starts, rig->map->target_names, o.out, inputs, &written,
                                           &head));
  with_head.clear();
  for (size_t i = 0; i < warped_clips.size(); ++i) {
    auto p = write_retarget_preview(*rig, clips[i], warped_clips[i], previews[i]);
    if (!p.ok()) return p.status();
    warped_clips[i] = Eigen::MatrixXd();
    if (log) {
      std::string frames;
      for (const PreviewFrame& f : p->frames)
        frames += (frames.empty() ? "" : ", ") + std::to_string(f.frame) +
                  (f.label.empty() ? "" : " (" + f.label + ")");
      log->push_back(previews[i] + ": " + std::to_string(p->width) + " x " +
                     std::to_string(p->height) + " contact sheet, frames " + frames);
    }
  }
  RIGCAST_RETURN_IF_ERROR(report_clips(o, rig->solver_type(), reports, previews, inputs, log));
  for (const auto& w : written)
    if (log)
      log->push_back(w + ": " + std::to_string(is_csv(w) ? 1 : clips.size()) + " animation(s)");
  return Status::Ok();
}

}  // namespace rigcast
