// rigcast batch on the bundled samples through the CLI: captured takes and PCA parameters onto
// the Rocketbox character give the same bytes as `rigcast retarget`; bad lines of each kind
// (missing file, wrong markers, wrong dimension, NaN) fail alone with messages naming them.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>

#include "test_util.h"

namespace rigcast {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

std::pair<int, std::string> rigcast(const std::string& args, const test::TempDir& dir) {
  const std::string out = dir.file("cli_out.txt");
  const int status = std::system(
      ("timeout 300 '" + std::string(RIGCAST_EXE) + "' " + args + " >'" + out + "' 2>&1 </dev/null")
          .c_str());
  return {WIFEXITED(status) ? WEXITSTATUS(status) : -1, test::slurp(out)};
}

TEST(BatchSamples, MatchesRetargetAndFailsBadLinesAlone) {
  test::TempDir dir;
  const std::string s = std::string(RIGCAST_SOURCE_DIR) + "/samples";
  const std::string d = dir.path().string();
  auto ok = [&](const std::string& args) {
    auto [rc, out] = rigcast(args, dir);
    ASSERT_EQ(rc, 0) << args << "\n" << out;
  };
  ok("convert '" + s + "/animface_cheeks.c3d' '" + d + "/cheeks.c3d' --frames 0:240");
  ok("convert '" + s + "/animface_eyebrows.c3d' '" + d +
     "/nomouth.c3d' --frames 0:120 --drop "
     "'Mouth_.*'");
  ok("pca fit --speaker 'cheeks=" + s + "/animface_cheeks.c3d' --speaker 'eyebrows=" + s +
     "/animface_eyebrows.c3d' --stabilize ForeHead_M,ForeHead_L,ForeHead_R,NoseTop --drop "
     "'Leye_.*|Reye_.*' --out '" +
     d + "/basis.json'");
  ok("pca project --basis '" + d + "/basis.json' --markers '" + d + "/cheeks.c3d' --k 33 --out '" +
     d + "/cheeks_k33.f32'");
  // A NaN in frame 10, and a file cut short (not a whole number of frames).
  std::string params = test::slurp(d + "/cheeks_k33.f32");
  const std::string sidecar = test::slurp(d + "/cheeks_k33.f32.json");
  std::string nan = params;
  const float q = std::nanf("");
  std::memcpy(&nan[4 * (33 * 10 + 3)], &q, 4);
  std::ofstream(d + "/nan.f32", std::ios::binary) << nan;
  std::ofstream(d + "/nan.f32.json") << sidecar;
  std::ofstream(d + "/cut.f32", std::ios::binary) << params.substr(0, params.size() - 4 * 5);
  std::ofstream(d + "/cut.f32.json") << sidecar;

  const json manifest = {{"characters",
                          {{{"name", "rocketbox"},
                            {"file", s + "/characters/rocketbox_male_08.glb"},
                            {"map", s + "/characters/rocketbox_male_08.map.json"}}}},
                         {"basis", "basis.json"},
                         {"speaker", "cheeks"},
                         {"lines",
                          {{{"take", "cheeks.c3d"}},
                           {{"params", "cheeks_k33.f32"}},
                           {{"params", "nan.f32"}},
                           {{"params", "cut.f32"}},
                           {{"take", "missing.c3d"}},
                           {{"take", "nomouth.c3d"}}}},
                         {"output", {{"mode", "per_line"}, {"name", "{line}.{character}.glb"}}}};
  std::ofstream(d + "/batch.json") << manifest.dump(1);
  auto [rc, out] = rigcast("batch '" + d + "/batch.json' --jobs 2", dir);
  EXPECT_EQ(rc, 2) << out;
  EXPECT_NE(out.find("rigcast: 4 of 6 items failed"), std::string::npos) << out;

  const json rep = json::parse(test::slurp(d + "/report.json"));
  ASSERT_EQ(rep["items"].size(), 6u);
  const char* want[6][2] = {{"done", ""},
                            {"done", ""},
                            {"failed", "frame 10 column 3: expected a finite number"},
                            {"failed", "cut.f32"},
                            {"failed", "missing.c3d"},
                            {"failed", "Mouth_"}};
  for (int i = 0; i < 6; ++i) {
    EXPECT_EQ(rep["items"][i]["status"], want[i][0]) << i;
    const std::string err = rep["items"][i]["error"];
    EXPECT_NE(err.find(want[i][1]), std::string::npos) << i << ": " << err;
  }
  EXPECT_GT(rep["items"][0]["frames"].get<int>(), 0);
  EXPECT_FALSE(fs::exists(d + "/nan.rocketbox.glb"));

  // The same bytes as rigcast retarget.
  ok("retarget --character '" + s + "/characters/rocketbox_male_08.glb' --map '" + s +
     "/characters/rocketbox_male_08.map.json' --markers '" + d + "/cheeks.c3d' --out '" + d +
     "/retarget_take.glb'");
  ok("retarget --character '" + s + "/characters/rocketbox_male_08.glb' --map '" + s +
     "/characters/rocketbox_male_08.map.json' --params '" + d + "/cheeks_k33.f32' --basis '" + d +
     "/basis.json' --speaker cheeks --out '" + d + "/retarget_params.glb'");
  EXPECT_TRUE(test::slurp(d + "/cheeks.rocketbox.glb") == test::slurp(d + "/retarget_take.glb"));
  EXPECT_TRUE(test::slurp(d + "/cheeks_k33.rocketbox.glb") ==
              test::slurp(d + "/retarget_params.glb"));
}

TEST(BatchSamples, TheMapsHeadJointTurnsTheHeadAsRetargetDoes) {
  // A map naming "head_joint": batch and retarget write the same bytes, with the head channel
  // (they differ from the map without it).
  test::TempDir dir;
  const std::string s = std::string(RIGCAST_SOURCE_DIR) + "/samples";
  const std::string d = dir.path().string();
  json map = json::parse(test::slurp(s + "/characters/rocketbox_male_08.map.json"));
  map["head_joint"] = "Bip01 Head";
  map["neutral"]["take"] = s + "/animface_cheeks.c3d";
  std::ofstream(d + "/head.map.json") << map.dump(1);
  auto [rc, out] =
      rigcast("convert '" + s + "/animface_cheeks.c3d' '" + d + "/cheeks.c3d' --frames 0:240", dir);
  ASSERT_EQ(rc, 0) << out;
  const json manifest = {{"characters",
                          {{{"name", "rocketbox"},
                            {"file", s + "/characters/rocketbox_male_08.glb"},
                            {"map", "head.map.json"}}}},
                         {"lines", {{{"take", "cheeks.c3d"}}}},
                         {"output", {{"mode", "per_line"}, {"name", "{line}.{character}.glb"}}}};
  std::ofstream(d + "/batch.json") << manifest.dump(1);
  std::tie(rc, out) = rigcast("batch '" + d + "/batch.json'", dir);
  ASSERT_EQ(rc, 0) << out;
  const std::string retarget = "retarget --character '" + s +
                               "/characters/rocketbox_male_08.glb' --markers '" + d +
                               "/cheeks.c3d' --map ";
  std::tie(rc, out) = rigcast(retarget + "'" + d + "/head.map.json' --out '" + d + "/r.glb'", dir);
  ASSERT_EQ(rc, 0) << out;
  std::tie(rc, out) = rigcast(
      retarget + "'" + s + "/characters/rocketbox_male_08.map.json' --out '" + d + "/still.glb'",
      dir);
  ASSERT_EQ(rc, 0) << out;
  EXPECT_TRUE(test::slurp(d + "/cheeks.rocketbox.glb") == test::slurp(d + "/r.glb"));
  EXPECT_FALSE(test::slurp(d + "/r.glb") == test::slurp(d + "/still.glb"));
}

TEST(BatchSamples, OutputMaxErrorReducesKeysAsRetargetDoes) {
  // output.max_error: the same bytes as retarget --max-error, fewer than without it, and the
  // report says what was kept.
  test::TempDir dir;
  const std::string s = std::string(RIGCAST_SOURCE_DIR) + "/samples";
  const std::string d = dir.path().string();
  auto [rc, out] =
      rigcast("convert '" + s + "/animface_cheeks.c3d' '" + d + "/cheeks.c3d' --frames 0:240", dir);
  ASSERT_EQ(rc, 0) << out;
  const json manifest = {
      {"characters",
       {{{"name", "rocketbox"},
         {"file", s + "/characters/rocketbox_male_08.glb"},
         {"map", s + "/characters/rocketbox_male_08.map.json"}}}},
      {"lines", {{{"take", "cheeks.c3d"}}}},
      {"output", {{"mode", "per_line"}, {"name", "{line}.{character}.glb"}, {"max_error", 0.01}}}};
  std::ofstream(d + "/batch.json") << manifest.dump(1);
  std::tie(rc, out) = rigcast("batch '" + d + "/batch.json'", dir);
  ASSERT_EQ(rc, 0) << out;
  const std::string retarget =
      "retarget --character '" + s + "/characters/rocketbox_male_08.glb' --map '" + s +
      "/characters/rocketbox_male_08.map.json' --markers '" + d + "/cheeks.c3d' --out '" + d;
  std::tie(rc, out) = rigcast(retarget + "/r.glb' --max-error 0.01", dir);
  ASSERT_EQ(rc, 0) << out;
  std::tie(rc, out) = rigcast(retarget + "/full.glb'", dir);
  ASSERT_EQ(rc, 0) << out;
  EXPECT_TRUE(test::slurp(d + "/cheeks.rocketbox.glb") == test::slurp(d + "/r.glb"));
  EXPECT_LT(test::slurp(d + "/r.glb").size(), test::slurp(d + "/full.glb").size());
  const json rep = json::parse(test::slurp(d + "/report.json"));
  const json& keys = rep["items"][0]["keys"];
  EXPECT_EQ(keys["before"], 240);
  EXPECT_LT(keys["after"].get<int>(), 240);
  EXPECT_LE(keys["max_weight_error"].get<double>(), 0.01);
  // A bad value is named.
  json bad = manifest;
  bad["output"]["max_error"] = -1;
  std::ofstream(d + "/bad.json") << bad.dump(1);
  std::tie(rc, out) = rigcast("batch '" + d + "/bad.json'", dir);
  EXPECT_EQ(rc, 2);
  EXPECT_NE(out.find("output.max_error"), std::string::npos) << out;
}

TEST(BatchSamples, BadManifestAndShardAreOneLineErrors) {
  test::TempDir dir;
  std::ofstream(dir.file("b.json")) << R"({"characters": [], "lines": []})";
  auto [rc, out] = rigcast("batch '" + dir.file("b.json") + "'", dir);
  EXPECT_EQ(rc, 2);
  EXPECT_EQ(out, "rigcast: " + dir.file("b.json") +
                     ": characters: expected a non-empty array of characters, found []\n");
  std::tie(rc, out) = rigcast("batch '" + dir.file("b.json") + "' --shard 4/3", dir);
  EXPECT_EQ(rc, 2);
  EXPECT_NE(out.find("--shard: expected I/N with 1 <= I <= N"), std::string::npos) << out;
  std::tie(rc, out) = rigcast("batch '" + dir.file("none.json") + "'", dir);
  EXPECT_EQ(rc, 2);
  EXPECT_NE(out.find("none.json: cannot open the manifest"), std::string::npos) << out;
}

}  // namespace
}  // namespace rigcast
