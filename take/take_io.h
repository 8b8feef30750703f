// Reading and writing marker takes in any supported format: the format is found from the
// content on read and from the extension on write. Everything read is in mm.
#pragma once

#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "rigcast/core/byte_source.h"
#include "rigcast/core/status.h"
#include "rigcast/take/marker_take.h"
#include "rigcast/take/take_read_options.h"

namespace rigcast {

enum class TakeFormat { kUnknown, kC3d, kTrc, kMotiveCsv, kWideCsv };

// "c3d", "trc", "motive-csv", "csv", "unknown".
const char* format_name(TakeFormat format);

// Recognises a format from the first bytes of a file (512 are enough).
TakeFormat detect_take_format(std::span<const uint8_t> head);

// Reads a take; warnings (recoverable problems: truncated data, renamed duplicate labels, ...)
// are appended to *warnings when given. Errors name the file and what is wrong where.
Expected<MarkerTake> read_take(const std::string& path, const TakeReadOptions& options = {},
                               std::vector<std::string>* warnings = nullptr);
Expected<MarkerTake> read_take(const ByteSource& source, const TakeReadOptions& options = {},
                               std::vector<std::string>* warnings = nullptr);

// The writable format for a path's extension (.c3d, .trc, .csv), kUnknown otherwise.
TakeFormat format_for_extension(const std::string& path);

// Writes `take` in the format of the extension, atomically (temp file + rename).
Status write_take(const MarkerTake& take, const std::string& path);

}  // namespace rigcast
