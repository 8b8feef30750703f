// Large inputs through the command line tool: takes of 100k, 300k and 1M frames (the last is
// about 3 hours at 100 Hz) of the 41 AnimFace markers, through `pca evaluate`, `pca project` and
// `retarget` (onto the bundled character with its map). For each: wall time, time per frame
// relative to the 100k run (1.0 = linear in frames) and peak RSS relative to the take's size in
// memory (frames x 3M doubles; the goal is <= 2.5x). The takes are written by a child process,
// so this process stays small and the children's peaks are their own.
// Run: build/bench/bench_large_inputs build/cli/rigcast [frames,frames,...]
#include <sys/wait.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <sstream>
#include <string>
#include <vector>

#include "bench_util.h"
#include "rigcast/take/marker_take.h"
#include "rigcast/take/take_io.h"

namespace fs = std::filesystem;
using rigcast::bench::run_process;

namespace {

// Frame 0 of the cheeks sample, moved smoothly (a few mm per marker, incommensurate frequencies).
int write_take(const std::string& sample, long frames, const std::string& path) {
  auto base = rigcast::read_take(sample);
  if (!base.ok()) return 1;
  const int m = static_cast<int>(base->names.size());
  rigcast::MarkerTake take = rigcast::make_empty_take(base->names, frames);
  take.rate_hz = 100;
  for (long t = 0; t < frames; ++t)
    for (int r = 0; r < 3 * m; ++r)
      take.positions(r, t) = base->positions(r, 0) + 3.0 * std::sin(0.013 * (r + 1) * t + r) +
                             1.5 * std::sin(0.071 * t + 0.3 * r);
  rigcast::update_validity(take);
  return rigcast::write_take(take, path).ok() ? 0 : 1;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 2) {
    std::fprintf(stderr, "usage: bench_large_inputs RIGCAST [frames,frames,...]\n");
    return 2;
  }
  const std::string rigcast = fs::absolute(argv[1]).string();
  std::vector<long> sizes = {100000, 300000, 1000000};
  if (argc > 2) {
    sizes.clear();
    std::stringstream ss(argv[2]);
    for (std::string s; std::getline(ss, s, ',');) sizes.push_back(std::atol(s.c_str()));
  }
  const std::string src = RIGCAST_SOURCE_DIR;
  const std::string sample = src + "/samples/animface_cheeks.c3d";
  const fs::path dir = fs::temp_directory_path() /
                       ("rigcast_bench_large_" + std::to_string(static_cast<long>(::getpid())));
  fs::create_directories(dir);
  const int markers = 41;
  std::printf("bench_large_inputs: %d markers, 100 Hz, rigcast %s\n", markers, rigcast.c_str());
  std::printf("  %-9s %-18s %9s %12s %10s %12s\n", "frames", "command", "seconds", "per frame",
              "peak MB", "peak / data");
  struct Row {
    long frames;
    double seconds[3];
  };
  std::vector<Row> rows;
  for (long n : sizes) {
    const std::string take = (dir / ("take_" + std::to_string(n) + ".c3d")).string();
    const pid_t pid = fork();
    if (pid == 0) _exit(write_take(sample, n, take));
    int status = 0;
    waitpid(pid, &status, 0);
    if (!WIFEXITED(status) || WEXITSTATUS(status) != 0) {
      std::fprintf(stderr, "could not write %s\n", take.c_str());
      return 1;
    }
    const double data_mb = n * 3.0 * markers * sizeof(double) / 1e6;
    const std::string basis = (dir / "basis.json").string();
    if (rows.empty()) {  // a basis fitted on the first (smallest) take, for project
      double s, r;
      if (!run_process({rigcast, "pca", "fit", "--speaker", "a=" + take, "--out", basis}, s, r))
        return 1;
    }
    const std::vector<std::pair<std::string, std::vector<std::string>>> commands = {
        {"pca evaluate",
         {rigcast, "pca", "evaluate", "--speaker", "a=" + take, "--no-png", "--out",
          (dir / ("ev_" + std::to_string(n))).string()}},
        {"pca project",
         {rigcast, "pca", "project", "--basis", basis, "--markers", take, "--out",
          (dir / ("p_" + std::to_string(n) + ".f32")).string()}},
        {"retarget",
         {rigcast, "retarget", "--character", src + "/samples/characters/rocketbox_male_08.glb",
          "--map", src + "/samples/characters/rocketbox_male_08.map.json", "--markers", take,
          "--out", (dir / ("r_" + std::to_string(n) + ".glb")).string()}},
    };
    Row row{n, {0, 0, 0}};
    for (size_t c = 0; c < commands.size(); ++c) {
      double seconds = 0, rss = 0;
      const bool ok = run_process(commands[c].second, seconds, rss);
      row.seconds[c] = seconds;
      const double per_frame =
          rows.empty() ? 1.0 : (seconds / n) / (rows[0].seconds[c] / rows[0].frames);
      std::printf("  %-9ld %-18s %9.2f %11.2fx %10.0f %11.2fx%s\n", n, commands[c].first.c_str(),
                  seconds, per_frame, rss, rss / data_mb, ok ? "" : "  (FAILED)");
      std::fflush(stdout);
    }
    rows.push_back(row);
    fs::remove(take);
  }
  std::printf(
      "  (per frame: time per frame relative to the first size; data: frames x 3M doubles;"
      " goal: peak <= 2.5x data, per frame ~1x)\n");
  fs::remove_all(dir);
  return 0;
}
