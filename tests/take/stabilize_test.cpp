#include "rigcast/take/stabilize.h"

#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <cmath>

#include "pca/pca_test_util.h"
#include "rigcast/pca/evaluation.h"

namespace rigcast {
namespace {

const std::vector<std::string> kStable = {"S0", "S1", "S2", "S3"};

// 4 stable markers (a rigid head, plus optional jitter) and 6 markers that move with the face,
// in head space around (100, 800, 30) mm.
MarkerTake face_take(std::mt19937_64& rng, int frames, double stable_jitter_mm,
                     double face_noise_mm = 0.0) {
  std::vector<std::string> names = kStable;
  for (int i = 0; i < 6; ++i) names.push_back("F" + std::to_string(i));
  Eigen::Matrix3Xd head(3, 10);
  head << 0, 40, -40, 0, 25, -25, 30, -30, 10, -10,  //
      60, 45, 45, 0, -20, -20, -45, -45, -70, -70,   //
      0, -15, -15, 20, 5, 5, 10, 10, -5, -5;
  head.colwise() += Eigen::Vector3d(100, 800, 30);
  Eigen::MatrixXd pos(30, frames);
  std::normal_distribution<double> g;
  for (int f = 0; f < frames; ++f) {
    const double phase = 0.07 * f;
    for (int m = 0; m < 10; ++m) {
      Eigen::Vector3d p = head.col(m);
      if (m < 4) {
        p += stable_jitter_mm * Eigen::Vector3d(g(rng), g(rng), g(rng));
      } else {
        p += Eigen::Vector3d(2 * std::sin(phase + m), 5 * std::sin(1.3 * phase + 0.5 * m),
                             std::cos(0.7 * phase * m)) +
             face_noise_mm * Eigen::Vector3d(g(rng), g(rng), g(rng));
      }
      pos.block<3, 1>(3 * m, f) = p;
    }
  }
  return test::take_from(names, pos);
}

// Moves every frame by its own random rigid motion (rotation up to 0.4 rad, translation up to
// 100 mm).
MarkerTake with_head_motion(const MarkerTake& take, std::mt19937_64& rng) {
  MarkerTake out = take;
  std::uniform_real_distribution<double> u(-100, 100);
  for (int f = 0; f < take.frame_count(); ++f) {
    const Eigen::Matrix3d r = test::random_rotation(rng, 0.4);
    const Eigen::Vector3d t(u(rng), u(rng), u(rng));
    for (int m = 0; m < take.marker_count(); ++m) {
      auto p = out.positions.block<3, 1>(3 * m, f);
      p = r * p + t;  // NaN stays NaN
    }
  }
  return out;
}

TEST(Stabilize, RigidMotionChangesNothing) {
  std::mt19937_64 rng(11);
  MarkerTake still = face_take(rng, 500, 0.2);
  for (int f = 0; f < 500; f += 37) set_missing(still, 5 + f % 5, f);  // missing face samples
  set_missing(still, 1, 40);  // one stable marker missing: 3 remain, frame kept
  MarkerTake moving = with_head_motion(still, rng);

  auto ref = stable_reference(still, kStable);
  ASSERT_TRUE(ref.ok()) << ref.status().message();
  auto a = stabilize(still, kStable, *ref);
  auto b = stabilize(moving, kStable, *ref);
  ASSERT_TRUE(a.ok() && b.ok());
  EXPECT_TRUE(a->excluded_frames.empty());
  EXPECT_TRUE(b->excluded_frames.empty());
  EXPECT_TRUE((still.valid == moving.valid).all());
  double worst = 0;
  for (int f = 0; f < 500; ++f)
    for (int m = 0; m < 10; ++m)
      if (still.valid(m, f))
        worst = std::max(
            worst, (still.positions.block<3, 1>(3 * m, f) - moving.positions.block<3, 1>(3 * m, f))
                       .cwiseAbs()
                       .maxCoeff());
  EXPECT_LT(worst, 1e-9);
  EXPECT_TRUE(std::isnan(moving.positions(3 * 5, 0)));  // missing samples stay missing
  EXPECT_TRUE(still.Validate().ok());
  EXPECT_TRUE(moving.Validate().ok());
  // Stable markers land on the reference up to their jitter (0.2 mm per coordinate).
  EXPECT_NEAR(a->residual_rms_mm, b->residual_rms_mm, 1e-9);
  EXPECT_GT(a->residual_rms_mm, 0.1);
  EXPECT_LT(a->residual_rms_mm, 0.4);
}

TEST(Stabilize, DefaultReferenceGivesTheSameEvaluation) {
  // Rigid stable markers: the default references of the still and the moving corpus differ
  // only by one rigid motion, which PCA does not see. Face markers carry noise so that the
  // data have full rank outside the directions stabilisation fixes.
  std::mt19937_64 rng(12);
  std::vector<Speaker> still = {{"a", {face_take(rng, 300, 0.0, 0.3)}},
                                {"b", {face_take(rng, 250, 0.0, 0.3)}}};
  // Speaker b gets its own extra deformation so the speakers differ.
  still[1].takes[0].positions.row(3 * 7) *= 1.01;
  std::vector<Speaker> moving = still;
  for (Speaker& s : moving) s.takes[0] = with_head_motion(s.takes[0], rng);

  StabilizeSettings s1{kStable, {}}, s2{kStable, {}};
  auto r1 = stabilize_speakers(still, s1);
  auto r2 = stabilize_speakers(moving, s2);
  ASSERT_TRUE(r1.ok() && r2.ok());
  ASSERT_EQ(r1->size(), 2u);
  EXPECT_EQ(s1.reference.cols(), 4);  // filled in for the caller to record
  auto e1 = pca_evaluation(still);
  auto e2 = pca_evaluation(moving);
  ASSERT_TRUE(e1.ok() && e2.ok()) << e1.status().message() << e2.status().message();
  ASSERT_EQ(e1->rmse.size(), e2->rmse.size());
  ASSERT_EQ(e1->rmse.size(), 6u * 30u);
  // The stable markers are constant after stabilisation (12 of the 30 dimensions carry no
  // variance), so RMSE(k) for k >= 18 is 0 up to the rounding floor of the scatter formula,
  // about sqrt(eps) x (data spread) ~ 1e-8 mm: there only "both below 1e-6" is asserted.
  int compared = 0;
  for (size_t i = 0; i < e1->rmse.size(); ++i) {
    if (e1->rmse[i].k >= 18) {
      EXPECT_LT(e1->rmse[i].rmse_mm, 1e-6);
      EXPECT_LT(e2->rmse[i].rmse_mm, 1e-6);
      continue;
    }
    EXPECT_NEAR(e1->rmse[i].rmse_mm, e2->rmse[i].rmse_mm, 1e-9)
        << e1->rmse[i].label << " k=" << e1->rmse[i].k;
    EXPECT_GT(e1->rmse[i].rmse_mm, 1e-3);
    ++compared;
  }
  EXPECT_EQ(compared, 6 * 17);
  for (size_t i = 0; i < e1->per_marker.size(); ++i)
    EXPECT_NEAR(e1->per_marker[i].rmse_mm, e2->per_marker[i].rmse_mm, 1e-9)
        << e1->per_marker[i].marker;
}

TEST(Stabilize, FramesWithFewerThanThreeStableMarkersAreExcluded) {
  std::mt19937_64 rng(13);
  MarkerTake take = face_take(rng, 20, 0.0);
  set_missing(take, 0, 5);
  set_missing(take, 2, 5);  // 2 stable markers left
  set_missing(take, 3, 6);  // 3 left: stabilised
  for (int m = 0; m < 4; ++m) set_missing(take, m, 9);
  auto ref = stable_reference(take, kStable);
  ASSERT_TRUE(ref.ok());
  auto report = stabilize(take, kStable, *ref);
  ASSERT_TRUE(report.ok());
  EXPECT_EQ(report->frames, 20);
  EXPECT_EQ(report->excluded_frames, (std::vector<int>{5, 9}));
  for (int m = 0; m < 10; ++m) {
    EXPECT_EQ(take.valid(m, 5), 0);
    EXPECT_TRUE(std::isnan(take.positions(3 * m + 2, 9)));
  }
  EXPECT_EQ(take.valid(4, 6), 1);
  EXPECT_LT(report->residual_max_mm, 1e-9);
  EXPECT_TRUE(take.Validate().ok());
}

TEST(Stabilize, Errors) {
  std::mt19937_64 rng(14);
  MarkerTake take = face_take(rng, 5, 0.0);
  auto unknown = stable_reference(take, {"S0", "S1", "Nose"});
  ASSERT_FALSE(unknown.ok());
  EXPECT_NE(unknown.status().message().find("'Nose'"), std::string::npos);
  EXPECT_FALSE(stable_reference(take, {"S0", "S1"}).ok());
  EXPECT_FALSE(stable_reference(take, {"S0", "S1", "S1"}).ok());
  auto ref = stable_reference(take, kStable);
  ASSERT_TRUE(ref.ok());
  EXPECT_FALSE(stabilize(take, {"S0", "S1", "S2"}, *ref).ok());  // 4 reference points for 3
}

}  // namespace
}  // namespace rigcast
