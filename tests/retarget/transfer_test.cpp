// The ground truth of bench_transfer on a small scale: speech-like ARKit curves drive virtual
// markers on one rig and are solved back on it and on another (tests/transfer_eval.h).
#include <gtest/gtest.h>

#include "test_util.h"
#include "transfer_eval.h"

namespace rigcast {
namespace {

const transfer::Rig kRocketbox = {
    "rocketbox_male",
    std::string(RIGCAST_SOURCE_DIR) + "/samples/characters/rocketbox_male_08.glb",
    3423,
    3441,
    3874,
    3406,
    3418};

TEST(Transfer, SelfRetargetRecoversTheWeights) {
  test::TempDir dir;
  const Eigen::MatrixXd truth = transfer::speech_curves(900, 60, 3);
  transfer::Case c{kRocketbox, kRocketbox,
                   std::string(RIGCAST_SOURCE_DIR) + "/samples/animface_cheeks.c3d", dir.file("t")};
  auto s = transfer::run(c, truth, 60);
  ASSERT_TRUE(s.ok()) << s.status().message();
  EXPECT_GE(s->shapes, 30);
  EXPECT_GE(s->mean_r, 0.97);
  EXPECT_GE(s->jaw_r, 0.99);
  EXPECT_LE(s->mae, 0.01);
  EXPECT_LE(s->antagonists, 0.05);
  EXPECT_EQ(s->compound_share, 0.0);  // the visemes are held
  EXPECT_LT(s->fit_rmse_mm, 0.5);
}

TEST(TransferConformance, IctCurvesOntoRocketbox) {
  RIGCAST_REQUIRE_SHARED_DATA();
  test::TempDir dir;
  const Eigen::MatrixXd truth = transfer::speech_curves(900, 60, 3);
  const transfer::Rig ict = {"ict", shared + "/rigs/ict-facekit-full", 975, 968, 6331, 5826, 4841};
  transfer::Case c{ict, kRocketbox,
                   std::string(RIGCAST_SOURCE_DIR) + "/samples/animface_cheeks.c3d", dir.file("t")};
  auto s = transfer::run(c, truth, 60);
  ASSERT_TRUE(s.ok()) << s.status().message();
  // Measured at 3,000 frames: r 0.76, jawOpen r 0.95 (it was 0.63 and 0.00 with visemes and
  // antagonists free).
  EXPECT_GE(s->mean_r, 0.65);
  EXPECT_GE(s->jaw_r, 0.9);
  EXPECT_LE(s->antagonists, 0.05);
  EXPECT_EQ(s->compound_share, 0.0);
  // Calibrated on a range-of-motion take (range_mode 2), weight 1 is the actor's extreme on
  // Rocketbox too, whose shapes move the markers about a third as far as ICT's: fewer weights
  // pinned at the bound and a smaller error (3,000 frames: 3.4 -> 0.3 a frame, MAE 0.15 ->
  // 0.07).
  c.calibrate = true;
  auto a = transfer::run(c, truth, 60);
  ASSERT_TRUE(a.ok()) << a.status().message();
  EXPECT_LT(a->at_bound_mean, 0.5 * s->at_bound_mean);
  EXPECT_LT(a->mae, 0.7 * s->mae);
  EXPECT_GE(a->jaw_r, 0.9);
}

TEST(Transfer, CalibratedSelfRetargetStaysExact) {
  test::TempDir dir;
  const Eigen::MatrixXd truth = transfer::speech_curves(900, 60, 5);
  transfer::Case c{kRocketbox, kRocketbox,
                   std::string(RIGCAST_SOURCE_DIR) + "/samples/animface_cheeks.c3d", dir.file("t"),
                   true};
  auto s = transfer::run(c, truth, 60);
  ASSERT_TRUE(s.ok()) << s.status().message();
  EXPECT_GE(s->mean_r, 0.97);
  EXPECT_LE(s->mae, 0.01);
}

}  // namespace
}  // namespace rigcast
