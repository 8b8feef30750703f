// Semantic transfer in a batch: characters whose maps name one reference share its binding and
// its solve of each line: one solve per line, not per (line, character), and the same weights
// as retargeting each character alone.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>

#include "batch_test_util.h"
#include "rigcast/app/batch.h"
#include "rigcast/app/retarget_command.h"
#include "rigcast/retarget/correspondence_map.h"
#include "test_util.h"

namespace rigcast {
namespace {

TEST(BatchReference, OneReferenceSolvePerLine) {
  test::TempDir dir;
  const std::string s = std::string(RIGCAST_SOURCE_DIR) + "/samples/";
  auto map = load_correspondence_map(s + "characters/rocketbox_male_08.map.json");
  ASSERT_TRUE(map.ok());
  map->neutral_take = s + "animface_cheeks.c3d";
  ASSERT_TRUE(save_correspondence_map(*map, dir.file("reference.map.json")).ok());
  CorrespondenceMap copy = *map;
  copy.reference.character = s + "characters/rocketbox_male_08.glb";
  copy.reference.map = dir.file("reference.map.json");
  ASSERT_TRUE(save_correspondence_map(copy, dir.file("copy.map.json")).ok());
  nlohmann::json j = {{"format", "rigcast-batch"}, {"version", 1}};
  for (const char* name : {"a", "b", "c"})
    j["characters"].push_back({{"name", name},
                               {"file", s + "characters/rocketbox_male_08.glb"},
                               {"map", dir.file("copy.map.json")}});
  j["lines"] = {{{"take", s + "animface_cheeks.c3d"}}, {{"take", s + "animface_eyebrows.c3d"}}};
  j["output"] = {{"mode", "per_character"}, {"folder", dir.file("out")}};
  test::write_json(j, dir.file("batch.json"));
  BatchOptions o;
  o.manifest = dir.file("batch.json");
  o.jobs = 2;
  BatchSummary sum;
  Status st = run_batch(o, &sum, nullptr);
  ASSERT_TRUE(st.ok()) << st.message();
  EXPECT_EQ(sum.done, 6);
  EXPECT_EQ(sum.reference_solves, 2);  // one per line
  // The weights' statistics are reported, and a resumed run reports them from the sidecar.
  ASSERT_TRUE(std::isfinite(sum.items[0].at_bound_per_frame));
  EXPECT_EQ(sum.items[0].compound_share, 0.0);
  BatchSummary again;
  ASSERT_TRUE(run_batch(o, &again, nullptr).ok());
  EXPECT_EQ(again.skipped, 6);
  EXPECT_EQ(again.items[0].at_bound_per_frame, sum.items[0].at_bound_per_frame);
  EXPECT_EQ(again.items[0].active_per_frame, sum.items[0].active_per_frame);
  // The same file as retargeting one character alone with that map.
  RetargetOptions r;
  r.character = s + "characters/rocketbox_male_08.glb";
  r.map = dir.file("copy.map.json");
  r.takes = {s + "animface_cheeks.c3d", s + "animface_eyebrows.c3d"};
  r.out = dir.file("alone.glb");
  ASSERT_TRUE(retarget(r, nullptr).ok());
  EXPECT_EQ(test::slurp(dir.file("out/b.glb")), test::slurp(dir.file("alone.glb")));
}

}  // namespace
}  // namespace rigcast
