#include "rigcast/core/atomic_file.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <set>

#include "test_util.h"

namespace rigcast {
namespace {

namespace fs = std::filesystem;

TEST(TemporaryName, IsOneTheCleanupRecognises) {
  std::set<std::string> seen;
  for (unsigned a = 0; a < 100; ++a) {
    const std::string t = temporary_name("dir/face.glb", a);
    EXPECT_EQ(t.rfind("dir/face.glb.tmp.", 0), 0u) << t;
    EXPECT_TRUE(is_temporary_of(fs::path(t).filename().string(), "face.glb")) << t;
    seen.insert(t);
  }
  EXPECT_EQ(seen.size(), 100u);                                     // distinct per attempt
  EXPECT_TRUE(is_temporary_of("face.glb.tmp.Ab3xY9", "face.glb"));  // mkstemp's form
  for (const char* not_one : {"face.glb.tmp.Ab3xY", "face.glb.tmp.Ab3xY9z", "face.glb.tmp.12.345",
                              "face.gltf.tmp.Ab3xY9", "face.glb", "face.glb.tmp.Ab3-Y9"})
    EXPECT_FALSE(is_temporary_of(not_one, "face.glb")) << not_one;
}

TEST(WriteFileAtomic, ReplacesInPlaceAndLeavesNoTemporary) {
  test::TempDir dir;
  const std::string out = dir.file("out.txt");
  ASSERT_TRUE(write_text_atomic(out, "first").ok());
  ASSERT_TRUE(write_text_atomic(out, "second").ok());  // linked beside, renamed over
  EXPECT_EQ(test::slurp(out), "second");
  int files = 0;
  for (const auto& e : fs::directory_iterator(dir.path())) ++files, (void)e;
  EXPECT_EQ(files, 1);
}

TEST(WriteFileAtomic, AFailedWriteLeavesTheOldFileAndNothingElse) {
  test::TempDir dir;
  const std::string out = dir.file("out.txt");
  ASSERT_TRUE(write_text_atomic(out, "kept").ok());
  const Status s =
      write_file_atomic(out, [](std::FILE*) { return InvalidInput("the writer gave up"); });
  EXPECT_FALSE(s.ok());
  EXPECT_EQ(test::slurp(out), "kept");
  int files = 0;
  for (const auto& e : fs::directory_iterator(dir.path())) ++files, (void)e;
  EXPECT_EQ(files, 1);
}

TEST(WriteFilesAtomic, AllOrNone) {
  test::TempDir dir;
  const std::vector<std::string> out = {dir.file("a.csv"), dir.file("b.csv"), dir.file("c.csv")};
  ASSERT_TRUE(write_text_atomic(out[0], "old a").ok());
  auto files = [&dir] {
    std::set<std::string> names;
    for (const auto& e : fs::directory_iterator(dir.path()))
      names.insert(e.path().filename().string());
    return names;
  };
  // The third writer fails: the first two are not written either, a.csv keeps its old bytes.
  Status s = write_files_atomic(out, [](size_t i, std::FILE* f) {
    std::fprintf(f, "new %zu", i);
    return i == 2 ? InvalidInput("the writer gave up") : Status::Ok();
  });
  EXPECT_FALSE(s.ok());
  EXPECT_EQ(files(), std::set<std::string>{"a.csv"});
  EXPECT_EQ(test::slurp(out[0]), "old a");
  // A path that is a folder (a rename onto it would fail after the others): refused first.
  fs::create_directories(out[2]);
  s = write_files_atomic(out, [](size_t i, std::FILE* f) {
    std::fprintf(f, "new %zu", i);
    return Status::Ok();
  });
  EXPECT_FALSE(s.ok());
  EXPECT_NE(s.message().find("c.csv: is a folder"), std::string::npos) << s.message();
  EXPECT_EQ(files(), (std::set<std::string>{"a.csv", "c.csv"}));
  EXPECT_EQ(test::slurp(out[0]), "old a");
  fs::remove(out[2]);
  ASSERT_TRUE(write_files_atomic(out, [](size_t i, std::FILE* f) {
                std::fprintf(f, "new %zu", i);
                return Status::Ok();
              }).ok());
  for (size_t i = 0; i < 3; ++i) EXPECT_EQ(test::slurp(out[i]), "new " + std::to_string(i));
}

}  // namespace
}  // namespace rigcast
