#include "rigcast/pca/evaluation.h"

#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <cmath>

#include "pca/pca_test_util.h"

namespace rigcast {
namespace {

// A speaker: mean + a few strong correlated directions + noise, 3M x n, with some missing
// samples. Each speaker has its own mean, directions and scales.
Speaker random_speaker(std::mt19937_64& rng, const std::string& name, int markers, int frames,
                       int missing) {
  const int d = 3 * markers;
  const Eigen::VectorXd mean = test::gaussian(rng, d, 1, 30.0);
  const Eigen::MatrixXd mix = test::gaussian(rng, d, 5, 3.0);
  Eigen::MatrixXd pos = (mix * test::gaussian(rng, 5, frames)).colwise() + mean;
  pos += test::gaussian(rng, d, frames, 0.3);
  MarkerTake take = test::take_from(test::marker_names(markers), pos);
  std::uniform_int_distribution<int> fm(0, frames - 1), mm(0, markers - 1);
  for (int i = 0; i < missing; ++i) set_missing(take, mm(rng), fm(rng));
  // Split into two takes (utterances) to exercise stacking.
  MarkerTake first = take, second = take;
  first.positions = take.positions.leftCols(frames / 3);
  first.valid = take.valid.leftCols(frames / 3);
  second.positions = take.positions.rightCols(frames - frames / 3);
  second.valid = take.valid.rightCols(frames - frames / 3);
  return {name, {first, second}};
}

// The complete frames of a speaker, d x n.
Eigen::MatrixXd complete_frames(const Speaker& s) {
  std::vector<Eigen::VectorXd> cols;
  for (const MarkerTake& t : s.takes)
    for (int f = 0; f < t.frame_count(); ++f)
      if ((t.valid.col(f) != 0).all()) cols.push_back(t.positions.col(f));
  Eigen::MatrixXd out(cols.front().size(), cols.size());
  for (size_t j = 0; j < cols.size(); ++j) out.col(j) = cols[j];
  return out;
}

TEST(Evaluation, MatchesDirectSvdReconstruction) {
  std::mt19937_64 rng(21);
  const int markers = 12, d = 36;
  std::vector<Speaker> speakers = {random_speaker(rng, "dsc", markers, 300, 25),
                                   random_speaker(rng, "mpu", markers, 240, 0),
                                   random_speaker(rng, "nke", markers, 380, 40)};
  EvaluationOptions options;
  options.per_marker_k = 6;
  auto eval = pca_evaluation(speakers, options);
  ASSERT_TRUE(eval.ok()) << eval.status().message();
  ASSERT_EQ(eval->rmse.size(), 9u * d);
  ASSERT_EQ(eval->dimension, d);

  // Independent implementation: explicit mean-removed data, JacobiSVD of the stack, explicit
  // reconstruction and error matrix for every k.
  std::vector<Eigen::MatrixXd> centred;
  for (const Speaker& s : speakers) {
    Eigen::MatrixXd x = complete_frames(s);
    centred.push_back(x.colwise() - x.rowwise().mean());
  }
  for (int s = 0; s < 3; ++s) {
    EXPECT_EQ(eval->speakers[s].frames_used, centred[s].cols());
    EXPECT_EQ(eval->speakers[s].frames_used + eval->speakers[s].frames_excluded, s == 0   ? 300
                                                                                 : s == 1 ? 240
                                                                                          : 380);
  }
  EXPECT_GT(eval->speakers[0].frames_excluded, 0);

  const char* names[] = {"dsc", "mpu", "nke"};
  Eigen::MatrixXd marker_sum = Eigen::MatrixXd::Zero(3, markers);  // method x marker
  size_t row = 0;
  for (int t = 0; t < 3; ++t) {
    for (int method = 1; method <= 3; ++method) {
      std::vector<int> used;
      for (int s = 0; s < 3; ++s)
        if ((method == 1 && s == t) || method == 2 || (method == 3 && s != t)) used.push_back(s);
      Eigen::Index cols = 0;
      for (int s : used) cols += centred[s].cols();
      Eigen::MatrixXd stack(d, cols);
      cols = 0;
      for (int s : used) {
        stack.middleCols(cols, centred[s].cols()) = centred[s];
        cols += centred[s].cols();
      }
      Eigen::JacobiSVD<Eigen::MatrixXd> svd(stack, Eigen::ComputeThinU);
      const Eigen::MatrixXd& u = svd.matrixU();
      const Eigen::MatrixXd& x = centred[t];
      std::string label = std::string(names[t]) + ".";
      for (size_t i = 0; i < used.size(); ++i)
        label += (i ? "+" : "") + std::string(names[used[i]]);
      for (int k = 1; k <= d; ++k, ++row) {
        const Eigen::MatrixXd uk = u.leftCols(k);
        const Eigen::MatrixXd e = x - uk * (uk.transpose() * x);
        const double rmse = std::sqrt(e.squaredNorm() / (d * static_cast<double>(x.cols())));
        const RmseRow& r = eval->rmse[row];
        ASSERT_EQ(r.target, names[t]);
        ASSERT_EQ(r.method, method);
        ASSERT_EQ(r.k, k);
        ASSERT_EQ(r.label, label);
        EXPECT_NEAR(r.rmse_mm, rmse, 1e-9) << label << " k=" << k;
        if (k == options.per_marker_k) {
          for (int m = 0; m < markers; ++m)
            marker_sum(method - 1, m) +=
                std::sqrt(e.middleRows(3 * m, 3).squaredNorm() / (3.0 * x.cols()));
        }
      }
    }
  }
  ASSERT_EQ(eval->per_marker.size(), 3u * markers);
  for (const MarkerRmseRow& r : eval->per_marker) {
    const int m = std::stoi(r.marker.substr(1));
    EXPECT_EQ(r.targets, 3);
    EXPECT_EQ(r.k, 6);
    EXPECT_NEAR(r.rmse_mm, marker_sum(r.method - 1, m) / 3.0, 1e-9) << r.method << r.marker;
  }
  // Bins: 20 per condition.
  EXPECT_EQ(eval->bins.size(), 9u * 20u);
}

TEST(Evaluation, RankPlusIsotropicNoiseFollowsTheAnalyticCurve) {
  // Rank-r signal in a subspace shared by all speakers, plus isotropic Gaussian noise sigma:
  // for k >= r the residual is the noise outside U_k, RMSE = sigma sqrt((d - k) / d).
  std::mt19937_64 rng(22);
  // 120,000 frames per speaker: enough that finite-sample bias stays inside 2 % (below).
  const int markers = 10, d = 30, r = 4, frames = 120000;
  const double sigma = 0.5;
  Eigen::HouseholderQR<Eigen::MatrixXd> qr(test::gaussian(rng, d, r));
  const Eigen::MatrixXd basis = qr.householderQ() * Eigen::MatrixXd::Identity(d, r);
  std::vector<Speaker> speakers;
  for (int s = 0; s < 3; ++s) {
    Eigen::VectorXd scales(r);
    scales << 20 + 3 * s, 12 - s, 7 + s, 4;
    Eigen::MatrixXd coeff = scales.asDiagonal() * test::gaussian(rng, r, frames);
    Eigen::MatrixXd pos = (basis * coeff).colwise() + test::gaussian(rng, d, 1, 50.0).col(0);
    pos += test::gaussian(rng, d, frames, sigma);
    speakers.push_back(
        {std::string(1, char('a' + s)), {test::take_from(test::marker_names(markers), pos)}});
  }
  auto eval = pca_evaluation(speakers);
  ASSERT_TRUE(eval.ok()) << eval.status().message();
  double worst_self = 0, worst_all = 0, worst_held = 0;
  for (const RmseRow& row : eval->rmse) {
    const double expected = sigma * std::sqrt(double(d - row.k) / d);
    if (row.k < r) {  // signal left over: well above the noise floor
      EXPECT_GT(row.rmse_mm, 1.5 * expected) << row.label << " k=" << row.k;
      continue;
    }
    if (row.k == d) {
      EXPECT_EQ(row.rmse_mm, 0.0);
      continue;
    }
    const double rel = row.rmse_mm / expected - 1;
    if (row.method == 3) {
      // Held-out: U's noise directions are independent of the target's noise.
      worst_held = std::max(worst_held, std::abs(rel));
      EXPECT_LT(std::abs(rel), 0.02) << row.label << " k=" << row.k;
      continue;
    }
    // Self and all: U's trailing directions are the target's own smallest noise directions
    // (all of them for self, a third for all), so the residual is biased low as k nears d: the
    // smallest sample eigenvalue is about sigma^2 (1 - sqrt(d/n))^2 (Marchenko-Pastur), 1.6 %
    // low in RMSE at k = d - 1 for n = 120000, never high.
    (row.method == 1 ? worst_self : worst_all) =
        std::min(row.method == 1 ? worst_self : worst_all, rel);
    EXPECT_LT(std::abs(rel), 0.02) << row.label << " k=" << row.k;
    EXPECT_LT(rel, 0.005) << row.label << " k=" << row.k;
  }
  std::cout << "relative deviation from sigma sqrt((d-k)/d), k = r..d-1: held-out max |.| "
            << worst_held << ", all min " << worst_all << ", self min " << worst_self << "\n";
}

TEST(Evaluation, OneSpeakerGivesSelfOnly) {
  std::mt19937_64 rng(23);
  std::vector<Speaker> one = {random_speaker(rng, "solo", 7, 120, 0)};
  auto eval = pca_evaluation(one);
  ASSERT_TRUE(eval.ok());
  EXPECT_EQ(eval->rmse.size(), 21u);
  for (const RmseRow& r : eval->rmse) {
    EXPECT_EQ(r.method, 1);
    EXPECT_EQ(r.label, "solo.solo");
  }
  EXPECT_EQ(eval->rmse.back().rmse_mm, 0.0);
  // Decreasing in k.
  for (size_t i = 1; i < eval->rmse.size(); ++i)
    EXPECT_LE(eval->rmse[i].rmse_mm, eval->rmse[i - 1].rmse_mm);
}

TEST(Evaluation, TwoSpeakersGiveSixConditions) {
  std::mt19937_64 rng(24);
  std::vector<Speaker> two = {random_speaker(rng, "x", 7, 120, 0),
                              random_speaker(rng, "y", 7, 150, 0)};
  auto eval = pca_evaluation(two);
  ASSERT_TRUE(eval.ok());
  EXPECT_EQ(eval->rmse.size(), 6u * 21u);
  std::vector<std::string> labels;
  for (const RmseRow& r : eval->rmse)
    if (r.k == 1) labels.push_back(r.label);
  EXPECT_EQ(labels, (std::vector<std::string>{"x.x", "x.x+y", "x.y", "y.y", "y.x+y", "y.x"}));
}

TEST(Evaluation, Errors) {
  std::mt19937_64 rng(25);
  std::vector<Speaker> two = {random_speaker(rng, "x", 7, 120, 0),
                              random_speaker(rng, "y", 6, 150, 0)};
  EXPECT_FALSE(pca_evaluation(two).ok());  // markers differ
  two[1] = random_speaker(rng, "x", 7, 150, 0);
  EXPECT_FALSE(pca_evaluation(two).ok());  // duplicate name
  two[1].name = "a.b";
  EXPECT_FALSE(pca_evaluation(two).ok());
  two[1].name = "y";
  EvaluationOptions bad;
  bad.per_marker_k = 22;
  auto e = pca_evaluation(two, bad);
  ASSERT_FALSE(e.ok());
  EXPECT_NE(e.status().message().find("1..21"), std::string::npos);
  EXPECT_FALSE(pca_evaluation(std::vector<Speaker>{}).ok());
}

}  // namespace
}  // namespace rigcast
