#include "rigcast/take/take_io.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <string_view>

#include "rigcast/core/atomic_file.h"
#include "rigcast/core/units.h"
#include "rigcast/take/c3d_read.h"
#include "rigcast/take/c3d_write.h"
#include "rigcast/take/motive_csv.h"
#include "rigcast/take/text_lines.h"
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

namespace {

// The factor on a C3D take read in its POINT:UNITS: options.units where the file declares
// nothing or (with override_units) the wrong thing, then options.scale.
Expected<double> c3d_units(const TakeReadOptions& options, const std::string& file,
                           MarkerTake& take) {
  if (options.units.empty()) return options.scale;
  const bool declared = take.metadata["units_source"] == "file";
  const std::string file_units = declared ? take.metadata["original_units"] : "";
  std::string units, source;
  auto to_mm = text::unit_factor(options, file_units, file, 0, "POINT:UNITS", &units, &source);
  if (!to_mm.ok()) return to_mm.status();
  const double applied = declared ? *mm_per_unit(file_units) : 1.0;
  take.metadata["original_units"] = units;
  take.metadata["units_source"] = source;
  return *to_mm / applied;
}

// What a file that is not a take looks like it is, for the message.
std::string other_kind(std::span<const uint8_t> head) {
  const std::string_view h(reinterpret_cast<const char*>(head.data()), head.size());
  if (h.substr(0, 4) == "glTF") return "a binary glTF (a character? give it as the character)";
  if (h.find("Kaydara FBX Binary") == 0)
    return "an FBX file (a character? give it as the character)";
  const size_t first = h.find_first_not_of(" \t\r\n");
  if (first != std::string_view::npos && h[first] == '{') {
    if (h.find("rigcast-map") != std::string_view::npos) return "a correspondence map (JSON)";
    if (h.find("asset") != std::string_view::npos)
      return "a glTF (a character? give it as the character)";
    return "a JSON document";
  }
  if (h.substr(0, 2) == "v " || h.find("\nv ") != std::string_view::npos) return "an OBJ mesh";
  return "none of them";
}

// A face is 100-300 mm wide: a take whose markers span far less, in units it only assumed, is
// likely in metres, centimetres or inches.
void check_assumed_units(const MarkerTake& take, const std::string& file, double scale,
                         std::vector<std::string>* warnings) {
  const auto it = take.metadata.find("units_source");
  // A scale is the caller's own factor (Blender units, glue-dot sizes): no guessing then.
  if (!warnings || it == take.metadata.end() || it->second != "assumed" || scale != 1.0) return;
  std::vector<double> widths;
  const int n = take.frame_count(), step = std::max(1, n / 200);
  for (int f = 0; f < n; f += step) {
    Eigen::Vector3d lo = Eigen::Vector3d::Constant(HUGE_VAL), hi = -lo;
    for (int m = 0; m < take.marker_count(); ++m) {
      if (!take.valid(m, f)) continue;
      lo = lo.cwiseMin(take.positions.block<3, 1>(3 * m, f));
      hi = hi.cwiseMax(take.positions.block<3, 1>(3 * m, f));
    }
    if (hi.x() >= lo.x()) widths.push_back((hi - lo).maxCoeff());
  }
  if (widths.empty() || take.marker_count() < 3) return;
  std::nth_element(widths.begin(), widths.begin() + widths.size() / 2, widths.end());
  const double width = widths[widths.size() / 2];
  if (!(width > 0) || width >= 50) return;
  std::string likely;
  for (const auto& [unit, mm] :
       {std::pair<const char*, double>{"m", 1000}, {"cm", 10}, {"in", 25.4}})
    if (width * mm >= 100 && width * mm <= 300)
      likely += std::string(likely.empty() ? "" : " or ") + unit;
  char buf[320];
  std::snprintf(buf, sizeof buf,
                "%s: assumed mm (the file declares no units), but its markers span %.3g mm where "
                "a face is 100-300 mm wide; %s (option 'units'), or its scale (option 'scale')",
                file.c_str(), width,
                likely.empty() ? "give the file's units"
                               : ("it looks like " + likely + ": give the file's units").c_str());
  warnings->push_back(buf);
}

}  // namespace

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
      if (take.ok()) {
        auto factor = c3d_units(options, src.name(), *take);
        if (!factor.ok()) return factor.status();
        if (*factor != 1.0) take->positions *= *factor;
      }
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
                          "(frame,time,<marker>_x,...) file, found " +
                          other_kind({head, n}));
  }
  if (!take.ok()) return take;
  if (take->frame_count() == 0)
    return InvalidInput(src.name() + ": frames: expected at least 1 frame of marker data, found 0");
  if (options.rate_hz > 0) take->rate_hz = options.rate_hz;
  // Facial capture runs at 24-360 Hz; far outside that, the rate is likely a mistake.
  if (warnings && take->rate_hz > 0 && (take->rate_hz < 15 || take->rate_hz > 600)) {
    char buf[160];
    std::snprintf(buf, sizeof buf,
                  ": rate %g Hz is unusual for motion capture (commonly 24-360 Hz); check it "
                  "(option 'rate' sets it)",
                  take->rate_hz);
    warnings->push_back(src.name() + buf);
  }
  take->metadata["source_format"] = format_name(format);
  if (Status s = take->Validate(); !s.ok()) return InvalidInput(src.name() + ": " + s.message());
  check_assumed_units(*take, src.name(), options.scale, warnings);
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
