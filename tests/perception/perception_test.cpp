// The perceptual test kit: plans (the paper's numbers), simulated votes, vote analysis and the
// choice of k, rendered comparisons checked pixel by pixel (and with ffprobe when installed).
#include <gtest/gtest.h>

#include <Eigen/QR>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <set>

#include "pca/pca_test_util.h"
#include "rigcast/app/perception_commands.h"
#include "rigcast/media/marker_render.h"
#include "rigcast/media/png_image.h"
#include "rigcast/media/video_encode.h"
#include "rigcast/pca/basis_json.h"
#include "rigcast/perception/csv_table.h"
#include "rigcast/perception/perception_plan.h"
#include "rigcast/perception/vote_analysis.h"
#include "rigcast/perception/vote_simulation.h"
#include "rigcast/take/take_io.h"
#include "test_util.h"

namespace rigcast {
namespace {

namespace fs = std::filesystem;

// An evaluation directory like `pca evaluate` writes for 3 speakers (9 conditions), d = 99:
// bins.csv and rmse.csv with 19 + 1 bins per condition.
std::string paper_eval_dir(const test::TempDir& dir) {
  const std::string eval = dir.file("eval");
  fs::create_directories(eval);
  std::ofstream bins(eval + "/bins.csv"), rmse(eval + "/rmse.csv");
  bins << "target,method,bin,k_first,k_last,k_representative\n";
  rmse << "target,method,svd_speakers,k,rmse_mm\n";
  const std::vector<std::string> spk = {"nke", "dsc", "mpu"};
  for (const auto& t : spk)
    for (const std::string m : {"self", "all", "heldout"}) {
      std::string svd = m == "self" ? t : "";
      for (const auto& s : spk)
        if (m == "all" || (m == "heldout" && s != t)) svd += (svd.empty() ? "" : "+") + s;
      std::vector<double> e(99);
      for (int k = 1; k <= 99; ++k) e[k - 1] = k == 99 ? 0.0 : 3.0 * std::exp(-k / 15.0);
      auto kb = k_bins(e, 19);
      EXPECT_TRUE(kb.ok());
      if (!kb.ok()) return eval;
      for (size_t b = 0; b < kb->size(); ++b)
        bins << t << "," << m << "," << b + 1 << "," << (*kb)[b].first << "," << (*kb)[b].last
             << "," << (*kb)[b].middle << "\n";
      for (int k = 1; k <= 99; ++k)
        rmse << t << "," << m << "," << svd << "," << k << "," << shortest_number(e[k - 1]) << "\n";
    }
  return eval;
}

TEST(PerceptionPlan, ThePapersDesign) {
  test::TempDir dir;
  std::string eval;
  ASSERT_NO_FATAL_FAILURE(eval = paper_eval_dir(dir));
  auto conditions = read_evaluation_conditions(eval);
  ASSERT_TRUE(conditions.ok()) << conditions.status().message();
  ASSERT_EQ(conditions->size(), 9u);
  EXPECT_EQ((*conditions)[2].svd_speakers, "dsc+mpu");
  std::vector<std::string> warnings;
  auto plan = perception_plan(*conditions, {5, 40, 2013}, &warnings);
  ASSERT_TRUE(plan.ok()) << plan.status().message();
  EXPECT_TRUE(warnings.empty());
  EXPECT_EQ(plan->bins, 20);
  ASSERT_EQ(plan->comparisons.size(), 900u);
  int votes = 0;
  for (const auto& c : plan->comparisons) {
    EXPECT_EQ(c.views, 2);
    votes += c.views;
    EXPECT_EQ(c.k, (*conditions)[c.condition].bins[c.bin - 1].middle);
  }
  EXPECT_EQ(votes, 1800);
  ASSERT_EQ(plan->playlists.size(), 40u);
  std::map<int, int> seen_by;  // comparison -> subjects
  int left = 0;
  for (const auto& c : plan->comparisons) left += c.original_left;
  EXPECT_GT(left, 350);
  EXPECT_LT(left, 550);
  for (const auto& list : plan->playlists) {
    ASSERT_EQ(list.size(), 45u);
    std::set<int> bins;
    std::set<std::pair<int, int>> cells;
    for (int id : list) {
      const auto& c = plan->comparisons[id - 1];
      bins.insert(c.bin);
      cells.insert({c.condition, c.sentence});
      ++seen_by[id];
    }
    EXPECT_EQ(bins.size(), 20u);   // at least one from each bin
    EXPECT_EQ(cells.size(), 45u);  // one per condition x sentence
  }
  ASSERT_EQ(seen_by.size(), 900u);
  for (const auto& [id, n] : seen_by) EXPECT_EQ(n, 2) << "comparison " << id;

  // Same seed, same bytes; another seed, another plan; the files read back.
  PerceptionPlanOptions o{eval, dir.file("plan_a"), {5, 40, 2013}};
  ASSERT_TRUE(perception_plan_dir(o, nullptr).ok());
  o.out_dir = dir.file("plan_b");
  ASSERT_TRUE(perception_plan_dir(o, nullptr).ok());
  o.out_dir = dir.file("plan_c");
  o.plan.seed = 2014;
  ASSERT_TRUE(perception_plan_dir(o, nullptr).ok());
  int files = 0;
  for (const auto& e : fs::directory_iterator(dir.file("plan_a"))) {
    const std::string name = e.path().filename().string();
    EXPECT_EQ(test::slurp(e.path().string()), test::slurp(dir.file("plan_b/" + name))) << name;
    ++files;
  }
  EXPECT_EQ(files, 42);  // plan.json, key.csv, 40 playlists
  EXPECT_NE(test::slurp(dir.file("plan_a/key.csv")), test::slurp(dir.file("plan_c/key.csv")));
  auto back = read_perception_plan(dir.file("plan_a"));
  ASSERT_TRUE(back.ok()) << back.status().message();
  EXPECT_EQ(back->playlists, plan->playlists);
  ASSERT_EQ(back->comparisons.size(), 900u);
  EXPECT_EQ(back->comparisons[123].video, plan->comparisons[123].video);
  EXPECT_EQ(back->comparisons[123].original_left, plan->comparisons[123].original_left);
}

TEST(PerceptionPlan, FewSubjectsWarnAndBadInputsFail) {
  test::TempDir dir;
  std::string eval;
  ASSERT_NO_FATAL_FAILURE(eval = paper_eval_dir(dir));
  auto conditions = read_evaluation_conditions(eval);
  ASSERT_TRUE(conditions.ok());
  std::vector<std::string> warnings, notes;
  auto plan = perception_plan(*conditions, {1, 30, 1}, &warnings, &notes);
  ASSERT_TRUE(plan.ok());
  EXPECT_EQ(warnings.size(), 1u);  // 30 is no multiple of 20
  // 9 trials < 20 bins: by design, so a note that says why.
  ASSERT_EQ(notes.size(), 1u);
  EXPECT_NE(notes[0].find("each subject rates 9 trials"), std::string::npos) << notes[0];
  EXPECT_NE(notes[0].find("see each comparison 1 or 2 times"), std::string::npos) << notes[0];
  for (const auto& c : plan->comparisons) EXPECT_TRUE(c.views == 1 || c.views == 2);
  EXPECT_FALSE(perception_plan(*conditions, {0, 40, 1}).ok());
  EXPECT_FALSE(read_evaluation_conditions(dir.file("nowhere")).ok());
  std::ofstream(eval + "/bins.csv", std::ios::app) << "nke,self,x,1,1,1\n";
  auto bad = read_evaluation_conditions(eval);
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.status().message().find("bins.csv:182: bin: expected an integer"),
            std::string::npos)
      << bad.status().message();
}

// Plan sizes are bounded in the library: 10^9 subjects would otherwise overflow the cell count
// and allocate a P x cells table.
TEST(PerceptionPlan, SizesAreBounded) {
  test::TempDir dir;
  std::string eval;
  ASSERT_NO_FATAL_FAILURE(eval = paper_eval_dir(dir));
  auto conditions = read_evaluation_conditions(eval);
  ASSERT_TRUE(conditions.ok());
  struct Bad {
    PlanOptions o;
    std::string expect;
  } bad[] = {
      {{5, 1000000000, 1}, "option 'subjects': expected <= 100000, found 1000000000"},
      {{100001, 40, 1}, "option 'sentences': expected <= 100000, found 100001"},
      {{100000, 100000, 1},
       "option 'subjects' x conditions x option 'sentences' = 100000 x 9 x 100000"},
      {{20000, 1000, 1}, "trials, expected <= 100000000"},
  };
  for (const auto& b : bad) {
    auto plan = perception_plan(*conditions, b.o);
    ASSERT_FALSE(plan.ok());
    EXPECT_EQ(plan.status().code(), StatusCode::kInvalidInput);
    EXPECT_NE(plan.status().message().find(b.expect), std::string::npos) << plan.status().message();
  }
  // perception_plan_dir checks the sizes before reading the evaluation.
  Status s =
      perception_plan_dir({dir.file("nowhere"), dir.file("plan"), {5, 1000000000, 1}}, nullptr);
  EXPECT_EQ(s.code(), StatusCode::kInvalidInput);
  EXPECT_NE(s.message().find("option 'subjects'"), std::string::npos) << s.message();
  EXPECT_FALSE(fs::exists(dir.file("plan")));
}

// Votes where bins 1..11 are always "different" and 12..20 never: the rule picks b = 12 and
// k = 1 + the largest k any condition has in bin 11.
TEST(VoteAnalysis, ChoiceOfKFollowsThePapersRule) {
  test::TempDir dir;
  std::string eval;
  ASSERT_NO_FATAL_FAILURE(eval = paper_eval_dir(dir));
  auto conditions = read_evaluation_conditions(eval);
  ASSERT_TRUE(conditions.ok());
  auto plan = perception_plan(*conditions, {5, 40, 9});
  ASSERT_TRUE(plan.ok());
  std::vector<Vote> votes;
  for (int s = 0; s < 40; ++s)
    for (int id : plan->playlists[s]) {
      const auto& c = plan->comparisons[id - 1];
      votes.push_back({std::to_string(s + 1), c.sentence, (*conditions)[c.condition].target,
                       (*conditions)[c.condition].method, c.bin, c.k, c.original_left,
                       c.bin <= 11});
    }
  auto a = vote_analysis(votes, {}, &*plan);
  ASSERT_TRUE(a.ok()) << a.status().message();
  ASSERT_EQ(a->pairs.size(), 190u);
  EXPECT_EQ(a->per_bin[0].votes, 90);
  EXPECT_EQ(a->per_bin[0].percent_different, 100.0);
  EXPECT_EQ(a->per_bin[19].different, 0);
  EXPECT_EQ(a->per_bin_method.size(), 60u);
  EXPECT_EQ(a->choice.bin, 12);
  int k11 = 0;
  for (const auto& c : *conditions) k11 = std::max(k11, c.bins[10].last);
  EXPECT_EQ(a->choice.k, k11 + 1);
  EXPECT_EQ(a->choice.k_source, "plan");
  for (const auto& p : a->pairs) {
    const bool across = p.bin_a <= 11 && p.bin_b >= 12;
    EXPECT_EQ(p.significant, across) << p.bin_a << "," << p.bin_b;
    EXPECT_EQ(p.n, 45);
    if (across) {  // 45 differences of +2: exact, p = 2 / 2^45
      EXPECT_TRUE(p.significant_bonferroni);
      EXPECT_DOUBLE_EQ(p.p_value, 2.0 / std::pow(2.0, 45));
    }
  }
  // Without the plan: the largest k shown in bin 11.
  auto b = vote_analysis(votes, {}, nullptr);
  ASSERT_TRUE(b.ok());
  int shown = 0;
  for (const auto& v : votes)
    if (v.bin == 11) shown = std::max(shown, v.k);
  EXPECT_EQ(b->choice.k, shown + 1);
  EXPECT_EQ(b->choice.k_source, "votes");

  // The report files; the votes CSV round-trips.
  ASSERT_TRUE(write_vote_report(*a, dir.file("report"), "votes.csv").ok());
  for (const char* f : {"per_bin.csv", "per_bin_method.csv", "bin_pairs.csv", "table2.txt",
                        "fig5_votes.svg", "chosen_k.json", "report.html"})
    EXPECT_TRUE(fs::exists(dir.file(std::string("report/") + f))) << f;
  const std::string pairs = test::slurp(dir.file("report/bin_pairs.csv"));
  EXPECT_EQ(std::count(pairs.begin(), pairs.end(), '\n'), 191);
  EXPECT_EQ(pairs.substr(0, pairs.find('\n')),
            "bin_a,bin_b,n,statistic,p_value,significant,significant_bonferroni");
  const auto chosen = nlohmann::json::parse(test::slurp(dir.file("report/chosen_k.json")));
  EXPECT_EQ(chosen["k"], k11 + 1);
  EXPECT_EQ(chosen["bin"], 12);
  const std::string html = test::slurp(dir.file("report/report.html"));
  EXPECT_NE(html.find("<svg"), std::string::npos);
  EXPECT_EQ(html.find("src=\"http"), std::string::npos);
  EXPECT_NE(test::slurp(dir.file("report/table2.txt")).find("\u25A0"), std::string::npos);
  auto again = parse_votes(votes_csv(votes), "v.csv");
  ASSERT_TRUE(again.ok());
  EXPECT_EQ(again->size(), votes.size());
}

// A single non-adjacent significant pair: bins 5 and 18 differ (bin 5 "different" from both
// viewers in 3 cells, bin 18 from neither in 3 other cells, every other comparison one of two)
// and no other pair does. The rule (smallest b with no significant pair inside b..20) gives
// b = 6, k = 1 + the largest k any condition has in bin 5.
TEST(VoteAnalysis, ChoiceOfKWithOneNonAdjacentPair) {
  test::TempDir dir;
  std::string eval;
  ASSERT_NO_FATAL_FAILURE(eval = paper_eval_dir(dir));
  auto conditions = read_evaluation_conditions(eval);
  ASSERT_TRUE(conditions.ok());
  auto plan = perception_plan(*conditions, {5, 40, 9});
  ASSERT_TRUE(plan.ok());
  std::vector<Vote> votes;
  std::map<int, int> voted;  // comparison -> votes so far
  for (int s = 0; s < 40; ++s)
    for (int id : plan->playlists[s]) {
      const auto& c = plan->comparisons[id - 1];
      ASSERT_EQ(c.views, 2);
      bool different = voted[id]++ == 0;  // one of the two viewers
      if (c.bin == 5 && c.condition == 0 && c.sentence <= 3) different = true;
      if (c.bin == 18 && c.condition == 1 && c.sentence <= 3) different = false;
      votes.push_back({std::to_string(s + 1), c.sentence, (*conditions)[c.condition].target,
                       (*conditions)[c.condition].method, c.bin, c.k, c.original_left, different});
    }
  auto a = vote_analysis(votes, {}, &*plan);
  ASSERT_TRUE(a.ok()) << a.status().message();
  ASSERT_EQ(a->pairs.size(), 190u);
  for (const auto& p : a->pairs)
    EXPECT_EQ(p.significant, p.bin_a == 5 && p.bin_b == 18)
        << p.bin_a << "," << p.bin_b << " p = " << p.p_value;
  EXPECT_EQ(a->choice.bin, 6);
  int k5 = 0;
  for (const auto& c : *conditions) k5 = std::max(k5, c.bins[4].last);
  EXPECT_EQ(a->choice.k, k5 + 1);
  EXPECT_EQ(a->choice.k_source, "plan");

  // analyze warns when the k comes from the votes (no --plan), and not with it.
  std::ofstream(dir.file("votes.csv")) << votes_csv(votes);
  ASSERT_TRUE(perception_plan_dir({eval, dir.file("plan"), {5, 40, 9}}, nullptr).ok());
  PerceptionAnalyzeOptions ao;
  ao.votes = dir.file("votes.csv");
  ao.out_dir = dir.file("analysis");
  std::vector<std::string> log;
  ASSERT_TRUE(perception_analyze(ao, &log).ok());
  auto warned = [](const std::vector<std::string>& lines) {
    for (const auto& l : lines)
      if (l.rfind("warning: without option 'plan' the chosen k", 0) == 0) return true;
    return false;
  };
  EXPECT_TRUE(warned(log));
  const auto chosen = nlohmann::json::parse(test::slurp(dir.file("analysis/chosen_k.json")));
  EXPECT_EQ(chosen["bin"], 6);
  ao.plan_dir = dir.file("plan");
  log.clear();
  ASSERT_TRUE(perception_analyze(ao, &log).ok());
  EXPECT_FALSE(warned(log));
  const auto with_plan = nlohmann::json::parse(test::slurp(dir.file("analysis/chosen_k.json")));
  EXPECT_EQ(with_plan["k"], k5 + 1);
}

TEST(VoteAnalysis, SimulatedViewersGiveThePapersShape) {
  test::TempDir dir;
  std::string eval;
  ASSERT_NO_FATAL_FAILURE(eval = paper_eval_dir(dir));
  ASSERT_TRUE(perception_plan_dir({eval, dir.file("plan"), {5, 40, 1}}, nullptr).ok());
  PerceptionSimulateOptions so{dir.file("plan"), dir.file("votes.csv"), {}};
  ASSERT_TRUE(perception_simulate(so, nullptr).ok());
  const std::string first = test::slurp(dir.file("votes.csv"));
  ASSERT_TRUE(perception_simulate(so, nullptr).ok());
  EXPECT_EQ(test::slurp(dir.file("votes.csv")), first);  // seeded
  PerceptionAnalyzeOptions ao;
  ao.votes = dir.file("votes.csv");
  ao.out_dir = dir.file("analysis");
  ao.plan_dir = dir.file("plan");
  std::vector<std::string> log;
  ASSERT_TRUE(perception_analyze(ao, &log).ok());
  auto votes = read_votes(dir.file("votes.csv"));
  ASSERT_TRUE(votes.ok());
  EXPECT_EQ(votes->size(), 1800u);
  auto a = vote_analysis(*votes, {}, nullptr);
  ASSERT_TRUE(a.ok());
  EXPECT_GT(a->per_bin[0].percent_different, 80);
  EXPECT_LT(a->per_bin[19].percent_different, 20);
  EXPECT_GT(a->choice.k, 1);
  EXPECT_LE(a->choice.k, 99);
  // The votes say they are simulated, and the report says so first.
  EXPECT_EQ(a->simulated_votes, 1800);
  EXPECT_NE(first.find("original_side,answer,source\n"), std::string::npos);
  const std::string report = test::slurp(dir.file("analysis/report.html"));
  EXPECT_NE(report.find("These votes are simulated"), std::string::npos);
  EXPECT_LT(report.find("These votes are simulated"), report.find("Chosen k"));
  bool said = false;
  for (const auto& l : log)
    said = said || l.find("1800 of the votes are simulated") != std::string::npos;
  EXPECT_TRUE(said);
  // Viewers' votes (no source column, as a listening test's sheet has them): no such words.
  std::string viewers = first;
  for (size_t at; (at = viewers.find(",simulated")) != std::string::npos;) viewers.erase(at, 10);
  viewers.replace(viewers.find(",source"), 7, "");
  auto real = parse_votes(viewers, "viewers.csv");
  ASSERT_TRUE(real.ok()) << real.status().message();
  auto b = vote_analysis(*real, {}, nullptr);
  ASSERT_TRUE(b.ok());
  EXPECT_EQ(b->simulated_votes, 0);
  EXPECT_EQ(b->choice.k, a->choice.k);
}

TEST(VoteAnalysis, BadVotesNameFileLineAndField) {
  const std::string h = "subject,sentence,target,method,bin,k,original_side,answer\n";
  struct Bad {
    std::string text, expect;
  } bad[] = {
      {"subject,sentence,target,method,bin,k,side,answer\n1,1,a,self,1,1,left,same\n",
       "v.csv:1: header: expected columns"},
      {h + "1,1,a,self,1,1,left,maybe\n", "v.csv:2: answer: expected same or different"},
      {h + "1,1,a,self,1,1,left\n", "v.csv:2: expected 8 fields, found 7"},
      {h + "1,1,a,self,1,1,left,same\n1,x,a,self,1,1,left,same\n",
       "v.csv:3: sentence: expected an integer"},
      {h + "1,1,a,self,1,1,up,same\n", "v.csv:2: original_side: expected left or right"},
      {h + "1,1,,self,1,1,left,same\n", "v.csv:2: target: expected a value"},
      {h + "1,1,a,self,101,1,left,same\n", "v.csv:2: bin: expected 1..100, found 101"},
      {h, "v.csv: expected at least one vote"},
      {"", "v.csv: empty file"},
  };
  for (const auto& b : bad) {
    auto v = parse_votes(b.text, "v.csv");
    ASSERT_FALSE(v.ok()) << b.text;
    EXPECT_NE(v.status().message().find(b.expect), std::string::npos) << v.status().message();
  }
}

// A synthetic 3-marker take, a basis with a random U, and a 2-comparison plan (k = 1, k = d).
struct RenderFixture {
  test::TempDir dir;
  std::string take_file, basis_file, plan_dir;
  MarkerTake take;
  PerceptionPlan plan;

  RenderFixture() {
    std::mt19937_64 rng(5);
    const int m = 3, n = 6;
    Eigen::MatrixXd pos(3 * m, n);
    const double base[3][3] = {{-40, 30, 0}, {45, 20, 10}, {0, -50, 20}};
    for (int t = 0; t < n; ++t)
      for (int i = 0; i < m; ++i)
        for (int c = 0; c < 3; ++c) pos(3 * i + c, t) = base[i][c] + 3 * std::sin(t + i + c);
    take = test::take_from(test::marker_names(m), pos);
    take.rate_hz = 50;
    take_file = dir.file("s1.c3d");
    EXPECT_TRUE(write_take(take, take_file).ok());
    take = *read_take(take_file);  // float-rounded as stored
    PcaBasis basis;
    basis.names = take.names;
    basis.speakers = {"spk"};
    basis.u = Eigen::HouseholderQR<Eigen::MatrixXd>(test::gaussian(rng, 9, 9)).householderQ();
    basis.eigenvalues = Eigen::VectorXd::LinSpaced(9, 9, 1);
    basis.means = {{"spk", n, take.positions.rowwise().mean()}};
    basis_file = dir.file("basis.json");
    EXPECT_TRUE(save_basis(basis, basis_file).ok());
    plan.seed = 1;
    plan.sentences = 1;
    plan.subjects = 1;
    plan.bins = 2;
    plan.dimension = 9;
    PlanCondition c{"spk", "self", "spk", {{1, 8, 1, 0}, {9, 9, 9, 0}}, {}};
    for (int k = 1; k <= 9; ++k) c.rmse_mm.push_back(9 - k);
    plan.conditions = {c};
    plan.comparisons = {{1, 0, 1, 1, 1, 8, false, 1, "spk_self_s01_b01"},
                        {2, 0, 1, 2, 9, 0, true, 1, "spk_self_s01_b02"}};
    plan.playlists = {{2, 1}};
    plan_dir = dir.file("plan");
    EXPECT_TRUE(write_perception_plan(plan, plan_dir).ok());
  }

  // The camera the renderer uses: fitted to every valid marker of every frame.
  Camera camera() const {
    Eigen::Matrix3Xd all(3, 3 * take.frame_count());
    for (int t = 0; t < take.frame_count(); ++t)
      for (int i = 0; i < 3; ++i) all.col(3 * t + i) = take.positions.block<3, 1>(3 * i, t);
    CameraFit fit;
    fit.width = 160;
    fit.height = 120;
    return fit_camera(all, fit);
  }

  PerceptionRenderOptions options(const std::string& out, bool png) const {
    PerceptionRenderOptions o;
    o.plan_dir = plan_dir;
    o.out_dir = out;
    o.bases = {basis_file};
    o.speakers = {{"spk", {take_file}}};
    o.width = 160;
    o.height = 120;
    o.png = png;
    return o;
  }
};

TEST(PerceptionRender, CubesLandWhereTheCameraProjectsTheMarkers) {
  RenderFixture f;
  auto o = f.options(f.dir.file("png"), true);
  std::vector<std::string> log;
  Status s = perception_render(o, &log);
  ASSERT_TRUE(s.ok()) << s.message();
  const Camera cam = f.camera();
  for (int t = 0; t < f.take.frame_count(); ++t) {
    char name[32];
    std::snprintf(name, sizeof name, "/frame_%05d.png", t + 1);
    // Comparison 1 has the original on the right, comparison 2 (k = d) on the left.
    auto k1 = read_png(f.dir.file("png/spk_self_s01_b01") + name);
    auto kd = read_png(f.dir.file("png/spk_self_s01_b02") + name);
    ASSERT_TRUE(k1.ok()) << k1.status().message();
    ASSERT_TRUE(kd.ok()) << kd.status().message();
    ASSERT_EQ(k1->width, 320);
    ASSERT_EQ(k1->height, 120);
    for (int i = 0; i < 3; ++i) {
      const Eigen::Vector3d p = project_point(cam, f.take.positions.block<3, 1>(3 * i, t));
      const int u = static_cast<int>(p.x()), v = static_cast<int>(p.y());
      ASSERT_TRUE(u >= 0 && u < 160 && v >= 0 && v < 120);
      EXPECT_GE(k1->pixel(160 + u, v)[0], 150) << "frame " << t << " marker " << i;
      EXPECT_GE(kd->pixel(u, v)[0], 150) << "frame " << t << " marker " << i;
    }
    EXPECT_EQ(k1->pixel(0, 0)[0], 0);  // black background
    // k = d: both sides identical, pixel for pixel.
    for (int y = 0; y < 120; ++y)
      ASSERT_EQ(std::memcmp(kd->pixel(0, y), kd->pixel(160, y), 160 * 3), 0) << "row " << y;
  }
  EXPECT_NE(test::slurp(f.dir.file("png/videos.csv")).find("spk_self_s01_b02,6,50,320,120"),
            std::string::npos);
}

TEST(PerceptionRender, Mp4HasTheTakesFramesRateAndSize) {
  if (!ffmpeg_available()) GTEST_SKIP() << "skipped: no ffmpeg with libx264";
  RenderFixture f;
  auto o = f.options(f.dir.file("mp4"), false);
  o.comparisons = {1};
  Status s = perception_render(o, nullptr);
  ASSERT_TRUE(s.ok()) << s.message();
  const std::string mp4 = f.dir.file("mp4/spk_self_s01_b01.mp4");
  ASSERT_TRUE(fs::exists(mp4));
  EXPECT_FALSE(fs::exists(f.dir.file("mp4/spk_self_s01_b02.mp4")));
  const std::string out = f.dir.file("probe.json");
  ASSERT_EQ(std::system(("ffprobe -v error -count_frames -select_streams v:0 -show_entries "
                         "stream=nb_read_frames,r_frame_rate,width,height,codec_name -of json '" +
                         mp4 + "' > '" + out + "'")
                            .c_str()),
            0);
  const auto j = nlohmann::json::parse(test::slurp(out))["streams"][0];
  EXPECT_EQ(j["codec_name"], "h264");
  EXPECT_EQ(j["width"], 320);
  EXPECT_EQ(j["height"], 120);
  EXPECT_EQ(j["r_frame_rate"], "50/1");
  EXPECT_EQ(j["nb_read_frames"], "6");
  // Frame by frame, decoded back to RGB: bright cubes where the camera projects the original's
  // markers (on the right: comparison 1 has the original there), black far from them.
  const std::string raw = f.dir.file("frames.rgb");
  ASSERT_EQ(
      std::system(
          ("ffmpeg -v error -i '" + mp4 + "' -f rawvideo -pix_fmt rgb24 '" + raw + "'").c_str()),
      0);
  const std::string rgb = test::slurp(raw);
  ASSERT_EQ(rgb.size(), 6u * 320 * 120 * 3);
  const Camera cam = f.camera();
  for (int t = 0; t < 6; ++t)
    for (int i = 0; i < 3; ++i) {
      const Eigen::Vector3d p = project_point(cam, f.take.positions.block<3, 1>(3 * i, t));
      const size_t at = ((static_cast<size_t>(t) * 120 + static_cast<int>(p.y())) * 320 + 160 +
                         static_cast<int>(p.x())) *
                        3;
      EXPECT_GE(static_cast<uint8_t>(rgb[at]), 120) << "frame " << t << " marker " << i;
      EXPECT_LE(static_cast<uint8_t>(rgb[(static_cast<size_t>(t) * 120 * 320 + 2) * 3]), 20);
    }
}

TEST(PerceptionRender, BadInputsFailBeforeAnyVideo) {
  RenderFixture f;
  auto o = f.options(f.dir.file("out"), true);
  o.speakers = {{"other", {f.take_file}}};
  Status s = perception_render(o, nullptr);
  EXPECT_EQ(s.code(), StatusCode::kInvalidInput);
  EXPECT_NE(s.message().find("target 'spk'"), std::string::npos) << s.message();
  EXPECT_FALSE(fs::exists(f.dir.file("out")));
  o = f.options(f.dir.file("out"), true);
  o.plan_dir = f.dir.file("missing");
  s = perception_render(o, nullptr);
  EXPECT_FALSE(s.ok());
  EXPECT_NE(s.message().find("missing"), std::string::npos);
}

TEST(PerceptionRender, SizesAreBounded) {
  RenderFixture f;
  for (auto [w, h] : {std::pair{8194, 120}, std::pair{160, 8194}, std::pair{1 << 30, 1 << 30}}) {
    auto o = f.options(f.dir.file("out"), true);
    o.width = w;
    o.height = h;
    Status s = perception_render(o, nullptr);
    EXPECT_EQ(s.code(), StatusCode::kInvalidInput);
    EXPECT_NE(s.message().find("option 'width'/option 'height': expected even numbers in 16..8192"),
              std::string::npos)
        << s.message();
    EXPECT_FALSE(fs::exists(f.dir.file("out")));
  }
  auto o = f.options(f.dir.file("out"), true);
  o.width = 8192;
  o.height = 16;
  o.max_frames = 1;
  o.comparisons = {1};
  Status s = perception_render(o, nullptr);
  EXPECT_TRUE(s.ok()) << s.message();
}

// A bad take of a later comparison (another target) fails before the first video is written.
TEST(PerceptionRender, BadTakeOfALaterComparisonFailsBeforeAnyVideo) {
  RenderFixture f;
  PerceptionPlan plan = f.plan;
  PlanCondition two = plan.conditions[0];
  two.target = "two";
  plan.conditions.push_back(two);
  plan.comparisons[1].condition = 1;
  plan.comparisons[1].video = "two_self_s01_b02";
  const std::string plan_dir = f.dir.file("plan2");
  ASSERT_TRUE(write_perception_plan(plan, plan_dir).ok());
  std::ofstream(f.dir.file("bad.c3d")) << "not a c3d file";
  auto o = f.options(f.dir.file("out"), true);
  o.plan_dir = plan_dir;
  o.speakers = {{"spk", {f.take_file}}, {"two", {f.dir.file("bad.c3d")}}};
  Status s = perception_render(o, nullptr);
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.message().find("bad.c3d"), std::string::npos) << s.message();
  EXPECT_FALSE(fs::exists(f.dir.file("out"))) << "a video was written before the check";
  // With a good take for "two" both videos and videos.csv are written.
  o.speakers[1].files = {f.take_file};
  s = perception_render(o, nullptr);
  ASSERT_TRUE(s.ok()) << s.message();
  EXPECT_TRUE(fs::exists(f.dir.file("out/spk_self_s01_b01")));
  EXPECT_TRUE(fs::exists(f.dir.file("out/two_self_s01_b02")));
  EXPECT_TRUE(fs::exists(f.dir.file("out/videos.csv")));
}

// Temporary files a killed render left (.X.mp4.partialN, its .log, PNG .X.partialN folders)
// are removed when the next render starts; other hidden files stay.
TEST(PerceptionRender, RemovesStalePartialFiles) {
  RenderFixture f;
  const std::string out = f.dir.file("out");
  fs::create_directories(out + "/.spk_self_s01_b02.partial99");
  std::ofstream(out + "/.spk_self_s01_b02.partial99/frame_00001.png") << "x";
  std::ofstream(out + "/.spk_self_s01_b01.mp4.partial123") << "x";
  std::ofstream(out + "/.spk_self_s01_b01.mp4.partial123.log") << "x";
  std::ofstream(out + "/.notes.partial") << "keep";
  std::ofstream(out + "/keep.partial5") << "keep";
  auto o = f.options(out, true);
  o.comparisons = {1};
  std::vector<std::string> log;
  Status s = perception_render(o, &log);
  ASSERT_TRUE(s.ok()) << s.message();
  EXPECT_FALSE(fs::exists(out + "/.spk_self_s01_b02.partial99"));
  EXPECT_FALSE(fs::exists(out + "/.spk_self_s01_b01.mp4.partial123"));
  EXPECT_FALSE(fs::exists(out + "/.spk_self_s01_b01.mp4.partial123.log"));
  EXPECT_TRUE(fs::exists(out + "/.notes.partial"));
  EXPECT_TRUE(fs::exists(out + "/keep.partial5"));
  ASSERT_FALSE(log.empty());
  EXPECT_NE(log[0].find("removed 3 temporary file(s)"), std::string::npos) << log[0];
}

// PNG frames (the fallback without ffmpeg) read back bit-exactly, and zlib agrees.
TEST(PngImage, RoundTripsAndZlibDecodesIt) {
  test::TempDir dir;
  std::mt19937_64 rng(3);
  Image img(97, 31);  // odd sizes; runs, every byte value, run lengths across 258
  for (size_t i = 0; i < img.rgb.size(); ++i)
    img.rgb[i] = (i / 700) % 3 == 0 ? static_cast<uint8_t>(rng()) : (i / 700) % 3 == 1 ? 0 : 255;
  ASSERT_TRUE(write_png(img, dir.file("a.png")).ok());
  auto back = read_png(dir.file("a.png"));
  ASSERT_TRUE(back.ok()) << back.status().message();
  EXPECT_EQ(back->width, 97);
  EXPECT_EQ(back->height, 31);
  EXPECT_EQ(back->rgb, img.rgb);
  if (std::system("/usr/bin/python3 -c 'import zlib' >/dev/null 2>&1") != 0)
    GTEST_SKIP() << "skipped: no /usr/bin/python3 for the zlib cross-check";
  std::ofstream(dir.file("check.py")) << R"PY(
import struct, sys, zlib
d = open(sys.argv[1], "rb").read()
at, idat = 8, b""
while at < len(d):
    n = struct.unpack(">I", d[at:at + 4])[0]
    assert zlib.crc32(d[at + 4:at + 8 + n]) == struct.unpack(">I", d[at + 8 + n:at + 12 + n])[0]
    if d[at + 4:at + 8] == b"IDAT": idat += d[at + 8:at + 8 + n]
    at += 12 + n
raw = zlib.decompress(idat)
open(sys.argv[2], "wb").write(b"".join(raw[y * 292 + 1:(y + 1) * 292] for y in range(31)))
)PY";
  ASSERT_EQ(std::system(("/usr/bin/python3 '" + dir.file("check.py") + "' '" + dir.file("a.png") +
                         "' '" + dir.file("raw.bin") + "'")
                            .c_str()),
            0);
  EXPECT_EQ(test::slurp(dir.file("raw.bin")), std::string(img.rgb.begin(), img.rgb.end()));
}

}  // namespace
}  // namespace rigcast
