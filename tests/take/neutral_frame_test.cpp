// The most neutral frame: on a take built to have one (rest pose with the least noise, under head
// motion and an expression held in 30% of the frames, frame 0 among them) it is found; a marker
// lost for good does not rule out every frame; too few markers is an error naming the file.
#include "rigcast/take/neutral_frame.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <random>

#include "test_util.h"

namespace rigcast {
namespace {

MarkerTake built_take(int frames, int rest) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(-1, 1);
  std::normal_distribution<double> g(0, 1);
  const int markers = 12;
  std::vector<std::string> names;
  for (int m = 0; m < markers; ++m) names.push_back("M" + std::to_string(m));
  MarkerTake take = make_empty_take(names, frames);
  Eigen::Matrix3Xd neutral(3, markers), smile = Eigen::Matrix3Xd::Zero(3, markers);
  for (int m = 0; m < markers; ++m) neutral.col(m) << 60 * u(rng), 80 * u(rng), 30 * u(rng);
  for (int m = 0; m < 4; ++m) smile.col(m) << 3, 5, -1;  // mm
  for (int f = 0; f < frames; ++f) {
    const double held = (f % 10 < 3) ? 1.0 : 0.0;  // frames 0-2, 10-12, ...: the expression
    const double noise = f == rest ? 0.02 : 0.3;
    Eigen::Matrix3Xd p = neutral + held * smile;
    for (int m = 0; m < markers; ++m) p.col(m) += noise * Eigen::Vector3d(g(rng), g(rng), g(rng));
    const Eigen::Matrix3d r =
        Eigen::AngleAxisd(0.17 * u(rng), Eigen::Vector3d(u(rng), u(rng), u(rng)).normalized())
            .toRotationMatrix();
    const Eigen::Vector3d t(20 * u(rng), 20 * u(rng), 20 * u(rng));
    p = (r * p).colwise() + t;
    for (int m = 0; m < markers; ++m) take.positions.block<3, 1>(3 * m, f) = p.col(m);
  }
  take.valid.setOnes();
  return take;
}

TEST(NeutralFrame, TheRestPoseNearestTheMedianIsFoundUnderHeadMotion) {
  MarkerTake take = built_take(200, 137);
  auto n = neutral_frame(take, "built.c3d");
  ASSERT_TRUE(n.ok()) << n.status().message();
  EXPECT_EQ(n->frame, 137);
  // The median itself is off by the noise and by the 30% expression frames pulling it (about
  // 0.2 mm here).
  EXPECT_LT(n->distance_mm, 0.3);
  // Frame 0 holds the expression: 4 of 12 markers 5.9 mm off, 2.8 mm RMS over all after the
  // best translation, a little less after the best rotation too.
  EXPECT_GT(n->asked_distance_mm, 2.0);
  EXPECT_LT(n->asked_distance_mm, 2.8);
}

TEST(NeutralFrame, AMarkerLostForGoodOrAGapDoesNotGetInTheWay) {
  MarkerTake take = built_take(200, 137);
  take.valid.row(5).setZero();  // never seen
  take.valid.row(5).segment(0, 30).setOnes();
  auto n = neutral_frame(take, "built.c3d");
  ASSERT_TRUE(n.ok()) << n.status().message();
  EXPECT_EQ(n->frame, 137);
  take.valid(2, 137) = false;  // a gap in a marker seen elsewhere: that frame cannot be judged
  n = neutral_frame(take, "built.c3d");
  ASSERT_TRUE(n.ok());
  EXPECT_NE(n->frame, 137);
  EXPECT_EQ(n->frame % 10 < 3, false);  // still a rest frame
}

TEST(NeutralFrame, TooFewMarkersIsNamed) {
  MarkerTake take = built_take(20, 3);
  take.valid.bottomRows(10).setZero();
  auto n = neutral_frame(take, "built.c3d");
  ASSERT_FALSE(n.ok());
  EXPECT_NE(n.status().message().find("built.c3d: "), std::string::npos) << n.status().message();
  EXPECT_NE(n.status().message().find("option 'frame'"), std::string::npos);
}

}  // namespace
}  // namespace rigcast
