// Speed and memory of the paper's objective evaluation on a paper-sized corpus: 3 speakers x
// 66,000 frames x 33 markers (d = 99), read from C3D. Goal (the issue): read + stabilise +
// evaluate in <= 0.5 s on a 2-core machine, peak memory <= 2x the data (3 x 66000 x 99 doubles).
// Reference in the same run: bench/pca_evaluate_numpy.py, the same scatter-matrix evaluation
// in numpy on the same files, which also checks its RMSE table against rigcast's.
//
//     build/bench/bench_pca_evaluate [frames per speaker = 66000] [repetitions = 5] [RIGCAST]
//
// With RIGCAST (the path of the rigcast executable, e.g. build/cli/rigcast) it also times the
// whole process `rigcast pca evaluate --stabilize ... --no-png` on the same files, with its
// peak RSS.
//
// Prints numbers, asserts nothing.
#include <fcntl.h>
#include <spawn.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <random>
#include <string>
#include <thread>
#include <vector>

#include "rigcast/app/evaluation_report.h"
#include "rigcast/pca/evaluation.h"
#include "rigcast/take/stabilize.h"
#include "rigcast/take/take_io.h"

#ifndef RIGCAST_SOURCE_DIR
#define RIGCAST_SOURCE_DIR "."
#endif

extern char** environ;

#include "bench_util.h"

namespace {
using rigcast::bench::median;
using rigcast::bench::run_process;
using rigcast::bench::seconds_since;

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

constexpr int kMarkers = 33;
constexpr int kStable = 4;
const char* kSpeakers[] = {"dsc", "mpu", "nke"};

double peak_rss_mb() {
  rusage ru{};
  getrusage(RUSAGE_SELF, &ru);
  return static_cast<double>(ru.ru_maxrss) * 1024.0 / 1e6;  // ru_maxrss is in KiB on Linux
}

std::vector<std::string> marker_names() {
  std::vector<std::string> names;
  for (int m = 0; m < kStable; ++m) names.push_back("Head" + std::to_string(m + 1));
  for (int m = kStable; m < kMarkers; ++m)
    names.push_back("Face" + std::to_string(m - kStable + 1));
  return names;
}

// One speaker's take at 100 Hz: a face (the 4 head markers rigid, the others moved by 8 smooth
// latent signals through a speaker-specific mixing matrix), 0.05 mm noise, a small smooth rigid
// head motion (up to ~2 degrees, ~5 mm), and 40 frames with an occluded face marker.
rigcast::MarkerTake synthetic_take(int speaker, int frames) {
  std::mt19937_64 rng(1000 + speaker);
  std::normal_distribution<double> g;
  std::uniform_real_distribution<double> u(0.0, 1.0);
  const int d = 3 * kMarkers;
  Eigen::Matrix3Xd shape(3, kMarkers);
  for (int m = 0; m < kMarkers; ++m) {
    const double a = 2 * M_PI * u(rng), b = 0.6 * M_PI * (u(rng) - 0.5);
    shape.col(m) = (80.0 + 5 * speaker) * Eigen::Vector3d(std::cos(a) * std::cos(b), std::sin(b),
                                                          std::sin(a) * std::cos(b));
  }
  shape.colwise() += Eigen::Vector3d(0, 1600, 0);
  constexpr int kLatent = 8;
  Eigen::MatrixXd mix = Eigen::MatrixXd::Zero(d, kLatent);
  for (int r = 3 * kStable; r < d; ++r)
    for (int j = 0; j < kLatent; ++j) mix(r, j) = g(rng) * 3.0 / (1 + j);
  double freq[kLatent], phase[kLatent];
  for (int j = 0; j < kLatent; ++j) freq[j] = 0.3 + 4.0 * u(rng), phase[j] = 2 * M_PI * u(rng);
  const double head_phase = 2 * M_PI * u(rng);

  rigcast::MarkerTake take = rigcast::make_empty_take(marker_names(), frames);
  take.rate_hz = 100;
  Eigen::VectorXd latent(kLatent);
  for (int f = 0; f < frames; ++f) {
    const double t = f / 100.0;
    for (int j = 0; j < kLatent; ++j) latent(j) = std::sin(2 * M_PI * freq[j] * t + phase[j]);
    const Eigen::VectorXd deform = mix * latent;
    const Eigen::Matrix3d rot =
        (Eigen::AngleAxisd(0.035 * std::sin(0.6 * t + head_phase), Eigen::Vector3d::UnitY()) *
         Eigen::AngleAxisd(0.02 * std::sin(0.37 * t), Eigen::Vector3d::UnitX()))
            .toRotationMatrix();
    const Eigen::Vector3d shift(5 * std::sin(0.21 * t), 3 * std::sin(0.13 * t + 1),
                                2 * std::cos(0.3 * t));
    for (int m = 0; m < kMarkers; ++m) {
      const Eigen::Vector3d p =
          shape.col(m) + deform.segment<3>(3 * m) + 0.05 * Eigen::Vector3d(g(rng), g(rng), g(rng));
      take.positions.block<3, 1>(3 * m, f) = rot * p + shift;
    }
  }
  rigcast::update_validity(take);
  std::uniform_int_distribution<int> fr(0, frames - 1), mk(kStable, kMarkers - 1);
  for (int i = 0; i < 40; ++i) rigcast::set_missing(take, mk(rng), fr(rng));
  return take;
}

std::string shell_quote(const std::string& s) {
  std::string out = "'";
  for (char c : s) {
    if (c == '\'')
      out += "'\\''";
    else
      out += c;
  }
  return out + "'";
}

struct Run {
  double read = 0, stabilize = 0, evaluate = 0, total = 0;
};

// read_take of every file, optionally stabilize_speakers, then pca_evaluation.
bool run_once(const std::vector<std::string>& files, bool stabilise, Run& run,
              rigcast::PcaEvaluation* result) {
  const auto t0 = Clock::now();
  std::vector<rigcast::Speaker> speakers;
  for (size_t i = 0; i < files.size(); ++i) {
    auto take = rigcast::read_take(files[i]);
    if (!take.ok()) {
      std::fprintf(stderr, "%s\n", take.status().message().c_str());
      return false;
    }
    speakers.push_back({kSpeakers[i], {}});
    speakers.back().takes.push_back(std::move(*take));
  }
  const auto t1 = Clock::now();
  if (stabilise) {
    rigcast::StabilizeSettings settings;
    const std::vector<std::string> names = marker_names();
    settings.stable_markers.assign(names.begin(), names.begin() + kStable);
    auto reports = rigcast::stabilize_speakers(speakers, settings);
    if (!reports.ok()) {
      std::fprintf(stderr, "%s\n", reports.status().message().c_str());
      return false;
    }
  }
  const auto t2 = Clock::now();
  auto ev = rigcast::pca_evaluation(speakers);
  if (!ev.ok()) {
    std::fprintf(stderr, "%s\n", ev.status().message().c_str());
    return false;
  }
  const auto t3 = Clock::now();
  run.read = std::chrono::duration<double>(t1 - t0).count();
  run.stabilize = std::chrono::duration<double>(t2 - t1).count();
  run.evaluate = std::chrono::duration<double>(t3 - t2).count();
  run.total = std::chrono::duration<double>(t3 - t0).count();
  if (result) *result = std::move(*ev);
  return true;
}

Run median_run(const std::vector<Run>& runs) {
  Run m;
  std::vector<double> v;
  for (auto field : {&Run::read, &Run::stabilize, &Run::evaluate, &Run::total}) {
    v.clear();
    for (const Run& r : runs) v.push_back(r.*field);
    m.*field = median(v);
  }
  return m;
}

}  // namespace

int main(int argc, char** argv) {
  const int frames = argc > 1 ? std::atoi(argv[1]) : 66000;
  const int reps = argc > 2 ? std::max(1, std::atoi(argv[2])) : 5;
  const fs::path dir = fs::temp_directory_path() /
                       ("rigcast_bench_pca_" + std::to_string(static_cast<long>(::getpid())));
  fs::create_directories(dir);
  std::vector<std::string> files;
  for (int s = 0; s < 3; ++s) {
    const rigcast::MarkerTake take = synthetic_take(s, frames);
    files.push_back((dir / (std::string(kSpeakers[s]) + ".c3d")).string());
    if (auto st = rigcast::write_take(take, files.back()); !st.ok()) {
      std::fprintf(stderr, "%s\n", st.message().c_str());
      return 1;
    }
  }
  const double rss_after_setup = peak_rss_mb();
  double file_mb = 0;
  for (const auto& f : files) file_mb += static_cast<double>(fs::file_size(f)) / 1e6;
  const double data_mb = 3.0 * frames * 3 * kMarkers * sizeof(double) / 1e6;

  // The command line tool, whole process.
  // Run first, before this process's own peak grows: a spawned child starts out with its
  // parent's peak RSS (Linux carries ru_maxrss across exec), so only a child peak above the
  // bench's peak so far is the child's own.
  std::string cli_line;
  if (argc > 3) {
    const double parent_peak = peak_rss_mb();
    std::vector<std::string> args = {argv[3], "pca", "evaluate"};
    for (size_t i = 0; i < files.size(); ++i) {
      args.push_back("--speaker");
      args.push_back(std::string(kSpeakers[i]) + "=" + files[i]);
    }
    std::string stable;
    for (int m = 0; m < kStable; ++m) stable += (m ? "," : "") + marker_names()[m];
    for (const char* a : {"--stabilize", stable.c_str(), "--no-png", "--out"}) args.push_back(a);
    args.push_back((dir / "cli_report").string());
    std::vector<double> t, r;
    bool ok = true;
    for (int i = 0; i < reps && ok; ++i) {
      double sec = 0, mb = 0;
      ok = run_process(args, sec, mb);
      t.push_back(sec);
      r.push_back(mb);
    }
    char buf[512];
    const double peak = *std::max_element(r.begin(), r.end());
    if (!ok)
      std::snprintf(buf, sizeof buf, "  %s pca evaluate: failed (run it by hand to see why)\n",
                    argv[3]);
    else
      std::snprintf(buf, sizeof buf,
                    "  rigcast pca evaluate --stabilize (whole process, report without PNG): "
                    "%.3f s (median of %d; goal <= 0.5 s), peak RSS %s%.1f MB = %.2fx the data\n",
                    median(t), reps, peak > parent_peak ? "" : "<= ", peak, peak / data_mb);
    cli_line = buf;
  }

  std::vector<Run> with_stab, without_stab;
  rigcast::PcaEvaluation plain;
  for (int i = 0; i < reps; ++i) {
    Run a, b;
    if (!run_once(files, true, a, nullptr) || !run_once(files, false, b, &plain)) return 1;
    with_stab.push_back(a);
    without_stab.push_back(b);
  }
  const Run a = median_run(with_stab), b = median_run(without_stab);
  const double rss = peak_rss_mb();

  // rigcast's RMSE table (no stabilisation, as numpy does none) for the numpy check.
  const fs::path report = dir / "report";
  rigcast::EvaluationReportOptions ro;
  ro.make_png = false;
  const auto tr = Clock::now();
  if (auto st = rigcast::write_evaluation_report(plain, ro, report.string()); !st.ok()) {
    std::fprintf(stderr, "%s\n", st.message().c_str());
    return 1;
  }
  const double t_report = seconds_since(tr);

  std::printf(
      "bench_pca_evaluate: 3 speakers x %d frames x %d markers (d = %d), %.1f MB of C3D, "
      "%.1f MB as doubles; %u hardware threads\n",
      frames, kMarkers, 3 * kMarkers, file_mb, data_mb,
      std::max(1u, std::thread::hardware_concurrency()));
  std::printf(
      "  (a) read + stabilise (%d stable markers) + evaluate: %.3f s  (median of %d; "
      "phases, each its own median: read %.3f, stabilise %.3f, evaluate %.3f; goal <= 0.5 s)\n",
      kStable, a.total, reps, a.read, a.stabilize, a.evaluate);
  std::printf(
      "  (b) read + evaluate, no stabilisation:              %.3f s  (read %.3f, "
      "evaluate %.3f)\n",
      b.total, b.read, b.evaluate);
  std::printf("  report (CSVs, SVGs, HTML) written in %.3f s\n", t_report);
  std::printf(
      "  peak RSS %.1f MB = %.2fx the data (goal <= 2x); %.1f MB after writing the test "
      "files\n",
      rss, rss / data_mb, rss_after_setup);

  // numpy reference.
  const std::string script = std::string(RIGCAST_SOURCE_DIR) + "/bench/pca_evaluate_numpy.py";
  const bool have_numpy = fs::exists("/usr/bin/python3") &&
                          std::system("/usr/bin/python3 -c 'import numpy' >/dev/null 2>&1") == 0 &&
                          fs::exists(script);
  if (!have_numpy) {
    std::printf("numpy reference: skipped (python3-numpy not installed)\n");
  } else {
    std::string cmd = "/usr/bin/python3 " + shell_quote(script) + " --reps " +
                      std::to_string(reps) + " --compare " +
                      shell_quote((report / "rmse.csv").string());
    for (const auto& f : files) cmd += " " + shell_quote(f);
    cmd += " 2>&1";
    const auto tn = Clock::now();
    std::FILE* p = ::popen(cmd.c_str(), "r");
    double numpy_s = -1;
    if (p) {
      char line[4096];
      while (std::fgets(line, sizeof line, p)) {
        if (std::sscanf(line, "numpy_total_s=%lf", &numpy_s) == 1) continue;
        std::printf("  %s", line);
      }
      const int rc = ::pclose(p);
      if (rc != 0) std::printf("  numpy reference: the script failed (status %d)\n", rc);
    }
    const double wall = seconds_since(tn);
    if (numpy_s > 0)
      std::printf(
          "  numpy (b)-equivalent %.3f s vs rigcast (b) %.3f s: rigcast %.2fx faster "
          "(rigcast (a), with stabilisation: %.2fx); the numpy process took %.1f s for "
          "%d runs incl. start-up\n",
          numpy_s, b.total, numpy_s / b.total, numpy_s / a.total, wall, reps);
  }
  std::printf("%s", cli_line.c_str());
  std::error_code ec;
  fs::remove_all(dir, ec);
  return 0;
}
