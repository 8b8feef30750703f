// The stable-marker choice: on a made-up take with a rigid group and moving markers, and on the
// bundled AnimFace speech take, whose forehead markers are the rigid ones and whose nose bridge
// widens them into a set that fixes the head's nod.
#include "rigcast/take/stable_markers.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>

#include "rigcast/take/stabilize.h"
#include "rigcast/take/take_io.h"
#include "test_util.h"

namespace rigcast {
namespace {

TEST(StableMarkers, TheRigidGroupIsChosenWhateverTheHeadDoes) {
  // Four markers fixed on a rotating, moving head; two that also slide (a brow, a lip).
  const std::vector<std::string> names = {"a", "brow", "b", "c", "lip", "d"};
  const std::vector<Eigen::Vector3d> rest = {{0, 90, 10},  {30, 60, 20}, {40, 80, 0},
                                             {-40, 80, 0}, {0, 0, 30},   {0, 50, 40}};
  MarkerTake take = make_empty_take(names, 200);
  for (int t = 0; t < 200; ++t) {
    const Eigen::Matrix3d r =
        Eigen::AngleAxisd(0.3 * std::sin(0.05 * t), Eigen::Vector3d(0.2, 1, 0.1).normalized())
            .toRotationMatrix();
    const Eigen::Vector3d shift(5 * std::sin(0.03 * t), 2 * t / 200.0, 0);
    for (size_t i = 0; i < names.size(); ++i) {
      Eigen::Vector3d p = rest[i];
      if (names[i] == "brow") p.y() += 4 * std::sin(0.2 * t);
      if (names[i] == "lip") p.y() -= 8 * std::abs(std::sin(0.1 * t));
      take.positions.block<3, 1>(3 * i, t) = r * p + shift;
    }
  }
  take.positions(3 * 5, 17) = NAN;  // a gap does not count against d
  update_validity(take);
  auto c = stable_markers(take, names);
  ASSERT_TRUE(c.ok()) << c.status().message();
  EXPECT_EQ(c->markers, (std::vector<std::string>{"a", "b", "c", "d"}));
  for (double d : c->distance_change_mm) EXPECT_LT(d, 1e-9);
  // Too few candidates, or one the take lacks, are refused.
  EXPECT_FALSE(stable_markers(take, {"a", "b"}).ok());
  EXPECT_FALSE(stable_markers(take, {"a", "b", "x"}).ok());
}

TEST(StableMarkers, TheSpeechTakesForeheadAndNoseBridgeFixTheHead) {
  auto take = read_take(std::string(RIGCAST_SOURCE_DIR) + "/samples/animface_cheeks.c3d");
  ASSERT_TRUE(take.ok()) << take.status().message();
  // The upper face's markers map init would offer (forehead, brow centre, nose bridge).
  auto c = stable_markers(*take, {"ForeHead_M", "ForeHead_L", "ForeHead_R", "NoseTop"});
  ASSERT_TRUE(c.ok()) << c.status().message();
  ASSERT_GE(c->markers.size(), 3u);
  for (const auto& m : c->markers) EXPECT_TRUE(m.rfind("ForeHead", 0) == 0 || m == "NoseTop") << m;
  auto ref = stable_reference(*take, c->markers);
  ASSERT_TRUE(ref.ok());
  // The forehead row alone is thin (17 mm deep for 64 mm wide), so the nose bridge joins it.
  EXPECT_EQ(c->markers,
            (std::vector<std::string>{"ForeHead_M", "ForeHead_L", "ForeHead_R", "NoseTop"}));
  auto report = stabilize(*take, c->markers, *ref);
  ASSERT_TRUE(report.ok()) << report.status().message();
  EXPECT_LT(report->residual_rms_mm, 1.0);
  // What the nose bridge buys: the nose tip, which no set here uses, moves less about its mean
  // once stabilised (2.4 mm) than with the forehead row alone (3.3 mm), whose poorly fixed nod
  // swings it; on the eyebrows take the row alone makes it 9.8 mm, more than unstabilised.
  auto tip_motion = [&](const std::vector<std::string>& set) {
    MarkerTake t = *read_take(std::string(RIGCAST_SOURCE_DIR) + "/samples/animface_cheeks.c3d");
    auto r = stable_reference(t, set);
    EXPECT_TRUE(r.ok());
    EXPECT_TRUE(stabilize(t, set, *r).ok());
    const int m =
        static_cast<int>(std::find(t.names.begin(), t.names.end(), "NoseHead") - t.names.begin());
    Eigen::Vector3d mean = Eigen::Vector3d::Zero();
    int n = 0;
    for (int f = 0; f < t.frame_count(); ++f)
      if (t.valid(m, f)) mean += t.positions.block<3, 1>(3 * m, f), ++n;
    mean /= n;
    double sq = 0;
    for (int f = 0; f < t.frame_count(); ++f)
      if (t.valid(m, f)) sq += (t.positions.block<3, 1>(3 * m, f) - mean).squaredNorm();
    return std::sqrt(sq / n);
  };
  const double chosen = tip_motion(c->markers);
  const double row = tip_motion({"ForeHead_M", "ForeHead_L", "ForeHead_R"});
  EXPECT_LT(chosen, 2.6);
  EXPECT_GT(row, 3.0);
}

}  // namespace
}  // namespace rigcast
