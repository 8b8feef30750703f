#include "rigcast/take/wide_csv.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstring>
#include <random>
#include <string>
#include <vector>

#include "test_util.h"

namespace rigcast {
namespace {

Expected<MarkerTake> read_text(const std::string& text, const TakeReadOptions& opt = {},
                               std::vector<std::string>* warnings = nullptr) {
  auto src = memory_source(
      std::span<const uint8_t>(reinterpret_cast<const uint8_t*>(text.data()), text.size()),
      "t.csv");
  return read_wide_csv(*src, opt, warnings);
}

std::string write_to_string(const MarkerTake& take, Status* status) {
  std::FILE* f = std::tmpfile();
  *status = write_wide_csv(take, f);
  std::string s;
  std::rewind(f);
  char buf[65536];
  size_t n;
  while ((n = std::fread(buf, 1, sizeof buf, f)) > 0) s.append(buf, n);
  std::fclose(f);
  return s;
}

void expect_error(const Expected<MarkerTake>& r, const std::string& text) {
  ASSERT_FALSE(r.ok()) << "expected an error containing: " << text;
  EXPECT_EQ(r.status().code(), StatusCode::kInvalidInput);
  EXPECT_NE(r.status().message().find(text), std::string::npos) << r.status().message();
  EXPECT_EQ(r.status().message().find('\n'), std::string::npos) << "one line";
}

const std::string kSmall =
    "Frame,Time,A_x,A_y,A_z,notes,B_X,B_Y,B_Z\n"
    "10,0.00,1,2,3,hello,4,5,6\n"
    "11,0.01,NA,2,3,,4,5,6\n"
    "12,0.02,7,8,9,x,,,\n"
    "13,0.03,1.5,-2.5,1e2,y,0,0,0\n";

TEST(WideCsv, ReadsSmallFileAnalytically) {
  std::vector<std::string> warnings;
  Expected<MarkerTake> r = read_text(kSmall, {}, &warnings);
  ASSERT_TRUE(r.ok()) << r.status().message();
  const MarkerTake& t = *r;
  EXPECT_TRUE(t.Validate().ok());
  EXPECT_EQ(t.names, (std::vector<std::string>{"A", "B"}));
  EXPECT_EQ(t.first_frame, 10);
  EXPECT_EQ(t.rate_hz, 100.0);  // 3 intervals over 0.03 s
  ASSERT_EQ(t.frame_count(), 4);
  EXPECT_EQ(t.positions(0, 0), 1.0);
  EXPECT_EQ(t.positions(5, 0), 6.0);
  EXPECT_EQ(t.positions(2, 3), 100.0);
  EXPECT_EQ(t.positions(1, 3), -2.5);
  // NA in one coordinate, or all three empty: missing; the other two rows are NaN too.
  EXPECT_EQ(t.valid(0, 1), 0);
  EXPECT_TRUE(std::isnan(t.positions(1, 1)));
  EXPECT_EQ(t.valid(1, 2), 0);
  EXPECT_EQ(t.missing_count(), 2);
  EXPECT_EQ(t.metadata.at("source_format"), "csv");
  EXPECT_EQ(t.metadata.at("original_units"), "mm");
  ASSERT_EQ(warnings.size(), 1u);  // ONE warning for the ignored column
  EXPECT_NE(warnings[0].find("ignored 1 column(s)"), std::string::npos) << warnings[0];
  EXPECT_NE(warnings[0].find("'notes'"), std::string::npos) << warnings[0];
}

TEST(WideCsv, SemicolonsNoTimeNoFrame) {
  std::vector<std::string> warnings;
  Expected<MarkerTake> r = read_text("P_x;P_y;P_z\n1;2;3\n4;5;6\n", {}, &warnings);
  ASSERT_TRUE(r.ok()) << r.status().message();
  EXPECT_EQ(r->names, (std::vector<std::string>{"P"}));
  EXPECT_EQ(r->first_frame, 1);
  EXPECT_EQ(r->rate_hz, 0.0);
  EXPECT_EQ(r->positions(2, 1), 6.0);
  ASSERT_EQ(warnings.size(), 1u);
  EXPECT_NE(warnings[0].find("frame rate unknown; pass option 'rate'"), std::string::npos);
}

TEST(WideCsv, UnitsScaleAndRateOptions) {
  TakeReadOptions opt;
  opt.units = "cm";
  Expected<MarkerTake> cm = read_text(kSmall, opt);
  ASSERT_TRUE(cm.ok());
  EXPECT_EQ(cm->positions(5, 0), 60.0);  // 6 cm
  EXPECT_EQ(cm->metadata.at("original_units"), "cm");
  opt.units = "m";
  opt.scale = 0.5;
  opt.rate_hz = 30;
  Expected<MarkerTake> m = read_text(kSmall, opt);
  ASSERT_TRUE(m.ok());
  EXPECT_EQ(m->positions(5, 0), 3000.0);
  EXPECT_EQ(m->rate_hz, 30.0);
  opt = {};
  opt.scale = -1;
  expect_error(read_text(kSmall, opt), "scale option");
}

TEST(WideCsv, RateFromTimeIsRounded) {
  // Times printed to 6 decimals at 120 Hz: the raw estimate is 120.0048...
  std::string text = "time,a_x,a_y,a_z\n";
  for (int i = 0; i < 1000; ++i) {
    char row[64];
    std::snprintf(row, sizeof row, "%.6f,1,2,3\n", i / 120.0);
    text += row;
  }
  Expected<MarkerTake> r = read_text(text);
  ASSERT_TRUE(r.ok()) << r.status().message();
  EXPECT_EQ(r->rate_hz, 120.0);
  EXPECT_EQ(r->names, (std::vector<std::string>{"a"}));
}

TEST(WideCsv, ErrorMismatchedColumns) {
  expect_error(read_text("frame,A_x,A_y,A_z\n1,1,2,3\n2,1,2\n"),
               "t.csv: line 3: mismatched CSV columns: expected 4 fields as in the header, "
               "found 3");
  expect_error(read_text("frame,A_x,A_y,A_z\n1,1,2,3,\n"),
               "line 2: mismatched CSV columns: expected 4 fields as in the header, found 5");
}

TEST(WideCsv, ErrorValues) {
  expect_error(read_text("frame,A_x,A_y,A_z\n1,1,2,3\n2,1,two,3\n"),
               "t.csv: line 3: marker 'A' y (column 3): expected a number, found 'two'");
  expect_error(read_text("frame,A_x,A_y,A_z\n1.5,1,2,3\n"),
               "line 2: frame: expected an integer frame number, found '1.5'");
  expect_error(read_text("x,y,z\n1,2,3\n"), "line 1: header: expected <marker>_x,<marker>_y");
  expect_error(read_text(""), "line 1: header");
  expect_error(read_text("frame,_x,_y,_z\n1,1,2,3\n"),
               "line 1: column 2: expected a marker name before _x, found '_x'");
}

TEST(WideCsv, DuplicatesRenamedAndIncompleteTriplesIgnored) {
  std::vector<std::string> warnings;
  Expected<MarkerTake> r =
      read_text("A_x,A_y,A_z,A_x,A_y,A_z,C_x,C_y\n1,2,3,4,5,6,7,8\n", {}, &warnings);
  ASSERT_TRUE(r.ok()) << r.status().message();
  EXPECT_EQ(r->names, (std::vector<std::string>{"A", "A_2"}));
  EXPECT_EQ(r->positions(3, 0), 4.0);
  ASSERT_EQ(warnings.size(), 3u);
  EXPECT_NE(warnings[0].find("ignored 2 column(s)"), std::string::npos) << warnings[0];
  EXPECT_NE(warnings[0].find("'C_x', 'C_y'"), std::string::npos) << warnings[0];
  EXPECT_NE(warnings[2].find("duplicate marker name"), std::string::npos) << warnings[2];
}

MarkerTake sample_take(double rate) {
  std::mt19937 rng(3);
  std::uniform_real_distribution<float> u(-1.0f, 1.0f);
  MarkerTake t = make_empty_take({"CL7", "BL7", "jaw"}, 40);
  t.rate_hz = rate;
  t.first_frame = 800;
  for (int f = 0; f < 40; ++f)
    for (int r = 0; r < 9; ++r) t.positions(r, f) = static_cast<double>(u(rng));
  t.positions(4, 5) = 1.0 / 3.0;
  update_validity(t);
  set_missing(t, 0, 0);
  set_missing(t, 1, 17);
  set_missing(t, 2, 39);
  return t;
}

void expect_same_take(const MarkerTake& a, const MarkerTake& b) {
  EXPECT_EQ(a.names, b.names);
  EXPECT_EQ(a.rate_hz, b.rate_hz);
  EXPECT_EQ(a.first_frame, b.first_frame);
  ASSERT_EQ(a.positions.rows(), b.positions.rows());
  ASSERT_EQ(a.positions.cols(), b.positions.cols());
  EXPECT_TRUE((a.valid == b.valid).all());
  for (Eigen::Index f = 0; f < a.positions.cols(); ++f)
    for (Eigen::Index r = 0; r < a.positions.rows(); ++r) {
      const double x = a.positions(r, f), y = b.positions(r, f);
      if (std::isnan(x)) {
        ASSERT_TRUE(std::isnan(y)) << r << "," << f;
      } else {
        ASSERT_EQ(std::memcmp(&x, &y, sizeof x), 0) << r << "," << f << ": " << x << " " << y;
      }
    }
}

TEST(WideCsv, RoundTripIsExact) {
  for (const double rate : {59.94, 120.0, 1000.0}) {
    const MarkerTake t = sample_take(rate);
    Status s;
    const std::string text = write_to_string(t, &s);
    ASSERT_TRUE(s.ok()) << s.message();
    EXPECT_EQ(text.rfind("frame,time,CL7_x,CL7_y,CL7_z,BL7_x,", 0), 0u);
    std::vector<std::string> warnings;
    Expected<MarkerTake> back = read_text(text, {}, &warnings);
    ASSERT_TRUE(back.ok()) << back.status().message();
    expect_same_take(t, *back);
    EXPECT_EQ(back->missing_count(), 3);
    EXPECT_TRUE(warnings.empty()) << warnings.front();
  }
}

TEST(WideCsv, RoundTripUnknownRate) {
  const MarkerTake t = sample_take(0.0);
  Status s;
  const std::string text = write_to_string(t, &s);
  ASSERT_TRUE(s.ok()) << s.message();
  EXPECT_NE(text.find("\n800,,,,,"), std::string::npos);  // empty time, CL7 missing
  std::vector<std::string> warnings;
  Expected<MarkerTake> back = read_text(text, {}, &warnings);
  ASSERT_TRUE(back.ok()) << back.status().message();
  expect_same_take(t, *back);
  ASSERT_EQ(warnings.size(), 1u);
  EXPECT_NE(warnings[0].find("frame rate unknown"), std::string::npos);
}

TEST(WideCsv, WriterRejectsNamesThatBreakTheHeader) {
  MarkerTake t = sample_take(60);
  t.names[2] = "a,b";
  Status s;
  write_to_string(t, &s);
  EXPECT_FALSE(s.ok());
  EXPECT_EQ(s.code(), StatusCode::kInvalidInput);
}

TEST(WideCsv, ConformanceBlenderFaceSubject01) {
  RIGCAST_REQUIRE_SHARED_DATA();
  auto src = open_file_source(shared + "/mocap/blenderface/Subject_01.csv");
  ASSERT_TRUE(src.ok()) << src.status().message();
  std::vector<std::string> warnings;
  Expected<MarkerTake> r = read_wide_csv(**src, {}, &warnings);
  ASSERT_TRUE(r.ok()) << r.status().message();
  const MarkerTake& t = *r;
  EXPECT_TRUE(t.Validate().ok());
  EXPECT_EQ(t.marker_count(), 16);
  EXPECT_EQ(t.frame_count(), 1714);
  EXPECT_EQ(t.missing_count(), 13808);  // independent Python count
  EXPECT_EQ(t.first_frame, 1);
  EXPECT_EQ(t.rate_hz, 0.0);
  EXPECT_EQ(t.names.front(), "CL7");
  ASSERT_EQ(warnings.size(), 2u);
  EXPECT_NE(warnings[0].find("'Stimulustype'"), std::string::npos) << warnings[0];
  EXPECT_NE(warnings[1].find("frame rate unknown; pass option 'rate'"), std::string::npos);
  const int f = static_cast<int>(800 - t.first_frame);  // the row with Frame 800
  ASSERT_EQ(t.valid(0, f), 1);
  EXPECT_EQ(t.positions(0, f), -0.18874520063400269);
  EXPECT_EQ(t.positions(1, f), -0.2221827507019043);
  EXPECT_EQ(t.positions(2, f), -0.11583328247070312);

  // BlenderFace's own scale: mm = value * 8 / GlueDotDiameter (0.04328 for subject 1).
  TakeReadOptions opt;
  opt.scale = 8 / 0.04328;
  Expected<MarkerTake> mm = read_wide_csv(**src, opt, nullptr);
  ASSERT_TRUE(mm.ok());
  EXPECT_EQ(mm->positions(0, f), -0.18874520063400269 * (8 / 0.04328));
  EXPECT_NEAR(mm->positions(0, f), -34.888, 1e-3);

  Status s;
  const std::string text = write_to_string(t, &s);
  ASSERT_TRUE(s.ok()) << s.message();
  Expected<MarkerTake> back = read_text(text);
  ASSERT_TRUE(back.ok()) << back.status().message();
  expect_same_take(t, *back);
}

}  // namespace
}  // namespace rigcast
