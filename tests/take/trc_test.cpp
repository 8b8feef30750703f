#include "rigcast/take/trc.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstring>
#include <limits>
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
      "t.trc");
  return read_trc(*src, opt, warnings);
}

std::string write_to_string(const MarkerTake& take, Status* status) {
  std::FILE* f = std::tmpfile();
  *status = write_trc(take, f);
  std::string s;
  std::rewind(f);
  char buf[65536];
  size_t n;
  while ((n = std::fread(buf, 1, sizeof buf, f)) > 0) s.append(buf, n);
  std::fclose(f);
  return s;
}

// Header for markers A and B (2 markers), then `rows` appended.
std::string small_trc(const std::string& rows, const std::string& units = "mm",
                      const std::string& num_frames = "3", const std::string& num_markers = "2",
                      const std::string& rate = "100.00",
                      const std::string& names = "Frame#\tTime\tA\t\t\tB\t\t") {
  return "PathFileType\t4\t(X/Y/Z)\tsmall.trc\n"
         "DataRate\tCameraRate\tNumFrames\tNumMarkers\tUnits\tOrigDataRate\tOrigDataStartFrame\t"
         "OrigNumFrames\n" +
         rate + "\t" + rate + "\t" + num_frames + "\t" + num_markers + "\t" + units + "\t" + rate +
         "\t5\t3\n" + names + "\n\t\tX1\tY1\tZ1\tX2\tY2\tZ2\n\n" + rows;
}

const std::string kRows =
    "5\t0.00\t1.5\t2\t-3\t10\t20\t30\n"
    "6\t0.01\t1.25\t\t-3\tNaN\tNaN\tNaN\n"
    "7\t0.02\t4\t5\t6\t7\t8\t9\n";

void expect_error(const Expected<MarkerTake>& r, const std::string& text) {
  ASSERT_FALSE(r.ok()) << "expected an error containing: " << text;
  EXPECT_EQ(r.status().code(), StatusCode::kInvalidInput);
  EXPECT_NE(r.status().message().find(text), std::string::npos) << r.status().message();
  EXPECT_EQ(r.status().message().find('\n'), std::string::npos) << "one line";
  EXPECT_EQ(r.status().message().rfind("t.trc: ", 0), 0u) << "names the file";
}

TEST(Trc, ReadsSmallFileAnalytically) {
  std::vector<std::string> warnings;
  Expected<MarkerTake> r = read_text(small_trc(kRows), {}, &warnings);
  ASSERT_TRUE(r.ok()) << r.status().message();
  const MarkerTake& t = *r;
  EXPECT_TRUE(t.Validate().ok());
  EXPECT_EQ(t.names, (std::vector<std::string>{"A", "B"}));
  EXPECT_EQ(t.rate_hz, 100.0);
  EXPECT_EQ(t.first_frame, 5);
  ASSERT_EQ(t.frame_count(), 3);
  EXPECT_EQ(t.positions(0, 0), 1.5);
  EXPECT_EQ(t.positions(2, 0), -3.0);
  EXPECT_EQ(t.positions(5, 0), 30.0);
  EXPECT_EQ(t.positions(4, 2), 8.0);
  // Frame 6: A has an empty field, B is NaN: both missing, all three coordinates NaN.
  EXPECT_EQ(t.valid(0, 1), 0);
  EXPECT_EQ(t.valid(1, 1), 0);
  EXPECT_TRUE(std::isnan(t.positions(0, 1)));
  EXPECT_EQ(t.missing_count(), 2);
  EXPECT_EQ(t.metadata.at("source_format"), "trc");
  EXPECT_EQ(t.metadata.at("original_units"), "mm");
  EXPECT_EQ(t.metadata.at("take_name"), "small.trc");
  EXPECT_TRUE(warnings.empty()) << warnings.front();
}

TEST(Trc, ConvertsUnitsAndAppliesOptions) {
  Expected<MarkerTake> cm = read_text(small_trc(kRows, "cm"));
  ASSERT_TRUE(cm.ok()) << cm.status().message();
  EXPECT_EQ(cm->positions(0, 0), 15.0);  // 1.5 cm
  EXPECT_EQ(cm->positions(5, 0), 300.0);
  EXPECT_EQ(cm->metadata.at("original_units"), "cm");
  Expected<MarkerTake> m = read_text(small_trc(kRows, "m"));
  ASSERT_TRUE(m.ok());
  EXPECT_EQ(m->positions(5, 0), 30000.0);
  TakeReadOptions opt;
  opt.units = "cm";  // differs from the file's mm: refused, as a silent 10x would be
  opt.scale = 2.0;
  opt.rate_hz = 250;
  expect_error(read_text(small_trc(kRows), opt),
               "line 3: Units: the file declares 'mm'; option 'units' 'cm' would scale it by 10 "
               "(drop option 'units', or add option 'override_units' if the declaration is "
               "wrong)");
  opt.units = "Millimeters";  // the same units, spelled otherwise: fine
  Expected<MarkerTake> same = read_text(small_trc(kRows), opt);
  ASSERT_TRUE(same.ok()) << same.status().message();
  EXPECT_EQ(same->positions(5, 0), 60.0);
  EXPECT_EQ(same->metadata.at("units_source"), "file");
  opt.units = "cm";
  opt.override_units = true;  // the user knows the declaration is wrong
  Expected<MarkerTake> o = read_text(small_trc(kRows), opt);
  ASSERT_TRUE(o.ok());
  EXPECT_EQ(o->metadata.at("units_source"), "option");
  EXPECT_EQ(o->positions(5, 0), 600.0);
  EXPECT_EQ(o->rate_hz, 250.0);
  EXPECT_EQ(o->metadata.at("original_units"), "cm");
  opt = {};
  opt.units = "parsec";
  expect_error(read_text(small_trc(kRows), opt), "option 'units': expected mm, cm, m or in");
}

TEST(Trc, AcceptsPaddingVariants) {
  // Names row without trailing tabs, a trailing empty field on data rows, CRLF, no blank line.
  std::string text = small_trc("", "mm", "2", "2", "100", "Frame#\tTime\tA\t\t\tB");
  text.pop_back();  // drop the blank line
  text += "1\t0\t1\t2\t3\t4\t5\t6\t\r\n2\t0.01\t1\t2\t3\t4\t5\t6\r\n";
  Expected<MarkerTake> r = read_text(text);
  ASSERT_TRUE(r.ok()) << r.status().message();
  EXPECT_EQ(r->frame_count(), 2);
  EXPECT_EQ(r->positions(5, 1), 6.0);
}

MarkerTake sample_take() {
  std::mt19937 rng(7);
  std::uniform_real_distribution<float> u(-900.0f, 900.0f);
  MarkerTake t = make_empty_take({"ForeHead_M", "Chin", "Mouth Up"}, 50);
  t.rate_hz = 59.94;
  t.first_frame = 7;
  for (int f = 0; f < 50; ++f)
    for (int r = 0; r < 9; ++r) t.positions(r, f) = static_cast<double>(u(rng));  // C3D floats
  t.positions(0, 1) = 0.1 + 0.2;  // a full double, not from a float
  t.positions(1, 2) = -1e-300;
  update_validity(t);
  set_missing(t, 0, 0);
  set_missing(t, 2, 49);
  set_missing(t, 0, 10);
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

TEST(Trc, RoundTripIsExact) {
  const MarkerTake t = sample_take();
  Status s;
  const std::string text = write_to_string(t, &s);
  ASSERT_TRUE(s.ok()) << s.message();
  std::vector<std::string> warnings;
  Expected<MarkerTake> back = read_text(text, {}, &warnings);
  ASSERT_TRUE(back.ok()) << back.status().message();
  expect_same_take(t, *back);
  EXPECT_EQ(back->missing_count(), 3);
  EXPECT_TRUE(warnings.empty());
  // Missing samples are empty fields; the header says mm and the first frame.
  EXPECT_NE(text.find("\n7\t0\t\t\t\t"), std::string::npos);
  EXPECT_NE(text.find("59.94\t59.94\t50\t3\tmm\t59.94\t7\t50\n"), std::string::npos);
}

TEST(Trc, WriterRejectsBadTakes) {
  MarkerTake t = sample_take();
  t.names[1] = "bad\tname";
  Status s;
  write_to_string(t, &s);
  EXPECT_FALSE(s.ok());
  t = sample_take();
  t.valid(1, 0) = 0;  // disagrees with the coordinates
  write_to_string(t, &s);
  EXPECT_FALSE(s.ok());
}

TEST(Trc, ErrorPathFileType) {
  std::string text = small_trc(kRows);
  text.replace(text.find("\t4\t"), 3, "\t3\t");
  expect_error(read_text(text), "t.trc: line 1: PathFileType: expected 4, found '3'");
  expect_error(read_text("Frame,time\n1,2\n"), "line 1: PathFileType: expected 'PathFileType'");
  expect_error(read_text(""), "line 1: PathFileType");
}

TEST(Trc, ErrorHeaderCounts) {
  expect_error(read_text(small_trc(kRows, "mm", "3", "3")),
               "line 3: NumMarkers: expected 2 (the names on line 4), found 3");
  expect_error(read_text(small_trc(kRows, "mm", "-5")),
               "line 3: NumFrames: expected an integer >= 0, found '-5'");
  expect_error(read_text(small_trc(kRows, "mm", "3.5")),
               "line 3: NumFrames: expected an integer >= 0, found '3.5'");
  expect_error(read_text(small_trc(kRows, "mm", "3", "-2")),
               "line 3: NumMarkers: expected an integer >= 0, found '-2'");
  expect_error(read_text(small_trc(kRows, "mm", "3", "two")),
               "line 3: NumMarkers: expected an integer >= 0, found 'two'");
  expect_error(read_text(small_trc(kRows, "furlong")),
               "line 3: Units: expected mm, cm, m or in, found 'furlong'");
}

TEST(Trc, ErrorDataRate) {
  expect_error(read_text(small_trc(kRows, "mm", "3", "2", "-60")),
               "line 3: DataRate: expected a finite rate >= 0, found '-60'");
  expect_error(read_text(small_trc(kRows, "mm", "3", "2", "inf")),
               "line 3: DataRate: expected a finite rate >= 0, found 'inf'");
  expect_error(read_text(small_trc(kRows, "mm", "3", "2", "NaN")),
               "line 3: DataRate: expected a finite rate >= 0, found 'NaN'");
}

TEST(Trc, HugeNumFramesAllocatesOnlyTheRows) {
  std::vector<std::string> warnings;
  Expected<MarkerTake> r = read_text(small_trc(kRows, "mm", "999999999999"), {}, &warnings);
  ASSERT_TRUE(r.ok()) << r.status().message();
  EXPECT_EQ(r->frame_count(), 3);
  ASSERT_EQ(warnings.size(), 1u);
  EXPECT_NE(warnings[0].find("NumFrames is 999999999999 but the file has 3 data rows"),
            std::string::npos)
      << warnings[0];
}

TEST(Trc, NumFramesDisagreementKeepsRowsAndWarns) {
  std::vector<std::string> warnings;
  Expected<MarkerTake> r = read_text(small_trc(kRows, "mm", "4"), {}, &warnings);
  ASSERT_TRUE(r.ok());
  EXPECT_EQ(r->frame_count(), 3);
  ASSERT_EQ(warnings.size(), 1u);
  EXPECT_NE(warnings[0].find("NumFrames is 4"), std::string::npos);
}

TEST(Trc, ErrorDataRowFieldCount) {
  expect_error(read_text(small_trc("5\t0\t1\t2\t3\t4\t5\n")),
               "line 7: data row: expected 8 fields (Frame#, Time and 3 x 2 coordinates), found 7");
  expect_error(read_text(small_trc("5\t0\t1\t2\t3\t4\t5\t6\t7\n")),
               "line 7: data row: expected 8 fields");
  expect_error(read_text(small_trc("5\t0\t1\t2\t3\t4\t5\t6\t\t\n")), "found 10");
}

TEST(Trc, ErrorNonNumericValue) {
  expect_error(read_text(small_trc(kRows + "8\t0.03\t1\t2\t3\t4\tabc\t6\n")),
               "t.trc: line 10: marker 'B' y (column 7): expected a number, found 'abc'");
  expect_error(read_text(small_trc("x\t0\t1\t2\t3\t4\t5\t6\n")),
               "line 7: Frame#: expected an integer frame number, found 'x'");
  expect_error(read_text(small_trc("1\t0\t1\t2\tinf\t4\t5\t6\n")),
               "marker 'A' z (column 5): expected a number, found 'inf'");
}

TEST(Trc, ErrorNames) {
  expect_error(read_text(small_trc(kRows, "mm", "3", "2", "100", "Frame#\tTime\t\t\t\tB\t\t")),
               "line 4: marker 1 name (column 3): expected a name, found an empty field");
  expect_error(read_text(small_trc(kRows, "mm", "3", "2", "100", "Frame#\tTime\tA\tA2\t\tB\t\t")),
               "line 4: column 4: expected an empty field after marker name 'A', found 'A2'");
  expect_error(read_text(small_trc(kRows, "mm", "3", "0", "100", "Frame#\tTime\t\t")),
               "line 4: marker names: expected at least one name, found none");
}

TEST(Trc, DuplicateNamesAreRenamedWithAWarning) {
  std::vector<std::string> warnings;
  Expected<MarkerTake> r = read_text(
      small_trc(kRows, "mm", "3", "2", "100", "Frame#\tTime\tA\t\t\tA\t\t"), {}, &warnings);
  ASSERT_TRUE(r.ok()) << r.status().message();
  EXPECT_EQ(r->names, (std::vector<std::string>{"A", "A_2"}));
  ASSERT_EQ(warnings.size(), 1u);
  EXPECT_NE(warnings[0].find("1 duplicate marker name(s) renamed"), std::string::npos);
}

TEST(Trc, ConformanceCheeksMoCap) {
  RIGCAST_REQUIRE_SHARED_DATA();
  auto src = open_file_source(shared + "/mocap/animface/CheeksMoCap.trc");
  ASSERT_TRUE(src.ok()) << src.status().message();
  std::vector<std::string> warnings;
  Expected<MarkerTake> r = read_trc(**src, {}, &warnings);
  ASSERT_TRUE(r.ok()) << r.status().message();
  const MarkerTake& t = *r;
  EXPECT_TRUE(t.Validate().ok());
  EXPECT_EQ(t.marker_count(), 41);
  EXPECT_EQ(t.frame_count(), 1499);
  EXPECT_EQ(t.missing_count(), 0);
  EXPECT_EQ(t.rate_hz, 60.0);
  EXPECT_EQ(t.first_frame, 1);
  EXPECT_TRUE(warnings.empty()) << warnings.front();
  EXPECT_EQ(t.names.front(), "ForeHead_M");
  EXPECT_EQ(t.names.back(), "Chin_L2");
  EXPECT_EQ(t.positions(0, 0), 137.01833);
  EXPECT_EQ(t.positions(1, 0), 840.85211);
  EXPECT_EQ(t.positions(2, 0), 35.42926);
  // Last row, last marker (Chin_L2): 191.04973 688.00854 3.11891.
  EXPECT_EQ(t.positions(120, 1498), 191.04973);
  EXPECT_EQ(t.positions(122, 1498), 3.11891);

  // And back through the writer, bit for bit.
  Status s;
  const std::string text = write_to_string(t, &s);
  ASSERT_TRUE(s.ok()) << s.message();
  Expected<MarkerTake> back = read_text(text);
  ASSERT_TRUE(back.ok()) << back.status().message();
  expect_same_take(t, *back);
}

TEST(Trc, ConformanceEyebrowsMoCap) {
  RIGCAST_REQUIRE_SHARED_DATA();
  auto src = open_file_source(shared + "/mocap/animface/EyebrowsMoCap.trc");
  ASSERT_TRUE(src.ok()) << src.status().message();
  Expected<MarkerTake> r = read_trc(**src, {}, nullptr);
  ASSERT_TRUE(r.ok()) << r.status().message();
  EXPECT_EQ(r->marker_count(), 41);
  EXPECT_EQ(r->frame_count(), 902);
  EXPECT_EQ(r->missing_count(), 0);
}

}  // namespace
}  // namespace rigcast
