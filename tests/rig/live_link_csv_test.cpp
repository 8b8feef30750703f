#include "rigcast/rig/live_link_csv.h"

#include <gtest/gtest.h>

#include <fstream>
#include <random>
#include <sstream>

#include "rigcast/rig/arkit_names.h"
#include "test_util.h"

namespace rigcast {
namespace {

ArkitCurves random_curves(int frames, double rate, double start, uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(0, 1);
  ArkitCurves c;
  c.rate_hz = rate;
  c.start_seconds = start;
  c.weights.resize(kArkitShapes, frames);
  c.head.resize(3, frames);
  c.eyes.resize(6, frames);
  for (Eigen::Index i = 0; i < c.weights.size(); ++i) c.weights.data()[i] = u(rng);
  for (Eigen::Index i = 0; i < c.head.size(); ++i) c.head.data()[i] = u(rng) - 0.5;
  for (Eigen::Index i = 0; i < c.eyes.size(); ++i) c.eyes.data()[i] = u(rng) - 0.5;
  return c;
}

std::vector<std::string> lines_of(const std::string& path) {
  std::ifstream f(path);
  std::vector<std::string> out;
  for (std::string l; std::getline(f, l);) out.push_back(l);
  return out;
}

void write_lines(const std::string& path, const std::vector<std::string>& lines) {
  std::ofstream f(path);
  for (const auto& l : lines) f << l << "\n";
}

TEST(LiveLinkCsv, WritesTheLayoutAndReadsItBack) {
  test::TempDir dir;
  const ArkitCurves c = random_curves(150, 60, 1.0 / 60, 7);  // a take's frame 1 at 60 Hz
  ASSERT_TRUE(write_live_link_csv(c, dir.file("a.csv")).ok());
  const auto lines = lines_of(dir.file("a.csv"));
  ASSERT_EQ(lines.size(), 151u);
  std::string header;
  for (const auto& n : live_link_columns()) header += (header.empty() ? "" : ",") + n;
  EXPECT_EQ(lines[0], header);
  EXPECT_EQ(live_link_columns().size(), 63u);
  EXPECT_EQ(lines[0].substr(0, 47), "Timecode,BlendShapeCount,EyeBlinkLeft,EyeLookDo");
  EXPECT_EQ(lines[1].substr(0, 19), "00:00:00:01.000,61,");
  EXPECT_EQ(lines[60].substr(0, 16), "00:00:01:00.000,");  // frame 60 = one second
  EXPECT_EQ(lines[150].substr(0, 16), "00:00:02:30.000,");
  auto back = read_live_link_csv(dir.file("a.csv"));
  ASSERT_TRUE(back.ok()) << back.status().message();
  EXPECT_EQ(back->rate_hz, 60);  // from the frame field's cycle
  EXPECT_NEAR(back->start_seconds, 1.0 / 60, 1e-12);
  ASSERT_EQ(back->weights.cols(), 150);
  EXPECT_LT((back->weights - c.weights).cwiseAbs().maxCoeff(), 5e-7);
  EXPECT_LT((back->head - c.head).cwiseAbs().maxCoeff(), 5e-7);
  EXPECT_LT((back->eyes - c.eyes).cwiseAbs().maxCoeff(), 5e-7);
  // Column order is Live Link's, not ARKit's: JawOpen is the 20th column.
  std::stringstream row(lines[1]);
  std::string cell;
  for (int i = 0; i < 20; ++i) std::getline(row, cell, ',');
  const int jaw = arkit_match("jawOpen").index;
  EXPECT_NEAR(std::stod(cell), c.weights(jaw, 0), 5e-7);
}

TEST(LiveLinkCsv, DroppedAndRepeatedPhoneFramesKeepTheirTimes) {
  test::TempDir dir;
  const ArkitCurves c = random_curves(120, 60, 0, 3);
  ASSERT_TRUE(write_live_link_csv(c, dir.file("a.csv")).ok());
  auto lines = lines_of(dir.file("a.csv"));
  lines.erase(lines.begin() + 11);              // frame 10 dropped
  lines.insert(lines.begin() + 30, lines[30]);  // frame 30 (now row 29) twice
  write_lines(dir.file("b.csv"), lines);
  auto back = read_live_link_csv(dir.file("b.csv"));
  ASSERT_TRUE(back.ok()) << back.status().message();
  ASSERT_EQ(back->weights.cols(), 120);
  EXPECT_NEAR(back->weights(0, 10), 0.5 * (c.weights(0, 9) + c.weights(0, 11)), 1e-6);
  EXPECT_LT((back->weights.rightCols(100) - c.weights.rightCols(100)).cwiseAbs().maxCoeff(), 5e-7);
}

TEST(LiveLinkCsv, ABadHeaderOrRowIsNamed) {
  test::TempDir dir;
  ASSERT_TRUE(write_live_link_csv(random_curves(80, 60, 0, 1), dir.file("a.csv")).ok());
  auto lines = lines_of(dir.file("a.csv"));
  auto expect = [&](std::vector<std::string> l, const std::string& what) {
    write_lines(dir.file("b.csv"), l);
    auto r = read_live_link_csv(dir.file("b.csv"));
    ASSERT_FALSE(r.ok()) << what;
    EXPECT_NE(r.status().message().find(what), std::string::npos) << r.status().message();
  };
  auto l = lines;
  l[0].replace(l[0].find("JawOpen"), 7, "JawOpn");
  expect(
      l,
      "b.csv: line 1: column 20: expected 'JawOpen' (the Live Link Face layout), found 'JawOpn'");
  l = lines;
  l[0] = "frame,time,A_x,A_y,A_z";
  expect(l, "column 1: expected 'Timecode'");
  l = lines;
  l[5].replace(0, 15, "00:00:00:04x000");
  expect(l, "b.csv: line 6: Timecode: expected HH:MM:SS:FF(.fff), found '00:00:00:04x000'");
  l = lines;
  l[7].replace(l[7].rfind(','), std::string::npos, ",oops");
  expect(l, "b.csv: line 8: RightEyeRoll: expected a number, found 'oops'");
  l = lines;
  l.resize(30);  // half a second: the rate cannot be read off
  expect(l, "the frames span less than a second, so the rate is unknown (give option 'rate')");
  write_lines(dir.file("c.csv"), l);
  auto given = read_live_link_csv(dir.file("c.csv"), 60);
  ASSERT_TRUE(given.ok()) << given.status().message();
  EXPECT_EQ(given->weights.cols(), 29);
}

// A mesh with ARKit targets spelt as vendors do, a split shape and a viseme.
Character arkit_character() {
  Character c;
  c.file = "face.glb";
  CharacterMesh m;
  m.name = "Head";
  m.neutral = Eigen::Matrix3Xd::Zero(3, 3);
  m.triangles = Eigen::Matrix3Xi(3, 1);
  m.triangles << 0, 1, 2;
  for (const char* n : {"AK_25_JawOpen", "browInnerUp_L", "browInnerUp_R", "AA_VI_00_Sil", "smile"})
    m.targets.push_back({n, Eigen::Matrix3Xd::Zero(3, 3)});
  m.nodes = {0};
  c.meshes.push_back(m);
  CharacterNode node;
  node.name = "Head";
  node.mesh = 0;
  c.nodes.push_back(node);
  return c;
}

TEST(LiveLinkCsv, CurvesGoOntoARigByArkitMeaning) {
  const Character ch = arkit_character();
  ArkitCurves c = random_curves(10, 30, 0, 5);
  auto clip = arkit_clip(ch, c, "line", {{"mouthSmileLeft", "smile"}});
  ASSERT_TRUE(clip.ok()) << clip.status().message();
  ASSERT_EQ(clip->weights.size(), 1u);
  const Eigen::MatrixXd& w = clip->weights[0].values;
  const int jaw = arkit_match("jawOpen").index, brow = arkit_match("browInnerUp").index,
            smile = arkit_match("mouthSmileLeft").index;
  EXPECT_EQ(w.row(0), c.weights.row(jaw));
  EXPECT_EQ(w.row(1), c.weights.row(brow));  // both sides of a split shape
  EXPECT_EQ(w.row(2), c.weights.row(brow));
  EXPECT_TRUE(w.row(3).isZero());             // a viseme is no ARKit shape
  EXPECT_EQ(w.row(4), c.weights.row(smile));  // named by the map's target_names
  // And back: the split sides' mean, the shapes the rig lacks at 0.
  AnimationClip edited = *clip;
  edited.weights[0].values.row(2) *= 0.5;
  auto curves = arkit_curves(ch, edited, {{"mouthSmileLeft", "smile"}});
  ASSERT_TRUE(curves.ok()) << curves.status().message();
  EXPECT_LT((curves->weights.row(jaw) - c.weights.row(jaw)).cwiseAbs().maxCoeff(), 1e-15);
  EXPECT_LT((curves->weights.row(brow) - 0.75 * c.weights.row(brow)).cwiseAbs().maxCoeff(), 1e-15);
  EXPECT_LT((curves->weights.row(smile) - c.weights.row(smile)).cwiseAbs().maxCoeff(), 1e-15);
  EXPECT_TRUE(curves->weights.row(arkit_match("tongueOut").index).isZero());
  Character plain = ch;
  plain.meshes[0].targets = {{"smile", Eigen::Matrix3Xd::Zero(3, 3)}};
  EXPECT_FALSE(arkit_clip(plain, c, "line").ok());
}

}  // namespace
}  // namespace rigcast
