#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <random>

#include "rigcast/take/c3d_read.h"
#include "rigcast/take/c3d_write.h"
#include "rigcast/take/take_io.h"
#include "test_util.h"

namespace rigcast {
namespace {

using test::TempDir;

// M markers x n frames of smooth motion, with a few missing samples.
MarkerTake synthetic_take(int markers, int frames, uint32_t seed, double missing_share = 0.02) {
  std::vector<std::string> names;
  for (int m = 0; m < markers; ++m) names.push_back("M" + std::to_string(m));
  MarkerTake take = make_empty_take(names, frames);
  take.rate_hz = 100;
  take.first_frame = 1;
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-400, 400);
  std::uniform_real_distribution<double> p(0, 1);
  for (int m = 0; m < markers; ++m) {
    const double base[3] = {u(rng), u(rng), u(rng)};
    for (int f = 0; f < frames; ++f) {
      if (p(rng) < missing_share) continue;
      for (int c = 0; c < 3; ++c)
        take.positions(3 * m + c, f) =
            static_cast<float>(base[c] + 20 * std::sin(0.05 * f + m + c));  // float-exact
    }
  }
  update_validity(take);
  return take;
}

std::vector<uint8_t> write_to_bytes(const MarkerTake& take, const C3dWriteOptions& opt) {
  char* buf = nullptr;
  size_t len = 0;
  std::FILE* f = open_memstream(&buf, &len);
  Status s = write_c3d(take, f, opt);
  std::fclose(f);
  EXPECT_TRUE(s.ok()) << s.message();
  std::vector<uint8_t> out(buf, buf + len);
  std::free(buf);
  return out;
}

Expected<MarkerTake> read_bytes(const std::vector<uint8_t>& bytes,
                                std::vector<std::string>* warnings = nullptr) {
  auto src = memory_source(bytes, "mem.c3d");
  return read_c3d(*src, warnings);
}

struct EncodingCase {
  C3dProcessor processor;
  bool integer;
};

void PrintTo(const EncodingCase& c, std::ostream* os) {
  *os << "processor " << static_cast<int>(c.processor) << (c.integer ? " int" : " float");
}

class C3dEncodingTest : public ::testing::TestWithParam<EncodingCase> {};

TEST_P(C3dEncodingTest, RoundTripsEveryProcessorAndStorage) {
  const MarkerTake take = synthetic_take(7, 250, 11);
  C3dWriteOptions opt;
  opt.processor = GetParam().processor;
  opt.integer = GetParam().integer;
  const auto bytes = write_to_bytes(take, opt);
  ASSERT_EQ(bytes.size() % 512, 0u);
  auto back = read_bytes(bytes);
  ASSERT_TRUE(back.ok()) << back.status().message();
  EXPECT_EQ(back->names, take.names);
  EXPECT_EQ(back->rate_hz, 100);
  EXPECT_EQ(back->first_frame, 1);
  ASSERT_EQ(back->frame_count(), 250);
  EXPECT_TRUE((back->valid == take.valid).all());
  const double step = std::stod(back->metadata.at("point_scale"));
  double max_err = 0;
  for (int f = 0; f < 250; ++f)
    for (int m = 0; m < 7; ++m)
      if (take.valid(m, f))
        max_err = std::max(
            max_err, (back->positions.block<3, 1>(3 * m, f) - take.positions.block<3, 1>(3 * m, f))
                         .cwiseAbs()
                         .maxCoeff());
  if (GetParam().integer) {
    EXPECT_GT(step, 0);
    EXPECT_LE(max_err, step / 2 * (1 + 1e-9));
    EXPECT_GT(max_err, 0);  // quantisation really happened
  } else {
    EXPECT_EQ(max_err, 0.0);  // float storage of float-exact values is exact
  }
}

INSTANTIATE_TEST_SUITE_P(AllEncodings, C3dEncodingTest,
                         ::testing::Values(EncodingCase{C3dProcessor::kIntel, false},
                                           EncodingCase{C3dProcessor::kIntel, true},
                                           EncodingCase{C3dProcessor::kDec, false},
                                           EncodingCase{C3dProcessor::kDec, true},
                                           EncodingCase{C3dProcessor::kMips, false},
                                           EncodingCase{C3dProcessor::kMips, true}));

TEST(C3dEncoding, ProcessorsGiveDifferentBytesForTheSameTake) {
  const MarkerTake take = synthetic_take(3, 10, 5, 0);
  C3dWriteOptions a, b, c;
  b.processor = C3dProcessor::kDec;
  c.processor = C3dProcessor::kMips;
  const auto ba = write_to_bytes(take, a), bb = write_to_bytes(take, b),
             bc = write_to_bytes(take, c);
  EXPECT_NE(ba, bb);
  EXPECT_NE(ba, bc);
  EXPECT_EQ(ba[512 + 3], 84);
  EXPECT_EQ(bb[512 + 3], 85);
  EXPECT_EQ(bc[512 + 3], 86);
}

TEST(C3dEncoding, DecFloatMatchesHandEncodedVaxValue) {
  // VAX F-float of 1.0: exponent 129, fraction 0 -> words 0x4080, 0x0000 (little-endian words).
  const uint8_t vax_one[4] = {0x80, 0x40, 0x00, 0x00};
  EXPECT_EQ(c3d_f32(vax_one, C3dProcessor::kDec), 1.0f);
  const uint8_t vax_minus_half[4] = {0x00, 0xC0, 0x00, 0x00};
  EXPECT_EQ(c3d_f32(vax_minus_half, C3dProcessor::kDec), -0.5f);
  uint8_t out[4];
  c3d_put_f32(out, 1.0f, C3dProcessor::kDec);
  EXPECT_EQ(std::vector<uint8_t>(out, out + 4), std::vector<uint8_t>(vax_one, vax_one + 4));
  const uint8_t mips_one[4] = {0x3f, 0x80, 0x00, 0x00};
  EXPECT_EQ(c3d_f32(mips_one, C3dProcessor::kMips), 1.0f);
}

TEST(C3dWrite, LongTakesUseLongFramesAndTrialFields) {
  MarkerTake take = synthetic_take(1, 70001, 3, 0.001);
  take.first_frame = 7;
  const auto bytes = write_to_bytes(take, {});
  auto back = read_bytes(bytes);
  ASSERT_TRUE(back.ok()) << back.status().message();
  EXPECT_EQ(back->frame_count(), 70001);
  EXPECT_EQ(back->first_frame, 7);
  EXPECT_TRUE((back->valid == take.valid).all());
  EXPECT_EQ(back->positions.cwiseEqual(take.positions).count(), 3 * take.valid.cast<int>().sum());
}

TEST(C3dWrite, ManyMarkersSpillIntoLabels2) {
  const MarkerTake take = synthetic_take(300, 4, 9, 0);
  const auto bytes = write_to_bytes(take, {});
  auto back = read_bytes(bytes);
  ASSERT_TRUE(back.ok()) << back.status().message();
  EXPECT_EQ(back->names, take.names);
}

TEST(C3dWrite, RefusesUnknownRate) {
  MarkerTake take = synthetic_take(2, 3, 1, 0);
  take.rate_hz = 0;
  std::FILE* f = std::tmpfile();
  Status s = write_c3d(take, f, {});
  std::fclose(f);
  EXPECT_FALSE(s.ok());
  EXPECT_NE(s.message().find("rate"), std::string::npos);
}

TEST(C3dRead, DuplicateLabelsAreKeptWithASuffix) {
  MarkerTake take = synthetic_take(3, 5, 2, 0);
  take.names = {"RKNE", "RKNX", "LKNE"};
  auto bytes = write_to_bytes(take, {});
  // Turn the label "RKNX" into a second "RKNE", as Motion Analysis files have.
  const std::string needle = "RKNX";
  auto it = std::search(bytes.begin(), bytes.end(), needle.begin(), needle.end());
  ASSERT_NE(it, bytes.end());
  it[3] = 'E';
  std::vector<std::string> warnings;
  auto back = read_bytes(bytes, &warnings);
  ASSERT_TRUE(back.ok()) << back.status().message();
  EXPECT_EQ(back->names, (std::vector<std::string>{"RKNE", "RKNE_2", "LKNE"}));
  ASSERT_EQ(warnings.size(), 1u);
  EXPECT_NE(warnings[0].find("duplicate"), std::string::npos);
}

TEST(C3dRead, TruncatedDataKeepsWholeFramesAndWarns) {
  const MarkerTake take = synthetic_take(4, 100, 8, 0);
  auto bytes = write_to_bytes(take, {});
  const size_t data_start = bytes.size() - ((100 * 4 * 16 + 511) / 512) * 512;
  bytes.resize(data_start + 37 * 4 * 16 + 10);  // 37 whole frames and a piece
  std::vector<std::string> warnings;
  auto back = read_bytes(bytes, &warnings);
  ASSERT_TRUE(back.ok()) << back.status().message();
  EXPECT_EQ(back->frame_count(), 37);
  EXPECT_EQ(back->positions, take.positions.leftCols(37));
  ASSERT_EQ(warnings.size(), 1u);
  EXPECT_NE(warnings[0].find("truncated"), std::string::npos);
}

TEST(C3dRead, HeaderCountsTheFileCannotHoldGiveWayToParametersThatFillIt) {
  // Issue 23, case 8: the header claims 65,535 points (and a last frame of 65,535, which the
  // writer's TRIAL fields override to 580); POINT:USED
  // (51) x POINT:FRAMES (580) is what the file's size holds.
  const MarkerTake take = synthetic_take(51, 580, 3, 0);
  auto bytes = write_to_bytes(take, {});
  auto patch = [](std::vector<uint8_t>& b) {
    b[2] = b[3] = 0xff;  // points
    b[8] = b[9] = 0xff;  // last frame
  };
  patch(bytes);
  std::vector<std::string> warnings;
  auto back = read_bytes(bytes, &warnings);
  ASSERT_TRUE(back.ok()) << back.status().message();
  EXPECT_EQ(back->marker_count(), 51);
  EXPECT_EQ(back->frame_count(), 580);
  EXPECT_EQ(back->names, take.names);
  EXPECT_EQ(back->positions, take.positions);
  ASSERT_EQ(warnings.size(), 1u);
  EXPECT_EQ(warnings[0],
            "mem.c3d: the header says 65535 points x 580 frames, more than the file holds; "
            "POINT:USED (51) x POINT:FRAMES (580) fill it exactly: using them");
  // Leniency only where size and parameters agree: a file cut short of 580 frames keeps the
  // header's layout, which the file cannot hold either, and is refused.
  auto cut = write_to_bytes(take, {});
  patch(cut);
  cut.resize(cut.size() - 51 * 16 * 20);
  auto refused = read_bytes(cut, &warnings);
  ASSERT_FALSE(refused.ok());
  EXPECT_NE(refused.status().message().find("frames: expected at least 1 frame of 65535 points"),
            std::string::npos)
      << refused.status().message();
}

TEST(C3dRead, FileWrittenThroughTakeIoRoundTrips) {
  TempDir dir;
  const MarkerTake take = synthetic_take(5, 40, 4);
  ASSERT_TRUE(write_take(take, dir.file("a.c3d")).ok());
  auto back = read_take(dir.file("a.c3d"));
  ASSERT_TRUE(back.ok()) << back.status().message();
  EXPECT_EQ(back->positions.cwiseEqual(take.positions).count(), 3 * take.valid.cast<int>().sum());
  EXPECT_EQ(back->missing_count(), take.missing_count());
  EXPECT_EQ(back->metadata.at("source_format"), "c3d");
}

// ---- Conformance: the ezc3d test files (values from their EXPECTED.md) ----

std::string ezc3d(const std::string& shared, const std::string& name) {
  return shared + "/c3d/ezc3d-testfiles/" + name;
}

TEST(C3dConformance, ViconMatchesEzc3dValues) {
  RIGCAST_REQUIRE_SHARED_DATA();
  auto take = read_take(ezc3d(shared, "Vicon.c3d"));
  ASSERT_TRUE(take.ok()) << take.status().message();
  EXPECT_EQ(take->marker_count(), 51);
  EXPECT_EQ(take->rate_hz, 100);
  EXPECT_EQ(take->frame_count(), 580);
  EXPECT_EQ(take->first_frame, 1);
  EXPECT_EQ(take->metadata.at("manufacturer"), "Vicon");
  EXPECT_EQ(take->metadata.at("storage"), "float");
  EXPECT_DOUBLE_EQ(take->positions(0, 0), 44.16278839111328);
  EXPECT_DOUBLE_EQ(take->positions(3 * 50 + 2, 579), 99.682586669921875);
  double sum = 0;
  for (int f = 0; f < take->frame_count(); ++f)
    for (int m = 0; m < take->marker_count(); ++m)
      if (take->valid(m, f)) sum += take->positions.block<3, 1>(3 * m, f).sum();
  EXPECT_NEAR(sum, 42506014.918278672, 1e-3);
}

struct ConformanceCase {
  const char* file;
  int points;
  double rate;
  int frames;
  int64_t first_frame;
};

void PrintTo(const ConformanceCase& c, std::ostream* os) { *os << c.file; }

class C3dConformanceFiles : public ::testing::TestWithParam<ConformanceCase> {};

TEST_P(C3dConformanceFiles, LoadWithExpectedCounts) {
  RIGCAST_REQUIRE_SHARED_DATA();
  const auto& c = GetParam();
  std::vector<std::string> warnings;
  auto take = read_take(ezc3d(shared, c.file), {}, &warnings);
  ASSERT_TRUE(take.ok()) << take.status().message();
  EXPECT_EQ(take->marker_count(), c.points);
  EXPECT_FLOAT_EQ(take->rate_hz, c.rate);
  EXPECT_EQ(take->frame_count(), c.frames);
  EXPECT_EQ(take->first_frame, c.first_frame);
  EXPECT_TRUE(take->Validate().ok());
}

// Qualisys: ezc3d counts frames from 0 (704..1043); the header word is 705.
INSTANTIATE_TEST_SUITE_P(Ezc3dFiles, C3dConformanceFiles,
                         ::testing::Values(ConformanceCase{"Vicon.c3d", 51, 100, 580, 1},
                                           ConformanceCase{"Qualisys.c3d", 55, 200, 340, 705},
                                           ConformanceCase{"Optotrak.c3d", 54, 30, 29, 1},
                                           ConformanceCase{"BTS.c3d", 22, 100, 675, 1},
                                           ConformanceCase{"FP_Type1.c3d", 22, 100, 634, 1},
                                           ConformanceCase{"FP_Type3.c3d", 34, 250, 2, 1166},
                                           ConformanceCase{"read_NOTworking2.c3d", 23, 25, 670, 0}),
                         [](const auto& info) {
                           std::string n = info.param.file;
                           return n.substr(0, n.find('.'));
                         });

TEST(C3dConformance, OptotrakIsTruncatedTo29FramesWithAWarning) {
  RIGCAST_REQUIRE_SHARED_DATA();
  std::vector<std::string> warnings;
  auto take = read_take(ezc3d(shared, "Optotrak.c3d"), {}, &warnings);
  ASSERT_TRUE(take.ok()) << take.status().message();
  EXPECT_EQ(take->frame_count(), 29);
  EXPECT_EQ(take->names.front(), "Marker_1");
  EXPECT_EQ(take->names.back(), "Marker_54");
  EXPECT_EQ(take->metadata.at("original_units"), "mm");
  bool truncated = false;
  for (const auto& w : warnings) truncated |= w.find("truncated") != std::string::npos;
  EXPECT_TRUE(truncated);
}

TEST(C3dConformance, FilesWithoutPointsFailClearly) {
  RIGCAST_REQUIRE_SHARED_DATA();
  for (const char* name : {"Kistler.c3d", "C3DRotationExample.c3d"}) {
    auto take = read_take(ezc3d(shared, name));
    ASSERT_FALSE(take.ok()) << name;
    EXPECT_EQ(take.status().code(), StatusCode::kInvalidInput);
    EXPECT_NE(take.status().message().find(name), std::string::npos);
    EXPECT_NE(take.status().message().find("POINT:USED"), std::string::npos);
  }
}

TEST(C3dConformance, ReadWriteReadIsIdentical) {
  RIGCAST_REQUIRE_SHARED_DATA();
  TempDir dir;
  for (const char* name : {"Vicon.c3d", "Qualisys.c3d", "BTS.c3d", "Optotrak.c3d"}) {
    auto a = read_take(ezc3d(shared, name));
    ASSERT_TRUE(a.ok()) << a.status().message();
    const std::string out = dir.file(std::string("rt_") + name);
    ASSERT_TRUE(write_take(*a, out).ok()) << name;
    auto b = read_take(out);
    ASSERT_TRUE(b.ok()) << b.status().message();
    EXPECT_EQ(a->names, b->names) << name;
    EXPECT_EQ(a->rate_hz, b->rate_hz) << name;
    EXPECT_EQ(a->first_frame, b->first_frame) << name;
    EXPECT_TRUE((a->valid == b->valid).all()) << name;
    // Identical where valid (NaN != NaN elsewhere).
    EXPECT_EQ(a->positions.cwiseEqual(b->positions).count(), 3 * a->valid.cast<int>().sum())
        << name;
  }
}

}  // namespace
}  // namespace rigcast
