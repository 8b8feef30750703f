#include "rigcast/take/text_lines.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <limits>
#include <random>
#include <string>
#include <vector>

namespace rigcast::text {
namespace {

std::vector<std::string> all_lines(std::string_view s) {
  LineReader r(s);
  std::vector<std::string> out;
  std::string_view line;
  while (r.next(&line)) out.emplace_back(line);
  return out;
}

TEST(TextLines, LineEndings) {
  EXPECT_EQ(all_lines("a\nb\r\nc"), (std::vector<std::string>{"a", "b", "c"}));
  EXPECT_EQ(all_lines("a\n"), (std::vector<std::string>{"a"}));
  EXPECT_EQ(all_lines("a\r\n\r\n"), (std::vector<std::string>{"a", ""}));
  EXPECT_EQ(all_lines("\n\n"), (std::vector<std::string>{"", ""}));
  EXPECT_TRUE(all_lines("").empty());
  LineReader r("x\ny\nz");
  std::string_view line;
  ASSERT_TRUE(r.next(&line));
  ASSERT_TRUE(r.next(&line));
  EXPECT_EQ(r.line_number(), 2);
  EXPECT_EQ(r.rest(), "z");
  LineReader copy = r;  // copies resume from the same place (the readers' two passes)
  ASSERT_TRUE(copy.next(&line));
  EXPECT_EQ(line, "z");
  EXPECT_EQ(copy.line_number(), 3);
  EXPECT_FALSE(copy.next(&line));
  EXPECT_EQ(r.rest(), "z");
}

TEST(TextLines, SplitFields) {
  std::vector<std::string_view> f;
  split_fields("a,,b", ',', &f);
  EXPECT_EQ(f, (std::vector<std::string_view>{"a", "", "b"}));
  split_fields("", ',', &f);
  EXPECT_EQ(f, (std::vector<std::string_view>{""}));
  split_fields("1\t2\t", '\t', &f);
  EXPECT_EQ(f, (std::vector<std::string_view>{"1", "2", ""}));
  EXPECT_EQ(count_fields("1\t2\t", '\t'), 3u);
  EXPECT_EQ(count_fields("", ';'), 1u);
  split_fields_quoted(R"("a,b", c ,"d",,"")", ',', &f);
  EXPECT_EQ(f, (std::vector<std::string_view>{"a,b", "c", "d", "", ""}));
  EXPECT_EQ(count_newlines("a\nb\n\n"), 3u);
}

TEST(TextLines, ParseNumber) {
  double v = 0;
  EXPECT_EQ(parse_number("1.5", &v), NumberKind::kNumber);
  EXPECT_EQ(v, 1.5);
  EXPECT_EQ(parse_number("  -2e3\t", &v), NumberKind::kNumber);
  EXPECT_EQ(v, -2000.0);
  EXPECT_EQ(parse_number("+4", &v), NumberKind::kNumber);
  EXPECT_EQ(v, 4.0);
  EXPECT_EQ(parse_number(".25", &v), NumberKind::kNumber);
  EXPECT_EQ(v, 0.25);
  EXPECT_EQ(parse_number("0.1", &v), NumberKind::kNumber);
  EXPECT_EQ(v, 0.1);  // correctly rounded, like strtod
  for (const char* missing : {"", "   ", "NA", "na", "NaN", "nan", "-nan", " NaN "})
    EXPECT_EQ(parse_number(missing, &v), NumberKind::kMissing) << "'" << missing << "'";
  for (const char* bad :
       {"abc", "1.5x", "inf", "-Infinity", "1e999", "1,5", "+", "+-1", "--1", "0x10", "1 2", "N/A"})
    EXPECT_EQ(parse_number(bad, &v), NumberKind::kInvalid) << "'" << bad << "'";
}

TEST(TextLines, ParseInt) {
  int64_t v = 0;
  EXPECT_TRUE(parse_int("12", &v));
  EXPECT_EQ(v, 12);
  EXPECT_TRUE(parse_int(" -3 ", &v));
  EXPECT_EQ(v, -3);
  EXPECT_TRUE(parse_int("+7", &v));
  EXPECT_EQ(v, 7);
  EXPECT_TRUE(parse_int("12.0", &v));
  EXPECT_EQ(v, 12);
  for (const char* bad : {"12.5", "", "NA", "abc", "99999999999999999999", "1e30", "nan"})
    EXPECT_FALSE(parse_int(bad, &v)) << "'" << bad << "'";
}

TEST(TextLines, ShortestNumberRoundTripsExactly) {
  std::mt19937_64 rng(42);
  std::uniform_real_distribution<double> mm(-3000.0, 3000.0);
  std::string s;
  for (int i = 0; i < 20000; ++i) {
    // Half of them come from float data (C3D), half are full doubles.
    const double x = (i % 2) ? mm(rng) : static_cast<double>(static_cast<float>(mm(rng)));
    s.clear();
    append_number(x, &s);
    double back = 0;
    ASSERT_EQ(parse_number(s, &back), NumberKind::kNumber) << s;
    ASSERT_EQ(std::memcmp(&back, &x, sizeof x), 0) << s;
  }
  s.clear();
  append_number(std::numeric_limits<double>::quiet_NaN(), &s);
  EXPECT_EQ(s, "");
  append_number(137.01833, &s);
  EXPECT_EQ(s, "137.01833");
  s.clear();
  append_number(-0.18874520063400269, &s);
  EXPECT_EQ(s, "-0.18874520063400269");  // this one needs all 17 digits
}

TEST(TextLines, MessagesAreOneLine) {
  EXPECT_EQ(quote_for_message("a\tb\nc"), "'a\\tb\\x0ac'");
  EXPECT_EQ(quote_for_message(std::string(50, 'x')), "'" + std::string(40, 'x') + "...'");
  const Status s = field_error("f.trc", 7, "DataRate", "a finite rate >= 0", "'-1'");
  EXPECT_EQ(s.code(), StatusCode::kInvalidInput);
  EXPECT_EQ(s.message(), "f.trc: line 7: DataRate: expected a finite rate >= 0, found '-1'");
}

TEST(TextLines, UnitFactorAndOptions) {
  TakeReadOptions opt;
  std::string used;
  Expected<double> f = unit_factor(opt, "cm", "x", 3, "Units", &used);
  ASSERT_TRUE(f.ok());
  EXPECT_EQ(*f, 10.0);
  EXPECT_EQ(used, "cm");
  f = unit_factor(opt, "", "x", 3, "Units", &used);
  ASSERT_TRUE(f.ok());
  EXPECT_EQ(*f, 1.0);
  EXPECT_EQ(used, "mm");
  opt.units = "m";
  opt.scale = 2.0;
  std::string source;
  f = unit_factor(opt, "cm", "x", 3, "Units", &used, &source);
  ASSERT_FALSE(f.ok());  // a declaration is not silently replaced
  EXPECT_NE(f.status().message().find("x: line 3: Units: the file declares 'cm'; option 'units' "
                                      "'m' would scale it by 100"),
            std::string::npos)
      << f.status().message();
  f = unit_factor(opt, "", "x", 3, "Units", &used, &source);  // nothing declared: the option
  ASSERT_TRUE(f.ok());
  EXPECT_EQ(*f, 2000.0);
  EXPECT_EQ(source, "option");
  opt.override_units = true;
  f = unit_factor(opt, "cm", "x", 3, "Units", &used, &source);
  ASSERT_TRUE(f.ok());
  EXPECT_EQ(*f, 2000.0);
  EXPECT_EQ(used, "m");
  EXPECT_EQ(source, "option");
  opt.units.clear();
  f = unit_factor(opt, "", "x", 3, "Units", &used, &source);
  ASSERT_TRUE(f.ok());
  EXPECT_EQ(source, "assumed");
  opt = {};
  f = unit_factor(opt, "furlong", "x", 3, "Units", &used);
  ASSERT_FALSE(f.ok());
  EXPECT_EQ(f.status().message(), "x: line 3: Units: expected mm, cm, m or in, found 'furlong'");
  opt.scale = 0;
  EXPECT_FALSE(check_read_options(opt, "x").ok());
  opt.scale = 1;
  opt.rate_hz = std::numeric_limits<double>::infinity();
  EXPECT_FALSE(check_read_options(opt, "x").ok());
  opt.rate_hz = 0;
  EXPECT_TRUE(check_read_options(opt, "x").ok());
}

RowLayout two_marker_layout() {
  RowLayout l;
  l.delim = ',';
  l.field_count = 8;
  l.frame_col = 0;
  l.time_col = 1;
  l.coord_cols = {2, 3, 4, 5, 6, 7};
  l.names = {"A", "B"};
  return l;
}

TEST(TextLines, ParseMarkerRows) {
  RowLayout l = two_marker_layout();
  l.factor = 10.0;
  const std::string data = "5,0.5,1,2,3,4,5,6\n\n6,0.6,1.5,,3,NA,5,6\r\n7,,7,8,9,1,2,3";
  MarkerRows r;
  ASSERT_TRUE(parse_marker_rows(LineReader(data), l, "f", &r).ok());
  ASSERT_EQ(r.positions.rows(), 6);
  ASSERT_EQ(r.positions.cols(), 3);
  EXPECT_EQ(r.first_frame, 5);
  EXPECT_EQ(r.frame_gap_line, 0);
  EXPECT_EQ(r.first_time, 0.5);
  EXPECT_TRUE(std::isnan(r.last_time));  // empty time in the last row
  EXPECT_EQ(r.positions(0, 0), 10.0);
  EXPECT_EQ(r.positions(5, 0), 60.0);
  EXPECT_EQ(r.positions(3, 2), 10.0);
  // One missing coordinate makes the whole sample missing.
  EXPECT_TRUE(std::isnan(r.positions(0, 1)) && std::isnan(r.positions(1, 1)) &&
              std::isnan(r.positions(2, 1)));
  EXPECT_TRUE(std::isnan(r.positions(3, 1)) && std::isnan(r.positions(5, 1)));
  EXPECT_EQ(r.valid(0, 0), 1);
  EXPECT_EQ(r.valid(0, 1), 0);
  EXPECT_EQ(r.valid(1, 1), 0);
  EXPECT_EQ(r.valid(1, 2), 1);
}

TEST(TextLines, ParseMarkerRowsErrors) {
  const RowLayout l = two_marker_layout();
  MarkerRows r;
  Status s = parse_marker_rows(LineReader("1,0,1,2,3,4,5,6\n2,0,1,2,3,4,5\n"), l, "f", &r);
  EXPECT_EQ(s.message(),
            "f: line 2: mismatched columns: expected 8 fields as in the header, found 7");
  s = parse_marker_rows(LineReader("1,0,1,2,3,4,x5,6\n"), l, "f", &r);
  EXPECT_EQ(s.message(), "f: line 1: marker 'B' y (column 7): expected a number, found 'x5'");
  s = parse_marker_rows(LineReader("1.5,0,1,2,3,4,5,6\n"), l, "f", &r);
  EXPECT_EQ(s.message(), "f: line 1: frame: expected an integer frame number, found '1.5'");
  s = parse_marker_rows(LineReader("1,t,1,2,3,4,5,6\n"), l, "f", &r);
  EXPECT_EQ(s.message(), "f: line 1: time: expected a number, found 't'");
  RowLayout big = l;
  big.factor = 1000;
  s = parse_marker_rows(LineReader("1,0,1e307,2,3,4,5,6\n"), big, "f", &r);
  EXPECT_NE(s.message().find("line 1: marker 'A' x (column 3): expected a number within range"),
            std::string::npos)
      << s.message();
  // A trailing empty field is accepted only where the layout says so.
  RowLayout trc = l;
  EXPECT_FALSE(parse_marker_rows(LineReader("1,0,1,2,3,4,5,6,\n"), trc, "f", &r).ok());
  trc.allow_trailing_empty = true;
  EXPECT_TRUE(parse_marker_rows(LineReader("1,0,1,2,3,4,5,6,\n"), trc, "f", &r).ok());
  EXPECT_FALSE(parse_marker_rows(LineReader("1,0,1,2,3,4,5,6,7\n"), trc, "f", &r).ok());
  // Frame numbers that skip are reported by line.
  ASSERT_TRUE(parse_marker_rows(LineReader("1,0,1,2,3,4,5,6\n3,0,1,2,3,4,5,6\n"), l, "f", &r).ok());
  EXPECT_EQ(r.frame_gap_line, 2);
}

}  // namespace
}  // namespace rigcast::text
