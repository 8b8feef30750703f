#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <optional>
#include <sstream>

#include "rigcast/app/batch_run.h"

namespace rigcast::batch_detail {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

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
      get_weight_statistics(e, r);
      out.push_back(r);
    }
  } catch (const json::exception&) {
    return false;  // a field of the wrong type: not ours, redo
  }
  return true;
}

}  // namespace

std::vector<int> resume_batch(BatchRun& run) {
  const BatchOptions& o = *run.options;
  const BatchManifest& m = *run.manifest;
  const BatchPlan& plan = *run.plan;
  const std::vector<int>& owned = run.owned;
  const std::vector<CharacterData>& chars = run.chars;
  std::vector<BatchItemReport>& items = run.items;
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
      // Asked-for sheets count as outputs: one missing, or older than the inputs, redoes the
      // output (and so its sheets).
      bool sheets = true;
      for (int i : out.items) {
        const std::string& sheet = items[i].preview;
        if (sheet.empty()) continue;
        const auto t = fs::last_write_time(sheet, ec);
        sheets = sheets && !ec && in_time && t >= *in_time;
      }
      ec.clear();
      const auto out_time = fs::last_write_time(out.path, ec);
      if (in_time && !ec && out_time >= *in_time && sheets) {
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
            r.active_per_frame = previous[k].active_per_frame;
            r.at_bound_per_frame = previous[k].at_bound_per_frame;
            r.antagonists = previous[k].antagonists;
            r.compound_share = previous[k].compound_share;
          }
        }
      }
    }
    if (!skip) pending.push_back(oi);
  }

  return pending;
}

}  // namespace rigcast::batch_detail
