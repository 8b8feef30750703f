// `rigcast convert`: read a take in any format, optionally drop markers, write any format.
#pragma once

#include <string>
#include <vector>

#include "rigcast/core/status.h"
#include "rigcast/take/take_io.h"

namespace rigcast {

struct TakeConvertOptions {
  std::string input;
  std::string output;
  TakeReadOptions read;  // units / scale / rate overrides
  std::string drop;      // regex of marker names to remove; empty = keep all
  // Frame range to keep, as 0-based indices [first, end); end < 0 = to the last frame.
  int64_t first = 0;
  int64_t end = -1;
};

// Refuses an output that is the input; the output appears atomically or not at all. `log`
// (optional) gets one line saying what was written.
Status take_convert(const TakeConvertOptions& options, std::vector<std::string>* warnings,
                    std::vector<std::string>* log = nullptr);

}  // namespace rigcast
