#include "rigcast/pca/basis.h"

#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <cstring>
#include <fstream>
#include <functional>
#include <nlohmann/json.hpp>
#include <sstream>

#include "pca/pca_test_util.h"
#include "rigcast/pca/basis_json.h"
#include "test_util.h"

namespace rigcast {
namespace {

SpeakerScatter random_scatter(std::mt19937_64& rng, const std::string& name, int markers,
                              int frames) {
  const int d = 3 * markers;
  Eigen::MatrixXd pos =
      (test::gaussian(rng, d, 4, 5.0) * test::gaussian(rng, 4, frames)).colwise() +
      test::gaussian(rng, d, 1, 100.0).col(0);
  pos += test::gaussian(rng, d, frames, 0.7);
  Speaker s{name, {test::take_from(test::marker_names(markers), pos)}};
  auto out = speaker_scatter(s);
  EXPECT_TRUE(out.ok());
  return *out;
}

PcaBasis random_basis(std::mt19937_64& rng) {
  std::vector<SpeakerScatter> sc = {random_scatter(rng, "dsc", 11, 400),
                                    random_scatter(rng, "mpu", 11, 300)};
  StabilizeSettings stab{{"M0", "M1", "M2"}, test::gaussian(rng, 3, 3, 80.0)};
  auto basis = pca_basis(sc, stab);
  EXPECT_TRUE(basis.ok());
  return *basis;
}

TEST(Basis, ConventionsHold) {
  std::mt19937_64 rng(31);
  PcaBasis b = random_basis(rng);
  const int d = b.dimension();
  ASSERT_EQ(d, 33);
  EXPECT_LT((b.u.transpose() * b.u - Eigen::MatrixXd::Identity(d, d)).cwiseAbs().maxCoeff(), 1e-12);
  for (int j = 0; j < d; ++j) {
    if (j) {
      EXPECT_GE(b.eigenvalues(j - 1), b.eigenvalues(j));
    }
    Eigen::Index i;
    b.u.col(j).cwiseAbs().maxCoeff(&i);
    EXPECT_GT(b.u(i, j), 0) << "column " << j;
  }
  EXPECT_EQ(b.speakers, (std::vector<std::string>{"dsc", "mpu"}));
  ASSERT_NE(b.mean_of("mpu"), nullptr);
  EXPECT_EQ(b.mean_of("nke"), nullptr);
  EXPECT_EQ(b.means[0].frames, 400);
}

TEST(Basis, FullDimensionReconstructsExactly) {
  std::mt19937_64 rng(32);
  PcaBasis b = random_basis(rng);
  const Eigen::VectorXd mean = test::gaussian(rng, 33, 1, 100.0).col(0);  // a held-out target
  const Eigen::MatrixXd x = (test::gaussian(rng, 33, 50, 10.0)).colwise() + mean;
  auto c = project(b, x, mean, 33);
  ASSERT_TRUE(c.ok());
  auto back = reconstruct(b, *c, mean);
  ASSERT_TRUE(back.ok());
  EXPECT_LT((*back - x).cwiseAbs().maxCoeff(), 1e-9);
  // k < d: the reconstruction is the orthogonal projection onto mean + span(U_k).
  auto c6 = project(b, x, mean, 6);
  ASSERT_TRUE(c6.ok());
  EXPECT_EQ(c6->rows(), 6);
  auto x6 = reconstruct(b, *c6, mean);
  ASSERT_TRUE(x6.ok());
  const Eigen::MatrixXd u6 = b.u.leftCols(6);
  EXPECT_LT((u6.transpose() * ((x - *x6))).cwiseAbs().maxCoeff(), 1e-9);
  EXPECT_FALSE(project(b, x, mean, 0).ok());
  EXPECT_FALSE(project(b, x, mean, 34).ok());
  EXPECT_FALSE(project(b, x.topRows(30), mean, 3).ok());
  EXPECT_FALSE(reconstruct(b, *c6, mean.head(30)).ok());
}

void expect_identical(const PcaBasis& a, const PcaBasis& b) {
  EXPECT_EQ(a.names, b.names);
  EXPECT_EQ(a.speakers, b.speakers);
  ASSERT_EQ(a.means.size(), b.means.size());
  for (size_t s = 0; s < a.means.size(); ++s) {
    EXPECT_EQ(a.means[s].speaker, b.means[s].speaker);
    EXPECT_EQ(a.means[s].frames, b.means[s].frames);
    ASSERT_EQ(a.means[s].mean.size(), b.means[s].mean.size());
    EXPECT_EQ(std::memcmp(a.means[s].mean.data(), b.means[s].mean.data(),
                          sizeof(double) * a.means[s].mean.size()),
              0);
  }
  ASSERT_EQ(a.u.size(), b.u.size());
  EXPECT_EQ(std::memcmp(a.u.data(), b.u.data(), sizeof(double) * a.u.size()), 0);
  ASSERT_EQ(a.eigenvalues.size(), b.eigenvalues.size());
  EXPECT_EQ(std::memcmp(a.eigenvalues.data(), b.eigenvalues.data(),
                        sizeof(double) * a.eigenvalues.size()),
            0);
  EXPECT_EQ(a.stabilization.stable_markers, b.stabilization.stable_markers);
  ASSERT_EQ(a.stabilization.reference.size(), b.stabilization.reference.size());
  EXPECT_TRUE((a.stabilization.reference.array() == b.stabilization.reference.array()).all());
}

TEST(BasisJson, RoundTripIsBitExact) {
  std::mt19937_64 rng(33);
  PcaBasis b = random_basis(rng);
  b.means[0].mean(0) = 0.1 + 0.2;  // awkward doubles
  b.means[0].mean(1) = -0.0;
  b.means[1].mean(2) = 1e-300;
  b.means[1].mean(3) = 123456789.123456789;
  test::TempDir dir;
  const std::string path = dir.file("basis.json");
  ASSERT_TRUE(save_basis(b, path).ok());
  auto back = load_basis(path);
  ASSERT_TRUE(back.ok()) << back.status().message();
  expect_identical(b, *back);
  EXPECT_TRUE(std::signbit(back->means[0].mean(1)));
  // Saving what was loaded gives the same bytes.
  ASSERT_TRUE(save_basis(*back, dir.file("again.json")).ok());
  auto read = [](const std::string& p) {
    std::ifstream in(p);
    std::stringstream ss;
    ss << in.rdbuf();
    return ss.str();
  };
  EXPECT_EQ(read(path), read(dir.file("again.json")));
  // Without stabilisation.
  b.stabilization = {};
  auto text = basis_json(b);
  ASSERT_TRUE(text.ok());
  auto parsed = parse_basis_json(*text, "mem");
  ASSERT_TRUE(parsed.ok()) << parsed.status().message();
  expect_identical(b, *parsed);
}

TEST(BasisJson, CorruptFilesGiveClearErrors) {
  std::mt19937_64 rng(34);
  PcaBasis b = random_basis(rng);
  auto good = basis_json(b);
  ASSERT_TRUE(good.ok());
  auto fails_with = [](const std::string& text, const std::string& needle) {
    auto r = parse_basis_json(text, "basis.json");
    ASSERT_FALSE(r.ok()) << "accepted: expected error containing " << needle;
    EXPECT_EQ(r.status().code(), StatusCode::kInvalidInput);
    EXPECT_NE(r.status().message().find("basis.json: "), std::string::npos) << r.status().message();
    EXPECT_NE(r.status().message().find(needle), std::string::npos) << r.status().message();
  };
  auto edit = [&](const std::function<void(nlohmann::ordered_json&)>& f) {
    auto j = nlohmann::ordered_json::parse(*good);
    f(j);
    return j.dump();
  };
  fails_with(good->substr(0, good->size() / 2), "not valid JSON");
  fails_with("[1, 2]", "expected an object");
  fails_with(edit([](auto& j) { j.erase("eigenvalues"); }), "eigenvalues: missing");
  fails_with(edit([](auto& j) { j["format"] = "something"; }), "format: expected");
  fails_with(edit([](auto& j) { j["version"] = 2; }), "version: expected 1");
  fails_with(edit([](auto& j) { j["dimension"] = 30; }), "dimension: expected 33");
  fails_with(edit([](auto& j) { j["u_columns"][3].erase(0); }),
             "u_columns[3]: expected 33 numbers, found an array of 32");
  fails_with(edit([](auto& j) { j["u_columns"][2][5] = "x"; }),
             "u_columns[2][5]: expected a number, found a string");
  fails_with(edit([](auto& j) { j["u_columns"][0][0] = 0.5; }), "not orthonormal");
  fails_with(edit([](auto& j) { j["means"][1]["speaker"] = "nke"; }), "means[1].speaker");
  fails_with(edit([](auto& j) { j["means"][0]["mean"][4] = nullptr; }),
             "means[0].mean[4]: expected a number, found null");
  fails_with(edit([](auto& j) { j["markers"][1] = j["markers"][0]; }), "markers[1]: duplicate");
  fails_with(edit([](auto& j) { j["eigenvalues"][3] = 1e30; }), "eigenvalues[3]");
  fails_with(edit([](auto& j) { j["stabilization"]["reference"].erase(0); }),
             "stabilization.reference: expected 3 points");

  auto missing = load_basis("/nonexistent/dir/basis.json");
  ASSERT_FALSE(missing.ok());
  EXPECT_EQ(missing.status().code(), StatusCode::kIoError);
  EXPECT_NE(missing.status().message().find("/nonexistent/dir/basis.json"), std::string::npos);

  test::TempDir dir;
  const std::string path = dir.file("bad.json");
  std::ofstream(path) << "{\"format\": \"rigcast.pca_basis\"";
  auto bad = load_basis(path);
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.status().message().find(path + ": not valid JSON"), std::string::npos)
      << bad.status().message();
}

}  // namespace
}  // namespace rigcast
