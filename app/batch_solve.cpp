#include <oneapi/tbb/task_arena.h>
#include <oneapi/tbb/task_group.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <filesystem>
#include <map>
#include <mutex>
#include <nlohmann/json.hpp>
#include <set>

#include "rigcast/app/batch_run.h"
#include "rigcast/app/head_joint.h"
#include "rigcast/app/retarget_preview.h"
#include "rigcast/core/atomic_file.h"
#include "rigcast/pca/basis_json.h"
#include "rigcast/pca/param_take.h"
#include "rigcast/rig/animated_gltf.h"
#include "rigcast/rig/character_io.h"
#include "rigcast/rig/keyframe_reduction.h"
#include "rigcast/take/take_io.h"

namespace rigcast::batch_detail {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;
using Bases = std::map<std::string, Expected<PcaBasis>>;

// Items done, rate and time left: a redrawn bar on a terminal, else a line every 5 s.
class Progress {
 public:
  Progress(std::FILE* out, int total) : out_(out), total_(total), start_(Clock::now()) {
    tty_ = out_ && ::isatty(::fileno(out_));
    last_ = start_;
  }
  void tick(bool failed) {
    if (!out_) return;
    std::lock_guard<std::mutex> lock(mu_);
    ++done_;
    failed_ += failed;
    const auto now = Clock::now();
    const double since = std::chrono::duration<double>(now - last_).count();
    if (done_ < total_ && since < (tty_ ? 0.2 : 5.0)) return;
    last_ = now;
    const double el = std::chrono::duration<double>(now - start_).count();
    const double rate = el > 0 ? done_ / el : 0;
    const double left = rate > 0 ? (total_ - done_) / rate : 0;
    if (tty_) {
      const int width = 30, fill = total_ ? width * done_ / total_ : width;
      std::string bar(fill, '#');
      bar.resize(width, '.');
      std::fprintf(out_, "\r[%s] %d/%d items  %.1f/s  %s left%s%s", bar.c_str(), done_, total_,
                   rate, format_duration(left).c_str(),
                   failed_ ? ("  " + std::to_string(failed_) + " failed").c_str() : "",
                   done_ == total_ ? "\n" : "   ");
    } else {
      std::fprintf(out_, "rigcast batch: %d/%d items, %.1f/s, %s left%s\n", done_, total_, rate,
                   format_duration(left).c_str(),
                   failed_ ? (", " + std::to_string(failed_) + " failed").c_str() : "");
    }
    std::fflush(out_);
  }

 private:
  std::FILE* out_;
  int total_, done_ = 0, failed_ = 0;
  bool tty_ = false;
  Clock::time_point start_, last_;
  std::mutex mu_;
};

// After a line's solve: its contact sheet (drawn from the stabilised clip), then the map's head
// joint on lines whose takes were stabilised (PCA lines carry no head motion).
Status finish_clip(const RetargetRig& rig, AnimationClip& clip, ClipReport& rep,
                   const Eigen::MatrixXd* warped, const std::string& preview, double max_error) {
  if (warped) RIGCAST_RETURN_IF_ERROR(write_retarget_preview(rig, clip, *warped, preview).status());
  if (!rig.map->head_joint.empty() && !rep.head_rotation.empty())
    RIGCAST_RETURN_IF_ERROR(
        add_head_channel(rig, rig.map->head_joint, rig.map->file + ": head_joint", rep, clip));
  if (max_error > 0)
    rep.keys = reduce_keys(clip, KeyTolerance::uniform(max_error, rig.map->mesh_unit_mm));
  return Status::Ok();
}

// A solved item's figures, as the report gives them.
void record(const ClipReport& rep, BatchItemReport& r) {
  r.frames = rep.frames;
  r.fit_rmse_mm = rep.fit_rmse_mm;
  r.max_error_mm = rep.max_error_mm;
  r.jitter = rep.jitter;
  r.active_per_frame = rep.active_per_frame;
  r.at_bound_per_frame = rep.at_bound_per_frame;
  r.antagonists = rep.antagonists;
  r.compound_share = rep.compound_share;
  r.keys_before = rep.keys.keys_before;
  r.keys_after = rep.keys.keys_after;
  r.key_weight_error = rep.keys.weight_error;
  r.key_degrees_error = rep.keys.degrees_error;
}

Status check_finite(const MarkerTake& take, const std::string& what) {
  for (Eigen::Index f = 0; f < take.positions.cols(); ++f)
    for (Eigen::Index r = 0; r < take.positions.rows(); ++r)
      if (take.valid(static_cast<int>(r / 3), static_cast<int>(f)) &&
          !std::isfinite(take.positions(r, f)))
        return InvalidInput(what + ": frame " + std::to_string(f) + ", marker '" +
                            take.names[r / 3] + "': expected finite values, found " +
                            std::to_string(take.positions(r, f)));
  return Status::Ok();
}

// Loads the bases and characters the items `to_solve` need, each once, and binds every character
// once per head space its lines need, in parallel over characters.
void bind_characters(BatchRun& run, const std::vector<int>& to_solve, Bases& bases,
                     tbb::task_arena& arena, ReferenceShare& share) {
  const BatchManifest& m = *run.manifest;
  const BatchPlan& plan = *run.plan;
  std::vector<CharacterData>& chars = run.chars;
  // Bases, characters and rigs needed by the pending items: once each.
  std::vector<std::set<std::string>> spaces(m.characters.size());
  for (int i : to_solve) {
    const BatchLine& l = m.lines[plan.items[i].line];
    if (!l.basis.empty() && !bases.count(l.basis)) bases.emplace(l.basis, load_basis(l.basis));
    spaces[plan.items[i].character].insert(l.basis);
  }
  // One character: loaded once, bound once per head space its lines need.
  auto prepare = [&](size_t c) {
    CharacterData& d = chars[c];
    const BatchCharacter& bc = m.characters[c];
    Status fail = Status::Ok();
    if (!d.map.ok()) {
      fail = d.map.status();
    } else {
      auto ch = load_character(bc.file, bc.neutral);
      if (ch.ok())
        d.character = std::make_shared<const Character>(std::move(*ch));
      else
        fail = ch.status();
    }
    for (const auto& space : spaces[c]) {
      if (!fail.ok()) {
        d.rigs.emplace(space, fail);
        continue;
      }
      const StabilizeSettings* head = nullptr;
      if (!space.empty()) {
        const auto& b = bases.at(space);
        if (!b.ok()) {
          d.rigs.emplace(space, b.status());
          continue;
        }
        head = &b->stabilization;
      }
      d.rigs.emplace(space, retarget_rig(d.character, *d.map, "", head, &share));
    }
  };
  arena.execute([&] {
    tbb::task_group g;
    for (size_t c = 0; c < m.characters.size(); ++c)
      if (!spaces[c].empty()) g.run([&, c] { tbb::this_task_arena::isolate([&] { prepare(c); }); });
    g.wait();
  });
}

}  // namespace

void solve_batch(BatchRun& run, const std::vector<int>& pending) {
  const BatchOptions& o = *run.options;
  const BatchManifest& m = *run.manifest;
  const BatchPlan& plan = *run.plan;
  std::vector<CharacterData>& chars = run.chars;
  std::vector<BatchItemReport>& items = run.items;
  const int jobs = run.jobs;
  std::vector<int> to_solve;  // items to solve, in plan order
  for (int oi : pending)
    to_solve.insert(to_solve.end(), plan.outputs[oi].items.begin(), plan.outputs[oi].items.end());
  std::sort(to_solve.begin(), to_solve.end());

  Bases bases;
  tbb::task_arena arena(jobs);
  // Semantic transfer: a reference rig is bound once, and each line solved on it once, for
  // all the characters that name it; a line's shared solve goes when its last item is done.
  ReferenceShare share;
  bind_characters(run, to_solve, bases, arena, share);
  std::vector<std::atomic<int>> line_left(m.lines.size());
  for (int i : to_solve) ++line_left[plan.items[i].line];

  run.prepare_seconds = std::chrono::duration<double>(Clock::now() - run.start).count();
  // Solve items in plan order; the thread finishing an output's last item writes it.
  std::vector<AnimationClip> clips(plan.items.size());
  std::vector<std::atomic<int>> remaining(plan.outputs.size());
  for (int oi : pending) remaining[oi] = static_cast<int>(plan.outputs[oi].items.size());
  std::atomic<size_t> next{0};
  std::atomic<int> written{0};
  Progress progress(o.progress, static_cast<int>(to_solve.size()));

  auto solve = [&](int i, AnimationClip& clip, ClipReport& rep) -> Status {
    Eigen::MatrixXd warped;
    const bool sheet = !items[i].preview.empty();
    const BatchPlanItem& it = plan.items[i];
    const BatchLine& l = m.lines[it.line];
    const auto& rig = chars[it.character].rigs.at(l.basis);
    if (!rig.ok())
      return InvalidInput("character " + m.characters[it.character].name + ": " +
                          rig.status().message());
    Expected<MarkerTake> take = InvalidInput("");
    if (!l.take.empty()) {
      TakeReadOptions ro;
      ro.rate_hz = l.rate_hz;
      take = read_take(l.take, ro);
      if (!take.ok()) return take.status();
    } else {
      const auto& b = bases.at(l.basis);
      if (!b.ok()) return b.status();
      const Eigen::VectorXd* mean = b->mean_of(l.speaker);
      if (!mean)
        return InvalidInput(l.basis + ": speaker '" + l.speaker + "': not a speaker of the basis");
      ParamTakeOptions po;
      po.static_only = l.static_only;
      po.rate_hz = l.rate_hz;
      take = params_take(*b, l.basis, l.params, *mean, po);
      if (!take.ok()) return take.status();
      RIGCAST_RETURN_IF_ERROR(check_finite(*take, l.params));
    }
    Status s =
        retarget_clip(*rig, std::move(*take), l.name, clip, rep, sheet ? &warped : nullptr, &share);
    if (!s.ok()) return InvalidInput((l.take.empty() ? l.params : l.take) + ": " + s.message());
    s = clip.Validate();
    if (!s.ok())
      return InvalidInput((l.take.empty() ? l.params : l.take) + ": solved clip: " + s.message());
    return finish_clip(*rig, clip, rep, sheet ? &warped : nullptr, items[i].preview, m.max_error);
  };

  auto write_output = [&](int oi) {
    const BatchPlanOutput& out = plan.outputs[oi];
    std::vector<AnimationClip> good;
    json side = {{"format", "rigcast-batch-output"},
                 {"version", 1},
                 {"settings_hash", out.settings_hash},
                 {"items", json::array()}};
    for (int i : out.items) {
      const BatchItemReport& r = items[i];
      side["items"].push_back({{"line", r.line},
                               {"status", r.status},
                               {"error", r.error},
                               {"frames", r.frames},
                               {"fit_rmse_mm", r.fit_rmse_mm},
                               {"max_error_mm", r.max_error_mm},
                               {"jitter", r.jitter}});
      put_weight_statistics(r, side["items"].back());
      if (r.status == "done") good.push_back(std::move(clips[i]));
      clips[i] = AnimationClip{};
    }
    if (good.empty()) {
      // Nothing solved: nothing to write, and an output left by an earlier run would pass for
      // this run's result of the failed lines, so it goes (with its sidecar).
      std::error_code ec;
      fs::remove(sidecar_of(out.path), ec);
      if (fs::remove(out.path, ec))
        for (int i : out.items) items[i].error += " (the earlier " + out.path + " was removed)";
      return;
    }
    std::error_code ec;
    fs::remove(sidecar_of(out.path), ec);  // an output without its sidecar is redone
    Status s = write_animated_gltf(*chars[out.character].character, good, out.path);
    if (s.ok()) s = write_text_atomic(sidecar_of(out.path), side.dump(1) + "\n");
    if (!s.ok()) {
      for (int i : out.items)
        if (items[i].status == "done") items[i].status = "failed", items[i].error = s.message();
      return;
    }
    ++written;
  };

  arena.execute([&] {
    tbb::task_group g;
    for (int w = 0; w < jobs; ++w)
      g.run([&] {
        for (size_t k; (k = next++) < to_solve.size();) {
          const int i = to_solve[k];
          const auto ts = Clock::now();
          ClipReport rep;
          // Isolated: a thread waiting inside an item's own parallel loops (stabilisation) must
          // not pick up another worker loop, or it would run all remaining items nested, alone.
          Status s;
          tbb::this_task_arena::isolate([&] { s = solve(i, clips[i], rep); });
          BatchItemReport& r = items[i];
          r.seconds = std::chrono::duration<double>(Clock::now() - ts).count();
          if (s.ok()) {
            r.status = "done";
            record(rep, r);
          } else {
            r.status = "failed";
            r.error = "lines[" + std::to_string(plan.items[i].line) + "] " + r.line + " -> " +
                      r.character + ": " + s.message();
            clips[i] = AnimationClip{};
          }
          if (--line_left[plan.items[i].line] == 0) share.forget(m.lines[plan.items[i].line].name);
          progress.tick(!s.ok());
          if (--remaining[plan.items[i].output] == 0) write_output(plan.items[i].output);
        }
      });
    g.wait();
  });

  run.written = written;
  run.reference_solves = share.clips_solved();
}

}  // namespace rigcast::batch_detail
