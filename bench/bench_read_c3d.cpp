// Reading speed of the C3D reader on a paper-sized take: 65,000 frames x 33 markers (11 minutes
// at 100 Hz, one speaker of the paper's corpus), warm disk cache. Reference in the same run: a
// plain read() of the same file into memory, the ceiling for any reader.
#include <fcntl.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <vector>

#include "bench_util.h"
#include "rigcast/take/take_io.h"

namespace {
using rigcast::bench::median;
using rigcast::bench::seconds_since;

}  // namespace

int main(int argc, char** argv) {
  const int frames = argc > 1 ? std::atoi(argv[1]) : 65000;
  const int markers = 33;
  const int reps = 7;
  std::vector<std::string> names;
  for (int m = 0; m < markers; ++m) names.push_back("Marker" + std::to_string(m));
  rigcast::MarkerTake take = rigcast::make_empty_take(names, frames);
  take.rate_hz = 100;
  for (int f = 0; f < frames; ++f)
    for (int r = 0; r < 3 * markers; ++r) take.positions(r, f) = 100 * std::sin(0.01 * f + r);
  rigcast::update_validity(take);
  const std::string path =
      (std::filesystem::temp_directory_path() / "rigcast_bench_read.c3d").string();
  if (auto s = rigcast::write_take(take, path); !s.ok()) {
    std::fprintf(stderr, "%s\n", s.message().c_str());
    return 1;
  }
  const double mb = static_cast<double>(std::filesystem::file_size(path)) / 1e6;

  std::vector<char> raw(static_cast<size_t>(std::filesystem::file_size(path)));
  std::vector<double> t_raw, t_read;
  for (int i = 0; i < reps + 1; ++i) {  // first round warms the cache
    auto t0 = std::chrono::steady_clock::now();
    const int fd = ::open(path.c_str(), O_RDONLY);
    size_t got = 0;
    while (got < raw.size()) {
      const ssize_t n = ::read(fd, raw.data() + got, raw.size() - got);
      if (n <= 0) break;
      got += static_cast<size_t>(n);
    }
    ::close(fd);
    if (i) t_raw.push_back(seconds_since(t0));
    t0 = std::chrono::steady_clock::now();
    auto back = rigcast::read_take(path);
    if (!back.ok() || back->frame_count() != frames) return 1;
    if (i) t_read.push_back(seconds_since(t0));
  }
  std::filesystem::remove(path);
  const double raw_mbs = mb / median(t_raw), read_mbs = mb / median(t_read);
  std::printf("bench_read_c3d: %d frames x %d markers, %.1f MB (Intel float C3D)\n", frames,
              markers, mb);
  std::printf("  reference read() into memory: %8.0f MB/s\n", raw_mbs);
  std::printf(
      "  rigcast read_take:            %8.0f MB/s  (%.0f%% of the reference; goal >= 500 "
      "MB/s)\n",
      read_mbs, 100 * read_mbs / raw_mbs);
  return 0;
}
