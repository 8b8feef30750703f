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

#include "rigcast/app/batch_run.h"
#include "rigcast/app/retarget_command.h"
#include "rigcast/core/atomic_file.h"
#include "rigcast/pca/basis_json.h"
#include "rigcast/pca/param_take.h"
#include "rigcast/retarget/rig_solver.h"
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
  for (const SettingSpec& spec : all_solver_settings()) {
    if (!c.solver_keys.count(spec.name)) continue;
    // Empty ranges add no key: the hash of the settings before they were declared per solver.
    if (spec.type == SettingType::kRanges && c.solver.ranges(spec.name).empty()) continue;
    s[spec.name] = setting_json(spec, c.solver, nullptr, false);
  }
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

void apply_overrides(const BatchCharacter& c, CorrespondenceMap& m) {
  if (!c.solver_type.empty()) m.solver_type = c.solver_type;
  for (const SettingSpec& spec : all_solver_settings())
    if (c.solver_keys.count(spec.name)) m.solver.assign(spec, c.solver);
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
    if (m.max_error > 0) s["max_error"] = m.max_error;  // absent when 0: older hashes still hold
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

// Plan, outputs, resume, solve, report: each step is a function of app/batch_run.h.
Status run_batch(const BatchOptions& o, BatchSummary* summary, std::vector<std::string>* log) {
  using namespace batch_detail;
  BatchRun run;
  run.start = Clock::now();
  if (o.shards < 1 || o.shard < 1 || o.shard > o.shards)
    return InvalidInput("option 'shard': expected I/N with 1 <= I <= N");
  auto manifest = load_batch_manifest(o.manifest);
  if (!manifest.ok()) return manifest.status();
  const BatchManifest& m = *manifest;
  auto planned = plan_batch(m);
  if (!planned.ok()) return planned.status();
  const BatchPlan& plan = *planned;
  run.options = &o;
  run.manifest = &m;
  run.plan = &plan;
  for (int i = 0; i < static_cast<int>(plan.outputs.size()); ++i)
    if (batch_shard_owns(i, o.shard, o.shards)) run.owned.push_back(i);
  std::vector<BatchItemReport>& items = run.items;
  items.resize(plan.items.size());
  for (size_t i = 0; i < plan.items.size(); ++i) {
    items[i].line = m.lines[plan.items[i].line].name;
    items[i].character = m.characters[plan.items[i].character].name;
    items[i].output = plan.outputs[plan.items[i].output].path;
    if (!o.preview.empty())
      items[i].preview =
          (std::filesystem::path(o.preview) / items[i].character / (items[i].line + ".png"))
              .string();
  }
  RIGCAST_RETURN_IF_ERROR(prepare_batch_outputs(run));

  // Maps are read up front: cheap, and the resume check needs their neutral takes.
  std::vector<CharacterData>& chars = run.chars;
  chars.resize(m.characters.size());
  for (size_t c = 0; c < m.characters.size(); ++c) {
    chars[c].map = load_correspondence_map(m.characters[c].map);
    if (chars[c].map.ok()) {
      apply_overrides(m.characters[c], *chars[c].map);
      chars[c].map->any_character = m.characters[c].any_character;
    }
    if (chars[c].map.ok() && log)
      for (const auto& w : chars[c].map->warnings) log->push_back("warning: " + w);
  }

  // Default: the CPUs this process may use (a Slurm or container CPU set), not the machine's.
  run.jobs = o.jobs > 0 ? o.jobs : std::max(1, tbb::info::default_concurrency());
  solve_batch(run, resume_batch(run));
  auto reported = write_batch_report(run);
  if (!reported.ok()) return reported.status();
  BatchSummary& sum = *reported;

  if (log) {
    char buf[512];
    std::snprintf(buf, sizeof buf,
                  "%zu items (shard %d/%d, %d thread%s): %d done, %d skipped (up to date), %d "
                  "failed; %d outputs written in %.1f s (%.1f s loading and binding "
                  "characters); report %s",
                  sum.items.size(), o.shard, o.shards, run.jobs, run.jobs == 1 ? "" : "s", sum.done,
                  sum.skipped, sum.failed, sum.outputs_written, sum.seconds, run.prepare_seconds,
                  run.report.c_str());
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
                        " items failed (see " + run.report + "); first: " + first_error);
  return Status::Ok();
}

}  // namespace rigcast
