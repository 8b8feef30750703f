// Outputs are atomic everywhere: each long-running command is killed with SIGKILL at points
// spread over its run; afterwards its output is either absent or byte-identical to an
// uninterrupted run's, no temporary file is left beside it, and the inputs are untouched.
#include <fcntl.h>
#include <gtest/gtest.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>

#include <chrono>
#include <cmath>
#include <filesystem>
#include <thread>

#include "rigcast/take/marker_take.h"
#include "rigcast/take/take_io.h"
#include "test_util.h"

extern char** environ;

namespace rigcast {
namespace {

namespace fs = std::filesystem;
using test::slurp;

// Starts rigcast with `args` in `dir`; kills it after `kill_after` seconds (< 0: never). Returns
// the wall time it ran and whether it was killed.
std::pair<double, bool> run(const std::vector<std::string>& args, const std::string& dir,
                            double kill_after) {
  std::vector<std::string> all = {RIGCAST_EXE};
  all.insert(all.end(), args.begin(), args.end());
  std::vector<char*> argv;
  for (auto& a : all) argv.push_back(a.data());
  argv.push_back(nullptr);
  posix_spawn_file_actions_t fa;
  posix_spawn_file_actions_init(&fa);
  posix_spawn_file_actions_addchdir_np(&fa, dir.c_str());
  posix_spawn_file_actions_addopen(&fa, 1, "/dev/null", O_WRONLY, 0);
  posix_spawn_file_actions_addopen(&fa, 2, "/dev/null", O_WRONLY, 0);
  const auto t0 = std::chrono::steady_clock::now();
  pid_t pid = 0;
  EXPECT_EQ(posix_spawn(&pid, argv[0], &fa, nullptr, argv.data(), environ), 0);
  posix_spawn_file_actions_destroy(&fa);
  bool killed = false;
  if (kill_after >= 0) {
    std::this_thread::sleep_for(std::chrono::duration<double>(kill_after));
    killed = ::kill(pid, SIGKILL) == 0;
  }
  int status = 0;
  ::waitpid(pid, &status, 0);
  const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  if (kill_after < 0) {
    EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0) << all[1];
  }
  killed = killed && WIFSIGNALED(status);
  return {secs, killed};
}

std::set<std::string> names(const std::string& dir) {
  std::set<std::string> out;
  for (const auto& e : fs::recursive_directory_iterator(dir))
    out.insert(fs::relative(e.path(), dir).string());
  return out;
}

TEST(KillMidWrite, OutputsAreWholeOrAbsent) {
  test::TempDir dir;
  const std::string d = dir.path();
  // A take long enough that every command runs for a while (41 markers, 30k frames).
  {
    auto base = read_take(std::string(RIGCAST_SOURCE_DIR) + "/samples/animface_cheeks.c3d");
    ASSERT_TRUE(base.ok());
    const long frames = 30000;
    MarkerTake take = make_empty_take(base->names, frames);
    take.rate_hz = 100;
    for (long t = 0; t < frames; ++t)
      for (Eigen::Index r = 0; r < take.positions.rows(); ++r)
        take.positions(r, t) = base->positions(r, 0) + 3 * std::sin(0.013 * (r + 1) * t + r);
    update_validity(take);
    ASSERT_TRUE(write_take(take, d + "/take.c3d").ok());
  }
  ASSERT_FALSE(run({"pca", "fit", "--speaker", "a=take.c3d", "--out", "basis.json"}, d, -1).second);
  // The solve dominates retarget: a shorter take keeps its runs to a few seconds.
  ASSERT_FALSE(run({"convert", "take.c3d", "short.c3d", "--frames", "0:3000"}, d, -1).second);
  ASSERT_FALSE(run({"pca", "project", "--basis", "basis.json", "--markers", "take.c3d", "--speaker",
                    "a", "--out", "p.f32"},
                   d, -1)
                   .second);
  const std::string src = RIGCAST_SOURCE_DIR;
  struct Command {
    const char* name;
    std::vector<std::string> args;
    std::vector<std::string> outputs;
  };
  const std::vector<Command> commands = {
      {"convert", {"convert", "take.c3d", "out.trc"}, {"out.trc"}},
      {"pca project",
       {"pca", "project", "--basis", "basis.json", "--markers", "take.c3d", "--out", "q.f32"},
       {"q.f32", "q.f32.json"}},
      {"pca reconstruct",
       {"pca", "reconstruct", "--basis", "basis.json", "--params", "p.f32", "--speaker", "a",
        "--out", "rec.c3d"},
       {"rec.c3d"}},
      {"retarget",
       {"retarget", "--character", src + "/samples/characters/rocketbox_male_08.glb", "--map",
        src + "/samples/characters/rocketbox_male_08.map.json", "--markers", "short.c3d", "--out",
        "anim.glb"},
       {"anim.glb"}},
  };
  const std::string inputs =
      slurp(d + "/take.c3d") + slurp(d + "/basis.json") + slurp(d + "/p.f32");
  for (const Command& c : commands) {
    SCOPED_TRACE(c.name);
    const std::string ref_dir = d + "/ref_" + std::to_string(&c - commands.data());
    fs::create_directory(ref_dir);
    for (const char* f : {"take.c3d", "short.c3d", "basis.json", "p.f32", "p.f32.json"})
      fs::copy_file(d + "/" + f, ref_dir + "/" + f);
    const auto before = names(ref_dir);
    const double full = run(c.args, ref_dir, -1).first;
    std::vector<std::string> reference;
    for (const auto& o : c.outputs) reference.push_back(slurp(ref_dir + "/" + o));
    std::cout << c.name << ": " << full << " s uninterrupted\n";
    int killed = 0, absent = 0;
    for (double frac : {0.05, 0.2, 0.4, 0.6, 0.8, 0.95}) {
      const std::string kd = ref_dir + "_kill";
      fs::remove_all(kd);
      fs::create_directory(kd);
      for (const char* f : {"take.c3d", "short.c3d", "basis.json", "p.f32", "p.f32.json"})
        fs::copy_file(d + "/" + f, kd + "/" + f);
      const bool k = run(c.args, kd, frac * full).second;
      killed += k;
      for (size_t i = 0; i < c.outputs.size(); ++i) {
        const std::string p = kd + "/" + c.outputs[i];
        if (!fs::exists(p)) {
          ++absent;
          continue;
        }
        EXPECT_EQ(slurp(p), reference[i]) << c.outputs[i] << " partial after a kill at " << frac;
      }
      // Nothing but the inputs and whole outputs: no temporary files.
      for (const auto& n : names(kd))
        EXPECT_TRUE(before.count(n) ||
                    std::find(c.outputs.begin(), c.outputs.end(), n) != c.outputs.end())
            << "left behind: " << n;
      EXPECT_EQ(slurp(kd + "/take.c3d") + slurp(kd + "/basis.json") + slurp(kd + "/p.f32"), inputs);
    }
    std::cout << c.name << ": killed " << killed << " of 6 runs, " << absent
              << " outputs absent afterwards\n";
    EXPECT_GE(killed, 3);  // the kills landed while it ran
  }
}

}  // namespace
}  // namespace rigcast
