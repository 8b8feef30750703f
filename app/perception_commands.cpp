#include "rigcast/app/perception_commands.h"

#include <Eigen/QR>
#include <charconv>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <functional>
#include <map>
#include <nlohmann/json.hpp>

#include "rigcast/core/atomic_file.h"
#include "rigcast/media/marker_render.h"
#include "rigcast/media/video_encode.h"
#include "rigcast/pca/basis_json.h"
#include "rigcast/perception/csv_table.h"

namespace rigcast {
namespace {

namespace fs = std::filesystem;

std::string fmt(const char* f, double v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, f, v);
  return buf;
}

Expected<Eigen::Vector3d> parse_axis(const std::string& flag, const std::string& s) {
  const bool neg = !s.empty() && s[0] == '-';
  const std::string a = s.substr(neg || (!s.empty() && s[0] == '+') ? 1 : 0);
  Eigen::Vector3d v = Eigen::Vector3d::Zero();
  if (a == "x")
    v.x() = 1;
  else if (a == "y")
    v.y() = 1;
  else if (a == "z")
    v.z() = 1;
  else
    return InvalidInput(flag + ": expected x, y, z, -x, -y or -z, found '" + s + "'");
  return neg ? -v : v;
}

Expected<std::vector<double>> parse_numbers(const std::string& flag, const std::string& s) {
  std::vector<double> out;
  size_t at = 0;
  while (at <= s.size()) {
    const size_t c = std::min(s.find(',', at), s.size());
    std::string f = s.substr(at, c - at);
    while (!f.empty() && f.front() == ' ') f.erase(f.begin());
    while (!f.empty() && f.back() == ' ') f.pop_back();
    double v = 0;
    auto [p, ec] = std::from_chars(f.data(), f.data() + f.size(), v);
    if (f.empty() || ec != std::errc() || p != f.data() + f.size() || !std::isfinite(v))
      return InvalidInput(flag + ": value " + std::to_string(out.size() + 1) +
                          ": expected a finite number, found '" + f + "'");
    out.push_back(v);
    at = c + 1;
  }
  return out;
}

Status check_plan_inputs(const std::string& plan_dir, const std::string& out) {
  for (const char* name : {"plan.json", "key.csv"})
    RIGCAST_RETURN_IF_ERROR(check_not_same_file((fs::path(plan_dir) / name).string(), out));
  return Status::Ok();
}

// The target's own mean mu_t over the complete frames of all its takes (as pca evaluate).
Expected<Eigen::VectorXd> target_mean(const SpeakerSpec& spec, const PcaBasis& basis,
                                      const TakeReadOptions& read) {
  Eigen::VectorXd sum = Eigen::VectorXd::Zero(basis.dimension());
  int64_t n = 0;
  for (const auto& file : spec.files) {
    auto take = prepared_take(file, basis.stabilization, basis.names, read, nullptr);
    if (!take.ok()) return take.status();
    for (Eigen::Index t = 0; t < take->positions.cols(); ++t)
      if ((take->valid.col(t) != 0).all()) {
        sum += take->positions.col(t);
        ++n;
      }
  }
  if (n == 0)
    return InvalidInput("option 'speaker' " + spec.name +
                        ": expected at least one frame with every marker present");
  return Eigen::VectorXd(sum / static_cast<double>(n));
}

// U_k U_k^T (x - mu) + mu per frame; frames with missing markers by least squares on their
// valid coordinates. Frames that cannot be reconstructed stay NaN.
Eigen::MatrixXd reconstruction(const MarkerTake& take, const PcaBasis& basis,
                               const Eigen::VectorXd& mean, int k) {
  const Eigen::MatrixXd uk = basis.u.leftCols(k);
  Eigen::MatrixXd out(take.positions.rows(), take.positions.cols());
  for (Eigen::Index t = 0; t < take.positions.cols(); ++t) {
    if ((take.valid.col(t) != 0).all()) {
      out.col(t) = uk * (uk.transpose() * (take.positions.col(t) - mean)) + mean;
      continue;
    }
    std::vector<Eigen::Index> rows;
    for (Eigen::Index m = 0; m < take.valid.rows(); ++m)
      if (take.valid(m, t))
        for (int c = 0; c < 3; ++c) rows.push_back(3 * m + c);
    if (static_cast<int>(rows.size()) < k) {
      out.col(t).setConstant(NAN);
      continue;
    }
    Eigen::MatrixXd a(rows.size(), k);
    Eigen::VectorXd b(rows.size());
    for (size_t i = 0; i < rows.size(); ++i) {
      a.row(i) = uk.row(rows[i]);
      b(i) = take.positions(rows[i], t) - mean(rows[i]);
    }
    out.col(t) = uk * a.colPivHouseholderQr().solve(b) + mean;
  }
  return out;
}

std::string join_speakers(const std::vector<std::string>& s) {
  std::string out;
  for (const auto& n : s) out += (out.empty() ? "" : "+") + n;
  return out;
}

}  // namespace

Status perception_plan_dir(const PerceptionPlanOptions& o, std::vector<std::string>* log) {
  if (o.out_dir.empty()) return InvalidInput("option 'out': expected a plan directory");
  // Sizes first (at least one condition), before reading the evaluation.
  RIGCAST_RETURN_IF_ERROR(check_plan_sizes(o.plan, 1));
  for (const char* name : {"bins.csv", "rmse.csv"})
    RIGCAST_RETURN_IF_ERROR(check_not_same_file((fs::path(o.eval_dir) / name).string(),
                                                (fs::path(o.out_dir) / "key.csv").string()));
  if (fs::exists(fs::path(o.out_dir) / "bins.csv") || fs::exists(fs::path(o.out_dir) / "rmse.csv"))
    return InvalidInput(o.out_dir +
                        ": holds an evaluation (bins.csv); choose another option 'out'");
  auto conditions = read_evaluation_conditions(o.eval_dir);
  if (!conditions.ok()) return conditions.status();
  std::vector<std::string> warnings, notes;
  auto plan = perception_plan(*conditions, o.plan, &warnings, &notes);
  if (!plan.ok()) return plan.status();
  RIGCAST_RETURN_IF_ERROR(write_perception_plan(*plan, o.out_dir));
  if (log) {
    for (const auto& w : warnings) log->push_back("warning: " + w);
    for (const auto& n : notes) log->push_back("note: " + n);
    int votes = 0;
    for (const auto& c : plan->comparisons) votes += c.views;
    log->push_back(o.out_dir + ": " + std::to_string(plan->conditions.size()) + " conditions x " +
                   std::to_string(plan->sentences) + " sentences x " + std::to_string(plan->bins) +
                   " bins: " + std::to_string(plan->comparisons.size()) + " comparisons, " +
                   std::to_string(plan->subjects) + " subjects x " +
                   std::to_string(plan->playlists[0].size()) +
                   " trials = " + std::to_string(votes) + " votes");
  }
  return Status::Ok();
}

namespace {

// One comparison's n frames, the original and the reconstruction with c.k dimensions side by
// side (which side is the original: c.original_left), into `video`; progress(t + 1) after
// frame t.
Status render_comparison(const PerceptionRenderOptions& o, const Eigen::Vector3d& up,
                         const Eigen::Vector3d& front, const MarkerTake& take,
                         const PcaBasis& basis, const Eigen::VectorXd& mean,
                         const PlanComparison& c, int n, VideoOutput& video,
                         const std::function<void(int)>& progress) {
  const Eigen::MatrixXd rec = reconstruction(take, basis, mean, c.k);
  const int m = take.marker_count();
  Eigen::Matrix3Xd all(3, static_cast<Eigen::Index>(m) * n);
  for (int t = 0; t < n; ++t)
    for (int i = 0; i < m; ++i)
      all.col(static_cast<Eigen::Index>(t) * m + i) =
          take.valid(i, t) ? Eigen::Vector3d(take.positions.block<3, 1>(3 * i, t))
                           : Eigen::Vector3d::Constant(NAN);
  CameraFit fit;
  fit.width = o.width;
  fit.height = o.height;
  fit.up = up;
  fit.front = front;
  const Camera camera = fit_camera(all, fit);
  Image img(2 * o.width, o.height);
  for (int t = 0; t < n; ++t) {
    std::fill(img.rgb.begin(), img.rgb.end(), 0);
    std::vector<bool> visible(m);
    for (int i = 0; i < m; ++i) visible[i] = take.valid(i, t) != 0;
    const Eigen::VectorXd orig = take.positions.col(t);
    const Eigen::VectorXd re = rec.col(t);
    render_cubes(camera, orig, visible, o.cube_mm, img, c.original_left ? 0 : o.width);
    render_cubes(camera, re, visible, o.cube_mm, img, c.original_left ? o.width : 0);
    RIGCAST_RETURN_IF_ERROR(write_frame(video, img));
    progress(t + 1);
  }
  return Status::Ok();
}

}  // namespace

Status perception_render(const PerceptionRenderOptions& o, std::vector<std::string>* log) {
  if (o.out_dir.empty()) return InvalidInput("option 'out': expected a video directory");
  if (o.bases.empty()) return InvalidInput("option 'basis': expected at least one basis.json");
  constexpr int kMaxSide = 8192;
  if (o.width < 16 || o.height < 16 || o.width % 2 || o.height % 2 || o.width > kMaxSide ||
      o.height > kMaxSide)
    return InvalidInput("option 'width'/option 'height': expected even numbers in 16.." +
                        std::to_string(kMaxSide) + ", found " + std::to_string(o.width) + " x " +
                        std::to_string(o.height));
  if (!(o.cube_mm > 0)) return InvalidInput("option 'cube_mm': expected > 0");
  auto up = parse_axis("option 'up'", o.up);
  if (!up.ok()) return up.status();
  auto front = parse_axis("option 'front'", o.front);
  if (!front.ok()) return front.status();
  if (std::fabs(up->dot(*front)) > 0.5)
    return InvalidInput("option 'up' and option 'front': expected two different axes");
  auto plan = read_perception_plan(o.plan_dir);
  if (!plan.ok()) return plan.status();
  std::vector<PcaBasis> bases;
  for (const auto& b : o.bases) {
    auto basis = load_basis(b);
    if (!basis.ok()) return basis.status();
    if (basis->dimension() != plan->dimension)
      return InvalidInput(b + ": dimension " + std::to_string(basis->dimension()) +
                          ", but the plan's evaluation has d = " + std::to_string(plan->dimension));
    bases.push_back(std::move(*basis));
  }
  std::map<std::string, const SpeakerSpec*> speakers;
  for (const auto& s : o.speakers) speakers[s.name] = &s;
  std::vector<int> ids = o.comparisons;
  if (ids.empty())
    for (const auto& c : plan->comparisons) ids.push_back(c.id);
  for (int id : ids)
    if (id < 1 || id > static_cast<int>(plan->comparisons.size()))
      return InvalidInput("option 'comparisons': " + std::to_string(id) + ": expected 1.." +
                          std::to_string(plan->comparisons.size()));
  // Check everything that can be checked before the first (slow) video.
  std::vector<int> basis_of(plan->conditions.size(), -1);
  std::vector<std::string> warnings;
  for (int id : ids) {
    const PlanComparison& c = plan->comparisons[id - 1];
    const PlanCondition& cond = plan->conditions[c.condition];
    auto sp = speakers.find(cond.target);
    if (sp == speakers.end())
      return InvalidInput("option 'speaker': expected NAME=FILE,... for target '" + cond.target +
                          "' (comparison " + std::to_string(id) + ")");
    if (c.sentence > static_cast<int>(sp->second->files.size()))
      return InvalidInput("option 'speaker' " + cond.target + ": sentence " +
                          std::to_string(c.sentence) + " needs at least " +
                          std::to_string(c.sentence) + " takes, found " +
                          std::to_string(sp->second->files.size()));
    if (basis_of[c.condition] >= 0) continue;
    for (size_t b = 0; b < bases.size(); ++b)
      if (join_speakers(bases[b].speakers) == cond.svd_speakers) basis_of[c.condition] = b;
    if (basis_of[c.condition] < 0) {
      if (bases.size() != 1)
        return InvalidInput("option 'basis': no basis built from '" + cond.svd_speakers +
                            "' (condition " + cond.label() + ")");
      basis_of[c.condition] = 0;
      warnings.push_back("condition " + cond.label() + " rendered with " + o.bases[0] +
                         " (built from " + join_speakers(bases[0].speakers) + ")");
    }
  }
  std::vector<std::string> inputs = o.bases;
  for (const auto& s : o.speakers) inputs.insert(inputs.end(), s.files.begin(), s.files.end());
  // Load and check every take and target mean the videos need, so that a bad input fails
  // before any video is written (and videos.csv never goes stale).
  std::map<std::pair<std::string, int>, MarkerTake> takes;       // (file, basis)
  std::map<std::pair<std::string, int>, Eigen::VectorXd> means;  // (target, basis)
  for (int id : ids) {
    const PlanComparison& c = plan->comparisons[id - 1];
    const PlanCondition& cond = plan->conditions[c.condition];
    const int bi = basis_of[c.condition];
    const PcaBasis& basis = bases[bi];
    const SpeakerSpec& spec = *speakers[cond.target];
    const std::string& file = spec.files[c.sentence - 1];
    const std::string stem = (fs::path(o.out_dir) / c.video).string();
    for (const auto& in : inputs) {
      RIGCAST_RETURN_IF_ERROR(check_not_same_file(in, stem + ".mp4"));
      RIGCAST_RETURN_IF_ERROR(check_not_same_file(in, stem));
    }
    auto take_key = std::make_pair(file, bi);
    if (!takes.count(take_key)) {
      auto take = prepared_take(file, basis.stabilization, basis.names, o.read, &warnings);
      if (!take.ok()) return take.status();
      if (!(take->rate_hz > 0)) return InvalidInput(file + ": frame rate unknown");
      takes.emplace(take_key, std::move(*take));
    }
    auto key = std::make_pair(cond.target, bi);
    if (!means.count(key)) {
      auto mean = target_mean(spec, basis, o.read);
      if (!mean.ok()) return mean.status();
      means[key] = *mean;
    }
  }
  const bool mp4 = !o.png && ffmpeg_available();
  std::error_code ec;
  fs::create_directories(o.out_dir, ec);
  if (ec) return IoError(o.out_dir + ": cannot create directory: " + ec.message());
  if (const int stale = remove_stale_partials(o.out_dir); stale > 0)
    warnings.push_back(o.out_dir + ": removed " + std::to_string(stale) +
                       " temporary file(s) left by an interrupted render");
  std::string index = "comparison,video,file,frames,rate_hz,width,height,original_side,k\n";
  const auto start = std::chrono::steady_clock::now();
  int64_t total_frames = 0;
  for (size_t done = 0; done < ids.size(); ++done) {
    const PlanComparison& c = plan->comparisons[ids[done] - 1];
    const PlanCondition& cond = plan->conditions[c.condition];
    const PcaBasis& basis = bases[basis_of[c.condition]];
    const SpeakerSpec& spec = *speakers[cond.target];
    const std::string& file = spec.files[c.sentence - 1];
    const std::string stem = (fs::path(o.out_dir) / c.video).string();
    const MarkerTake& take = takes.at(std::make_pair(file, basis_of[c.condition]));
    const Eigen::VectorXd& mean = means.at(std::make_pair(cond.target, basis_of[c.condition]));
    const int n =
        o.max_frames > 0 ? std::min(o.max_frames, take.frame_count()) : take.frame_count();
    auto video = open_video(stem, 2 * o.width, o.height, take.rate_hz, mp4);
    if (!video.ok()) return video.status();
    if (Status s = render_comparison(o, *up, *front, take, basis, mean, c, n, *video,
                                     [&](int frame) {
                                       if (o.progress)
                                         o.progress(static_cast<int>(done),
                                                    static_cast<int>(ids.size()), frame, n);
                                     });
        !s.ok()) {
      abort_video(*video);
      return s;
    }
    RIGCAST_RETURN_IF_ERROR(close_video(*video));
    total_frames += n;
    index += std::to_string(c.id) + "," + c.video + "," +
             fs::path(video->final_path).filename().string() + "," + std::to_string(n) + "," +
             shortest_number(take.rate_hz) + "," + std::to_string(2 * o.width) + "," +
             std::to_string(o.height) + "," + (c.original_left ? "left" : "right") + "," +
             std::to_string(c.k) + "\n";
  }
  RIGCAST_RETURN_IF_ERROR(write_text_atomic((fs::path(o.out_dir) / "videos.csv").string(), index));
  if (log) {
    for (const auto& w : warnings) log->push_back("warning: " + w);
    const double secs =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    log->push_back(o.out_dir + ": " + std::to_string(ids.size()) + " comparisons, " +
                   std::to_string(total_frames) + " frames as " +
                   (mp4 ? "H.264 MP4 (ffmpeg)" : "PNG sequences") + ", " +
                   fmt("%.1f", secs > 0 ? total_frames / secs : 0.0) + " frames/s; videos.csv");
  }
  return Status::Ok();
}

Status perception_simulate(const PerceptionSimulateOptions& o, std::vector<std::string>* log) {
  if (o.out.empty()) return InvalidInput("option 'out': expected a votes CSV path");
  RIGCAST_RETURN_IF_ERROR(check_plan_inputs(o.plan_dir, o.out));
  auto plan = read_perception_plan(o.plan_dir);
  if (!plan.ok()) return plan.status();
  for (int s = 1; s <= plan->subjects; ++s)
    RIGCAST_RETURN_IF_ERROR(check_not_same_file(
        (fs::path(o.plan_dir) / subject_file_name(s, plan->subjects)).string(), o.out));
  auto votes = simulated_votes(*plan, o.simulation);
  if (!votes.ok()) return votes.status();
  RIGCAST_RETURN_IF_ERROR(write_text_atomic(o.out, votes_csv(*votes)));
  if (log) {
    int diff = 0;
    for (const auto& v : *votes) diff += v.different;
    log->push_back(o.out + ": " + std::to_string(votes->size()) + " simulated votes, " +
                   std::to_string(diff) + " \"different\"");
  }
  return Status::Ok();
}

Status perception_analyze(const PerceptionAnalyzeOptions& o, std::vector<std::string>* log) {
  if (o.out_dir.empty()) return InvalidInput("option 'out': expected a directory");
  for (const char* name : {"per_bin.csv", "per_bin_method.csv", "bin_pairs.csv", "table2.txt",
                           "fig5_votes.svg", "chosen_k.json", "report.html"})
    RIGCAST_RETURN_IF_ERROR(check_not_same_file(o.votes, (fs::path(o.out_dir) / name).string()));
  auto votes = read_votes(o.votes);
  if (!votes.ok()) return votes.status();
  PerceptionPlan plan;
  if (!o.plan_dir.empty()) {
    auto p = read_perception_plan(o.plan_dir);
    if (!p.ok()) return p.status();
    plan = std::move(*p);
  }
  auto a = vote_analysis(*votes, o.analysis, o.plan_dir.empty() ? nullptr : &plan);
  if (!a.ok()) return InvalidInput(o.votes + ": " + a.status().message());
  RIGCAST_RETURN_IF_ERROR(write_vote_report(*a, o.out_dir, o.votes));
  if (log) {
    int sig = 0, sigb = 0;
    for (const auto& p : a->pairs) {
      sig += p.significant;
      sigb += p.significant_bonferroni;
    }
    log->push_back(o.votes + ": " + std::to_string(a->votes) + " votes, " +
                   std::to_string(a->bins) + " bins, " + std::to_string(a->pairs.size()) +
                   " bin pairs: " + std::to_string(sig) + " significant, " + std::to_string(sigb) +
                   " after Bonferroni" +
                   (a->simulated_votes ? " (" + std::to_string(a->simulated_votes) +
                                             " of the votes are simulated, not from viewers)"
                                       : std::string()));
    log->push_back("chosen k = " + std::to_string(a->choice.k) + " (bin " +
                   std::to_string(a->choice.bin) + "): " + a->choice.reason);
    if (o.plan_dir.empty() && a->choice.bin > 1)
      log->push_back(
          "warning: without option 'plan' the chosen k is only 1 + the largest k shown in bin " +
          std::to_string(a->choice.bin - 1) +
          " (a representative k), not 1 + that bin's last k, and may be too low; "
          "give option 'plan' for the paper's rule");
    log->push_back(o.out_dir +
                   ": per_bin.csv, per_bin_method.csv, bin_pairs.csv, table2.txt, "
                   "fig5_votes.svg, chosen_k.json, report.html");
  }
  return Status::Ok();
}

Status perception_wilcoxon(const PerceptionWilcoxonOptions& o, std::string* out) {
  auto x = parse_numbers("option 'x'", o.x);
  if (!x.ok()) return x.status();
  auto y = parse_numbers("option 'y'", o.y);
  if (!y.ok()) return y.status();
  auto r = wilcoxon(*x, *y, o.test);
  if (!r.ok()) return r.status();
  if (o.json) {
    nlohmann::ordered_json j;
    j["statistic"] = r->statistic;
    j["p_value"] = r->p_value;
    j["n"] = r->n;
    j["exact"] = r->exact;
    if (!r->exact) j["z"] = r->z;
    j["zero_method"] = zero_method_name(o.test.zero_method);
    j["correction"] = o.test.correction;
    j["mode"] = wilcoxon_mode_name(o.test.mode);
    *out = j.dump();
  } else {
    *out = "statistic " + shortest_number(r->statistic) + ", p_value " +
           shortest_number(r->p_value) + ", n " + std::to_string(r->n) +
           (r->exact ? " (exact)" : " (normal approximation)");
  }
  return Status::Ok();
}

}  // namespace rigcast
