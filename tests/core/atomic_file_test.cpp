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

}  // namespace
}  // namespace rigcast
