#include "rigcast/take/take_io.h"

#include <gtest/gtest.h>

#include <cmath>
#include <fstream>

#include "test_util.h"

namespace rigcast {
namespace {

// Three markers 150 mm apart (a face) in `unit_per_mm` units per mm, 4 frames.
std::string face_csv(double unit_per_mm) {
  std::string s = "Frame,Time,A_x,A_y,A_z,B_x,B_y,B_z,C_x,C_y,C_z\n";
  for (int f = 0; f < 4; ++f) {
    char row[256];
    const double u = unit_per_mm;
    std::snprintf(row, sizeof row, "%d,%g,%g,%g,%g,%g,%g,%g,%g,%g,%g\n", f, 0.01 * f, 0.0, 0.0, 0.0,
                  150 * u, 0.0, 0.0, 75 * u, 100 * u, (10 + f) * u);
    s += row;
  }
  return s;
}

Expected<MarkerTake> read_text(const std::string& text, const TakeReadOptions& opt,
                               std::vector<std::string>* warnings) {
  const std::span<const uint8_t> bytes(reinterpret_cast<const uint8_t*>(text.data()), text.size());
  return read_take(*memory_source(bytes, "face.csv"), opt, warnings);
}

TEST(ReadTake, SaysWhenAssumedMillimetresLookLikeAnotherUnit) {
  std::vector<std::string> warnings;
  auto mm = read_text(face_csv(1.0), {}, &warnings);
  ASSERT_TRUE(mm.ok()) << mm.status().message();
  EXPECT_EQ(mm->metadata.at("units_source"), "assumed");
  EXPECT_TRUE(warnings.empty()) << warnings[0];  // 150 mm: a face

  auto m = read_text(face_csv(0.001), {}, &warnings);
  ASSERT_TRUE(m.ok());
  ASSERT_EQ(warnings.size(), 1u);
  EXPECT_EQ(warnings[0],
            "face.csv: assumed mm (the file declares no units), but its markers span 0.15 mm "
            "where a face is 100-300 mm wide; it looks like m: give the file's units (option "
            "'units'), or its scale (option 'scale')");
  warnings.clear();
  TakeReadOptions scaled;
  scaled.scale = 1000;  // the caller's own factor: no guess
  ASSERT_TRUE(read_text(face_csv(0.001), scaled, &warnings).ok());
  EXPECT_TRUE(warnings.empty());
  warnings.clear();
  auto in = read_text(face_csv(1 / 25.4), {}, &warnings);
  ASSERT_EQ(warnings.size(), 1u);
  EXPECT_NE(warnings[0].find("span 5.91 mm where a face is 100-300 mm wide; it looks like in:"),
            std::string::npos)
      << warnings[0];  // 59 mm in cm is no face either

  warnings.clear();
  TakeReadOptions opt;
  opt.units = "m";
  auto given = read_text(face_csv(0.001), opt, &warnings);
  ASSERT_TRUE(given.ok());
  EXPECT_TRUE(warnings.empty());
  EXPECT_NEAR(given->positions(3, 0), 150.0, 1e-9);  // B_x
  EXPECT_EQ(given->metadata.at("units_source"), "option");
}

TEST(ReadTake, AnUnusualRateIsReadWithAWarning) {
  for (const double rate : {1.0, 1000.0, 60.0}) {
    TakeReadOptions opt;
    opt.rate_hz = rate;
    std::vector<std::string> warnings;
    ASSERT_TRUE(read_text(face_csv(1.0), opt, &warnings).ok());
    if (rate == 60.0) {
      EXPECT_TRUE(warnings.empty()) << warnings[0];
      continue;
    }
    ASSERT_EQ(warnings.size(), 1u) << rate;
    char want[128];
    std::snprintf(want, sizeof want, "face.csv: rate %g Hz is unusual for motion capture", rate);
    EXPECT_EQ(warnings[0].rfind(want, 0), 0u) << warnings[0];
  }
}

TEST(ReadTake, UnitsOptionNeverSilentlyReplacesAC3dDeclaration) {
  test::TempDir dir;
  MarkerTake take;
  take.names = {"A", "B", "C"};
  take.rate_hz = 100;
  take.positions = Eigen::MatrixXd::Zero(9, 2);
  take.positions(3, 0) = take.positions(3, 1) = 150;
  take.positions(7, 0) = take.positions(7, 1) = 100;
  take.valid = ValidityMask::Ones(3, 2);
  const std::string c3d = dir.file("t.c3d");
  ASSERT_TRUE(write_take(take, c3d).ok());
  std::vector<std::string> warnings;
  auto plain = read_take(c3d, {}, &warnings);
  ASSERT_TRUE(plain.ok()) << plain.status().message();
  EXPECT_EQ(plain->metadata.at("units_source"), "file");
  EXPECT_TRUE(warnings.empty());

  TakeReadOptions opt;
  opt.units = "m";
  auto refused = read_take(c3d, opt, &warnings);
  ASSERT_FALSE(refused.ok());
  EXPECT_EQ(refused.status().message(),
            c3d +
                ": POINT:UNITS: the file declares 'mm'; option 'units' 'm' would scale it by "
                "1000 (drop option 'units', or add option 'override_units' if the declaration "
                "is wrong)");
  opt.units = "millimetres";
  auto same = read_take(c3d, opt, &warnings);
  ASSERT_TRUE(same.ok()) << same.status().message();
  EXPECT_NEAR(same->positions(3, 0), 150.0, 1e-4);
  opt.units = "cm";
  opt.override_units = true;
  auto over = read_take(c3d, opt, &warnings);
  ASSERT_TRUE(over.ok()) << over.status().message();
  EXPECT_NEAR(over->positions(3, 0), 1500.0, 1e-3);
  EXPECT_EQ(over->metadata.at("units_source"), "option");
}

}  // namespace
}  // namespace rigcast
