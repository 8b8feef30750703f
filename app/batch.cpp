#include "rigcast/app/batch.h"

#include <malloc.h>
#include <oneapi/tbb/info.h>
#include <oneapi/tbb/task_arena.h>
#include <oneapi/tbb/task_group.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <memory>
#include <mutex>
#include <nlohmann/json.hpp>
#include <optional>
#include <set>
#include <sstream>
#include <thread>

#include "rigcast/app/retarget_command.h"
#include "rigcast/core/atomic_file.h"
#include "rigcast/pca/basis_json.h"
#include "rigcast/pca/param_take.h"
#include "rigcast/rig/animated_gltf.h"
#include "rigcast/rig/character_io.h"
#include "rigcast/take/take_io.h"

namespace rigcast {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;
using Clock = std::chrono::steady_clock;

std::string fnv1a_hex(const std::string& s) {
  uint64_t h = 14695981039346656037ull;
  for (unsigned char c : s) h = (h ^ c) * 1099511628211ull;
  char buf[17];
  std::snprintf(buf, sizeof buf, "%016llx", static_cast<unsigned long long>(h));
  return buf;
}

// Paths enter the hash relative to the manifest's folder: a batch tree moved or copied whole
// keeps its outputs up to date.
std::string rel(const std::string& path, const fs::path& base) {
  std::error_code ec;
  if (path.empty()) return path;
  const fs::path p = fs::absolute(path, ec).lexically_normal();
  return ec ? path : p.lexically_relative(base).generic_string();
}

json character_settings(const BatchCharacter& c, const fs::path& base) {
  json j = {{"name", c.name},
            {"file", rel(c.file, base)},
            {"neutral", c.neutral},
            {"map", rel(c.map, base)}};
  json s = json::object();
  if (!c.solver_type.empty()) s["type"] = c.solver_type;
  for (const auto& [k, v] : c.solver_numbers) s[k] = v;
  if (c.has_targets) s["targets"] = c.targets;
  if (c.has_bounds)
    for (const auto& [k, v] : c.bounds) s["bounds"][k] = {v.first, v.second};
  if (c.has_fixed) s["fixed"] = c.fixed;
  j["solver"] = s;
  return j;
}

json line_settings(const BatchLine& l, const fs::path& base) {
  return {{"name", l.name},
          {"take", rel(l.take, base)},
          {"params", rel(l.params, base)},
          {"basis", rel(l.basis, base)},
          {"speaker", l.speaker},
          {"static_only", l.static_only},
          {"rate_hz", l.rate_hz}};
}

std::string sidecar_of(const std::string& output) { return output + ".batch.json"; }

// The newest modification time of the files (a folder counts with its entries); nullopt when
// one is missing.
std::optional<fs::file_time_type> newest(const std::vector<std::string>& paths) {
  fs::file_time_type t = fs::file_time_type::min();
  std::error_code ec;
  for (const auto& p : paths) {
    if (p.empty()) continue;
    const auto m = fs::last_write_time(p, ec);
    if (ec) return std::nullopt;
    t = std::max(t, m);
    if (fs::is_directory(p, ec))
      for (fs::directory_iterator it(p, ec), end; !ec && it != end; it.increment(ec)) {
        const auto me = it->last_write_time(ec);
        if (!ec) t = std::max(t, me);
      }
  }
  return t;
}

Status write_text(const std::string& path, const std::string& text) {
  return write_file_atomic(path, [&](std::FILE* f) -> Status {
    return std::fwrite(text.data(), 1, text.size(), f) == text.size()
               ? Status::Ok()
               : IoError(path + ": write failed");
  });
}

// Removes <name>.tmp.XXXXXX files (write_file_atomic's) that a killed run left beside the given
// files; only those, so other shards' temporaries in the same folder are left alone.
void remove_stale_temporaries(const std::vector<std::string>& files) {
  std::map<fs::path, std::set<std::string>> by_dir;
  for (const auto& f : files) {
    const fs::path p(f);
    by_dir[p.parent_path()].insert(p.filename().string());
  }
  for (const auto& [dir, names] : by_dir) {
    std::error_code ec;
    std::vector<fs::path> stale;
    for (fs::directory_iterator it(dir.empty() ? "." : dir, ec), end; !ec && it != end;
         it.increment(ec)) {
      const std::string n = it->path().filename().string();
      if (n.size() < 12 || n.compare(n.size() - 11, 5, ".tmp.") != 0) continue;
      if (names.count(n.substr(0, n.size() - 11))) stale.push_back(it->path());
    }
    for (const auto& p : stale) fs::remove(p, ec);
  }
}

// The results a sidecar records when it matches `hash`, has `n` items and all of them were done;
// false for anything else (missing, old, edited, a failure to retry).
bool read_sidecar(const std::string& path, const std::string& hash, size_t n,
                  std::vector<BatchItemReport>& out) {
  std::ifstream f(path);
  std::stringstream ss;
  ss << f.rdbuf();
  const json s = json::parse(ss.str(), nullptr, false);
  try {
    if (!s.is_object() || s.value("settings_hash", "") != hash || !s.contains("items") ||
        !s["items"].is_array() || s["items"].size() != n)
      return false;
    for (const json& e : s["items"]) {
      if (!e.is_object() || e.value("status", "") != "done") return false;
      BatchItemReport r;
      r.frames = e.value("frames", 0);
      r.fit_rmse_mm = e.value("fit_rmse_mm", 0.0);
      r.max_error_mm = e.value("max_error_mm", 0.0);
      r.jitter = e.value("jitter", 0.0);
      out.push_back(r);
    }
  } catch (const json::exception&) {
    return false;  // a field of the wrong type: not ours, redo
  }
  return true;
}

std::string html_escape(const std::string& s) {
  std::string o;
  for (char c : s) {
    switch (c) {
      case '<':
        o += "&lt;";
        break;
      case '>':
        o += "&gt;";
        break;
      case '&':
        o += "&amp;";
        break;
      case '"':
        o += "&quot;";
        break;
      default:
        o += c;
    }
  }
  return o;
}

std::string format_duration(double s) {
  if (!std::isfinite(s) || s < 0) s = 0;
  const long t = std::lround(s);
  char buf[32];
  if (t >= 3600)
    std::snprintf(buf, sizeof buf, "%ld:%02ld:%02ld", t / 3600, t / 60 % 60, t % 60);
  else
    std::snprintf(buf, sizeof buf, "%ld:%02ld", t / 60, t % 60);
  return buf;
}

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

struct CharacterData {
  Expected<CorrespondenceMap> map = InvalidInput("not loaded");
  // Rigs by head space: "" = captured takes (the map's stabilisation), else a basis file.
  std::map<std::string, Expected<RetargetRig>> rigs;
  std::shared_ptr<const Character> character;
};

void apply_overrides(const BatchCharacter& c, CorrespondenceMap& m) {
  if (!c.solver_type.empty()) m.solver_type = c.solver_type;
  for (const auto& [k, v] : c.solver_numbers)
    (k == "l2" ? m.l2 : k == "l1" ? m.l1 : m.smoothing) = v;
  if (c.has_targets) m.solver_targets = c.targets;
  if (c.has_bounds) m.bounds = c.bounds;
  if (c.has_fixed) m.fixed = c.fixed;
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

}  // namespace

Expected<BatchPlan> plan_batch(const BatchManifest& m) {
  BatchPlan plan;
  std::map<std::string, int> seen;
  for (int c = 0; c < static_cast<int>(m.characters.size()); ++c) {
    const std::string& cname = m.characters[c].name;
    int per_character_output = -1;
    for (int l = 0; l < static_cast<int>(m.lines.size()); ++l) {
      const auto& targets = m.lines[l].characters;
      if (!targets.empty() && std::find(targets.begin(), targets.end(), cname) == targets.end())
        continue;
      BatchPlanItem item{l, c, -1};
      if (m.mode == BatchOutputMode::kPerLine || per_character_output < 0) {
        BatchPlanOutput out;
        out.path = batch_output_path(m, m.lines[l].name, cname);
        out.character = c;
        if (!seen.emplace(out.path, static_cast<int>(plan.outputs.size())).second)
          return InvalidInput(m.file + ": output.name: two outputs would be the same file " +
                              out.path);
        plan.outputs.push_back(std::move(out));
        per_character_output = static_cast<int>(plan.outputs.size()) - 1;
      }
      item.output = per_character_output;
      plan.outputs[item.output].items.push_back(static_cast<int>(plan.items.size()));
      plan.items.push_back(item);
    }
  }
  std::error_code ec;
  const fs::path base = fs::absolute(m.file, ec).parent_path().lexically_normal();
  for (auto& out : plan.outputs) {
    json s = {{"batch", 1},
              {"rigcast", RIGCAST_VERSION},  // the solvers' results may change between versions
              {"mode", m.mode == BatchOutputMode::kPerLine ? "per_line" : "per_character"},
              {"character", character_settings(m.characters[out.character], base)},
              {"lines", json::array()}};
    for (int i : out.items) s["lines"].push_back(line_settings(m.lines[plan.items[i].line], base));
    out.settings_hash = fnv1a_hex(s.dump());
  }
  return plan;
}

void batch_tune_allocator() {
#ifdef M_MMAP_THRESHOLD
  mallopt(M_MMAP_THRESHOLD, 64 << 20);
  mallopt(M_TRIM_THRESHOLD, 256 << 20);
#endif
}

bool batch_shard_owns(int index, int shard, int shards) {
  return shards <= 1 || index % shards == shard - 1;
}

Status parse_batch_shard(const std::string& text, int& shard, int& shards) {
  const size_t slash = text.find('/');
  try {
    size_t a = 0, b = 0;
    if (slash != std::string::npos) {
      shard = std::stoi(text.substr(0, slash), &a);
      shards = std::stoi(text.substr(slash + 1), &b);
      if (a == slash && b == text.size() - slash - 1 && shards >= 1 && shard >= 1 &&
          shard <= shards)
        return Status::Ok();
    }
  } catch (const std::exception&) {
  }
  return InvalidInput("option 'shard': expected I/N with 1 <= I <= N (e.g. 2/8), found '" + text +
                      "'");
}

Status run_batch(const BatchOptions& o, BatchSummary* summary, std::vector<std::string>* log) {
  const auto t0 = Clock::now();
  if (o.shards < 1 || o.shard < 1 || o.shard > o.shards)
    return InvalidInput("option 'shard': expected I/N with 1 <= I <= N");
  auto manifest = load_batch_manifest(o.manifest);
  if (!manifest.ok()) return manifest.status();
  const BatchManifest& m = *manifest;
  auto planned = plan_batch(m);
  if (!planned.ok()) return planned.status();
  const BatchPlan& plan = *planned;

  // Never overwrite an input.
  std::vector<std::string> inputs = {o.manifest};
  for (const auto& c : m.characters) inputs.insert(inputs.end(), {c.file, c.map});
  for (const auto& l : m.lines) inputs.insert(inputs.end(), {l.take, l.params, l.basis});
  std::vector<int> owned;
  for (int i = 0; i < static_cast<int>(plan.outputs.size()); ++i)
    if (batch_shard_owns(i, o.shard, o.shards)) owned.push_back(i);
  // As check_not_same_file, with each input stat'ed once (thousands of lines x outputs).
  std::set<std::string> input_paths;
  std::set<std::pair<dev_t, ino_t>> input_files;
  for (const auto& in : inputs) {
    struct stat st {};
    if (in.empty()) continue;
    input_paths.insert(fs::path(in).lexically_normal().string());
    if (::stat(in.c_str(), &st) == 0) input_files.emplace(st.st_dev, st.st_ino);
  }
  auto overwrites_input = [&](const std::string& out) -> Status {
    struct stat st {};
    if (input_paths.count(fs::path(out).lexically_normal().string()) ||
        (::stat(out.c_str(), &st) == 0 && input_files.count({st.st_dev, st.st_ino})))
      return InvalidInput(out + ": output would overwrite an input of the batch");
    return Status::Ok();
  };
  for (int i : owned) RIGCAST_RETURN_IF_ERROR(overwrites_input(plan.outputs[i].path));

  std::string report = o.report;
  if (report.empty())
    report = (fs::path(m.folder) / (o.shards > 1 ? "report.shard" + std::to_string(o.shard) + "of" +
                                                       std::to_string(o.shards) + ".json"
                                                 : std::string("report.json")))
                 .string();
  RIGCAST_RETURN_IF_ERROR(overwrites_input(report));

  // Output folders, and what a killed run left there.
  std::vector<std::string> owned_files;
  for (int i : owned) {
    const std::string& p = plan.outputs[i].path;
    std::error_code ec;
    fs::create_directories(fs::path(p).parent_path(), ec);
    if (ec) return IoError(p + ": cannot create the output folder: " + ec.message());
    owned_files.push_back(p);
    owned_files.push_back(sidecar_of(p));
    if (fs::path(p).extension() == ".gltf")
      owned_files.push_back(
          (fs::path(p).parent_path() / (fs::path(p).stem().string() + ".bin")).string());
  }
  remove_stale_temporaries(owned_files);

  std::vector<BatchItemReport> items(plan.items.size());
  for (size_t i = 0; i < plan.items.size(); ++i) {
    items[i].line = m.lines[plan.items[i].line].name;
    items[i].character = m.characters[plan.items[i].character].name;
    items[i].output = plan.outputs[plan.items[i].output].path;
  }

  // Maps are read up front: cheap, and the resume check needs their neutral takes.
  std::vector<CharacterData> chars(m.characters.size());
  for (size_t c = 0; c < m.characters.size(); ++c) {
    chars[c].map = load_correspondence_map(m.characters[c].map);
    if (chars[c].map.ok()) apply_overrides(m.characters[c], *chars[c].map);
  }

  // Resume: outputs up to date are skipped, with their items' results from the sidecar.
  std::vector<int> pending;
  for (int oi : owned) {
    const BatchPlanOutput& out = plan.outputs[oi];
    bool skip = false;
    if (!o.force) {
      std::vector<std::string> deps = {m.characters[out.character].file,
                                       m.characters[out.character].map};
      if (chars[out.character].map.ok())
        deps.push_back(chars[out.character].map->neutral_take_path());
      for (int i : out.items) {
        const BatchLine& l = m.lines[plan.items[i].line];
        deps.insert(deps.end(), {l.take, l.params, l.basis});
        std::error_code ec;
        if (!l.params.empty() && fs::exists(l.params + ".json", ec))
          deps.push_back(l.params + ".json");
      }
      const auto in_time = newest(deps);
      std::error_code ec;
      const auto out_time = fs::last_write_time(out.path, ec);
      if (in_time && !ec && out_time >= *in_time) {
        std::vector<BatchItemReport> previous;
        if (read_sidecar(sidecar_of(out.path), out.settings_hash, out.items.size(), previous)) {
          skip = true;
          for (size_t k = 0; k < out.items.size(); ++k) {
            BatchItemReport& r = items[out.items[k]];
            r.status = "skipped";
            r.frames = previous[k].frames;
            r.fit_rmse_mm = previous[k].fit_rmse_mm;
            r.max_error_mm = previous[k].max_error_mm;
            r.jitter = previous[k].jitter;
          }
        }
      }
    }
    if (!skip) pending.push_back(oi);
  }

  std::vector<int> todo;  // items to solve, in plan order
  for (int oi : pending)
    todo.insert(todo.end(), plan.outputs[oi].items.begin(), plan.outputs[oi].items.end());
  std::sort(todo.begin(), todo.end());

  // Bases, characters and rigs needed by the pending items: once each.
  std::map<std::string, Expected<PcaBasis>> bases;
  std::vector<std::set<std::string>> spaces(m.characters.size());
  for (int i : todo) {
    const BatchLine& l = m.lines[plan.items[i].line];
    if (!l.basis.empty() && !bases.count(l.basis)) bases.emplace(l.basis, load_basis(l.basis));
    spaces[plan.items[i].character].insert(l.basis);
  }
  // Default: the CPUs this process may use (a Slurm or container CPU set), not the machine's.
  const int jobs = o.jobs > 0 ? o.jobs : std::max(1, tbb::info::default_concurrency());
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
      d.rigs.emplace(space, retarget_rig(d.character, *d.map, "", head));
    }
  };
  tbb::task_arena arena(jobs);
  arena.execute([&] {
    tbb::task_group g;
    for (size_t c = 0; c < m.characters.size(); ++c)
      if (!spaces[c].empty()) g.run([&, c] { tbb::this_task_arena::isolate([&] { prepare(c); }); });
    g.wait();
  });

  const double prepare_seconds = std::chrono::duration<double>(Clock::now() - t0).count();
  // Solve items in plan order; the thread finishing an output's last item writes it.
  std::vector<AnimationClip> clips(plan.items.size());
  std::vector<std::atomic<int>> remaining(plan.outputs.size());
  for (int oi : pending) remaining[oi] = static_cast<int>(plan.outputs[oi].items.size());
  std::atomic<size_t> next{0};
  std::atomic<int> written{0};
  Progress progress(o.progress, static_cast<int>(todo.size()));

  auto solve = [&](int i, AnimationClip& clip, ClipReport& rep) -> Status {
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
      take = params_take(*b, l.basis, l.params, *mean, po, nullptr);
      if (!take.ok()) return take.status();
      RIGCAST_RETURN_IF_ERROR(check_finite(*take, l.params));
    }
    Status s = retarget_clip(*rig, std::move(*take), l.name, clip, rep);
    if (!s.ok()) return InvalidInput((l.take.empty() ? l.params : l.take) + ": " + s.message());
    s = clip.Validate();
    if (!s.ok())
      return InvalidInput((l.take.empty() ? l.params : l.take) + ": solved clip: " + s.message());
    return Status::Ok();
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
    if (s.ok()) s = write_text(sidecar_of(out.path), side.dump(1) + "\n");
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
        for (size_t k; (k = next++) < todo.size();) {
          const int i = todo[k];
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
            r.frames = rep.frames;
            r.fit_rmse_mm = rep.fit_rmse_mm;
            r.max_error_mm = rep.max_error_mm;
            r.jitter = rep.jitter;
          } else {
            r.status = "failed";
            r.error = "lines[" + std::to_string(plan.items[i].line) + "] " + r.line + " -> " +
                      r.character + ": " + s.message();
            clips[i] = AnimationClip{};
          }
          progress.tick(!s.ok());
          if (--remaining[plan.items[i].output] == 0) write_output(plan.items[i].output);
        }
      });
    g.wait();
  });

  // The report: this shard's items in plan order.
  BatchSummary sum;
  for (int oi : owned)
    for (int i : plan.outputs[oi].items) sum.items.push_back(items[i]);
  for (const auto& r : sum.items) {
    sum.done += r.status == "done";
    sum.skipped += r.status == "skipped";
    sum.failed += r.status == "failed";
  }
  sum.outputs_written = written;
  sum.seconds = std::chrono::duration<double>(Clock::now() - t0).count();
  sum.report = report;

  json rep = {
      {"manifest", o.manifest}, {"shard", std::to_string(o.shard) + "/" + std::to_string(o.shards)},
      {"jobs", jobs},           {"items_total", sum.items.size()},
      {"done", sum.done},       {"skipped", sum.skipped},
      {"failed", sum.failed},   {"outputs_written", sum.outputs_written},
      {"seconds", sum.seconds}, {"items", json::array()}};
  std::ostringstream html;
  html << "<!DOCTYPE html>\n<html><head><meta charset=\"utf-8\"><title>rigcast batch report</title>"
          "<style>body{font-family:sans-serif;margin:2em}table{border-collapse:collapse}"
          "td,th{border:1px solid #ccc;padding:2px 8px;text-align:left}td.n{text-align:right}"
          "tr.failed{background:#fdd}tr.skipped{color:#777}</style></head><body>\n"
       << "<h1>rigcast batch</h1>\n<p>" << html_escape(o.manifest) << ", shard " << o.shard << "/"
       << o.shards << ", " << jobs << " threads: " << sum.done << " done, " << sum.skipped
       << " skipped (up to date), " << sum.failed << " failed, " << sum.outputs_written
       << " outputs written in " << format_duration(sum.seconds) << ".</p>\n"
       << "<table><tr><th>line</th><th>character</th><th>status</th><th>frames</th>"
          "<th>fit RMSE (mm)</th><th>max error (mm)</th><th>jitter</th><th>time (s)</th>"
          "<th>output</th><th>error</th></tr>\n";
  for (const auto& r : sum.items) {
    rep["items"].push_back({{"line", r.line},
                            {"character", r.character},
                            {"output", r.output},
                            {"status", r.status},
                            {"error", r.error},
                            {"frames", r.frames},
                            {"fit_rmse_mm", r.fit_rmse_mm},
                            {"max_error_mm", r.max_error_mm},
                            {"jitter", r.jitter},
                            {"seconds", r.seconds}});
    char nums[256];
    std::snprintf(nums, sizeof nums,
                  "<td class=n>%d</td><td class=n>%.3f</td><td class=n>%.3f</td>"
                  "<td class=n>%.2e</td><td class=n>%.3f</td>",
                  r.frames, r.fit_rmse_mm, r.max_error_mm, r.jitter, r.seconds);
    html << "<tr class=\"" << r.status << "\"><td>" << html_escape(r.line) << "</td><td>"
         << html_escape(r.character) << "</td><td>" << r.status << "</td>" << nums << "<td>"
         << html_escape(fs::path(r.output).lexically_relative(m.folder).string()) << "</td><td>"
         << html_escape(r.error) << "</td></tr>\n";
  }
  html << "</table>\n</body></html>\n";
  RIGCAST_RETURN_IF_ERROR(write_text(report, rep.dump(2) + "\n"));
  const std::string html_path = (fs::path(report).replace_extension(".html")).string();
  RIGCAST_RETURN_IF_ERROR(write_text(html_path, html.str()));

  if (log) {
    char buf[512];
    std::snprintf(buf, sizeof buf,
                  "%zu items (shard %d/%d, %d thread%s): %d done, %d skipped (up to date), %d "
                  "failed; %d outputs written in %.1f s (%.1f s loading and binding "
                  "characters); report %s",
                  sum.items.size(), o.shard, o.shards, jobs, jobs == 1 ? "" : "s", sum.done,
                  sum.skipped, sum.failed, sum.outputs_written, sum.seconds, prepare_seconds,
                  report.c_str());
    log->push_back(buf);
  }
  std::string first_error;
  for (const auto& r : sum.items)
    if (r.status == "failed") {
      first_error = r.error;
      break;
    }
  const int failed = sum.failed;
  const size_t total = sum.items.size();
  if (summary) *summary = std::move(sum);
  if (failed)
    return InvalidInput(std::to_string(failed) + " of " + std::to_string(total) +
                        " items failed (see " + report + "); first: " + first_error);
  return Status::Ok();
}

}  // namespace rigcast
