// The ground truth of bench_transfer on a small scale: speech-like ARKit curves drive virtual
// markers on one rig and are solved back on it and on another (tests/transfer_eval.h).
#include <gtest/gtest.h>

#include "rigcast/take/take_io.h"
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
  // Measured at 3,000 frames: r 0.77, jawOpen r 0.96, 0.7 weights pinned a frame (with
  // visemes and antagonists free it was r 0.63, jawOpen 0.00, 4.5 pinned).
  EXPECT_GE(s->mean_r, 0.65);
  EXPECT_GE(s->jaw_r, 0.95);
  EXPECT_LE(s->antagonists, 0.05);
  EXPECT_EQ(s->compound_share, 0.0);
  EXPECT_LE(s->at_bound_mean, 1.0);
  // Without range alignment Rocketbox's shapes, which move the markers about a third as far as
  // ICT's, pin at 1 (2.6 a frame at 3,000 frames) and the error is larger (MAE 0.14 vs 0.09).
  c.range_mode = 0;
  auto a = transfer::run(c, truth, 60);
  ASSERT_TRUE(a.ok()) << a.status().message();
  EXPECT_GT(a->at_bound_mean, 2 * s->at_bound_mean);
  EXPECT_GT(a->mae, 1.2 * s->mae);
}

TEST(Transfer, CalibratedSelfRetargetStaysExact) {
  test::TempDir dir;
  const Eigen::MatrixXd truth = transfer::speech_curves(900, 60, 5);
  transfer::Case c{kRocketbox, kRocketbox,
                   std::string(RIGCAST_SOURCE_DIR) + "/samples/animface_cheeks.c3d", dir.file("t"),
                   true};
  auto s = transfer::run(c, truth, 60);
  ASSERT_TRUE(s.ok()) << s.status().message();
  // Measured 0.954 and 0.004: the ridge map init writes (l2 1e-2) shrinks the calibration's
  // weights a little, and with them the scales (0.997 at l2 1e-3).
  EXPECT_GE(s->mean_r, 0.94);
  EXPECT_LE(s->mae, 0.01);
}

}  // namespace
}  // namespace rigcast

namespace rigcast {
namespace {

// The report's weight statistics, counted again from the written weights of a real take.
TEST(WeightStatistics, ReportCountsWhatTheClipHolds) {
  const std::string s = std::string(RIGCAST_SOURCE_DIR) + "/samples/";
  auto map = load_correspondence_map(s + "characters/rocketbox_male_08.map.json");
  auto ch = load_character(s + "characters/rocketbox_male_08.glb");
  ASSERT_TRUE(map.ok() && ch.ok());
  map->solver.set_number("antagonists", 0);  // so that co-activation can show
  auto rig = retarget_rig(std::make_shared<const Character>(std::move(*ch)), *map, "");
  ASSERT_TRUE(rig.ok()) << rig.status().message();
  auto take = read_take(s + "animface_cheeks.c3d");
  ASSERT_TRUE(take.ok());
  AnimationClip clip;
  ClipReport rep;
  ASSERT_TRUE(retarget_clip(*rig, *take, "cheeks", clip, rep).ok());
  const Eigen::MatrixXd w = transfer::clip_weights(*rig, clip);
  const CharacterMesh& mesh = rig->character->meshes[rig->binding.mesh];
  double active = 0, bound = 0, both = 0, other = 0, total = 0;
  int most = 0;
  auto row = [&](const char* name) {
    for (size_t k = 0; k < mesh.targets.size(); ++k)
      if (mesh.targets[k].name == name) return static_cast<int>(k);
    return -1;
  };
  const int jl = row("AK_24_JawLeft"), jr = row("AK_26_JawRight");
  for (Eigen::Index f = 0; f < w.cols(); ++f) {
    int at = 0;
    for (Eigen::Index k = 0; k < w.rows(); ++k) {
      active += w(k, f) > 0.05;
      at += w(k, f) >= 0.99;
      total += w(k, f);
      if (mesh.targets[k].name.rfind("AK_", 0) != 0) other += w(k, f);
    }
    bound += at;
    most = std::max(most, at);
    both = std::max(both, std::min(w(jl, f), w(jr, f)));
  }
  EXPECT_NEAR(rep.active_per_frame, active / w.cols(), 1e-12);
  EXPECT_NEAR(rep.at_bound_per_frame, bound / w.cols(), 1e-12);
  EXPECT_EQ(rep.at_bound_max, most);
  EXPECT_GE(rep.antagonists, both);  // every pair counts, jawLeft/Right among them
  EXPECT_NEAR(rep.compound_share, other / total, 1e-12);
  EXPECT_EQ(rep.compound_share, 0.0);      // visemes held
  EXPECT_GT(rep.at_bound_per_frame, 1.0);  // what the README says: 1.6 a frame
}

}  // namespace
}  // namespace rigcast

namespace rigcast {
namespace {

// Semantic transfer onto the character itself is the direct solve's ARKit weights, the
// visemes at 0; multipliers and offsets apply by ARKit name and clamp to [0, 1].
TEST(SemanticTransfer, CopyByNameFromAReference) {
  test::TempDir dir;
  const std::string s = std::string(RIGCAST_SOURCE_DIR) + "/samples/";
  const std::string glb = s + "characters/rocketbox_male_08.glb";
  auto map = load_correspondence_map(s + "characters/rocketbox_male_08.map.json");
  ASSERT_TRUE(map.ok());
  map->neutral_take = s + "animface_cheeks.c3d";
  ASSERT_TRUE(save_correspondence_map(*map, dir.file("direct.map.json")).ok());
  CorrespondenceMap copy = *map;
  copy.reference.character = glb;
  copy.reference.map = dir.file("direct.map.json");
  copy.reference.multipliers = {{"jawOpen", 0.5}};
  copy.reference.offsets = {{"mouthClose", 2.0}};
  ASSERT_TRUE(save_correspondence_map(copy, dir.file("copy.map.json")).ok());
  auto direct = retarget_rig(glb, "", dir.file("direct.map.json"), "");
  auto copied = retarget_rig(glb, "", dir.file("copy.map.json"), "");
  ASSERT_TRUE(direct.ok()) << direct.status().message();
  ASSERT_TRUE(copied.ok()) << copied.status().message();
  EXPECT_EQ(copied->solver_type(), "reference");
  auto take = read_take(s + "animface_cheeks.c3d");
  ASSERT_TRUE(take.ok());
  AnimationClip a, b;
  ClipReport ra, rb;
  ASSERT_TRUE(retarget_clip(*direct, *take, "cheeks", a, ra).ok());
  ASSERT_TRUE(retarget_clip(*copied, *take, "cheeks", b, rb).ok());
  const Eigen::MatrixXd wa = transfer::clip_weights(*direct, a);
  const Eigen::MatrixXd wb = transfer::clip_weights(*copied, b);
  const CharacterMesh& mesh = direct->character->meshes[direct->binding.mesh];
  for (size_t k = 0; k < mesh.targets.size(); ++k) {
    const std::string& n = mesh.targets[k].name;
    const double diff = (wb.row(k) - wa.row(k)).cwiseAbs().maxCoeff();
    if (n == "AK_25_JawOpen")
      EXPECT_NEAR((wb.row(k) - 0.5 * wa.row(k)).cwiseAbs().maxCoeff(), 0, 1e-12);
    else if (n == "AK_27_MouthClose")
      EXPECT_EQ(wb.row(k).minCoeff(), 1.0);  // + 2, clamped
    else if (n.rfind("AK_", 0) == 0)
      EXPECT_LT(diff, 1e-12) << n;
    else
      EXPECT_EQ(wb.row(k).cwiseAbs().maxCoeff(), 0.0) << n;
  }
  // The map round trip keeps the reference; names must be ARKit's.
  auto back = load_correspondence_map(dir.file("copy.map.json"));
  ASSERT_TRUE(back.ok());
  EXPECT_EQ(back->reference.map, dir.file("direct.map.json"));
  EXPECT_EQ(back->reference.multipliers.at("jawOpen"), 0.5);
  nlohmann::json j = correspondence_map_json(*back);
  j["reference"]["multipliers"] = {{"AA_VI_10_aa", 1.0}};
  auto bad = parse_correspondence_map(j.dump(), "m.json");
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.status().message().find("m.json: reference.multipliers.AA_VI_10_aa: expected an "
                                        "ARKit shape name"),
            std::string::npos)
      << bad.status().message();
}

}  // namespace
}  // namespace rigcast
