// Progress of long work, on stderr: nothing for the first 2 s, then on a terminal a bar with the
// percentage, the rate and the time left (redrawn at most 5 times a second), elsewhere one line
// every 5 s; nothing at all with --quiet. stdout stays for what was asked for.
#pragma once

#include <chrono>
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "rigcast/core/status.h"

namespace rigcast::cli {

// The global --quiet.
bool& quiet();

class ProgressMeter {
 public:
  // `command`: "rigcast retarget"; `unit`: what done and total count ("frames").
  ProgressMeter(std::string command, std::string unit);
  ~ProgressMeter();  // ends a bar's line
  ProgressMeter(const ProgressMeter&) = delete;
  ProgressMeter& operator=(const ProgressMeter&) = delete;
  // `stage` says what is being done ("animface_cheeks: solving"). A `done` below the last one
  // starts a new piece of work (the next clip): the rate is measured from there.
  void update(int64_t done, int64_t total, const std::string& stage);

 private:
  using Clock = std::chrono::steady_clock;
  std::string command_, unit_;
  Clock::time_point start_, last_, piece_;
  int64_t last_done_ = 0;
  bool tty_ = false, drawn_ = false;
};

// The library's progress callback (stage, done, total), as retarget and the PCA corpus take it.
using ProgressSlot = std::function<void(const std::string& stage, int64_t done, int64_t total)>;

// Runs work(&log) with `*slot` feeding a ProgressMeter (command, unit), then clears the slot;
// the meter's line ends before the caller prints the log. Returns work's status.
template <typename Work>
Status with_progress(const char* command, const char* unit, ProgressSlot* slot,
                     std::vector<std::string>* log, Work work) {
  ProgressMeter meter(command, unit);
  *slot = [&meter](const std::string& stage, int64_t done, int64_t total) {
    meter.update(done, total, stage);
  };
  Status s = work(log);
  *slot = nullptr;
  return s;
}

}  // namespace rigcast::cli
