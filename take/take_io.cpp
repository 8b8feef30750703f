#include "rigcast/take/take_io.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <string_view>

#include "rigcast/core/atomic_file.h"
#include "rigcast/take/c3d_read.h"
#include "rigcast/take/c3d_write.h"
#include "rigcast/take/motive_csv.h"
#include "rigcast/take/trc.h"
#include "rigcast/take/wide_csv.h"

namespace rigcast {

const char* format_name(TakeFormat format) {
  switch (format) {
    case TakeFormat::kC3d:
      return "c3d";
    case TakeFormat::kTrc:
      return "trc";
    case TakeFormat::kMotiveCsv:
      return "motive-csv";
    case TakeFormat::kWideCsv:
      return "csv";
    case TakeFormat::kUnknown:
      break;
  }
  return "unknown";
}

TakeFormat detect_take_format(std::span<const uint8_t> head) {
  std::string_view text(reinterpret_cast<const char*>(head.data()), head.size());
  if (text.size() >= 3 && text.substr(0, 3) == "\xEF\xBB\xBF") text.remove_prefix(3);  // BOM
  if (text.starts_with("PathFileType")) return TakeFormat::kTrc;
  if (text.starts_with("Format Version")) return TakeFormat::kMotiveCsv;
  if (head.size() >= 512 && head[1] == 0x50 && head[0] >= 2) return TakeFormat::kC3d;
  // A wide CSV: a printable first line with a delimiter and an "_x" column.
  const size_t eol = std::min(text.find('\n'), text.size());
  const std::string_view line = text.substr(0, eol);
  bool printable = !line.empty();
  for (char c : line)
    if (static_cast<unsigned char>(c) < 0x20 && c != '\t' && c != '\r') printable = false;
  if (printable && (line.find(',') != line.npos || line.find(';') != line.npos)) {
    std::string lower(line);
    for (char& c : lower) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
    if (lower.find("_x") != std::string::npos) return TakeFormat::kWideCsv;
  }
  return TakeFormat::kUnknown;
}

Expected<MarkerTake> read_take(const ByteSource& src, const TakeReadOptions& options,
                               std::vector<std::string>* warnings) {
  uint8_t head[512];
  const size_t n = static_cast<size_t>(std::min<uint64_t>(sizeof head, src.size()));
  RIGCAST_RETURN_IF_ERROR(src.read(0, n, head));
  if (!(options.scale > 0) || !std::isfinite(options.scale))
    return InvalidInput(src.name() + ": option 'scale': expected a finite number > 0");
  if (options.rate_hz < 0 || !std::isfinite(options.rate_hz))
    return InvalidInput(src.name() + ": option 'rate': expected a finite rate >= 0 Hz");
  const TakeFormat format = detect_take_format({head, n});
  Expected<MarkerTake> take = InvalidInput("");
  switch (format) {
    case TakeFormat::kC3d:
      take = read_c3d(src, warnings);
      if (take.ok() && options.scale != 1.0) take->positions *= options.scale;
      break;
    case TakeFormat::kTrc:
      take = read_trc(src, options, warnings);
      break;
    case TakeFormat::kMotiveCsv:
      take = read_motive_csv(src, options, warnings);
      break;
    case TakeFormat::kWideCsv:
      take = read_wide_csv(src, options, warnings);
      break;
    case TakeFormat::kUnknown:
      return InvalidInput(src.name() +
                          ": offset 0: format: expected a C3D (byte 2 = 0x50), TRC "
                          "(PathFileType), Motive CSV (Format Version) or wide CSV "
                          "(frame,time,<marker>_x,...) file, found none of them");
  }
  if (!take.ok()) return take;
  if (take->frame_count() == 0)
    return InvalidInput(src.name() + ": frames: expected at least 1 frame of marker data, found 0");
  if (options.rate_hz > 0) take->rate_hz = options.rate_hz;
  take->metadata["source_format"] = format_name(format);
  if (Status s = take->Validate(); !s.ok()) return InvalidInput(src.name() + ": " + s.message());
  return take;
}

Expected<MarkerTake> read_take(const std::string& path, const TakeReadOptions& options,
                               std::vector<std::string>* warnings) {
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec))
    return InvalidInput(path + ": a folder; expected a take file (C3D, TRC or CSV)");
  auto src = open_file_source(path);
  if (!src.ok()) return src.status();
  return read_take(**src, options, warnings);
}

TakeFormat format_for_extension(const std::string& path) {
  const size_t dot = path.rfind('.');
  if (dot == std::string::npos || path.find('/', dot) != std::string::npos)
    return TakeFormat::kUnknown;
  std::string ext = path.substr(dot + 1);
  for (char& c : ext) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  if (ext == "c3d") return TakeFormat::kC3d;
  if (ext == "trc") return TakeFormat::kTrc;
  if (ext == "csv") return TakeFormat::kWideCsv;
  return TakeFormat::kUnknown;
}

Status write_take(const MarkerTake& take, const std::string& path) {
  const TakeFormat format = format_for_extension(path);
  if (format == TakeFormat::kUnknown)
    return InvalidInput(path + ": extension: expected .c3d, .trc or .csv");
  Status s = write_file_atomic(path, [&](std::FILE* f) -> Status {
    switch (format) {
      case TakeFormat::kC3d:
        return write_c3d(take, f);
      case TakeFormat::kTrc:
        return write_trc(take, f);
      default:
        return write_wide_csv(take, f);
    }
  });
  if (!s.ok() && s.message().rfind(path, 0) != 0) return {s.code(), path + ": " + s.message()};
  return s;
}

}  // namespace rigcast
