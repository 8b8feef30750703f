// The map preview: the map's points, labelled, on the neutral face from the front and in
// profile; written by `map preview` and by `map init --preview`.
#include "rigcast/app/map_preview.h"

#include <gtest/gtest.h>

#include <filesystem>

#include "retarget/retarget_test_util.h"
#include "rigcast/media/png_image.h"
#include "rigcast/rig/character_io.h"

namespace rigcast {
namespace {

int64_t count(const Image& img, bool (*match)(const uint8_t*)) {
  int64_t n = 0;
  for (int y = 0; y < img.height; ++y)
    for (int x = 0; x < img.width; ++x) n += match(img.pixel(x, y));
  return n;
}

TEST(MapPreview, PointsAndLabelsOnTheNeutralFace) {
  test::TempDir dir;
  std::filesystem::create_directories(dir.file("face"));
  test::write_sheet_face(dir.file("face"));
  auto c = load_character(dir.file("face"));
  ASSERT_TRUE(c.ok()) << c.status().message();
  CorrespondenceMap map = test::identity_map(c->meshes[0].neutral, {0, 30, 77, 143}, 10.0);
  map.file = dir.file("map.json");
  ASSERT_TRUE(save_correspondence_map(map, map.file).ok());
  MapPreviewCommand o{dir.file("face"), "", map.file, dir.file("map.png")};
  std::vector<std::string> log;
  Status s = map_preview(o, &log);
  ASSERT_TRUE(s.ok()) << s.message();
  auto png = read_png(o.out);
  ASSERT_TRUE(png.ok()) << png.status().message();
  EXPECT_EQ(png->width, 2 * 700 + 3 * 6);
  EXPECT_EQ(png->height, 700 + 26 + 2 * 6);
  // Red point discs (3 px radius, 4 markers, 2 views) and yellow or grey labels.
  const int64_t red = count(*png, [](const uint8_t* p) { return p[0] == 230 && p[1] == 40; });
  const int64_t label =
      count(*png, [](const uint8_t* p) { return p[0] == 255 && p[1] == 240 && p[2] == 120; });
  EXPECT_GT(red, 4 * 20);
  EXPECT_GT(label, 4 * 20);
  // The face itself: lit mesh in the front view.
  int64_t lit = 0;
  for (int y = 40; y < 700; ++y)
    for (int x = 10; x < 700; ++x) lit += png->pixel(x, y)[0] > 60 && png->pixel(x, y)[1] > 60;
  EXPECT_GT(lit, 700 * 660 / 10);
  // The output may not be an input.
  MapPreviewCommand same{dir.file("face"), "", map.file, map.file};
  EXPECT_FALSE(map_preview(same, nullptr).ok());
}

}  // namespace
}  // namespace rigcast
