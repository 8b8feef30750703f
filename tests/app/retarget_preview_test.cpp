// The contact sheet's frame choice, on displacements and fit errors made to peak at known
// frames, and a sheet of a take made to open the sheet face's jaw most at a known frame.
#include "rigcast/app/retarget_preview.h"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <set>

#include "retarget/retarget_test_util.h"
#include "rigcast/app/retarget_command.h"
#include "rigcast/media/png_image.h"
#include "rigcast/retarget/surface_points.h"
#include "rigcast/rig/character_io.h"
#include "rigcast/take/take_io.h"

namespace rigcast {
namespace {

TEST(PreviewFrames, NeutralWidestAndWorstThenEvenlySpaced) {
  const int t = 120;
  Eigen::VectorXd disp(t), err(t);
  for (int f = 0; f < t; ++f) {
    disp[f] = 1.0 + 0.05 * std::abs(f - 5) + 20.0 * std::exp(-0.1 * (f - 37) * (f - 37));
    err[f] = 0.5 + 3.0 * std::exp(-0.2 * (f - 80) * (f - 80));
  }
  disp[9] = NAN;  // an unknown frame is never chosen as neutral or widest
  const auto frames = preview_frames(disp, err, 8);
  ASSERT_EQ(frames.size(), 8u);
  std::map<std::string, int> by_label;
  std::set<int> distinct;
  for (size_t i = 0; i < frames.size(); ++i) {
    if (!frames[i].label.empty()) by_label[frames[i].label] = frames[i].frame;
    distinct.insert(frames[i].frame);
    if (i > 0) {
      EXPECT_LT(frames[i - 1].frame, frames[i].frame);
    }
  }
  EXPECT_EQ(distinct.size(), 8u);
  EXPECT_EQ(by_label["neutral"], 5);
  EXPECT_EQ(by_label["widest"], 37);
  EXPECT_EQ(by_label["worst fit"], 80);
  // The other five spread over the clip: none closer than a twentieth of it to another.
  for (auto a = distinct.begin(), b = std::next(a); b != distinct.end(); ++a, ++b)
    EXPECT_GE(*b - *a, 3) << *a << " " << *b;
}

TEST(PreviewFrames, AShortClipShowsEveryFrame) {
  Eigen::VectorXd disp(3), err(3);
  disp << 2, 1, 3;
  err << 0, 0, 0;
  const auto frames = preview_frames(disp, err, 8);
  ASSERT_EQ(frames.size(), 3u);
  EXPECT_EQ(frames[0].frame, 0);
  EXPECT_EQ(frames[1].label, "neutral");
  EXPECT_EQ(frames[2].label, "widest");
}

TEST(RetargetPreview, TheSheetShowsTheTakesWidestOpening) {
  test::TempDir dir;
  std::filesystem::create_directories(dir.file("face"));
  test::write_sheet_face(dir.file("face"));
  auto c = load_character(dir.file("face"));
  ASSERT_TRUE(c.ok()) << c.status().message();
  std::vector<int> verts;
  for (int v = 0; v < 144; v += 5) verts.push_back(v);
  CorrespondenceMap map = test::identity_map(c->meshes[0].neutral, verts, 10.0);
  ASSERT_TRUE(save_correspondence_map(map, dir.file("map.json")).ok());
  // The jaw opens most at frame 61 of 90 (jawOpen is target 0).
  const Eigen::MatrixXd d = surface_deltas(c->meshes[0], map);
  auto q = surface_points(c->meshes[0], map);
  ASSERT_TRUE(q.ok());
  std::vector<std::string> names;
  for (const auto& m : map.markers) names.push_back(m.name);
  MarkerTake take = make_empty_take(names, 90);
  take.rate_hz = 30;
  for (int t = 0; t < 90; ++t) {
    const double w = std::exp(-0.01 * (t - 61) * (t - 61));
    Eigen::VectorXd x = Eigen::Map<const Eigen::VectorXd>(q->data(), q->size()) + w * d.col(0);
    take.positions.col(t) = 10.0 * x;
  }
  update_validity(take);
  ASSERT_TRUE(write_take(take, dir.file("jaw.c3d")).ok());
  RetargetOptions o;
  o.character = dir.file("face");
  o.map = dir.file("map.json");
  o.takes = {dir.file("jaw.c3d")};
  o.out = dir.file("out.glb");
  o.report = dir.file("r.json");
  o.preview_dir = dir.file("sheets");  // created
  std::vector<std::string> log;
  Status s = retarget(o, &log);
  ASSERT_TRUE(s.ok()) << s.message();
  bool named = false;
  for (const auto& l : log) named = named || l.find("61 (widest)") != std::string::npos;
  EXPECT_TRUE(named);
  auto png = read_png(dir.file("sheets/jaw.png"));
  ASSERT_TRUE(png.ok()) << png.status().message();
  EXPECT_GE(png->width, 2 * 2 * 400);  // two cells of two 400 px views
  EXPECT_GE(png->height, 4 * 300);     // four rows of 300 px views for 8 frames
  // The face is drawn: a good share of the first view is lit mesh, not background.
  int64_t lit = 0;
  for (int y = 40; y < 320; ++y)
    for (int x = 10; x < 400; ++x) lit += png->pixel(x, y)[0] > 60;
  EXPECT_GT(lit, 400 * 280 / 10);
  // A run that fails on a later take writes no sheet and no preview folder.
  o.takes = {dir.file("jaw.c3d"), dir.file("missing.c3d")};
  o.preview_dir = dir.file("failed_sheets");
  o.out = dir.file("failed.glb");
  o.report.clear();
  EXPECT_FALSE(retarget(o, nullptr).ok());
  EXPECT_FALSE(std::filesystem::exists(o.preview_dir));
  EXPECT_FALSE(std::filesystem::exists(o.out));
  // A preview "folder" that is a file is refused before the animation is written.
  o.takes = {dir.file("jaw.c3d")};
  o.preview_dir = dir.file("map.json");
  EXPECT_FALSE(retarget(o, nullptr).ok());
  EXPECT_FALSE(std::filesystem::exists(o.out));
  // The report's page links the sheet.
  std::ifstream html(dir.file("r.html"));
  std::stringstream ss;
  ss << html.rdbuf();
  EXPECT_NE(ss.str().find("sheets/jaw.png"), std::string::npos);
}

}  // namespace
}  // namespace rigcast

namespace rigcast {
namespace {

// A take of the sheet face whose head slides 6 mm sideways over the clip (and, for `still`, does
// not), retargeted through a map that stabilises nothing.
std::vector<std::string> retarget_log(bool still) {
  test::TempDir dir;
  std::filesystem::create_directories(dir.file("face"));
  test::write_sheet_face(dir.file("face"));
  auto c = load_character(dir.file("face"));
  std::vector<int> verts;
  for (int v = 0; v < 144; v += 7) verts.push_back(v);
  CorrespondenceMap map = test::identity_map(c->meshes[0].neutral, verts, 10.0);
  EXPECT_TRUE(save_correspondence_map(map, dir.file("map.json")).ok());
  std::vector<std::string> names;
  for (const auto& m : map.markers) names.push_back(m.name);
  MarkerTake take = make_empty_take(names, 50);
  take.rate_hz = 25;
  for (int t = 0; t < 50; ++t)
    for (size_t i = 0; i < names.size(); ++i)
      take.positions.block<3, 1>(3 * i, t) =
          map.neutral_positions.at(names[i]) + Eigen::Vector3d(still ? 0.0 : 6.0 * t / 49, 0, 0);
  update_validity(take);
  EXPECT_TRUE(write_take(take, dir.file("slide.c3d")).ok());
  RetargetOptions o;
  o.character = dir.file("face");
  o.map = dir.file("map.json");
  o.takes = {dir.file("slide.c3d")};
  o.out = dir.file("out.glb");
  std::vector<std::string> log;
  Status s = retarget(o, &log);
  EXPECT_TRUE(s.ok()) << s.message();
  return log;
}

TEST(RetargetHeadMotion, AMovingHeadWithoutStabilisationIsNamed) {
  bool warned = false;
  for (const auto& l : retarget_log(false))
    warned = warned || l.find("warning: slide: the head moves by up to 6.0 mm") == 0;
  EXPECT_TRUE(warned);
  for (const auto& l : retarget_log(true)) EXPECT_EQ(l.find("warning"), std::string::npos) << l;
}

}  // namespace
}  // namespace rigcast
