// The rigcast executable end to end: version, help, info --json, convert.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "rigcast/take/take_io.h"
#include "test_util.h"

namespace rigcast {
namespace {

std::pair<int, std::string> run(const std::string& args, const test::TempDir& dir) {
  const std::string out = dir.file("cli_out.txt");
  const int status = std::system(
      ("timeout 60 '" + std::string(RIGCAST_EXE) + "' " + args + " >'" + out + "' 2>&1 </dev/null")
          .c_str());
  std::ifstream f(out);
  std::stringstream ss;
  ss << f.rdbuf();
  return {WIFEXITED(status) ? WEXITSTATUS(status) : -1, ss.str()};
}

MarkerTake small_take() {
  MarkerTake take = make_empty_take({"Chin", "Nose", "Lip"}, 50);
  take.rate_hz = 100;
  take.first_frame = 10;
  for (int f = 0; f < 50; ++f)
    for (int r = 0; r < 9; ++r) take.positions(r, f) = r * 3.25 + f * 0.5;
  update_validity(take);
  set_missing(take, 1, 7);
  set_missing(take, 2, 7);
  set_missing(take, 0, 49);
  return take;
}

TEST(Cli, RawBytesFromAFileAreEscapedNotEchoed) {
  // Issue 23, case 9: a damaged TRC's units field and a C3D label in Latin-1.
  test::TempDir dir;
  std::ofstream(dir.file("t.trc"), std::ios::binary)
      << "PathFileType\t4\t(X/Y/Z)\tt.trc\n"
         "DataRate\tCameraRate\tNumFrames\tNumMarkers\tUnits\n"
         "100\t100\t1\t1\tm\xe9\xff\x01tres\n"
         "Frame#\tTime\tA\n\t\tX1\tY1\tZ1\n\n1\t0\t1\t2\t3\n";
  auto [rc, out] = run("info '" + dir.file("t.trc") + "'", dir);
  EXPECT_EQ(rc, 2) << out;
  EXPECT_TRUE(test::valid_utf8(out)) << out;
  EXPECT_NE(out.find("'m\\xe9\\xff\\x01tres'"), std::string::npos) << out;
  MarkerTake take = small_take();
  take.names[0] = "Ch\xe9n";
  ASSERT_TRUE(write_take(take, dir.file("l.c3d")).ok());
  std::tie(rc, out) = run("info --json '" + dir.file("l.c3d") + "'", dir);
  EXPECT_EQ(rc, 0) << out;
  EXPECT_TRUE(test::valid_utf8(out)) << out;
  std::tie(rc, out) = run("info '" + dir.file("l.c3d") + "'", dir);
  EXPECT_EQ(rc, 0) << out;
  EXPECT_TRUE(test::valid_utf8(out)) << out;
}

TEST(Cli, EverySubcommandsHelpSaysRigcastAndShowsAnExample) {
  test::TempDir dir;
  for (const char* sub :
       {"info", "convert", "pca fit", "pca project", "pca reconstruct", "pca evaluate",
        "perception plan", "perception render", "perception simulate", "perception analyze",
        "perception wilcoxon", "retarget", "map init", "map preview", "map schema", "batch"}) {
    auto [rc, out] = run(std::string(sub) + " --help", dir);
    EXPECT_EQ(rc, 0) << sub;
    EXPECT_NE(out.find("Usage: rigcast " + std::string(sub)), std::string::npos) << out;
    const size_t example = out.find("Example:\n  ");
    ASSERT_NE(example, std::string::npos) << out;
    EXPECT_NE(out.find("rigcast " + std::string(sub) + " ", example), std::string::npos) << out;
  }
  auto [rc, out] = run("retarget --help", dir);
  EXPECT_NE(out.find("Rig solver: blendshape, bone, hybrid"), std::string::npos) << out;
  std::tie(rc, out) = run("info --help", dir);
  EXPECT_NE(out.find("(mm, cm, m, in)"), std::string::npos) << out;
}

TEST(Cli, AMistypedFlagIsNamedWithTheClosestOne) {
  // Issue 23, case 10: not "--character is required", not "arguments were not expected".
  test::TempDir dir;
  auto [rc, out] = run("retarget --charcter a.glb --map m.json --out o.glb", dir);
  EXPECT_EQ(rc, 2);
  EXPECT_EQ(out,
            "rigcast retarget: unknown option --charcter (did you mean --character?); see "
            "rigcast retarget --help\n");
  std::tie(rc, out) =
      run("retarget --character a.glb --map m.json --marker t.c3d --out o.glb", dir);
  EXPECT_EQ(rc, 2);
  EXPECT_NE(out.find("unknown option --marker (did you mean --markers?)"), std::string::npos)
      << out;
  std::tie(rc, out) = run("map init --landmrk=A=1", dir);
  EXPECT_NE(out.find("rigcast map init: unknown option --landmrk (did you mean --landmark?)"),
            std::string::npos)
      << out;
  std::tie(rc, out) = run("info --frobnicate x.c3d", dir);
  EXPECT_EQ(out, "rigcast info: unknown option --frobnicate; see rigcast info --help\n");
}

TEST(Cli, LongWorkShowsProgressOnStderrOnly) {
  // Issue 24: a bar on a terminal (a pseudo-terminal through script(1)), lines elsewhere, none
  // with --quiet; stdout keeps only what was asked for.
  test::TempDir dir;
  const std::string s = std::string(RIGCAST_SOURCE_DIR) + "/samples/";
  const std::string cmd = "RIGCAST_PROGRESS_NOW=1 '" + std::string(RIGCAST_EXE) +
                          "' retarget --character " + s +
                          "characters/rocketbox_male_08.glb --map " + s +
                          "characters/rocketbox_male_08.map.json --markers " + s +
                          "animface_cheeks.c3d --out '" + dir.file("o.glb") + "'";
  ASSERT_EQ(std::system((cmd + " >'" + dir.file("out") + "' 2>'" + dir.file("err") + "'").c_str()),
            0);
  const std::string err = test::slurp(dir.file("err")), out = test::slurp(dir.file("out"));
  EXPECT_NE(err.find("rigcast retarget: 100% (1499/1499 frames, "), std::string::npos) << err;
  EXPECT_NE(err.find("1/1 animface_cheeks: warping"), std::string::npos) << err;
  EXPECT_EQ(out.find("rigcast retarget:"), std::string::npos) << out;
  // pca fit and evaluate count the takes they read.
  const std::string fit = "RIGCAST_PROGRESS_NOW=1 '" + std::string(RIGCAST_EXE) +
                          "' pca fit --speaker a=" + s + "animface_cheeks.c3d --speaker b=" + s +
                          "animface_eyebrows.c3d --out '" + dir.file("basis.json") + "'";
  ASSERT_EQ(std::system((fit + " >'" + dir.file("out") + "' 2>'" + dir.file("err") + "'").c_str()),
            0);
  EXPECT_NE(test::slurp(dir.file("err")).find("rigcast pca fit: 50% (1/2 takes, "),
            std::string::npos)
      << test::slurp(dir.file("err"));
  EXPECT_EQ(test::slurp(dir.file("out")), "");
  ASSERT_EQ(std::system((cmd + " --quiet >/dev/null 2>'" + dir.file("quiet") + "'").c_str()), 0);
  EXPECT_EQ(test::slurp(dir.file("quiet")).find("%"), std::string::npos);
  if (std::system("command -v script >/dev/null 2>&1") != 0) GTEST_SKIP() << "no script(1)";
  ASSERT_EQ(
      std::system(("script -qec \"" + cmd + "\" /dev/null >'" + dir.file("tty") + "'").c_str()), 0);
  const std::string tty = test::slurp(dir.file("tty"));
  EXPECT_NE(tty.find("\r[########################] 100%"), std::string::npos) << tty;
  EXPECT_NE(tty.find(" frames/s  0:00 left  1/1 animface_cheeks: solved"), std::string::npos);
}

TEST(Cli, WhatACommandWroteGoesToStderrAndStdoutHoldsOnlyWhatWasAsked) {
  // Issue 24: stdout is for --json, CSV and descriptions a user pipes on; every command that
  // writes files says so on stderr (a line naming what it wrote).
  test::TempDir dir;
  const std::string s = std::string(RIGCAST_SOURCE_DIR) + "/samples/", d = dir.path().string();
  const std::string corpus = "--speaker cheeks=" + s +
                             "animface_cheeks.c3d --speaker eyebrows=" + s +
                             "animface_eyebrows.c3d --stabilize " +
                             "ForeHead_M,ForeHead_L,ForeHead_R,NoseTop --drop 'Leye_.*|Reye_.*'";
  const std::string character = "--character " + s + "characters/rocketbox_male_08.glb --map " + s +
                                "characters/rocketbox_male_08.map.json";
  const std::vector<std::pair<std::string, std::string>> commands = {
      {"convert " + s + "animface_cheeks.c3d " + d + "/c.trc --frames 0:200", d + "/c.trc"},
      {"pca evaluate " + corpus + " --no-png --out " + d + "/eval", d + "/eval"},
      {"pca fit " + corpus + " --out " + d + "/basis.json", d + "/basis.json"},
      {"pca project --basis " + d + "/basis.json --markers " + s +
           "animface_cheeks.c3d --k 33 --out " + d + "/p.f32",
       d + "/p.f32"},
      {"pca reconstruct --basis " + d + "/basis.json --params " + d + "/p.f32 --mean-from " + s +
           "animface_cheeks.c3d --out " + d + "/r.c3d",
       d + "/r.c3d"},
      {"perception plan --eval " + d + "/eval --sentences 1 --subjects 40 --out " + d + "/plan",
       d + "/plan"},
      {"retarget " + character + " --markers " + d + "/c.trc --out " + d + "/o.glb", d + "/o.glb"},
      {"retarget " + character + " --markers " + d + "/c.trc --out " + d + "/o.csv", d + "/o.csv"},
      {"map preview " + character + " --out " + d + "/map.png", d + "/map.png"},
  };
  for (const auto& [args, wrote] : commands) {
    const std::string cmd = "'" + std::string(RIGCAST_EXE) + "' " + args + " >'" + d +
                            "/stdout' 2>'" + d + "/stderr' </dev/null";
    ASSERT_EQ(std::system(cmd.c_str()), 0) << args << ": " << test::slurp(d + "/stderr");
    EXPECT_EQ(test::slurp(d + "/stdout"), "") << args;
    EXPECT_NE(test::slurp(d + "/stderr").find(wrote), std::string::npos)
        << args << ": stderr does not name " << wrote << ": " << test::slurp(d + "/stderr");
  }
  // What was asked for: a description, as JSON with --json.
  const std::string info = "'" + std::string(RIGCAST_EXE) + "' info --json " + d + "/c.trc >'" + d +
                           "/stdout' 2>'" + d + "/stderr'";
  ASSERT_EQ(std::system(info.c_str()), 0);
  EXPECT_EQ(nlohmann::json::parse(test::slurp(d + "/stdout"))["frames"], 200);
}

TEST(Cli, TwoClipsAsCsvAreWrittenBothOrNeither) {
  // One Live Link CSV per clip: when the second cannot be written, the first is not left alone.
  test::TempDir dir;
  const std::string s = std::string(RIGCAST_SOURCE_DIR) + "/samples/";
  const std::string cmd = "'" + std::string(RIGCAST_EXE) + "' retarget --character " + s +
                          "characters/rocketbox_male_08.glb --map " + s +
                          "characters/rocketbox_male_08.map.json --markers " + s +
                          "animface_cheeks.c3d --markers " + s + "animface_eyebrows.c3d --out '" +
                          dir.file("line.csv") + "' 2>'" + dir.file("err") + "'";
  std::filesystem::create_directories(dir.file("line_animface_eyebrows.csv"));
  EXPECT_EQ(WEXITSTATUS(std::system(cmd.c_str())), 2);
  EXPECT_NE(test::slurp(dir.file("err")).find("line_animface_eyebrows.csv: is a folder"),
            std::string::npos)
      << test::slurp(dir.file("err"));
  EXPECT_FALSE(std::filesystem::exists(dir.file("line_animface_cheeks.csv")));
  std::filesystem::remove(dir.file("line_animface_eyebrows.csv"));
  ASSERT_EQ(std::system(cmd.c_str()), 0) << test::slurp(dir.file("err"));
  EXPECT_TRUE(std::filesystem::exists(dir.file("line_animface_cheeks.csv")));
  EXPECT_TRUE(std::filesystem::exists(dir.file("line_animface_eyebrows.csv")));
}

TEST(Cli, InfoSaysWhatEachFieldMeans) {
  test::TempDir dir;
  const auto [code, text] =
      run("info " + std::string(RIGCAST_SOURCE_DIR) + "/samples/animface_cheeks.c3d", dir);
  ASSERT_EQ(code, 0) << text;
  for (const char* said :
       {"frames 1499 (the file numbers the first 1)", "units mm (file: mm)",
        "point_scale: -1.000000 (C3D POINT:SCALE: negative, so coordinates are stored as floats, "
        "1 file units per stored unit)",
        "processor: intel (the C3D writer's number format and byte order)",
        "storage: float (how the file stores coordinates"})
    EXPECT_NE(text.find(said), std::string::npos) << said << "\n" << text;
  // Every metadata line says what it is.
  std::istringstream lines(text);
  for (std::string line; std::getline(lines, line);)
    if (line.rfind("  ", 0) == 0 && line.find(": ") != std::string::npos &&
        line.rfind("  names:", 0) != 0 && line.rfind("  markers", 0) != 0 &&
        line.rfind("  units", 0) != 0)
      EXPECT_NE(line.find(" ("), std::string::npos) << line;
}

TEST(Cli, VersionAndHelp) {
  test::TempDir dir;
  auto [rc, out] = run("--version", dir);
  EXPECT_EQ(rc, 0);
  EXPECT_EQ(out, std::string("rigcast ") + RIGCAST_VERSION_STRING + "\n");
  std::tie(rc, out) = run("--help", dir);
  EXPECT_EQ(rc, 0);
  EXPECT_NE(out.find("convert"), std::string::npos);
  std::tie(rc, out) = run("convert --help", dir);
  EXPECT_EQ(rc, 0);
  EXPECT_NE(out.find("--drop"), std::string::npos);
}

TEST(Cli, InfoJsonHasTheDocumentedKeys) {
  test::TempDir dir;
  ASSERT_TRUE(write_take(small_take(), dir.file("t.c3d")).ok());
  auto [rc, out] = run("info --json '" + dir.file("t.c3d") + "'", dir);
  ASSERT_EQ(rc, 0) << out;
  const auto j = nlohmann::json::parse(out);
  EXPECT_EQ(j["format"], "c3d");
  EXPECT_EQ(j["markers"], (std::vector<std::string>{"Chin", "Nose", "Lip"}));
  EXPECT_EQ(j["frames"], 50);
  EXPECT_EQ(j["rate_hz"], 100.0);
  EXPECT_EQ(j["units"], "mm");
  EXPECT_EQ(j["missing"], 3);
  EXPECT_EQ(j["first_frame"], 10);
}

TEST(Cli, ConvertBetweenAllFormatsKeepsTheData) {
  test::TempDir dir;
  const MarkerTake take = small_take();
  ASSERT_TRUE(write_take(take, dir.file("a.c3d")).ok());
  ASSERT_EQ(run("convert '" + dir.file("a.c3d") + "' '" + dir.file("b.trc") + "'", dir).first, 0);
  ASSERT_EQ(run("convert '" + dir.file("b.trc") + "' '" + dir.file("c.csv") + "'", dir).first, 0);
  ASSERT_EQ(run("convert '" + dir.file("c.csv") + "' '" + dir.file("d.c3d") + "'", dir).first, 0);
  auto back = read_take(dir.file("d.c3d"));
  ASSERT_TRUE(back.ok()) << back.status().message();
  EXPECT_EQ(back->names, take.names);
  EXPECT_EQ(back->rate_hz, 100);
  EXPECT_TRUE((back->valid == take.valid).all());
  EXPECT_EQ(back->positions.cwiseEqual(take.positions).count(), 3 * (50 * 3 - 3));
}

TEST(Cli, ConvertDropsMarkersAndCutsFrames) {
  test::TempDir dir;
  ASSERT_TRUE(write_take(small_take(), dir.file("a.c3d")).ok());
  auto [rc, out] = run(
      "convert '" + dir.file("a.c3d") + "' '" + dir.file("b.c3d") + "' --drop 'N.*' --frames 5:15",
      dir);
  ASSERT_EQ(rc, 0) << out;
  auto back = read_take(dir.file("b.c3d"));
  ASSERT_TRUE(back.ok());
  EXPECT_EQ(back->names, (std::vector<std::string>{"Chin", "Lip"}));
  EXPECT_EQ(back->frame_count(), 10);
  EXPECT_EQ(back->first_frame, 15);
  EXPECT_EQ(back->missing_count(), 1);  // Lip at original frame 7
  EXPECT_EQ(back->positions(3, 0), small_take().positions(6, 5));
}

}  // namespace
}  // namespace rigcast
