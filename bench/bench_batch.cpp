// rigcast batch at scale: 1,000 lines of 3 s at 100 Hz onto 4 characters (a synthetic 12 x 12
// sheet face with 4 shapes, under 4 names with different smoothing), with 1 and 2 threads.
// `bench_batch [lines] rocketbox` uses the bundled Rocketbox character (67 targets) 4 times and
// 3 s windows of the bundled cheeks take instead. Each run is a forked child, so its wall time and
// peak RSS are its own. Prints seconds, the speed-up and peak memory; asserts nothing. Run:
// build/bench/bench_batch [lines] [synthetic|rocketbox] [2only|both] [rounds]
#include <pthread.h>
#include <sched.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <random>
#include <string>
#include <thread>
#include <vector>

#include "bench_util.h"
#include "rigcast/app/batch.h"
#include "rigcast/retarget/solve/spd_sweep.h"
#include "rigcast/take/marker_take.h"
#include "rigcast/take/take_io.h"

namespace fs = std::filesystem;
using namespace rigcast;

namespace {

constexpr int kGrid = 12, kShapes = 4;

Eigen::Matrix3Xd sheet(int shape, double amount) {
  Eigen::Matrix3Xd v(3, kGrid * kGrid);
  for (int i = 0; i < kGrid; ++i)
    for (int j = 0; j < kGrid; ++j) {
      const double x = (i - 5.5) * 1.5, y = (j - 5.5) * 1.5;
      Eigen::Vector3d p(x, y, 5 - 0.02 * (x * x + y * y)), d;
      switch (shape) {
        case 0:
          d << 0, -0.8 * std::exp(-(y + 5) * (y + 5) / 8), 0.1;
          break;
        case 1:
          d << 0.3 * x / 8, 0.4 * std::exp(-x * x / 30), 0;
          break;
        case 2:
          d << -0.2 * x / 8, 0, 0.6 * std::exp(-(x * x + y * y) / 10);
          break;
        default:
          d << 0, 0.5 * std::max(0.0, y / 8), 0.05 * x / 8;
          break;
      }
      v.col(i * kGrid + j) = p + amount * d;
    }
  return v;
}

void write_obj(const std::string& path, const Eigen::Matrix3Xd& v) {
  std::ofstream f(path);
  f.precision(17);
  for (int c = 0; c < v.cols(); ++c)
    f << "v " << v(0, c) << " " << v(1, c) << " " << v(2, c) << "\n";
  for (int i = 0; i + 1 < kGrid; ++i)
    for (int j = 0; j + 1 < kGrid; ++j) {
      const int a = i * kGrid + j + 1, b = a + 1, c = a + kGrid, d = c + 1;
      f << "f " << a << " " << c << " " << b << "\nf " << b << " " << c << " " << d << "\n";
    }
}

// Each CPU's speed right now, as sweeps of a 30 x 30 block (the batch's inner kernel) per second,
// run on that CPU alone. On a shared (virtual) machine one CPU can be much slower than the
// other for minutes, which caps what any program gains from a second thread: against one thread
// on the fastest CPU, 2 threads can at best be (v0 + v1) / max(v0, v1) times faster.
std::vector<double> cpu_speeds() {
  cpu_set_t allowed;
  CPU_ZERO(&allowed);
  if (sched_getaffinity(0, sizeof allowed, &allowed) != 0) return {};
  std::vector<double> speeds;
  for (int cpu = 0; cpu < CPU_SETSIZE && speeds.size() < 2; ++cpu) {
    if (!CPU_ISSET(cpu, &allowed)) continue;
    double rate = 0;
    std::thread worker([&] {
      cpu_set_t one;
      CPU_ZERO(&one);
      CPU_SET(cpu, &one);
      pthread_setaffinity_np(pthread_self(), sizeof one, &one);
      const int n = 30;
      std::vector<double> a0(n * n), a(n * n), scratch(2 * n);
      for (int j = 0; j < n; ++j)
        for (int i = 0; i < n; ++i) a0[i + j * n] = (i == j ? n : 0) + 1.0 / (1 + i + j);
      const auto t0 = std::chrono::steady_clock::now();
      int count = 0;
      while (bench::seconds_since(t0) < 0.2)
        for (int k = 0; k < 100; ++k, ++count) {
          a = a0;
          spd_sweep(a.data(), n, scratch.data());
        }
      rate = count / bench::seconds_since(t0);
    });
    worker.join();
    speeds.push_back(rate);
  }
  return speeds;
}

struct Run {
  double seconds = 0, cpu = 0, peak_mb = 0;
  int exit = -1;
};

Run run_child(const std::string& manifest, int jobs) {
  const auto t0 = std::chrono::steady_clock::now();
  const pid_t pid = ::fork();
  if (pid == 0) {
    batch_tune_allocator();  // as the CLI does
    BatchOptions o;
    o.manifest = manifest;
    o.jobs = jobs;
    o.force = true;
    BatchSummary s;
    Status st = run_batch(o, &s, nullptr);
    if (!st.ok()) std::fprintf(stderr, "batch: %s\n", st.message().c_str());
    ::_exit(st.ok() && s.done > 0 ? 0 : 1);
  }
  int status = 0;
  struct rusage ru {};
  ::wait4(pid, &status, 0, &ru);
  Run r;
  r.seconds = bench::seconds_since(t0);
  r.peak_mb = ru.ru_maxrss / 1024.0;
  r.cpu = ru.ru_utime.tv_sec + ru.ru_utime.tv_usec * 1e-6 + ru.ru_stime.tv_sec +
          ru.ru_stime.tv_usec * 1e-6;
  r.exit = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return r;
}

}  // namespace

// A 12 x 12 sheet face with 4 shapes as an OBJ folder, its map, and lines of smooth random weights.
void write_synthetic(const fs::path& dir, int lines, int frames, int characters,
                     nlohmann::json& manifest) {
  fs::create_directories(dir / "face");
  fs::create_directories(dir / "takes");
  write_obj((dir / "face/neutral.obj").string(), sheet(0, 0));
  const char* names[kShapes] = {"jawOpen", "smile", "pucker", "browUp"};
  for (int k = 0; k < kShapes; ++k)
    write_obj((dir / "face" / (std::string(names[k]) + ".obj")).string(), sheet(k, 1));

  // Markers on every 7th vertex; the map holds their neutral positions in mm (mesh in cm).
  std::vector<int> verts;
  for (int v = 0; v < kGrid * kGrid; v += 7) verts.push_back(v);
  const Eigen::Matrix3Xd n0 = sheet(0, 0);
  nlohmann::json map = {{"format", "rigcast-map"},
                        {"version", 1},
                        {"mesh", 0},
                        {"mesh_unit_mm", 10},
                        {"solver", {{"type", "blendshape"}, {"smoothing", 0.1}}}};
  std::vector<std::string> mnames;
  for (size_t i = 0; i < verts.size(); ++i) {
    mnames.push_back("M" + std::to_string(i));
    map["markers"].push_back({{"name", mnames.back()}, {"vertex", verts[i]}});
    const Eigen::Vector3d p = 10 * n0.col(verts[i]);
    map["neutral"]["positions"][mnames.back()] = {p.x(), p.y(), p.z()};
  }
  std::ofstream(dir / "map.json") << map.dump(1);

  // Lines: smooth random weights of the 4 shapes, as C3D takes.
  std::vector<Eigen::Matrix3Xd> delta;
  for (int k = 0; k < kShapes; ++k) delta.push_back(sheet(k, 1) - n0);
  std::mt19937 rng(1);
  std::uniform_real_distribution<double> u(0, 2 * M_PI);
  for (int l = 0; l < lines; ++l) {
    MarkerTake take = make_empty_take(mnames, frames);
    take.rate_hz = 100;
    double phase[kShapes];
    for (double& p : phase) p = u(rng);
    for (int t = 0; t < frames; ++t)
      for (size_t i = 0; i < verts.size(); ++i) {
        Eigen::Vector3d p = n0.col(verts[i]);
        for (int k = 0; k < kShapes; ++k)
          p += delta[k].col(verts[i]) * (0.5 + 0.5 * std::sin((0.02 + 0.01 * k) * t + phase[k]));
        take.positions.block<3, 1>(3 * i, t) = 10 * p;
      }
    update_validity(take);
    const std::string name = "takes/line_" + std::to_string(l) + ".c3d";
    if (Status s = write_take(take, (dir / name).string()); !s.ok()) {
      std::fprintf(stderr, "%s\n", s.message().c_str());
      std::exit(1);
    }
    manifest["lines"].push_back({{"take", name}});
  }
  for (int c = 0; c < characters; ++c)
    manifest["characters"].push_back({{"name", "face_" + std::to_string(c)},
                                      {"file", "face"},
                                      {"map", "map.json"},
                                      {"solver", {{"smoothing", 0.05 * (c + 1)}}}});
}

int main(int argc, char** argv) {
  const int lines = argc > 1 ? std::atoi(argv[1]) : 1000;
  const bool rocketbox = argc > 2 && std::string(argv[2]) == "rocketbox";
  const bool two_only = argc > 3 && std::string(argv[3]) == "2only";  // skip the 1-thread run
  const int rounds = argc > 4 ? std::max(1, std::atoi(argv[4])) : 3;
  const int frames = 300, characters = 4;
  const fs::path dir =
      fs::temp_directory_path() / ("rigcast_bench_batch_" + std::to_string(::getpid()));
  fs::create_directories(dir / "takes");
  nlohmann::json manifest = {{"format", "rigcast-batch"}, {"version", 1}};
  const auto tg = std::chrono::steady_clock::now();
  if (rocketbox) {
    // The bundled character 4 times; lines are 3 s windows of the bundled cheeks take, at 100 Hz.
    const std::string samples = std::string(RIGCAST_SOURCE_DIR) + "/samples";
    auto src = read_take(samples + "/animface_cheeks.c3d");
    if (!src.ok()) {
      std::fprintf(stderr, "%s\n", src.status().message().c_str());
      return 1;
    }
    for (int l = 0; l < lines; ++l) {
      const int off = (l * 37) % (src->frame_count() - frames);
      MarkerTake take = make_empty_take(src->names, frames);
      take.rate_hz = 100;
      take.positions = src->positions.middleCols(off, frames);
      update_validity(take);
      const std::string name = "takes/line_" + std::to_string(l) + ".c3d";
      if (Status s = write_take(take, (dir / name).string()); !s.ok()) return 1;
      manifest["lines"].push_back({{"take", name}});
    }
    for (int c = 0; c < characters; ++c)
      manifest["characters"].push_back({{"name", "rocketbox_" + std::to_string(c)},
                                        {"file", samples + "/characters/rocketbox_male_08.glb"},
                                        {"map", samples + "/characters/rocketbox_male_08.map.json"},
                                        {"solver", {{"smoothing", 0.05 * (c + 1)}}}});
  } else {
    write_synthetic(dir, lines, frames, characters, manifest);
  }
  manifest["output"] = {{"mode", "per_character"}, {"folder", "out"}};
  std::ofstream(dir / "batch.json") << manifest.dump(1);
  std::printf(
      "bench_batch: %d lines x %d frames (100 Hz) onto %d %s characters = %d items; "
      "inputs written in %.1f s\n",
      lines, frames, characters, rocketbox ? "Rocketbox" : "synthetic sheet-face",
      lines * characters, bench::seconds_since(tg));

  // Rounds of (2 threads, 1 thread), interleaved; the fastest of each counts, since other
  // processes on a shared machine only ever slow a run down.
  const std::string path = (dir / "batch.json").string();
  Run two, one;
  two.seconds = one.seconds = 1e300;
  bool failed = false;
  for (int r = 0; r < rounds; ++r) {
    const std::vector<double> speeds = cpu_speeds();
    if (speeds.size() == 2) {
      const double fast = std::max(speeds[0], speeds[1]);
      std::printf(
          "  round %d: CPU speeds now %.2f and %.2f of the faster: 2 threads can be at most %.2fx "
          "faster than 1\n",
          r + 1, speeds[0] / fast, speeds[1] / fast, (speeds[0] + speeds[1]) / fast);
    }
    for (int jobs : {2, 1}) {
      if (jobs == 1 && two_only) continue;
      const Run run = run_child(path, jobs);
      failed |= run.exit != 0;
      std::printf("  round %d, %d thread%s: %7.2f s  cpu %6.2f s  peak RSS %6.1f MB  (exit %d)\n",
                  r + 1, jobs, jobs == 1 ? " " : "s", run.seconds, run.cpu, run.peak_mb, run.exit);
      std::fflush(stdout);
      Run& best = jobs == 2 ? two : one;
      if (run.seconds < best.seconds) best = run;
    }
  }
  std::printf(
      "  best 2 threads: %.2f s (cpu/wall %.2f), peak RSS %.1f MB (target <= 30 s, <= 1024 "
      "MB)\n",
      two.seconds, two.cpu / two.seconds, two.peak_mb);
  if (!two_only)
    std::printf("  best 1 thread : %.2f s; speed-up 2 vs 1 threads: %.2fx (target >= 1.8x)\n",
                one.seconds, one.seconds / two.seconds);
  std::error_code ec;
  if (std::getenv("RIGCAST_BENCH_KEEP"))  // to rerun the batch by hand
    std::printf("  inputs kept in %s\n", dir.c_str());
  else
    fs::remove_all(dir, ec);
  return failed ? 1 : 0;
}
