#include "rigcast/app/take_convert.h"

#include <cstdio>
#include <filesystem>

#include "rigcast/core/atomic_file.h"

namespace rigcast {

Status take_convert(const TakeConvertOptions& o, std::vector<std::string>* warnings,
                    std::vector<std::string>* log) {
  RIGCAST_RETURN_IF_ERROR(check_not_same_file(o.input, o.output));
  if (format_for_extension(o.output) == TakeFormat::kUnknown)
    return InvalidInput(o.output + ": extension: expected .c3d, .trc or .csv");
  auto take = read_take(o.input, o.read, warnings);
  if (!take.ok()) {
    // The usual mistake: the output named first.
    std::error_code ec;
    if (!std::filesystem::exists(o.input, ec) && std::filesystem::is_regular_file(o.output, ec))
      return InvalidInput(take.status().message() + " (the input comes first: convert IN OUT; " +
                          o.output + " exists and would be overwritten)");
    return take.status();
  }
  if (!o.drop.empty()) {
    RIGCAST_RETURN_IF_ERROR(drop_markers(*take, o.drop));
    if (take->marker_count() == 0)
      return InvalidInput(o.input + ": option 'drop' '" + o.drop + "' removes every marker");
  }
  const int64_t n = take->frame_count();
  const int64_t end = o.end < 0 ? n : o.end;
  if (o.first < 0 || o.first >= end || end > n)
    return InvalidInput(o.input + ": option 'frames' " + std::to_string(o.first) + ":" +
                        std::to_string(o.end) +
                        ": expected a non-empty range inside 0:" + std::to_string(n));
  if (o.first > 0 || end < n) {
    const Eigen::Index a = o.first, c = end - o.first;
    take->positions = take->positions.middleCols(a, c).eval();
    take->valid = take->valid.middleCols(a, c).eval();
    take->first_frame += o.first;
  }
  RIGCAST_RETURN_IF_ERROR(write_take(*take, o.output));
  if (log) {
    std::error_code ec;
    const auto bytes = std::filesystem::file_size(o.output, ec);
    char line[160];
    std::snprintf(line, sizeof line, ": %d markers x %lld frames at %g Hz, %llu bytes",
                  take->marker_count(), static_cast<long long>(take->frame_count()), take->rate_hz,
                  static_cast<unsigned long long>(ec ? 0 : bytes));
    log->push_back("wrote " + o.output + line);
  }
  return Status::Ok();
}

}  // namespace rigcast
