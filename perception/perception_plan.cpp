#include "rigcast/perception/perception_plan.h"

#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>

#include "rigcast/core/atomic_file.h"
#include "rigcast/perception/csv_table.h"
#include "rigcast/perception/seeded_random.h"

namespace rigcast {
namespace {

namespace fs = std::filesystem;

std::string two(int v) {
  char buf[16];
  std::snprintf(buf, sizeof buf, "%02d", v);
  return buf;
}

}  // namespace

std::string subject_file_name(int subject, int subjects) {
  const int width = std::max<int>(2, static_cast<int>(std::to_string(subjects).size()));
  std::string n = std::to_string(subject);
  return "subject_" + std::string(width - std::min<int>(width, n.size()), '0') + n + ".csv";
}

Expected<std::vector<PlanCondition>> read_evaluation_conditions(const std::string& eval_dir) {
  if (!fs::is_directory(eval_dir))
    return IoError(eval_dir + ": expected a `rigcast pca evaluate` output directory");
  const std::string bins_path = (fs::path(eval_dir) / "bins.csv").string();
  const std::string rmse_path = (fs::path(eval_dir) / "rmse.csv").string();
  auto bins = read_csv_table(bins_path,
                             {"target", "method", "bin", "k_first", "k_last", "k_representative"});
  if (!bins.ok()) return bins.status();
  auto rmse = read_csv_table(rmse_path, {"target", "method", "svd_speakers", "k", "rmse_mm"});
  if (!rmse.ok()) return rmse.status();
  std::vector<PlanCondition> out;
  std::map<std::pair<std::string, std::string>, size_t> index;
  const int bt = bins->column("target"), bm = bins->column("method"), bb = bins->column("bin"),
            bf = bins->column("k_first"), bl = bins->column("k_last"),
            br = bins->column("k_representative");
  for (size_t r = 0; r < bins->rows.size(); ++r) {
    const auto& row = bins->rows[r];
    auto key = std::make_pair(row[bt], row[bm]);
    if (!index.count(key)) {
      index[key] = out.size();
      out.push_back({row[bt], row[bm], "", {}, {}});
    }
    PlanCondition& c = out[index[key]];
    auto bin = csv_int(*bins, r, bb);
    auto first = csv_int(*bins, r, bf);
    auto last = csv_int(*bins, r, bl);
    auto mid = csv_int(*bins, r, br);
    for (const auto* e : {&bin, &first, &last, &mid})
      if (!e->ok()) return e->status();
    if (*bin != static_cast<int>(c.bins.size()) + 1)
      return InvalidInput(bins->where(r) + "bin: expected " + std::to_string(c.bins.size() + 1) +
                          " (bins of a condition in order), found " + std::to_string(*bin));
    if (*first < 1 || *last < *first || *mid < *first || *mid > *last)
      return InvalidInput(bins->where(r) + "expected 1 <= k_first <= k_representative <= k_last");
    c.bins.push_back({*first, *last, *mid, 0.0});
  }
  if (out.empty()) return InvalidInput(bins_path + ": expected at least one bin row");
  const int rt = rmse->column("target"), rm = rmse->column("method"),
            rs = rmse->column("svd_speakers"), rk = rmse->column("k"), re = rmse->column("rmse_mm");
  for (size_t r = 0; r < rmse->rows.size(); ++r) {
    const auto& row = rmse->rows[r];
    auto it = index.find({row[rt], row[rm]});
    if (it == index.end())
      return InvalidInput(rmse->where(r) + "condition " + row[rt] + "/" + row[rm] + ": not in " +
                          bins_path);
    PlanCondition& c = out[it->second];
    auto k = csv_int(*rmse, r, rk);
    if (!k.ok()) return k.status();
    auto e = csv_double(*rmse, r, re);
    if (!e.ok()) return e.status();
    if (*k != static_cast<int>(c.rmse_mm.size()) + 1)
      return InvalidInput(rmse->where(r) + "k: expected " + std::to_string(c.rmse_mm.size() + 1) +
                          ", found " + std::to_string(*k));
    c.svd_speakers = row[rs];
    c.rmse_mm.push_back(*e);
  }
  for (const auto& c : out) {
    if (c.bins.size() != out[0].bins.size())
      return InvalidInput(bins_path + ": condition " + c.target + "/" + c.method + " has " +
                          std::to_string(c.bins.size()) + " bins, expected " +
                          std::to_string(out[0].bins.size()) + " as the first");
    if (c.rmse_mm.empty() || c.rmse_mm.size() != out[0].rmse_mm.size())
      return InvalidInput(rmse_path + ": condition " + c.target + "/" + c.method +
                          ": expected RMSE for k = 1.." + std::to_string(out[0].rmse_mm.size()));
    for (const KBin& b : c.bins)
      if (b.last > static_cast<int>(c.rmse_mm.size()))
        return InvalidInput(bins_path + ": condition " + c.target + "/" + c.method +
                            ": bin ends at k = " + std::to_string(b.last) +
                            " > d = " + std::to_string(c.rmse_mm.size()));
  }
  return out;
}

Status check_plan_sizes(const PlanOptions& o, int64_t condition_count) {
  if (o.sentences < 1)
    return InvalidInput("option 'sentences': expected >= 1, found " + std::to_string(o.sentences));
  if (o.subjects < 1)
    return InvalidInput("option 'subjects': expected >= 1, found " + std::to_string(o.subjects));
  if (o.sentences > kMaxPlanSentences)
    return InvalidInput("option 'sentences': expected <= " + std::to_string(kMaxPlanSentences) +
                        ", found " + std::to_string(o.sentences));
  if (o.subjects > kMaxPlanSubjects)
    return InvalidInput("option 'subjects': expected <= " + std::to_string(kMaxPlanSubjects) +
                        ", found " + std::to_string(o.subjects));
  const int64_t trials = static_cast<int64_t>(o.subjects) * condition_count * o.sentences;
  if (trials > kMaxPlanTrials)
    return InvalidInput("perception plan: option 'subjects' x conditions x option 'sentences' = " +
                        std::to_string(o.subjects) + " x " + std::to_string(condition_count) +
                        " x " + std::to_string(o.sentences) + " = " + std::to_string(trials) +
                        " trials, expected <= " + std::to_string(kMaxPlanTrials));
  return Status::Ok();
}

Expected<PerceptionPlan> perception_plan(const std::vector<PlanCondition>& conditions,
                                         const PlanOptions& o, std::vector<std::string>* warnings,
                                         std::vector<std::string>* notes) {
  if (conditions.empty()) return InvalidInput("perception plan: no conditions");
  RIGCAST_RETURN_IF_ERROR(check_plan_sizes(o, static_cast<int64_t>(conditions.size())));
  const int64_t cell_bins = static_cast<int64_t>(conditions.size()) * o.sentences *
                            static_cast<int64_t>(conditions[0].bins.size());
  if (cell_bins > kMaxPlanTrials)
    return InvalidInput(
        "perception plan: conditions x option 'sentences' x bins = " + std::to_string(cell_bins) +
        ", expected <= " + std::to_string(kMaxPlanTrials));
  PerceptionPlan plan;
  plan.seed = o.seed;
  plan.sentences = o.sentences;
  plan.subjects = o.subjects;
  plan.conditions = conditions;
  plan.bins = static_cast<int>(conditions[0].bins.size());
  plan.dimension = static_cast<int>(conditions[0].rmse_mm.size());
  const int c_count = static_cast<int>(conditions.size()), n = o.sentences, p = o.subjects,
            b_count = plan.bins, cells = c_count * n;
  SeededRandom rng(o.seed);
  const std::vector<int> sigma = rng.permutation(p), tau = rng.permutation(cells),
                         pi = rng.permutation(b_count);
  // views[cell][bin], and which bin each subject sees in each cell
  std::vector<std::vector<int>> seen(p, std::vector<int>(cells));
  std::vector<std::vector<int>> views(cells, std::vector<int>(b_count, 0));
  for (int s = 0; s < p; ++s)
    for (int j = 0; j < cells; ++j) {
      const int bin = pi[(sigma[s] + tau[j]) % b_count];
      seen[s][j] = bin;
      ++views[j][bin];
    }
  std::vector<std::vector<int>> id_of(cells, std::vector<int>(b_count, 0));
  for (int c = 0; c < c_count; ++c)
    for (int sentence = 1; sentence <= n; ++sentence)
      for (int b = 0; b < b_count; ++b) {
        const int j = c * n + sentence - 1;
        if (views[j][b] == 0) continue;
        PlanComparison cmp;
        cmp.id = static_cast<int>(plan.comparisons.size()) + 1;
        cmp.condition = c;
        cmp.sentence = sentence;
        cmp.bin = b + 1;
        cmp.k = conditions[c].bins[b].middle;
        cmp.rmse_mm = conditions[c].rmse_mm[cmp.k - 1];
        cmp.original_left = rng.below(2) == 0;
        cmp.views = views[j][b];
        cmp.video = conditions[c].target + "_" + conditions[c].method + "_s" + two(sentence) +
                    "_b" + two(b + 1);
        id_of[j][b] = cmp.id;
        plan.comparisons.push_back(std::move(cmp));
      }
  plan.playlists.resize(p);
  for (int s = 0; s < p; ++s) {
    for (int j = 0; j < cells; ++j) plan.playlists[s].push_back(id_of[j][seen[s][j]]);
    rng.shuffle(plan.playlists[s]);
  }
  if (warnings) {
    if (p % b_count != 0)
      warnings->push_back(std::to_string(p) + " subjects for " + std::to_string(b_count) +
                          " bins: comparisons are seen by " + std::to_string(p / b_count) + " or " +
                          std::to_string(p / b_count + 1) +
                          " subjects (a multiple of the bins gives equal views)");
  }
  if (notes && cells < b_count)
    notes->push_back("each subject rates " + std::to_string(cells) +
                     " trials (every condition and sentence " +
                     "once, each in one bin), so no subject sees all " + std::to_string(b_count) +
                     " bins; the " + std::to_string(p) + " subjects together see each comparison " +
                     std::to_string(p / b_count) +
                     (p % b_count ? " or " + std::to_string(p / b_count + 1) : "") + " times");
  return plan;
}

Status write_perception_plan(const PerceptionPlan& plan, const std::string& dir) {
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec) return IoError(dir + ": cannot create directory: " + ec.message());
  nlohmann::ordered_json j;
  j["format"] = "rigcast.perception_plan";
  j["version"] = 1;
  j["seed"] = plan.seed;
  j["sentences"] = plan.sentences;
  j["subjects"] = plan.subjects;
  j["bins"] = plan.bins;
  j["dimension"] = plan.dimension;
  j["comparisons"] = plan.comparisons.size();
  j["conditions"] = nlohmann::ordered_json::array();
  for (const auto& c : plan.conditions) {
    nlohmann::ordered_json jc;
    jc["target"] = c.target;
    jc["method"] = c.method;
    jc["svd_speakers"] = c.svd_speakers;
    jc["bins"] = nlohmann::ordered_json::array();
    for (size_t b = 0; b < c.bins.size(); ++b)
      jc["bins"].push_back({{"bin", b + 1},
                            {"k_first", c.bins[b].first},
                            {"k_last", c.bins[b].last},
                            {"k", c.bins[b].middle}});
    jc["rmse_mm"] = c.rmse_mm;
    j["conditions"].push_back(std::move(jc));
  }
  std::string key =
      "comparison,video,target,method,svd_speakers,sentence,bin,k,rmse_mm,original_side,views\n";
  for (const auto& c : plan.comparisons) {
    const PlanCondition& cond = plan.conditions[c.condition];
    key += std::to_string(c.id) + "," + c.video + "," + cond.target + "," + cond.method + "," +
           cond.svd_speakers + "," + std::to_string(c.sentence) + "," + std::to_string(c.bin) +
           "," + std::to_string(c.k) + "," + shortest_number(c.rmse_mm) + "," +
           (c.original_left ? "left" : "right") + "," + std::to_string(c.views) + "\n";
  }
  // Playlists first, plan.json last: a directory with plan.json is complete.
  for (int s = 0; s < plan.subjects; ++s) {
    std::string list = "trial,comparison,video\n";
    for (size_t t = 0; t < plan.playlists[s].size(); ++t) {
      const int id = plan.playlists[s][t];
      list += std::to_string(t + 1) + "," + std::to_string(id) + "," +
              plan.comparisons[id - 1].video + "\n";
    }
    RIGCAST_RETURN_IF_ERROR(
        write_text_atomic(fs::path(dir) / subject_file_name(s + 1, plan.subjects), list));
  }
  RIGCAST_RETURN_IF_ERROR(write_text_atomic(fs::path(dir) / "key.csv", key));
  RIGCAST_RETURN_IF_ERROR(
      write_text_atomic(fs::path(dir) / "plan.json",
                        j.dump(2, ' ', false, nlohmann::json::error_handler_t::replace) + "\n"));
  // Playlists of an earlier plan with more subjects would outlive it: remove them.
  std::set<std::string> current;
  for (int s = 1; s <= plan.subjects; ++s) current.insert(subject_file_name(s, plan.subjects));
  for (const auto& e : fs::directory_iterator(dir, ec)) {
    const std::string name = e.path().filename().string();
    if (name.rfind("subject_", 0) == 0 && name.size() > 4 &&
        name.compare(name.size() - 4, 4, ".csv") == 0 && !current.count(name))
      fs::remove(e.path(), ec);
  }
  return Status::Ok();
}

Expected<PerceptionPlan> read_perception_plan(const std::string& dir) {
  const std::string jpath = (fs::path(dir) / "plan.json").string();
  if (!fs::is_directory(dir))
    return IoError(dir + ": expected a plan directory (from `rigcast perception plan`)");
  std::ifstream f(jpath);
  if (!f) return IoError(jpath + ": cannot open for reading (not a plan directory?)");
  std::stringstream ss;
  ss << f.rdbuf();
  PerceptionPlan plan;
  try {
    const auto j = nlohmann::json::parse(ss.str());
    if (j.value("format", "") != "rigcast.perception_plan")
      return InvalidInput(jpath + ": format: expected \"rigcast.perception_plan\"");
    plan.seed = j.at("seed").get<uint64_t>();
    plan.sentences = j.at("sentences").get<int>();
    plan.subjects = j.at("subjects").get<int>();
    plan.bins = j.at("bins").get<int>();
    plan.dimension = j.at("dimension").get<int>();
    for (const auto& jc : j.at("conditions")) {
      PlanCondition c;
      c.target = jc.at("target").get<std::string>();
      c.method = jc.at("method").get<std::string>();
      c.svd_speakers = jc.at("svd_speakers").get<std::string>();
      for (const auto& jb : jc.at("bins"))
        c.bins.push_back(
            {jb.at("k_first").get<int>(), jb.at("k_last").get<int>(), jb.at("k").get<int>(), 0});
      c.rmse_mm = jc.at("rmse_mm").get<std::vector<double>>();
      if (static_cast<int>(c.bins.size()) != plan.bins ||
          static_cast<int>(c.rmse_mm.size()) != plan.dimension)
        return InvalidInput(jpath + ": condition " + c.label() +
                            ": expected bins and rmse_mm of the plan's sizes");
      plan.conditions.push_back(std::move(c));
    }
  } catch (const std::exception& e) {
    return InvalidInput(jpath + ": " + e.what());
  }
  if (plan.subjects < 1 || plan.sentences < 1 || plan.bins < 1 || plan.conditions.empty())
    return InvalidInput(jpath + ": expected subjects, sentences, bins >= 1 and conditions");
  const std::string kpath = (fs::path(dir) / "key.csv").string();
  auto key = read_csv_table(kpath, {"comparison", "video", "target", "method", "sentence", "bin",
                                    "k", "rmse_mm", "original_side", "views"});
  if (!key.ok()) return key.status();
  std::map<std::pair<std::string, std::string>, int> cond_index;
  for (size_t c = 0; c < plan.conditions.size(); ++c)
    cond_index[{plan.conditions[c].target, plan.conditions[c].method}] = static_cast<int>(c);
  for (size_t r = 0; r < key->rows.size(); ++r) {
    const auto& row = key->rows[r];
    PlanComparison c;
    auto id = csv_int(*key, r, key->column("comparison"));
    auto sentence = csv_int(*key, r, key->column("sentence"));
    auto bin = csv_int(*key, r, key->column("bin"));
    auto k = csv_int(*key, r, key->column("k"));
    auto views = csv_int(*key, r, key->column("views"));
    for (const auto* e : {&id, &sentence, &bin, &k, &views})
      if (!e->ok()) return e->status();
    auto rmse = csv_double(*key, r, key->column("rmse_mm"));
    if (!rmse.ok()) return rmse.status();
    if (*id != static_cast<int>(r) + 1)
      return InvalidInput(key->where(r) + "comparison: expected " + std::to_string(r + 1) +
                          ", found " + std::to_string(*id));
    auto ci = cond_index.find({row[key->column("target")], row[key->column("method")]});
    if (ci == cond_index.end())
      return InvalidInput(key->where(r) + "target/method: not a condition of " + jpath);
    if (*sentence < 1 || *sentence > plan.sentences || *bin < 1 || *bin > plan.bins || *k < 1 ||
        *k > plan.dimension)
      return InvalidInput(key->where(r) + "sentence, bin or k out of the plan's range");
    const std::string& side = row[key->column("original_side")];
    if (side != "left" && side != "right")
      return InvalidInput(key->where(r) + "original_side: expected left or right, found '" + side +
                          "'");
    c.id = *id;
    c.condition = ci->second;
    c.sentence = *sentence;
    c.bin = *bin;
    c.k = *k;
    c.rmse_mm = *rmse;
    c.original_left = side == "left";
    c.views = *views;
    c.video = row[key->column("video")];
    if (c.video.empty() || c.video.find('/') != std::string::npos)
      return InvalidInput(key->where(r) + "video: expected a file stem without '/'");
    plan.comparisons.push_back(std::move(c));
  }
  for (int s = 1; s <= plan.subjects; ++s) {
    const std::string path = (fs::path(dir) / subject_file_name(s, plan.subjects)).string();
    auto list = read_csv_table(path, {"trial", "comparison"});
    if (!list.ok()) return list.status();
    std::vector<int> ids;
    for (size_t r = 0; r < list->rows.size(); ++r) {
      auto id = csv_int(*list, r, list->column("comparison"));
      if (!id.ok()) return id.status();
      if (*id < 1 || *id > static_cast<int>(plan.comparisons.size()))
        return InvalidInput(list->where(r) + "comparison: expected 1.." +
                            std::to_string(plan.comparisons.size()) + ", found " +
                            std::to_string(*id));
      ids.push_back(*id);
    }
    plan.playlists.push_back(std::move(ids));
  }
  return plan;
}

}  // namespace rigcast
