// Target semantics: on the bundled Rocketbox character (52 ARKit shapes and 15 visemes) the
// visemes are held as compounds and the named pairs found; antagonist resolution keeps the net
// motion of an exactly opposed pair.
#include "rigcast/retarget/target_semantics.h"

#include <gtest/gtest.h>

#include "rigcast/retarget/correspondence_map.h"
#include "rigcast/retarget/surface_points.h"
#include "rigcast/rig/arkit_names.h"
#include "rigcast/rig/character_io.h"

namespace rigcast {
namespace {

TEST(TargetSemantics, RocketboxVisemesAreCompoundsOfItsArkitBase) {
  const std::string s = std::string(RIGCAST_SOURCE_DIR) + "/samples/characters/";
  auto c = load_character(s + "rocketbox_male_08.glb");
  ASSERT_TRUE(c.ok());
  auto map = load_correspondence_map(s + "rocketbox_male_08.map.json");
  ASSERT_TRUE(map.ok());
  auto mi = map_mesh_index(*c, *map);
  ASSERT_TRUE(mi.ok());
  const CharacterMesh& mesh = c->meshes[*mi];
  const Eigen::MatrixXd d = surface_deltas(mesh, *map);
  std::vector<int> moving;
  for (int k = 0; k < d.cols(); ++k)
    if (d.col(k).norm() > 1e-9) moving.push_back(k);
  const TargetSemantics sem = target_semantics(mesh, d, moving, true);
  EXPECT_TRUE(sem.arkit_base);
  // Held: the visemes, and the ARKit shapes markers cannot see (eye looks, tongue).
  int visemes = 0, unseen = 0;
  for (int k : sem.compounds) {
    const std::string& n = mesh.targets[k].name;
    const std::string a = arkit_name(sem.arkit[k]);
    visemes += n.rfind("AA_VI_", 0) == 0 && sem.arkit[k] < 0;
    unseen += a.rfind("eyeLook", 0) == 0 || a == "tongueOut";
  }
  EXPECT_EQ(visemes + unseen, static_cast<int>(sem.compounds.size()));
  EXPECT_GE(visemes, 14);  // of 15: a viseme that moves no marker is not solved at all
  EXPECT_GE(unseen, 1);
  bool jaw = false, mouth = false;
  for (const Antagonist& p : sem.antagonists) {
    const std::string a = arkit_name(sem.arkit[p.a]), b = arkit_name(sem.arkit[p.b]);
    jaw = jaw || (p.named && a == "jawLeft" && b == "jawRight");
    mouth = mouth || (p.named && a == "mouthLeft" && b == "mouthRight");
    // jawOpen with mouthClose is ARKit's own combination, never an antagonist.
    EXPECT_FALSE((a == "jawOpen" && b == "mouthClose") || (a == "mouthClose" && b == "jawOpen"));
  }
  EXPECT_TRUE(jaw);
  EXPECT_TRUE(mouth);
  // Without holding, nothing is a compound.
  EXPECT_TRUE(target_semantics(mesh, d, moving, false).compounds.empty());
}

TEST(TargetSemantics, ResolvedAntagonistsKeepTheNetMotion) {
  // Two targets, b = -0.5 a at the markers.
  Eigen::MatrixXd d(3, 2);
  d << 2, -1, 0, 0, 0, 0;
  Antagonist p;
  p.a = 0, p.b = 1;
  p.b_in_a = 0.5, p.a_in_b = 2;
  Eigen::MatrixXd w(2, 3);
  w << 0.8, 0.1, 0.3,  //
      0.4, 0.0, 0.9;
  const Eigen::MatrixXd before = d * w;
  resolve_antagonists({p}, w);
  EXPECT_DOUBLE_EQ(w(0, 0), 0.6);  // 0.8 - 0.5 x 0.4
  EXPECT_EQ(w(1, 0), 0.0);
  EXPECT_EQ(w(0, 1), 0.1);  // only one on: untouched
  EXPECT_EQ(w(0, 2), 0.0);  // b is larger: a goes, b gives up 2 x 0.3 (not below 0)
  EXPECT_DOUBLE_EQ(w(1, 2), 0.3);
  const Eigen::MatrixXd after = d * w;
  EXPECT_NEAR((after.col(0) - before.col(0)).norm(), 0, 1e-12);
  EXPECT_NEAR((after.col(2) - before.col(2)).norm(), 0, 1e-12);
}

}  // namespace
}  // namespace rigcast

namespace rigcast {
namespace {

TEST(Nnls, RecoversNonNegativeCoefficientsAndMeetsKkt) {
  Eigen::MatrixXd a = Eigen::MatrixXd::Random(30, 8);
  Eigen::VectorXd x_true(8);
  x_true << 0.5, 0, 1.2, 0, 0, 0.3, 0, 2.0;
  const Eigen::VectorXd x = nnls(a, a * x_true);
  EXPECT_LT((x - x_true).cwiseAbs().maxCoeff(), 1e-9);
  // A right-hand side that wants negative coefficients: the KKT conditions hold.
  const Eigen::VectorXd b = a * Eigen::VectorXd::LinSpaced(8, -1, 1);
  const Eigen::VectorXd y = nnls(a, b);
  const Eigen::VectorXd g = a.transpose() * (b - a * y);
  for (int i = 0; i < 8; ++i) {
    EXPECT_GE(y[i], 0);
    if (y[i] > 0)
      EXPECT_NEAR(g[i], 0, 1e-9);
    else
      EXPECT_LE(g[i], 1e-9);
  }
}

TEST(TargetSemantics, CompoundsOfARigWithoutArkitNames) {
  // Four base shapes, a "viseme" made of two of them (plus 3% noise), a bigger copy of one.
  CharacterMesh mesh;
  for (const char* n : {"a", "b", "c", "d", "viseme", "big_c"}) mesh.targets.push_back({n, {}});
  Eigen::MatrixXd d = Eigen::MatrixXd::Random(60, 6);
  d.col(4) = 0.7 * d.col(0) + 0.6 * d.col(1) + 0.03 * Eigen::VectorXd::Random(60);
  d.col(5) = 1.5 * d.col(2);
  const TargetSemantics sem = target_semantics(mesh, d, {0, 1, 2, 3, 4, 5}, true);
  EXPECT_FALSE(sem.arkit_base);
  EXPECT_EQ(sem.compounds, (std::vector<int>{4, 5}));
  EXPECT_TRUE(target_semantics(mesh, d, {0, 1, 2, 3, 4, 5}, false).compounds.empty());
}

}  // namespace
}  // namespace rigcast
