// rigcast batch killed with SIGKILL at random points, then rerun: the outputs are byte-identical
// to an uninterrupted run's and no temporary file is left.
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <random>
#include <thread>

#include "batch_test_util.h"

namespace rigcast {
namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

pid_t start_batch(const std::string& manifest, bool force = false) {
  std::fflush(stdout);  // or the child's freopen would print the buffer again
  const pid_t pid = ::fork();
  if (pid == 0) {
    // Quiet child: progress and summary to /dev/null.
    FILE* null = std::freopen("/dev/null", "w", stdout);
    (void)null;
    null = std::freopen("/dev/null", "w", stderr);
    ::execl(RIGCAST_EXE, RIGCAST_EXE, "batch", manifest.c_str(), "--jobs", "2",
            force ? "--force" : static_cast<char*>(nullptr), static_cast<char*>(nullptr));
    ::_exit(127);
  }
  return pid;
}

int wait_exit(pid_t pid) {
  int status = 0;
  ::waitpid(pid, &status, 0);
  return WIFEXITED(status) ? WEXITSTATUS(status) : -WTERMSIG(status);
}

std::vector<std::string> temporaries(const std::string& dir) {
  std::vector<std::string> out;
  for (const auto& e : fs::recursive_directory_iterator(dir))
    if (e.path().filename().string().find(".tmp.") != std::string::npos)
      out.push_back(e.path().string());
  return out;
}

class BatchFault : public ::testing::TestWithParam<std::string> {};

TEST_P(BatchFault, KilledRunsResumeToTheSameBytes) {
  test::TempDir dir;
  const std::string ref = dir.file("ref"), killed = dir.file("killed");
  for (const auto& d : {ref, killed}) {
    fs::create_directories(d);
    const bool per_line = GetParam() == "per_line";
    test::write_batch_inputs(d, per_line ? 30 : 20, 300);
    test::write_json(test::batch_manifest_json(per_line ? 30 : 20, per_line ? 2 : 4, GetParam()),
                     d + "/batch.json");
  }
  const auto t0 = Clock::now();
  ASSERT_EQ(wait_exit(start_batch(ref + "/batch.json")), 0);
  const double full = std::chrono::duration<double>(Clock::now() - t0).count();

  // Kills anywhere in a run (start-up, solving, writing). A run that finishes before its kill
  // leaves nothing to do, so the next one is started with --force to have work to kill again.
  std::mt19937 rng(GTEST_FLAG_GET(random_seed) + 7);
  std::uniform_real_distribution<double> when(0.0, full);
  int kills = 0, completed = 0, temps = 0;
  bool force = false;
  for (int attempt = 0; kills < 5 && attempt < 40; ++attempt) {
    const pid_t pid = start_batch(killed + "/batch.json", force);
    std::this_thread::sleep_for(std::chrono::duration<double>(when(rng)));
    int status = 0;
    if (::waitpid(pid, &status, WNOHANG) == pid) {
      ++completed;
      force = true;
      continue;
    }
    ::kill(pid, SIGKILL);
    const int exit = wait_exit(pid);
    if (exit == 0) {  // finished between the check above and the kill
      ++completed;
      force = true;
      continue;
    }
    EXPECT_EQ(exit, -SIGKILL);
    ++kills;
    force = false;
    temps += static_cast<int>(temporaries(killed).size());
  }
  std::printf(
      "[ batch fault ] %s: %d SIGKILLs, %d runs finished before their kill (uninterrupted "
      "run %.2f s); temporaries seen after kills: %d\n",
      GetParam().c_str(), kills, completed, full, temps);
  EXPECT_GE(kills, 5);
  ASSERT_EQ(wait_exit(start_batch(killed + "/batch.json")), 0);
  EXPECT_TRUE(temporaries(killed).empty());
  const auto want = test::tree_bytes(ref + "/out"), got = test::tree_bytes(killed + "/out");
  EXPECT_EQ(want.size(), got.size());
  for (const auto& [name, bytes] : want) {
    auto it = got.find(name);
    ASSERT_TRUE(it != got.end()) << name;
    EXPECT_TRUE(it->second == bytes) << name << " differs";
  }
}

INSTANTIATE_TEST_SUITE_P(Modes, BatchFault, ::testing::Values("per_character", "per_line"));

}  // namespace
}  // namespace rigcast
