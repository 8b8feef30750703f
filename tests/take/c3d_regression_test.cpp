// Inputs the fuzzers found, kept as regression tests (tests/regressions/).
#include <gtest/gtest.h>

#include <filesystem>

#include "rigcast/take/c3d_parameters.h"
#include "rigcast/take/take_io.h"
#include "test_util.h"

namespace rigcast {
namespace {

TEST(C3dRegression, FuzzFindingsLoadOrFailCleanly) {
  const std::filesystem::path dir = std::filesystem::path(RIGCAST_SOURCE_DIR) / "tests/regressions";
  int files = 0;
  for (const auto& e : std::filesystem::directory_iterator(dir)) {
    if (e.path().extension() != ".c3d") continue;
    ++files;
    std::vector<std::string> warnings;
    auto take = read_take(e.path().string(), {}, &warnings);
    if (take.ok()) {
      EXPECT_TRUE(take->Validate().ok()) << e.path();
    } else {
      EXPECT_EQ(take.status().code(), StatusCode::kInvalidInput) << e.path();
      EXPECT_NE(take.status().message().find(e.path().string()), std::string::npos);
    }
  }
  EXPECT_GE(files, 1);
}

// fuzz_c3d found TRIAL:ACTUAL_START_FIELD stored as a float of 1.58e29, converted to an
// integer (undefined behaviour). Counts now come through C3dParameters::count.
TEST(C3dRegression, CountsRejectValuesNoIntegerHolds) {
  C3dParameters p;
  auto add = [&](const std::string& name, float v) {
    C3dParameter q;
    q.group = "TRIAL";
    q.name = name;
    q.type = 4;
    q.data.resize(4);
    std::memcpy(q.data.data(), &v, 4);
    p.params.push_back(q);
  };
  add("HUGE", 1.58458e29f);
  add("NEG", -3.0f);
  add("FRACTION", 2.5f);
  add("NAN", std::nanf(""));
  add("GOOD", 70000.0f);
  EXPECT_FALSE(p.count("TRIAL", "HUGE"));
  EXPECT_FALSE(p.count("TRIAL", "NEG"));
  EXPECT_FALSE(p.count("TRIAL", "FRACTION"));
  EXPECT_FALSE(p.count("TRIAL", "NAN"));
  EXPECT_EQ(p.count("TRIAL", "GOOD"), 70000u);
  EXPECT_FALSE(p.count("TRIAL", "MISSING"));
}

}  // namespace
}  // namespace rigcast
