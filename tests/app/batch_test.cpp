// rigcast batch: manifest validation, determinism across threads and shards, resume, and a
// broken line among good ones.
#include "rigcast/app/batch.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <thread>

#include "batch_test_util.h"
#include "rigcast/app/batch_manifest.h"
#include "rigcast/core/atomic_file.h"
#include "rigcast/media/png_image.h"

namespace rigcast {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

std::string parse_error(const json& j) {
  auto m = parse_batch_manifest(j.dump(), "/data/batch.json");
  return m.ok() ? "ok" : m.status().message();
}

TEST(BatchManifest, ErrorsNameFileFieldAndExpectation) {
  json good = test::batch_manifest_json(2, 1, "per_character");
  EXPECT_EQ(parse_error(good), "ok");
  json j = good;
  j["lines"][1]["take"] = 12;
  EXPECT_EQ(parse_error(j),
            "/data/batch.json: lines[1].take: expected a non-empty string, found 12");
  j = good;
  j["lines"][0]["params"] = "x.f32";
  EXPECT_NE(parse_error(j).find("lines[0]: expected one of \"take\" or \"params\""),
            std::string::npos);
  j = good;
  j["lines"][0]["characters"] = {"nobody"};
  EXPECT_NE(parse_error(j).find("lines[0].characters[0]: expected a name from \"characters\""),
            std::string::npos);
  j = good;
  j["characters"][0]["solver"]["smooth"] = 1;
  EXPECT_NE(parse_error(j).find("characters[0].solver.smooth: expected one of the fields"),
            std::string::npos);
  j = good;
  j["lines"][1]["name"] = "line_00";
  EXPECT_NE(parse_error(j).find("lines[1].name: expected a line name not used before"),
            std::string::npos);
  j = good;
  j["output"]["name"] = "{line}.glb";
  EXPECT_NE(parse_error(j).find("output.name: expected a pattern with {character}"),
            std::string::npos);
  j = good;
  j["lines"][0] = {{"params", "a.f32"}};
  EXPECT_NE(parse_error(j).find("lines[0].basis: expected a basis"), std::string::npos);
  j = good;
  j["lines"][0]["take"] = "${RIGCAST_TEST_SURELY_UNSET}/a.c3d";
  EXPECT_NE(parse_error(j).find("expected environment variable RIGCAST_TEST_SURELY_UNSET"),
            std::string::npos);
  EXPECT_EQ(parse_batch_manifest("{", "b.json").status().message(),
            "b.json: expected a JSON document (rigcast-batch)");
}

TEST(BatchManifest, PathsResolveAgainstTheManifestFolder) {
  json j = test::batch_manifest_json(1, 1, "per_line");
  j["lines"][0]["take"] = "/abs/t.c3d";
  auto m = parse_batch_manifest(j.dump(), "/data/sub/batch.json");
  ASSERT_TRUE(m.ok()) << m.status().message();
  EXPECT_EQ(m->characters[0].file, "/data/sub/face");
  EXPECT_EQ(m->lines[0].take, "/abs/t.c3d");
  EXPECT_EQ(m->lines[0].name, "t");
  EXPECT_EQ(batch_output_path(*m, "t", "face_A"), "/data/sub/out/face_A/t.glb");
}

TEST(BatchShard, ParsesAndPartitions) {
  int i = 0, n = 0;
  EXPECT_TRUE(parse_batch_shard("2/3", i, n).ok());
  EXPECT_EQ(i, 2);
  EXPECT_EQ(n, 3);
  EXPECT_FALSE(parse_batch_shard("0/3", i, n).ok());
  EXPECT_FALSE(parse_batch_shard("4/3", i, n).ok());
  EXPECT_FALSE(parse_batch_shard("2", i, n).ok());
  EXPECT_FALSE(parse_batch_shard("1/3x", i, n).ok());
  for (int k = 0; k < 10; ++k) {
    int owners = 0;
    for (int s = 1; s <= 3; ++s) owners += batch_shard_owns(k, s, 3);
    EXPECT_EQ(owners, 1);
  }
}

// The animations in a GLB, or -1 if tinygltf cannot read it.
int animation_count(const std::string& glb) {
  tinygltf::TinyGLTF loader;
  tinygltf::Model model;
  std::string err, warn;
  if (!loader.LoadBinaryFromFile(&model, &err, &warn, glb)) {
    ADD_FAILURE() << glb << ": " << err;
    return -1;
  }
  return static_cast<int>(model.animations.size());
}

class Batch : public ::testing::TestWithParam<std::string> {
 protected:
  // The manifest in a fresh copy of the inputs: each run gets its own output folder.
  std::string setup(const std::string& name, int lines, int characters) {
    const std::string d = dir.file(name);
    fs::create_directories(d);
    test::write_batch_inputs(d, lines, 120);
    test::write_json(test::batch_manifest_json(lines, characters, GetParam()), d + "/batch.json");
    return d;
  }
  Status run(const std::string& d, int jobs, int shard = 1, int shards = 1, bool force = false,
             BatchSummary* sum = nullptr) {
    BatchOptions o;
    o.manifest = d + "/batch.json";
    o.jobs = jobs;
    o.shard = shard;
    o.shards = shards;
    o.force = force;
    return run_batch(o, sum, nullptr);
  }
  test::TempDir dir;
};

TEST_P(Batch, SameBytesWithOneOrTwoThreadsAndThreeShards) {
  const std::string a = setup("a", 7, 3), b = setup("b", 7, 3), c = setup("c", 7, 3);
  BatchSummary sum;
  Status s = run(a, 1, 1, 1, false, &sum);
  ASSERT_TRUE(s.ok()) << s.message();
  EXPECT_EQ(sum.done, 21);
  EXPECT_EQ(sum.outputs_written, GetParam() == "per_line" ? 21 : 3);
  ASSERT_TRUE(run(b, 2).ok());
  for (int shard = 1; shard <= 3; ++shard) ASSERT_TRUE(run(c, 2, shard, 3).ok());
  const auto ta = test::tree_bytes(a + "/out");
  EXPECT_EQ(ta.size(), 2 * static_cast<size_t>(sum.outputs_written));  // + sidecars
  EXPECT_TRUE(ta == test::tree_bytes(b + "/out"));
  EXPECT_TRUE(ta == test::tree_bytes(c + "/out"));
  // The characters differ (smoothing), so their outputs do.
  const std::string a0 = GetParam() == "per_line" ? "face_A/line_00.glb" : "face_A.glb";
  const std::string b0 = GetParam() == "per_line" ? "face_B/line_00.glb" : "face_B.glb";
  EXPECT_NE(ta.at(a0), ta.at(b0));
  // Each animation is the line's motion solved back (C3D float rounding only, plus smoothing).
  const Eigen::MatrixXd w = test::read_weights(a + "/out/" + a0, "line_00");
  EXPECT_EQ(w.rows(), 4);
  EXPECT_EQ(w.cols(), 120);
  const json rep = json::parse(test::slurp(a + "/out/report.json"));
  ASSERT_EQ(rep["items"].size(), 21u);
  EXPECT_EQ(rep["items"][0]["status"], "done");
  EXPECT_EQ(rep["items"][0]["frames"], 120);
  EXPECT_LT(rep["items"][0]["fit_rmse_mm"].get<double>(), 1.0);
  EXPECT_TRUE(fs::exists(a + "/out/report.html"));
}

TEST_P(Batch, ResumeSkipsUpToDateOutputsAndRedoesChangedOnes) {
  const std::string a = setup("a", 4, 2);
  ASSERT_TRUE(run(a, 2).ok());
  const auto first = test::tree_bytes(a + "/out");
  BatchSummary sum;
  ASSERT_TRUE(run(a, 2, 1, 1, false, &sum).ok());
  EXPECT_EQ(sum.skipped, 8);
  EXPECT_EQ(sum.done, 0);
  EXPECT_EQ(sum.outputs_written, 0);
  EXPECT_EQ(sum.items[0].frames, 120);  // results come from the sidecar
  // A newer input redoes the outputs that use it.
  fs::last_write_time(a + "/takes/line_02.c3d", fs::file_time_type::clock::now());
  ASSERT_TRUE(run(a, 2, 1, 1, false, &sum).ok());
  EXPECT_EQ(sum.done, GetParam() == "per_line" ? 2 : 8);
  EXPECT_EQ(sum.outputs_written, 2);
  // Changed settings redo that character only.
  json j = test::batch_manifest_json(4, 2, GetParam());
  j["characters"][1]["solver"]["smoothing"] = 0.3;
  test::write_json(j, a + "/batch.json");
  ASSERT_TRUE(run(a, 2, 1, 1, false, &sum).ok());
  EXPECT_EQ(sum.done, 4);
  EXPECT_EQ(sum.skipped, 4);
  ASSERT_TRUE(run(a, 2, 1, 1, true, &sum).ok());
  EXPECT_EQ(sum.done, 8);
  const auto last = test::tree_bytes(a + "/out");
  const std::string a0 = GetParam() == "per_line" ? "face_A/line_00.glb" : "face_A.glb";
  EXPECT_EQ(first.at(a0), last.at(a0));
}

TEST_P(Batch, OneBrokenLineAmongTwentyFailsAloneAndIsReported) {
  const std::string a = setup("a", 20, 1);
  fs::remove(a + "/takes/line_07.c3d");
  BatchSummary sum;
  Status s = run(a, 2, 1, 1, false, &sum);
  ASSERT_FALSE(s.ok());
  EXPECT_EQ(s.code(), StatusCode::kInvalidInput);  // CLI exit code 2
  EXPECT_NE(s.message().find("1 of 20 items failed"), std::string::npos) << s.message();
  EXPECT_NE(s.message().find("line_07"), std::string::npos) << s.message();
  EXPECT_EQ(sum.done, 19);
  EXPECT_EQ(sum.failed, 1);
  const json rep = json::parse(test::slurp(a + "/out/report.json"));
  ASSERT_EQ(rep["items"].size(), 20u);
  EXPECT_EQ(rep["items"][7]["status"], "failed");
  EXPECT_NE(rep["items"][7]["error"].get<std::string>().find("line_07.c3d"), std::string::npos);
  EXPECT_NE(test::slurp(a + "/out/report.html").find("line_07.c3d"), std::string::npos);
  if (GetParam() == "per_line") {
    int glbs = 0;
    for (const auto& e : fs::directory_iterator(a + "/out/face_A"))
      glbs += e.path().extension() == ".glb";
    EXPECT_EQ(glbs, 19);
    EXPECT_FALSE(fs::exists(a + "/out/face_A/line_07.glb"));
  } else {
    // The character's file holds the 19 good lines; the next run retries the failed one.
    EXPECT_EQ(animation_count(a + "/out/face_A.glb"), 19);
    ASSERT_FALSE(run(a, 2, 1, 1, false, &sum).ok());
    EXPECT_EQ(sum.failed, 1);
  }
}

// A line that worked once and then breaks (its take replaced by a broken file) must not leave
// the earlier run's output behind, where it would pass for this run's result.
TEST_P(Batch, AFailedLineLeavesNoEarlierOutputBehind) {
  const std::string a = setup("a", 3, 1);
  ASSERT_TRUE(run(a, 2).ok());
  const std::string line1 = a + "/out/face_A/line_01.glb";
  const bool per_line = GetParam() == "per_line";
  if (per_line) {
    ASSERT_TRUE(fs::exists(line1));
  }
  std::ofstream(a + "/takes/line_01.c3d", std::ios::trunc) << "not a C3D file";
  BatchSummary sum;
  Status s = run(a, 2, 1, 1, false, &sum);
  ASSERT_FALSE(s.ok());
  EXPECT_EQ(sum.failed, 1);
  if (per_line) {
    EXPECT_FALSE(fs::exists(line1));
    EXPECT_FALSE(fs::exists(line1 + ".batch.json"));
    EXPECT_NE(sum.items[1].error.find("line_01.glb was removed"), std::string::npos)
        << sum.items[1].error;
    EXPECT_TRUE(fs::exists(a + "/out/face_A/line_00.glb"));  // the good lines keep theirs
    EXPECT_EQ(sum.skipped, 2);
  } else {
    // The character's file now holds the 2 good lines only.
    EXPECT_EQ(animation_count(a + "/out/face_A.glb"), 2);
  }
}

TEST_P(Batch, RemovesTheTemporariesAKilledRunLeft) {
  // Both forms rigcast makes (mkstemp's and the one used to replace a file in place), beside
  // an output; another file's temporary and a look-alike stay.
  const std::string a = setup("a", 2, 1);
  ASSERT_TRUE(run(a, 1).ok());
  const std::string out =
      a + "/out/" + (GetParam() == "per_line" ? "face_A/line_00.glb" : "face_A.glb");
  const std::string replaced = temporary_name(out, 7), made = out + ".tmp.Ab3xY9";
  const std::string other = a + "/out/notes.txt.tmp.Ab3xY9", alike = out + ".tmp.12.34";
  for (const auto& f : {replaced, made, other, alike}) std::ofstream(f) << "x";
  ASSERT_TRUE(run(a, 1, 1, 1, /*force=*/true).ok());
  EXPECT_FALSE(fs::exists(replaced)) << replaced;
  EXPECT_FALSE(fs::exists(made));
  EXPECT_TRUE(fs::exists(other));
  EXPECT_TRUE(fs::exists(alike));
}

TEST_P(Batch, NeverOverwritesAnInput) {
  const std::string a = setup("a", 2, 1);
  json j = test::batch_manifest_json(2, 1, GetParam());
  j["characters"][0]["file"] = "out/face_A.glb";  // where per_character output would go
  j["output"]["name"] =
      GetParam() == "per_line" ? "../takes/{line}.c3d.{character}.glb" : "{character}.glb";
  test::write_json(j, a + "/batch.json");
  Status s = run(a, 1);
  if (GetParam() == "per_line") {
    EXPECT_FALSE(s.ok());  // ".." is refused by the manifest
    EXPECT_NE(s.message().find("output.name: expected a relative name inside"), std::string::npos)
        << s.message();
  } else {
    ASSERT_FALSE(s.ok());
    EXPECT_NE(s.message().find("face_A.glb: output would overwrite an input"), std::string::npos)
        << s.message();
  }
}

TEST_P(Batch, PreviewSheetsAreShownAndKeptUpToDate) {
  const std::string a = setup("a", 2, 2);
  BatchOptions o;
  o.manifest = a + "/batch.json";
  o.jobs = 2;
  o.preview = a + "/sheets";
  BatchSummary sum;
  ASSERT_TRUE(run_batch(o, &sum, nullptr).ok());
  ASSERT_EQ(sum.items.size(), 4u);
  for (const auto& r : sum.items) {
    EXPECT_EQ(r.preview, a + "/sheets/" + r.character + "/" + r.line + ".png");
    auto img = read_png(r.preview);
    ASSERT_TRUE(img.ok()) << img.status().message();
    EXPECT_GE(img->width, 2 * 400);   // front and three-quarter, 400 x 300 px each
    EXPECT_GE(img->height, 3 * 300);  // >= 6 frames, two per row
  }
  // The page shows each sheet, relative to the report.
  const std::string html = test::slurp(a + "/out/report.html");
  EXPECT_NE(html.find("src=\"../sheets/face_B/line_01.png\""), std::string::npos);
  std::ifstream jf(a + "/out/report.json");
  const json rep = json::parse(jf);
  EXPECT_EQ(rep["items"][0]["preview"], sum.items[0].preview);
  // Up to date with its sheets; a missing sheet redoes its output.
  ASSERT_TRUE(run_batch(o, &sum, nullptr).ok());
  EXPECT_EQ(sum.skipped, 4);
  fs::remove(a + "/sheets/face_A/line_00.png");
  ASSERT_TRUE(run_batch(o, &sum, nullptr).ok());
  EXPECT_EQ(sum.done, GetParam() == "per_line" ? 1 : 2);
  EXPECT_TRUE(fs::exists(a + "/sheets/face_A/line_00.png"));
  // A sheet never overwrites an input.
  o.preview = a;
  fs::create_directories(a + "/face_A");
  fs::copy_file(a + "/map.json", a + "/face_A/line_00.png");
  json j = test::batch_manifest_json(2, 2, GetParam());
  j["characters"][0]["map"] = "face_A/line_00.png";
  test::write_json(j, a + "/batch.json");
  Status s = run_batch(o, &sum, nullptr);
  EXPECT_NE(s.message().find("would overwrite an input"), std::string::npos) << s.message();
}

// Run from the manifest's own folder (as samples/slurm_batch.sh does), by a bare or ./ name:
// the outputs land in that folder (issue 23, case 5: "cannot create the output folder").
TEST_P(Batch, RunsFromTheManifestsOwnFolder) {
  const std::string a = setup("a", 1, 1);
  json j = test::batch_manifest_json(1, 1, GetParam());
  j["output"].erase("folder");
  test::write_json(j, a + "/batch.json");
  const fs::path before = fs::current_path();
  fs::current_path(a);
  for (const char* name : {"batch.json", "./batch.json"}) {
    BatchOptions o;
    o.manifest = name;
    o.force = true;
    Status s = run_batch(o, nullptr, nullptr);
    EXPECT_TRUE(s.ok()) << name << ": " << s.message();
  }
  fs::current_path(before);
  EXPECT_TRUE(fs::exists(a + (GetParam() == "per_line" ? "/face_A/line_00.glb" : "/face_A.glb")));
  EXPECT_TRUE(fs::exists(a + "/report.json"));
}

INSTANTIATE_TEST_SUITE_P(Modes, Batch, ::testing::Values("per_character", "per_line"));

}  // namespace
}  // namespace rigcast
