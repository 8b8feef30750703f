// `rigcast perception ...` end to end: the demo's chain on the bundled samples (pca evaluate ->
// plan -> simulate -> analyze), the wilcoxon subcommand, and bad inputs (exit code 2, one line
// on stderr naming the file and line, no output).
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>

#include "test_util.h"

namespace rigcast {
namespace {

namespace fs = std::filesystem;

struct RunResult {
  int exit_code = -1;
  std::string out, err;
};

RunResult run(const std::string& args, const test::TempDir& dir) {
  const std::string out = dir.file("stdout.txt"), err = dir.file("stderr.txt");
  const int status = std::system(("timeout 120 '" + std::string(RIGCAST_EXE) + "' " + args + " >'" +
                                  out + "' 2>'" + err + "' </dev/null")
                                     .c_str());
  return {WIFEXITED(status) ? WEXITSTATUS(status) : -1, test::slurp(out), test::slurp(err)};
}

int lines(const std::string& s) { return static_cast<int>(std::count(s.begin(), s.end(), '\n')); }

TEST(PerceptionCli, WilcoxonJson) {
  test::TempDir dir;
  auto r = run("perception wilcoxon --x 1,2,3,4,5,6,7,8 --y 2,4,1,8,9,12,3,20 --json", dir);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  // scipy 1.10: WilcoxonResult(statistic=7.5, pvalue=0.1484375) (exact despite the ties)
  EXPECT_EQ(j["statistic"], 7.5);
  EXPECT_DOUBLE_EQ(j["p_value"].get<double>(), 0.1484375);
  EXPECT_EQ(j["n"], 8);
  r = run("perception wilcoxon --x 1,2,3 --y 1,2 --json", dir);
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_EQ(lines(r.err), 1);
  r = run("perception wilcoxon --x 1,a --y 1,2 --zero-method pratt", dir);
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("--x: value 2"), std::string::npos) << r.err;
  r = run("perception wilcoxon --x 1,2 --y 1,3 --mode fast", dir);
  EXPECT_EQ(r.exit_code, 2);
}

TEST(PerceptionCli, DemoChainOnTheBundledSamples) {
  test::TempDir dir;
  const std::string s = std::string(RIGCAST_SOURCE_DIR) + "/samples/";
  const std::string corpus = "--speaker cheeks=" + s +
                             "animface_cheeks.c3d --speaker eyebrows=" + s +
                             "animface_eyebrows.c3d --stabilize " +
                             "ForeHead_M,ForeHead_L,ForeHead_R,NoseTop --drop 'Leye_.*|Reye_.*'";
  auto r = run("pca evaluate " + corpus + " --no-png --out '" + dir.file("eval") + "'", dir);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  r = run("perception plan --eval '" + dir.file("eval") + "' --sentences 1 --subjects 40 " +
              "--seed 3 --out '" + dir.file("plan") + "'",
          dir);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  // What a command did goes to stderr; stdout holds only what was asked for.
  EXPECT_NE(r.err.find("6 conditions x 1 sentences x 20 bins: 120 comparisons"), std::string::npos)
      << r.err;
  EXPECT_EQ(r.out, "");
  r = run(
      "perception simulate --plan '" + dir.file("plan") + "' --out '" + dir.file("votes.csv") + "'",
      dir);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  r = run("perception analyze '" + dir.file("votes.csv") + "' --plan '" + dir.file("plan") +
              "' --out '" + dir.file("analysis") + "'",
          dir);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.err.find("chosen k = "), std::string::npos);
  EXPECT_EQ(r.out, "");
  EXPECT_TRUE(fs::exists(dir.file("analysis/report.html")));
  const auto chosen = nlohmann::json::parse(test::slurp(dir.file("analysis/chosen_k.json")));
  EXPECT_GE(chosen["k"].get<int>(), 1);
  EXPECT_LE(chosen["k"].get<int>(), 99);

  // Bad inputs: exit 2, one line naming file and line, nothing written.
  const std::string votes = test::slurp(dir.file("votes.csv"));
  std::ofstream(dir.file("bad_answer.csv"))
      << votes.substr(0, votes.find('\n', votes.find('\n') + 1) + 1) << "01,1,cheeks,self,1,1,"
      << "left,perhaps,simulated\n";
  r = run(
      "perception analyze '" + dir.file("bad_answer.csv") + "' --out '" + dir.file("bad1") + "'",
      dir);
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_EQ(lines(r.err), 1);
  EXPECT_NE(r.err.find("bad_answer.csv:3: answer: expected same or different"), std::string::npos)
      << r.err;
  EXPECT_FALSE(fs::exists(dir.file("bad1")));
  std::ofstream(dir.file("bad_header.csv")) << "who,what\n1,2\n";
  r = run(
      "perception analyze '" + dir.file("bad_header.csv") + "' --out '" + dir.file("bad2") + "'",
      dir);
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("bad_header.csv:1: header"), std::string::npos) << r.err;
  r = run(
      "perception simulate --plan '" + dir.file("nowhere") + "' --out '" + dir.file("v2.csv") + "'",
      dir);
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("nowhere"), std::string::npos);
  EXPECT_FALSE(fs::exists(dir.file("v2.csv")));
  r = run("perception plan --eval '" + dir.file("nowhere") + "' --sentences 1 --subjects 2 " +
              "--out '" + dir.file("p2") + "'",
          dir);
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_FALSE(fs::exists(dir.file("p2")));
  // Never overwrite an input: votes written over the plan's key.
  r = run("perception simulate --plan '" + dir.file("plan") + "' --out '" +
              dir.file("plan/key.csv") + "'",
          dir);
  EXPECT_EQ(r.exit_code, 2);
}

}  // namespace
}  // namespace rigcast
