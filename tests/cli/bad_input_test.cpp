// The malformed-input corpus: every broken file makes `rigcast info` and `rigcast convert` exit
// with code 2 and one line on stderr naming the file, without a crash, a hang or any output.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "rigcast/take/c3d_parameters.h"
#include "rigcast/take/c3d_write.h"
#include "test_util.h"

namespace rigcast {
namespace {

using Bytes = std::vector<uint8_t>;

struct RunResult {
  int exit_code = -1;
  std::string out, err;
};

using test::slurp;

// Runs the rigcast executable with a 20 s limit (exit code 124 means it hung).
RunResult run_rigcast(const std::string& args, const test::TempDir& dir) {
  const std::string out = dir.file("stdout.txt"), err = dir.file("stderr.txt");
  const std::string cmd = "timeout 20 '" + std::string(RIGCAST_EXE) + "' " + args + " >'" + out +
                          "' 2>'" + err + "' </dev/null";
  const int status = std::system(cmd.c_str());
  RunResult r;
  r.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
  r.out = slurp(out);
  r.err = slurp(err);
  return r;
}

Bytes valid_c3d(int markers = 3, int frames = 20) {
  std::vector<std::string> names;
  for (int m = 0; m < markers; ++m) names.push_back("M" + std::to_string(m));
  MarkerTake take = make_empty_take(names, frames);
  take.rate_hz = 100;
  for (int f = 0; f < frames; ++f)
    for (int r = 0; r < 3 * markers; ++r) take.positions(r, f) = r * 10.0 + f;
  update_validity(take);
  char* buf = nullptr;
  size_t len = 0;
  std::FILE* f = open_memstream(&buf, &len);
  EXPECT_TRUE(write_c3d(take, f).ok());
  std::fclose(f);
  Bytes out(buf, buf + len);
  std::free(buf);
  return out;
}

// File offset of the data of parameter GROUP:NAME in a file rigcast wrote (Intel).
size_t param_data_offset(const Bytes& file, const std::string& group, const std::string& name) {
  const size_t start = 512 + 4;
  auto p = parse_c3d_parameters(std::span(file).subspan(start, 512 * file[512 + 2] - 4),
                                C3dProcessor::kIntel, start, "x");
  EXPECT_TRUE(p.ok());
  const C3dParameter* q = p->find(group, name);
  EXPECT_NE(q, nullptr) << group << ":" << name;
  const size_t nchars = file[q->offset];
  const size_t ndims = file[q->offset + 2 + nchars + 2 + 1];
  return q->offset + 2 + nchars + 2 + 2 + ndims;
}

void put_f32(Bytes& b, size_t at, float v) { std::memcpy(b.data() + at, &v, 4); }
void put_u16(Bytes& b, size_t at, uint16_t v) { std::memcpy(b.data() + at, &v, 2); }

struct BadFile {
  std::string name;
  Bytes bytes;
};

Bytes as_bytes(const std::string& s) { return Bytes(s.begin(), s.end()); }

const char* kTrcHead =
    "PathFileType\t4\t(X/Y/Z)\tt.trc\n"
    "DataRate\tCameraRate\tNumFrames\tNumMarkers\tUnits\tOrigDataRate\tOrigDataStartFrame\t"
    "OrigNumFrames\n";

std::string trc(const std::string& values_line, const std::string& names, const std::string& xyz,
                const std::string& rows) {
  return std::string(kTrcHead) + values_line + "\n" + names + "\n" + xyz + "\n\n" + rows;
}

std::vector<BadFile> corpus() {
  std::vector<BadFile> c;
  const Bytes good = valid_c3d();
  auto patched = [&](const std::string& name, auto&& edit) {
    Bytes b = good;
    edit(b);
    c.push_back({name, b});
  };
  // ---- C3D ----
  c.push_back({"empty.c3d", {}});
  c.push_back({"short_garbage.c3d", Bytes(100, 0x41)});
  patched("wrong_magic.c3d", [](Bytes& b) { b[1] = 0x51; });
  patched("header_only.c3d", [](Bytes& b) { b.resize(512); });
  patched("param_block_zero.c3d", [](Bytes& b) { b[0] = 0; });
  patched("param_block_past_end.c3d", [](Bytes& b) { b[0] = 200; });
  patched("bad_processor.c3d", [](Bytes& b) { b[512 + 3] = 99; });
  patched("cut_in_parameters.c3d", [](Bytes& b) { b.resize(512 + 40); });
  patched("negative_rate.c3d",
          [](Bytes& b) { put_f32(b, param_data_offset(b, "POINT", "RATE"), -100.0f); });
  patched("nan_rate.c3d",
          [](Bytes& b) { put_f32(b, param_data_offset(b, "POINT", "RATE"), std::nanf("")); });
  patched("zero_scale.c3d",
          [](Bytes& b) { put_f32(b, param_data_offset(b, "POINT", "SCALE"), 0.0f); });
  patched("nan_scale.c3d",
          [](Bytes& b) { put_f32(b, param_data_offset(b, "POINT", "SCALE"), std::nanf("")); });
  patched("zero_length_labels.c3d", [](Bytes& b) {
    const size_t at = param_data_offset(b, "POINT", "LABELS");
    b[at - 2] = 0;  // dims[0]: label length
  });
  patched("no_points.c3d", [](Bytes& b) {
    put_u16(b, 2, 0);
    put_u16(b, param_data_offset(b, "POINT", "USED"), 0);
  });
  patched("absurd_points_no_frames.c3d", [](Bytes& b) {
    put_u16(b, 2, 65535);  // 65535 points x 20 frames would need 21 MB; the file has 3 KB
    put_u16(b, param_data_offset(b, "POINT", "USED"), 65535);
  });
  patched("data_start_past_end.c3d", [](Bytes& b) {
    put_u16(b, 16, 60000);
    put_u16(b, param_data_offset(b, "POINT", "DATA_START"), 60000);
  });
  patched("data_start_inside_header.c3d", [](Bytes& b) {
    put_u16(b, 16, 1);
    put_u16(b, param_data_offset(b, "POINT", "DATA_START"), 1);
  });
  patched("param_offset_past_end.c3d", [](Bytes& b) {
    b.resize(1024);  // parameters end where the file ends
    const size_t at = 512 + 4;
    put_u16(b, at + 2 + b[at], 0x7000);  // first entry's offset to the next
  });
  patched("param_bad_type.c3d", [](Bytes& b) {
    const size_t at = param_data_offset(b, "POINT", "RATE");
    b[at - 2] = 3;  // type byte (before ndims = 0)
  });
  patched("param_dims_past_end.c3d", [](Bytes& b) {
    b.resize(1024);
    const size_t at = param_data_offset(b, "POINT", "LABELS");
    b[at - 2] = 255, b[at - 1] = 255;  // 255 x 255 chars in a 1 KB file
  });
  patched("huge_frame_count_no_data.c3d", [](Bytes& b) {
    const size_t data = 512 * (b[16] | b[17] << 8) - 512;
    b.resize(data);  // header and TRIAL fields say 20 frames, none present
  });
  // ---- TRC ----
  const std::string names1 = "Frame#\tTime\tA\t\t\tB\t\t";
  const std::string xyz1 = "\t\tX1\tY1\tZ1\tX2\tY2\tZ2";
  const std::string vals = "100\t100\t2\t2\tmm\t100\t1\t2";
  c.push_back({"trc_first_line_only.trc", as_bytes("PathFileType\t4\t(X/Y/Z)\tt.trc\n")});
  c.push_back({"trc_marker_count_mismatch.trc",
               as_bytes(trc("100\t100\t2\t3\tmm\t100\t1\t2", names1, xyz1,
                            "1\t0\t1\t2\t3\t4\t5\t6\n2\t0.01\t1\t2\t3\t4\t5\t6\n"))});
  c.push_back(
      {"trc_non_numeric.trc", as_bytes(trc(vals, names1, xyz1, "1\t0\t1\t2\tabc\t4\t5\t6\n"))});
  c.push_back({"trc_short_row.trc", as_bytes(trc(vals, names1, xyz1, "1\t0\t1\t2\t3\n"))});
  c.push_back({"trc_negative_rate.trc", as_bytes(trc("-100\t100\t2\t2\tmm\t100\t1\t2", names1, xyz1,
                                                     "1\t0\t1\t2\t3\t4\t5\t6\n"))});
  c.push_back({"trc_empty_marker_name.trc",
               as_bytes(trc(vals, "Frame#\tTime\t\t\t\tB\t\t", xyz1, "1\t0\t1\t2\t3\t4\t5\t6\n"))});
  c.push_back({"trc_no_rows.trc", as_bytes(trc(vals, names1, xyz1, ""))});
  c.push_back({"trc_unknown_units.trc", as_bytes(trc("100\t100\t1\t2\tfurlongs\t100\t1\t1", names1,
                                                     xyz1, "1\t0\t1\t2\t3\t4\t5\t6\n"))});
  c.push_back(
      {"trc_absurd_marker_count.trc", as_bytes(trc("100\t100\t2\t99999999\tmm\t100\t1\t2", names1,
                                                   xyz1, "1\t0\t1\t2\t3\t4\t5\t6\n"))});
  // ---- CSV ----
  c.push_back(
      {"csv_mismatched_columns.csv", as_bytes("frame,time,a_x,a_y,a_z\n1,0,1,2,3\n2,0.01,1,2\n")});
  c.push_back({"csv_extra_columns.csv", as_bytes("frame,time,a_x,a_y,a_z\n1,0,1,2,3,4,5\n")});
  c.push_back({"csv_non_numeric.csv", as_bytes("frame;a_x;a_y;a_z\n1;1;two;3\n")});
  c.push_back({"csv_header_only.csv", as_bytes("frame,time,a_x,a_y,a_z\n")});
  c.push_back({"csv_incomplete_triple.csv", as_bytes("frame,a_x,a_y\n1,1,2\n")});
  c.push_back(
      {"motive_truncated_header.csv",
       as_bytes("Format Version,1.23,Take Name,t,Export Frame Rate,120\n\nType,,Marker\n")});
  c.push_back({"motive_no_markers.csv",
               as_bytes("Format Version,1.23,Take Name,t,Export Frame Rate,120,Length Units,"
                        "Millimeters\n\nType,,Rigid Body,Rigid Body,Rigid Body\nName,,rb,rb,rb\n"
                        "ID,,1,1,1\n,,Position,Position,Position\nFrame,Time (Seconds),X,Y,Z\n"
                        "0,0,1,2,3\n")});
  // ---- no known format ----
  c.push_back({"unknown_format.c3d", as_bytes("hello world, this is not a take\n")});
  c.push_back({"binary_noise.trc", Bytes{0x00, 0xff, 0x10, 0x50, 0x00, 0x01, 0x02}});
  return c;
}

class BadInput : public ::testing::Test {
 protected:
  test::TempDir dir;
};

void expect_clean_failure(const RunResult& r, const std::string& file, const std::string& what) {
  EXPECT_EQ(r.exit_code, 2) << what << "\nstderr: " << r.err;
  ASSERT_FALSE(r.err.empty()) << what;
  EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << what << "\nstderr: " << r.err;
  EXPECT_EQ(r.err.back(), '\n') << what;
  EXPECT_TRUE(test::valid_utf8(r.err)) << what << ": stderr must be valid UTF-8\n" << r.err;
  EXPECT_NE(r.err.find(file), std::string::npos) << what << ": message must name the file\n"
                                                 << r.err;
}

TEST_F(BadInput, EveryBrokenFileFailsCleanly) {
  const auto files = corpus();
  ASSERT_GE(files.size(), 30u);
  for (const auto& bad : files) {
    const std::string in = dir.file(bad.name);
    {
      std::ofstream f(in, std::ios::binary);
      f.write(reinterpret_cast<const char*>(bad.bytes.data()),
              static_cast<std::streamsize>(bad.bytes.size()));
    }
    for (const char* ext : {".c3d", ".trc", ".csv"}) {
      const std::string out = dir.file("out" + std::string(ext));
      RunResult r = run_rigcast("convert '" + in + "' '" + out + "'", dir);
      expect_clean_failure(r, in, bad.name + " convert to " + ext);
      EXPECT_FALSE(std::filesystem::exists(out)) << bad.name;
    }
    RunResult r = run_rigcast("info --json '" + in + "'", dir);
    expect_clean_failure(r, in, bad.name + " info");
    EXPECT_TRUE(r.out.empty()) << bad.name;
  }
  // Nothing but the inputs and the captured output is left: no temporary files.
  size_t entries = 0;
  for (const auto& e : std::filesystem::directory_iterator(dir.path())) {
    const std::string n = e.path().filename().string();
    EXPECT_EQ(n.find(".tmp."), std::string::npos) << n;
    ++entries;
  }
  EXPECT_EQ(entries, files.size() + 2);
}

TEST_F(BadInput, MissingFileAndDirectoryFailCleanly) {
  const std::string missing = dir.file("nope.c3d");
  expect_clean_failure(run_rigcast("info '" + missing + "'", dir), missing, "missing file");
  const std::string sub = dir.file("adir");
  std::filesystem::create_directory(sub);
  expect_clean_failure(run_rigcast("info '" + sub + "'", dir), sub, "directory");
}

TEST_F(BadInput, ConvertNeverOverwritesItsInput) {
  const std::string in = dir.file("take.c3d");
  const Bytes good = valid_c3d();
  {
    std::ofstream f(in, std::ios::binary);
    f.write(reinterpret_cast<const char*>(good.data()), static_cast<std::streamsize>(good.size()));
  }
  RunResult r = run_rigcast("convert '" + in + "' '" + in + "'", dir);
  expect_clean_failure(r, in, "same file");
  // Through another spelling of the same path.
  const std::string other = dir.path().string() + "/./take.c3d";
  r = run_rigcast("convert '" + in + "' '" + other + "'", dir);
  EXPECT_EQ(r.exit_code, 2) << r.err;
  EXPECT_EQ(slurp(in), std::string(good.begin(), good.end()));
}

TEST_F(BadInput, UsageErrorsExitWithTwo) {
  EXPECT_EQ(run_rigcast("", dir).exit_code, 2);
  EXPECT_EQ(run_rigcast("frobnicate", dir).exit_code, 2);
  EXPECT_EQ(run_rigcast("convert onlyone.c3d", dir).exit_code, 2);
  const std::string in = dir.file("take.c3d");
  const Bytes good = valid_c3d();
  std::ofstream(in, std::ios::binary)
      .write(reinterpret_cast<const char*>(good.data()), static_cast<std::streamsize>(good.size()));
  RunResult r = run_rigcast("convert '" + in + "' '" + dir.file("x.xyz") + "'", dir);
  expect_clean_failure(r, dir.file("x.xyz"), "unknown extension");
  r = run_rigcast("convert '" + in + "' '" + dir.file("x.trc") + "' --drop '('", dir);
  EXPECT_EQ(r.exit_code, 2) << r.err;
  EXPECT_FALSE(std::filesystem::exists(dir.file("x.trc")));
}

}  // namespace
}  // namespace rigcast
