#include "rigcast/cli/progress.h"

#include <unistd.h>

#include <cstdio>
#include <cstdlib>

namespace rigcast::cli {
namespace {

std::string duration(double s) {
  char buf[32];
  const long t = static_cast<long>(s + 0.5);
  if (t >= 3600)
    std::snprintf(buf, sizeof buf, "%ld:%02ld:%02ld", t / 3600, t / 60 % 60, t % 60);
  else
    std::snprintf(buf, sizeof buf, "%ld:%02ld", t / 60, t % 60);
  return buf;
}

}  // namespace

bool& quiet() {
  static bool q = false;
  return q;
}

ProgressMeter::ProgressMeter(std::string command, std::string unit)
    : command_(std::move(command)), unit_(std::move(unit)), start_(Clock::now()) {
  tty_ = ::isatty(STDERR_FILENO) != 0;
  last_ = piece_ = start_;
}

ProgressMeter::~ProgressMeter() {
  if (drawn_ && tty_) std::fputc('\n', stderr);
}

void ProgressMeter::update(int64_t done, int64_t total, const std::string& stage) {
  if (quiet() || total <= 0) return;
  const auto now = Clock::now();
  if (done < last_done_) piece_ = now;
  last_done_ = done;
  const double elapsed = std::chrono::duration<double>(now - start_).count();
  const double since = std::chrono::duration<double>(now - last_).count();
  // RIGCAST_PROGRESS_NOW (tests): every update shows, from the start.
  static const bool now_all = std::getenv("RIGCAST_PROGRESS_NOW") != nullptr;
  if (!now_all && (elapsed < 2.0 || since < (tty_ ? 0.2 : 5.0))) return;
  last_ = now;
  const double run = std::chrono::duration<double>(now - piece_).count();
  const double rate = run > 0 ? done / run : 0;
  const double left = rate > 0 ? (total - done) / rate : 0;
  const int percent = static_cast<int>(100.0 * done / total);
  if (tty_) {
    const int width = 24, fill = static_cast<int>(width * done / total);
    std::string bar(static_cast<size_t>(fill), '#');
    bar.resize(width, '.');
    std::fprintf(stderr, "\r[%s] %3d%%  %.0f %s/s  %s left  %s\033[K", bar.c_str(), percent, rate,
                 unit_.c_str(), duration(left).c_str(), stage.c_str());
  } else {
    std::fprintf(stderr, "%s: %d%% (%lld/%lld %s, %.0f/s, %s left) %s\n", command_.c_str(), percent,
                 static_cast<long long>(done), static_cast<long long>(total), unit_.c_str(), rate,
                 duration(left).c_str(), stage.c_str());
  }
  std::fflush(stderr);
  drawn_ = true;
}

}  // namespace rigcast::cli
