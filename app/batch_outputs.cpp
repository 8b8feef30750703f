#include <sys/stat.h>

#include <filesystem>
#include <map>
#include <set>

#include "rigcast/app/batch_run.h"
#include "rigcast/core/atomic_file.h"

namespace rigcast::batch_detail {
namespace {

namespace fs = std::filesystem;

// Removes <name>.tmp.XXXXXX files (is_temporary_of: every temporary rigcast names) that a killed
// run left beside the given files; only those, so other shards' temporaries in the same folder are
// left alone.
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
      if (n.size() < 12) continue;
      const std::string target = n.substr(0, n.size() - 11);
      if (names.count(target) && is_temporary_of(n, target)) stale.push_back(it->path());
    }
    for (const auto& p : stale) fs::remove(p, ec);
  }
}

}  // namespace

std::string sidecar_of(const std::string& output) { return output + ".batch.json"; }

Status prepare_batch_outputs(BatchRun& run) {
  const BatchOptions& o = *run.options;
  const BatchManifest& m = *run.manifest;
  const BatchPlan& plan = *run.plan;
  // Never overwrite an input.
  std::vector<std::string> inputs = {o.manifest};
  for (const auto& c : m.characters) inputs.insert(inputs.end(), {c.file, c.map});
  for (const auto& l : m.lines) inputs.insert(inputs.end(), {l.take, l.params, l.basis});
  const std::vector<int>& owned = run.owned;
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
  for (int i : owned) {
    RIGCAST_RETURN_IF_ERROR(overwrites_input(plan.outputs[i].path));
    for (int k : plan.outputs[i].items)
      if (!run.items[k].preview.empty())
        RIGCAST_RETURN_IF_ERROR(overwrites_input(run.items[k].preview));
  }

  std::string& report = run.report;
  report = o.report;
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
    // An output in the current folder ("m.glb" from a manifest run where it lies) has no
    // folder to create.
    if (!fs::path(p).parent_path().empty()) fs::create_directories(fs::path(p).parent_path(), ec);
    if (ec) return IoError(p + ": cannot create the output folder: " + ec.message());
    owned_files.push_back(p);
    owned_files.push_back(sidecar_of(p));
    if (fs::path(p).extension() == ".gltf")
      owned_files.push_back(
          (fs::path(p).parent_path() / (fs::path(p).stem().string() + ".bin")).string());
    for (int k : plan.outputs[i].items) {
      const std::string& sheet = run.items[k].preview;
      if (sheet.empty()) continue;
      if (!fs::path(sheet).parent_path().empty())
        fs::create_directories(fs::path(sheet).parent_path(), ec);
      if (ec) return IoError(sheet + ": cannot create the preview folder: " + ec.message());
      owned_files.push_back(sheet);
    }
  }
  remove_stale_temporaries(owned_files);

  return Status::Ok();
}

}  // namespace rigcast::batch_detail
