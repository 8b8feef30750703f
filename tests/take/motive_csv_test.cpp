#include "rigcast/take/motive_csv.h"

#include <gtest/gtest.h>

#include <cmath>
#include <string>
#include <vector>

namespace rigcast {
namespace {

Expected<MarkerTake> read_text(const std::string& text, const TakeReadOptions& opt = {},
                               std::vector<std::string>* warnings = nullptr) {
  auto src = memory_source(
      std::span<const uint8_t>(reinterpret_cast<const uint8_t*>(text.data()), text.size()),
      "take.csv");
  return read_motive_csv(*src, opt, warnings);
}

std::string replaced(std::string s, const std::string& from, const std::string& to) {
  const size_t at = s.find(from);
  EXPECT_NE(at, std::string::npos) << from;
  if (at != std::string::npos) s.replace(at, from.size(), to);
  return s;
}

void expect_error(const Expected<MarkerTake>& r, const std::string& text) {
  ASSERT_FALSE(r.ok()) << "expected an error containing: " << text;
  EXPECT_EQ(r.status().code(), StatusCode::kInvalidInput);
  EXPECT_NE(r.status().message().find(text), std::string::npos) << r.status().message();
  EXPECT_EQ(r.status().message().find('\n'), std::string::npos) << "one line";
}

// Header layout of a real Motive 2.x export (Format Version 1.23): GitHub Skylark0924/Rofunc,
// data/MULTIMODAL/optitrack_data/Take 2023-03-29 06.23.40 PM.csv — info line, blank line,
// ",Type,..." / ",Name,..." / ",ID,..." (some IDs quoted) / ",,Rotation...Position" /
// "Frame,Time (Seconds),X,Y,Z,W,...". Shortened to one rigid body (7 columns), one of its
// markers (3), the same marker as a plain Marker (3) and an unlabeled marker (3); numbers ours.
const std::string kRofuncLayout =
    "Format Version,1.23,Take Name,Take 2023-03-29 06.23.40 PM,Take Notes,,Capture Frame Rate,"
    "120.000000,Export Frame Rate,120.000000,Capture Start Time,2023-03-29 06.23.40.520 PM,"
    "Capture Start Frame,87471,Total Frames in Take,3,Total Exported Frames,3,Rotation Type,"
    "Quaternion,Length Units,Millimeters,Coordinate Space,Global\n"
    "\n"
    ",Type,Rigid Body,Rigid Body,Rigid Body,Rigid Body,Rigid Body,Rigid Body,Rigid Body,"
    "Rigid Body Marker,Rigid Body Marker,Rigid Body Marker,Marker,Marker,Marker,Marker,Marker,"
    "Marker\n"
    ",Name,Box,Box,Box,Box,Box,Box,Box,Box:Marker1,Box:Marker1,Box:Marker1,Box:Marker1,"
    "Box:Marker1,Box:Marker1,Unlabeled 1000,Unlabeled 1000,Unlabeled 1000\n"
    ",ID,6375CFCECE1B11ED,6375CFCECE1B11ED,6375CFCECE1B11ED,6375CFCECE1B11ED,6375CFCECE1B11ED,"
    "6375CFCECE1B11ED,6375CFCECE1B11ED,6375CFCECE1B11ED,6375CFCECE1B11ED,6375CFCECE1B11ED,"
    "\"C5B98015CE1B11ED\",\"C5B98015CE1B11ED\",\"C5B98015CE1B11ED\",\"C5B9801DCE1B11ED\","
    "\"C5B9801DCE1B11ED\",\"C5B9801DCE1B11ED\"\n"
    ",,Rotation,Rotation,Rotation,Rotation,Position,Position,Position,Position,Position,"
    "Position,Position,Position,Position,Position,Position,Position\n"
    "Frame,Time (Seconds),X,Y,Z,W,X,Y,Z,X,Y,Z,X,Y,Z,X,Y,Z\n"
    "0,0.000000,0.001108,-0.016831,0.001360,0.999857,173.746262,1087.327515,-162.837524,"
    "357.782715,1083.405884,-401.697815,358.124146,1083.239258,-402.717468,-91.936111,"
    "882.915283,252.950699\n"
    "1,0.008333,0.001096,-0.016669,0.001407,0.999860,173.678802,1087.333008,-162.701797,"
    "357.638550,1083.422241,-401.621338,358.123932,1083.238770,-402.709991,-91.953690,"
    "882.940857,253.000641\n"
    "2,0.016667,0.001094,-0.016841,0.001430,0.999857,173.749924,1087.329712,-162.848709,"
    "357.791779,1083.426514,-401.705139,358.131592,1083.238525,-402.706360,,,\n";

TEST(MotiveCsv, ReadsRofuncLayout) {
  std::vector<std::string> warnings;
  Expected<MarkerTake> r = read_text(kRofuncLayout, {}, &warnings);
  ASSERT_TRUE(r.ok()) << r.status().message();
  const MarkerTake& t = *r;
  EXPECT_TRUE(t.Validate().ok());
  // Only Type == Marker: the rigid body and its solved marker are skipped.
  EXPECT_EQ(t.names, (std::vector<std::string>{"Box:Marker1", "Unlabeled 1000"}));
  EXPECT_EQ(t.rate_hz, 120.0);
  EXPECT_EQ(t.first_frame, 0);
  ASSERT_EQ(t.frame_count(), 3);
  EXPECT_EQ(t.positions(0, 0), 358.124146);
  EXPECT_EQ(t.positions(1, 0), 1083.239258);
  EXPECT_EQ(t.positions(2, 0), -402.717468);
  EXPECT_EQ(t.positions(3, 1), -91.953690);
  EXPECT_EQ(t.positions(5, 1), 253.000641);
  EXPECT_EQ(t.valid(1, 2), 0);  // occluded: empty cells
  EXPECT_TRUE(std::isnan(t.positions(4, 2)));
  EXPECT_EQ(t.missing_count(), 1);
  EXPECT_EQ(t.metadata.at("source_format"), "motive-csv");
  EXPECT_EQ(t.metadata.at("original_units"), "Millimeters");
  EXPECT_EQ(t.metadata.at("take_name"), "Take 2023-03-29 06.23.40 PM");
  EXPECT_EQ(t.metadata.at("motive_format_version"), "1.23");
  ASSERT_EQ(warnings.size(), 1u);
  EXPECT_NE(warnings[0].find("'Rigid Body' x7, 'Rigid Body Marker' x3"), std::string::npos)
      << warnings[0];
}

TEST(MotiveCsv, LengthUnits) {
  Expected<MarkerTake> m = read_text(replaced(kRofuncLayout, "Millimeters", "Meters"));
  ASSERT_TRUE(m.ok()) << m.status().message();
  EXPECT_EQ(m->positions(0, 0), 358.124146 * 1000);
  Expected<MarkerTake> cm = read_text(replaced(kRofuncLayout, "Millimeters", "Centimeters"));
  ASSERT_TRUE(cm.ok()) << cm.status().message();
  EXPECT_EQ(cm->positions(0, 0), 358.124146 * 10);  // a cm file gives 10x
  EXPECT_EQ(cm->metadata.at("original_units"), "Centimeters");
  TakeReadOptions opt;
  opt.units = "mm";  // override the file
  opt.override_units = true;
  opt.rate_hz = 60;
  Expected<MarkerTake> o = read_text(replaced(kRofuncLayout, "Millimeters", "Meters"), opt);
  ASSERT_TRUE(o.ok());
  EXPECT_EQ(o->positions(0, 0), 358.124146);
  EXPECT_EQ(o->rate_hz, 60.0);
  expect_error(read_text(replaced(kRofuncLayout, "Millimeters", "Furlongs")),
               "take.csv: line 1: Length Units: expected mm, cm, m or in, found 'Furlongs'");
}

TEST(MotiveCsv, LabelsInFirstCellParentRowAndErrorColumns) {
  // Labels in the first cell, a Parent row, a rigid body with Mean Marker Error, no blank line.
  const std::string text =
      "Format Version,1.25,Take Name,t,Export Frame Rate,240,Length Units,Millimeters\n"
      "Type,,Rigid Body,Rigid Body,Rigid Body,Rigid Body,Rigid Body,Rigid Body,Rigid Body,"
      "Rigid Body,Marker,Marker,Marker\n"
      "Name,,RB,RB,RB,RB,RB,RB,RB,RB,\"Head, top\",\"Head, top\",\"Head, top\"\n"
      "ID,,1,1,1,1,1,1,1,1,2,2,2\n"
      "Parent,,,,,,,,,,RB,RB,RB\n"
      ",,Rotation,Rotation,Rotation,Rotation,Position,Position,Position,Mean Marker Error,"
      "Position,Position,Position\n"
      "Frame,Time (Seconds),X,Y,Z,W,X,Y,Z,,X,Y,Z\n"
      "100,0.0,0,0,0,1,1,2,3,0.1,4,5,6\n"
      "101,0.004167,0,0,0,1,1,2,3,0.1,7,8,9\n";
  Expected<MarkerTake> r = read_text(text);
  ASSERT_TRUE(r.ok()) << r.status().message();
  EXPECT_EQ(r->names, (std::vector<std::string>{"Head, top"}));
  EXPECT_EQ(r->rate_hz, 240.0);
  EXPECT_EQ(r->first_frame, 100);
  EXPECT_EQ(r->positions(0, 0), 4.0);
  EXPECT_EQ(r->positions(2, 1), 9.0);
}

TEST(MotiveCsv, TimeCodeColumn) {
  // Motive 1.24 with a TimeCode column: the labels shift by one cell.
  const std::string text =
      "Format Version,1.24,Capture Frame Rate,120.000000,Length Units,Centimeters,"
      "Coordinate Space,Global\n"
      "\n"
      ",Type,,Marker,Marker,Marker\n"
      ",Name,,Unlabeled 1189,Unlabeled 1189,Unlabeled 1189\n"
      ",ID,,\"4CF0B31A\",\"4CF0B31A\",\"4CF0B31A\"\n"
      ",,,Position,Position,Position\n"
      "Frame,Time (Seconds),TimeCode,X,Y,Z\n"
      "0,0.000000,15:26:46:12.02,-92.003639,311.561951,134.137253\n";
  Expected<MarkerTake> r = read_text(text);
  ASSERT_TRUE(r.ok()) << r.status().message();
  EXPECT_EQ(r->names, (std::vector<std::string>{"Unlabeled 1189"}));
  EXPECT_EQ(r->rate_hz, 120.0);  // no Export Frame Rate: Capture Frame Rate
  EXPECT_EQ(r->positions(0, 0), -92.003639 * 10);
}

TEST(MotiveCsv, TotalExportedFramesDisagreementWarns) {
  std::vector<std::string> warnings;
  Expected<MarkerTake> r = read_text(
      replaced(kRofuncLayout, "Total Exported Frames,3", "Total Exported Frames,90000000000"), {},
      &warnings);
  ASSERT_TRUE(r.ok()) << r.status().message();
  EXPECT_EQ(r->frame_count(), 3);
  ASSERT_EQ(warnings.size(), 2u);
  EXPECT_NE(warnings[1].find("Total Exported Frames is 90000000000 but the file has 3 data rows"),
            std::string::npos)
      << warnings[1];
}

TEST(MotiveCsv, ErrorRowsAndValues) {
  expect_error(read_text(kRofuncLayout + "3,0.025,1,2\n"),
               "take.csv: line 11: mismatched CSV columns: expected 18 fields as in the header, "
               "found 4");
  expect_error(read_text(replaced(kRofuncLayout, "-402.706360", "-402.7O6360")),
               "line 10: marker 'Box:Marker1' z (column 15): expected a number, found "
               "'-402.7O6360'");
  expect_error(read_text(replaced(kRofuncLayout, "\n2,0.016667", "\nx,0.016667")),
               "line 10: Frame: expected an integer frame number, found 'x'");
}

TEST(MotiveCsv, ErrorHeader) {
  expect_error(read_text("Frame,Time\n1,2\n"),
               "line 1: Format Version: expected 'Format Version', found 'Frame'");
  expect_error(read_text(""), "line 1: Format Version");
  expect_error(read_text(kRofuncLayout.substr(0, kRofuncLayout.find("Frame,Time"))),
               "expected the 'Frame,Time (Seconds),X,Y,Z,...' row, found the end of the file");
  expect_error(
      read_text(replaced(kRofuncLayout, "Export Frame Rate,120.000000", "Export Frame Rate,-120")),
      "line 1: Export Frame Rate: expected a finite rate >= 0, found '-120'");
  expect_error(
      read_text(replaced(kRofuncLayout, "Total Exported Frames,3", "Total Exported Frames,-1")),
      "line 1: Total Exported Frames: expected an integer >= 0, found '-1'");
  expect_error(read_text(replaced(kRofuncLayout, ",Name,", ",Label,")),
               "line 4: header row: expected Type, Name, ID, Parent");
  // No plain Marker columns at all.
  std::string rb_only = kRofuncLayout;
  for (int i = 0; i < 6; ++i) rb_only = replaced(rb_only, ",Marker", ",Bone");
  expect_error(read_text(rb_only),
               "line 3: Type: expected at least one Marker column with Position X,Y,Z, found none");
  // A Marker whose position columns are not a whole X,Y,Z triple.
  expect_error(read_text(replaced(kRofuncLayout, "X,Y,Z,X,Y,Z\n", "X,Y,Z,X,Y,W\n")),
               "line 7: column 16: expected X,Y,Z position columns of marker 'Unlabeled 1000'");
}

}  // namespace
}  // namespace rigcast
