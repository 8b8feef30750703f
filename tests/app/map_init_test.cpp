// map init's stabilisation by default: on the bundled speech take and character it records the
// forehead markers; "none" records nothing; given names are kept as given.
#include "rigcast/app/map_init.h"

#include <gtest/gtest.h>

#include "rigcast/retarget/correspondence_map.h"
#include "test_util.h"

namespace rigcast {
namespace {

MapInitOptions bundled(const test::TempDir& dir) {
  const std::string s = std::string(RIGCAST_SOURCE_DIR) + "/samples/";
  MapInitOptions o;
  o.markers = s + "animface_cheeks.c3d";
  o.character = s + "characters/rocketbox_male_08.glb";
  o.landmarks = {{"ForeHead_M", 3423},
                 {"Chin", 3441},
                 {"Mouth_Lend", 3874},
                 {"Mouth_Rend", 3406},
                 {"NoseHead", 3418}};
  o.drop = "Leye_.*|Reye_.*";
  o.out = dir.file("map.json");
  return o;
}

TEST(MapInit, ChoosesTheRigidUpperFaceMarkersByDefault) {
  test::TempDir dir;
  std::vector<std::string> log;
  Status s = map_init(bundled(dir), &log);
  ASSERT_TRUE(s.ok()) << s.message();
  auto map = load_correspondence_map(dir.file("map.json"));
  ASSERT_TRUE(map.ok()) << map.status().message();
  ASSERT_GE(map->stabilize.size(), 3u);
  for (const auto& m : map->stabilize)
    EXPECT_TRUE(m.rfind("ForeHead", 0) == 0 || m == "NoseTop") << m;
  bool said = false;
  for (const auto& l : log) said = said || l.rfind("stabilize: ", 0) == 0;
  EXPECT_TRUE(said);
}

TEST(MapInit, NoneTurnsStabilisationOffAndNamesAreKept) {
  test::TempDir dir;
  MapInitOptions o = bundled(dir);
  o.stabilize = {"none"};
  ASSERT_TRUE(map_init(o, nullptr).ok());
  auto off = load_correspondence_map(dir.file("map.json"));
  ASSERT_TRUE(off.ok());
  EXPECT_TRUE(off->stabilize.empty());
  o.stabilize = {"ForeHead_M", "ForeHead_L", "ForeHead_R", "NoseTop"};
  ASSERT_TRUE(map_init(o, nullptr).ok());
  auto given = load_correspondence_map(dir.file("map.json"));
  ASSERT_TRUE(given.ok());
  EXPECT_EQ(given->stabilize, o.stabilize);
}

}  // namespace
}  // namespace rigcast
