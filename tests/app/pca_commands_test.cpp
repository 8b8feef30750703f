// The pca subcommands end to end through their library calls: fit -> project -> reconstruct
// agrees with evaluate, static + delta files, and the errors users will hit.
#include "rigcast/app/pca_commands.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <fstream>
#include <random>
#include <sstream>

#include "rigcast/pca/basis_json.h"
#include "rigcast/pca/corpus.h"
#include "rigcast/pca/param_file.h"
#include "rigcast/take/take_io.h"
#include "test_util.h"

namespace rigcast {
namespace {

// A take of 8 markers: 4 rigid "head" markers + 4 moving ones on a rank-3 motion, plus noise,
// under a per-frame rigid head motion.
MarkerTake head_take(uint32_t seed, int frames) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> noise(0, 0.05);
  std::vector<std::string> names{"H1", "H2", "H3", "H4", "Lip", "Jaw", "Cheek", "Brow"};
  MarkerTake take = make_empty_take(names, frames);
  take.rate_hz = 100;
  const double head[4][3] = {{0, 100, 0}, {50, 90, 10}, {-50, 90, 10}, {0, 60, 40}};
  const double face[4][3] = {{0, 0, 50}, {0, -30, 45}, {40, 10, 30}, {30, 80, 35}};
  for (int f = 0; f < frames; ++f) {
    const double a = 0.05 * std::sin(0.01 * f), b = 0.03 * std::cos(0.013 * f);
    const Eigen::Matrix3d r = (Eigen::AngleAxisd(a, Eigen::Vector3d::UnitY()) *
                               Eigen::AngleAxisd(b, Eigen::Vector3d::UnitX()))
                                  .toRotationMatrix();
    const Eigen::Vector3d t(3 * std::sin(0.02 * f), 2 * std::cos(0.017 * f), 1);
    const double c1 = 5 * std::sin(0.11 * f + seed), c2 = 3 * std::sin(0.07 * f),
                 c3 = std::sin(0.3 * f);
    for (int m = 0; m < 8; ++m) {
      Eigen::Vector3d p = m < 4 ? Eigen::Vector3d(head[m][0], head[m][1], head[m][2])
                                : Eigen::Vector3d(face[m - 4][0], face[m - 4][1], face[m - 4][2]);
      if (m >= 4)
        p += Eigen::Vector3d(c1 * (m - 3) * 0.2, c2 * (m % 2 ? 1 : -1), c3 * 0.5) +
             Eigen::Vector3d(noise(rng), noise(rng), noise(rng));
      take.positions.block<3, 1>(3 * m, f) = r * p + t;
    }
  }
  update_validity(take);
  return take;
}

class PcaCommands : public ::testing::Test {
 protected:
  void SetUp() override {
    a = dir.file("a.c3d");
    b = dir.file("b.trc");
    ASSERT_TRUE(write_take(head_take(1, 600), a).ok());
    ASSERT_TRUE(write_take(head_take(2, 400), b).ok());
    corpus.speakers = {{"spa", {a}}, {"spb", {b}}};
    corpus.stabilization.stable_markers = {"H1", "H2", "H3", "H4"};
  }
  test::TempDir dir;
  std::string a, b;
  CorpusOptions corpus;
};

double rms_difference(const MarkerTake& x, const MarkerTake& y) {
  EXPECT_EQ(x.positions.rows(), y.positions.rows());
  EXPECT_EQ(x.positions.cols(), y.positions.cols());
  return std::sqrt((x.positions - y.positions).squaredNorm() / x.positions.size());
}

std::vector<std::vector<std::string>> read_csv(const std::string& path) {
  std::ifstream f(path);
  std::vector<std::vector<std::string>> rows;
  std::string line;
  while (std::getline(f, line)) {
    std::vector<std::string> cells;
    std::stringstream ss(line);
    std::string cell;
    while (std::getline(ss, cell, ',')) cells.push_back(cell);
    rows.push_back(cells);
  }
  return rows;
}

TEST_F(PcaCommands, ProjectReconstructMatchesTheEvaluatedRmse) {
  // One speaker, own mean, k = 3: the round trip through the parameter file reproduces the
  // evaluation's self RMSE (to float32 precision of the parameters).
  PcaFitOptions fit{corpus, dir.file("basis.json")};
  fit.corpus.speakers.resize(1);
  ASSERT_TRUE(pca_fit(fit, nullptr).ok());
  PcaEvaluateOptions ev{fit.corpus, 6, dir.file("ev"), false};
  Status s = pca_evaluate(ev, nullptr);
  ASSERT_TRUE(s.ok()) << s.message();
  double evaluated = -1;
  for (const auto& row : read_csv(dir.file("ev/rmse.csv")))
    if (row.size() == 5 && row[0] == "spa" && row[1] == "self" && row[3] == "3")
      evaluated = std::stod(row[4]);
  ASSERT_GT(evaluated, 0.01);

  PcaProjectOptions pr;
  pr.basis = fit.out;
  pr.markers = a;
  pr.k = 3;
  pr.out = dir.file("p.f32");
  s = pca_project(pr, nullptr);
  ASSERT_TRUE(s.ok()) << s.message();
  auto info = read_param_sidecar(pr.out);
  ASSERT_TRUE(info.ok());
  EXPECT_EQ(info->k, 3);
  EXPECT_EQ(info->frames, 600);
  EXPECT_EQ(info->rate_hz, 100);
  EXPECT_EQ(std::filesystem::file_size(pr.out), 600u * 3 * 4);

  PcaReconstructOptions rc;
  rc.basis = fit.out;
  rc.params = pr.out;
  rc.mean_from = a;
  rc.out = dir.file("rec.c3d");
  s = pca_reconstruct(rc, nullptr);
  ASSERT_TRUE(s.ok()) << s.message();
  auto basis = load_basis(fit.out);
  auto original = prepared_take(a, basis->stabilization, basis->names, {}, nullptr);
  auto rec = read_take(rc.out);
  ASSERT_TRUE(original.ok() && rec.ok());
  EXPECT_NEAR(rms_difference(*original, *rec), evaluated, 1e-4);
}

TEST_F(PcaCommands, FullDimensionRoundTripIsExactToFloatPrecision) {
  PcaFitOptions fit{corpus, dir.file("basis.json")};
  ASSERT_TRUE(pca_fit(fit, nullptr).ok());
  PcaProjectOptions pr;
  pr.basis = fit.out;
  pr.markers = b;
  pr.speaker = "spb";
  pr.out = dir.file("p.f32");
  ASSERT_TRUE(pca_project(pr, nullptr).ok());
  PcaReconstructOptions rc;
  rc.basis = fit.out;
  rc.params = pr.out;
  rc.speaker = "spb";
  rc.out = dir.file("rec.trc");
  ASSERT_TRUE(pca_reconstruct(rc, nullptr).ok());
  auto basis = load_basis(fit.out);
  auto original = prepared_take(b, basis->stabilization, basis->names, {}, nullptr);
  auto rec = read_take(rc.out);
  ASSERT_TRUE(original.ok() && rec.ok());
  EXPECT_LT(rms_difference(*original, *rec), 1e-4);  // float32 parameters
  EXPECT_EQ(rec->rate_hz, 100);
}

TEST_F(PcaCommands, StaticPlusDeltaFilesNeedStaticOnly) {
  PcaFitOptions fit{corpus, dir.file("basis.json")};
  ASSERT_TRUE(pca_fit(fit, nullptr).ok());
  PcaProjectOptions pr;
  pr.basis = fit.out;
  pr.markers = a;
  pr.k = 4;
  pr.speaker = "spa";
  pr.out = dir.file("p.f32");
  ASSERT_TRUE(pca_project(pr, nullptr).ok());
  // A synthesizer's file: static + delta + delta-delta, no sidecar.
  auto stat = read_param_file(pr.out, 4);
  ASSERT_TRUE(stat.ok());
  {
    std::ofstream f(dir.file("synth.f32"), std::ios::binary);
    for (Eigen::Index t = 0; t < stat->cols(); ++t)
      for (int c = 0; c < 12; ++c) {
        const float v = c < 4 ? static_cast<float>((*stat)(c, t)) : 0.25f * c;
        f.write(reinterpret_cast<const char*>(&v), 4);
      }
  }
  PcaReconstructOptions rc;
  rc.basis = fit.out;
  rc.params = dir.file("synth.f32");
  rc.speaker = "spa";
  rc.k = 4;
  rc.columns = 12;
  rc.rate_hz = 100;
  rc.out = dir.file("synth.c3d");
  Status s = pca_reconstruct(rc, nullptr);
  EXPECT_FALSE(s.ok());
  EXPECT_NE(s.message().find("option 'static_only'"), std::string::npos) << s.message();
  EXPECT_FALSE(std::filesystem::exists(rc.out));
  rc.static_only = true;
  s = pca_reconstruct(rc, nullptr);
  ASSERT_TRUE(s.ok()) << s.message();
  PcaReconstructOptions ref = rc;
  ref.params = pr.out;
  ref.k = 0, ref.columns = 0, ref.static_only = false;
  ref.out = dir.file("static.c3d");
  ASSERT_TRUE(pca_reconstruct(ref, nullptr).ok());
  auto x = read_take(rc.out), y = read_take(ref.out);
  ASSERT_TRUE(x.ok() && y.ok());
  EXPECT_EQ(x->positions, y->positions);
}

TEST_F(PcaCommands, ErrorsNameWhatIsWrong) {
  PcaFitOptions fit{corpus, dir.file("basis.json")};
  ASSERT_TRUE(pca_fit(fit, nullptr).ok());
  EXPECT_FALSE(parse_speaker_spec("nofile").ok());
  EXPECT_FALSE(parse_speaker_spec("x=a.c3d,,b.c3d").ok());
  auto spec = parse_speaker_spec("nke=a.c3d,b.trc");
  ASSERT_TRUE(spec.ok());
  EXPECT_EQ(spec->files, (std::vector<std::string>{"a.c3d", "b.trc"}));

  PcaProjectOptions pr;
  pr.basis = fit.out;
  pr.markers = a;
  pr.out = dir.file("p.f32");
  pr.k = 25;  // d = 24
  Status s = pca_project(pr, nullptr);
  EXPECT_NE(s.message().find("option 'k'"), std::string::npos) << s.message();
  pr.k = 2;
  pr.speaker = "nobody";
  s = pca_project(pr, nullptr);
  EXPECT_NE(s.message().find("nobody"), std::string::npos) << s.message();
  EXPECT_FALSE(std::filesystem::exists(pr.out));
  pr.speaker.clear();
  pr.out = a;  // never overwrite an input
  s = pca_project(pr, nullptr);
  EXPECT_EQ(s.code(), StatusCode::kInvalidInput);

  // A parameter file with a NaN and one with a partial frame.
  {
    std::ofstream f(dir.file("nan.f32"), std::ios::binary);
    const float v[4] = {1, 2, std::nanf(""), 4};
    f.write(reinterpret_cast<const char*>(v), sizeof v);
    std::ofstream g(dir.file("short.f32"), std::ios::binary);
    g.write(reinterpret_cast<const char*>(v), 6);
  }
  PcaReconstructOptions rc;
  rc.basis = fit.out;
  rc.speaker = "spa";
  rc.k = 2;
  rc.rate_hz = 50;
  rc.params = dir.file("nan.f32");
  rc.out = dir.file("x.c3d");
  s = pca_reconstruct(rc, nullptr);
  EXPECT_NE(s.message().find("frame 1 column 0"), std::string::npos) << s.message();
  rc.params = dir.file("short.f32");
  s = pca_reconstruct(rc, nullptr);
  EXPECT_NE(s.message().find("whole number of frames"), std::string::npos) << s.message();
  rc.params = dir.file("nan.f32");
  rc.k = 0;  // no sidecar, no --k
  s = pca_reconstruct(rc, nullptr);
  EXPECT_NE(s.message().find("option 'k'"), std::string::npos) << s.message();
  EXPECT_FALSE(std::filesystem::exists(rc.out));

  // A take without the basis's markers.
  MarkerTake other = make_empty_take({"Q1", "Q2", "Q3"}, 10);
  other.rate_hz = 100;
  other.positions.setOnes();
  update_validity(other);
  ASSERT_TRUE(write_take(other, dir.file("other.c3d")).ok());
  pr.markers = dir.file("other.c3d");
  pr.out = dir.file("q.f32");
  s = pca_project(pr, nullptr);
  EXPECT_NE(s.message().find("H1"), std::string::npos) << s.message();
}

TEST_F(PcaCommands, PooledScatterEqualsStackedScatter) {
  const MarkerTake x = head_take(3, 50), y = head_take(4, 70);
  auto sx = frame_scatter(x.positions, x.valid), sy = frame_scatter(y.positions, y.valid);
  Eigen::MatrixXd both(x.positions.rows(), 120);
  both << x.positions, y.positions;
  ValidityMask v(x.valid.rows(), 120);
  v << x.valid, y.valid;
  auto sxy = frame_scatter(both, v);
  ASSERT_TRUE(sx.ok() && sy.ok() && sxy.ok());
  const SpeakerScatter pooled = pooled_scatter({*sx, *sy}, "s");
  EXPECT_EQ(pooled.frames_used, 120);
  EXPECT_LT((pooled.mean - sxy->mean).cwiseAbs().maxCoeff(), 1e-9);
  EXPECT_LT((pooled.scatter - sxy->scatter).cwiseAbs().maxCoeff(),
            1e-6 * sxy->scatter.norm() / 1e3);
}

}  // namespace
}  // namespace rigcast
