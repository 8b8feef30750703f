#include "rigcast/app/take_summary.h"

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <nlohmann/json.hpp>

namespace rigcast {
namespace {

std::string meta(const MarkerTake& take, const std::string& key) {
  auto it = take.metadata.find(key);
  return it == take.metadata.end() ? std::string() : it->second;
}

}  // namespace

nlohmann::json take_summary_json(const MarkerTake& take, const std::string& file,
                                 const std::vector<std::string>& warnings) {
  nlohmann::json j;
  j["file"] = file;
  j["format"] = meta(take, "source_format");
  j["markers"] = take.names;
  j["frames"] = take.frame_count();
  j["rate_hz"] = take.rate_hz;
  j["units"] = "mm";
  j["missing"] = take.missing_count();
  j["first_frame"] = take.first_frame;
  j["duration_s"] = take.rate_hz > 0 ? take.frame_count() / take.rate_hz : 0.0;
  j["metadata"] = take.metadata;
  j["warnings"] = warnings;
  return j;
}

// What a metadata field means, for the text summary (" (...)"; "" for fields that say it).
std::string meaning(const std::string& key, const std::string& value) {
  if (key == "point_scale") {
    char* end = nullptr;
    const double scale = std::strtod(value.c_str(), &end);
    if (end == value.c_str()) return "";
    char buf[160];
    std::snprintf(buf, sizeof buf, " (C3D POINT:SCALE: %s, %g file units per stored unit)",
                  scale < 0 ? "negative, so coordinates are stored as floats"
                            : "positive, so coordinates are stored as scaled integers",
                  std::abs(scale));
    return buf;
  }
  if (key == "processor") return " (the C3D writer's number format and byte order)";
  if (key == "storage") return " (how the file stores coordinates: float or scaled integers)";
  if (key == "manufacturer") return " (the C3D MANUFACTURER:COMPANY that wrote the file)";
  if (key == "software") return " (the software that wrote the file)";
  if (key == "take_name") return " (the take's name in the file)";
  if (key == "motive_format_version") return " (OptiTrack Motive's CSV format version)";
  if (key == "pca_k") return " (the PCA components this take was reconstructed from)";
  return "";
}

std::string take_summary_text(const MarkerTake& take, const std::string& file) {
  char buf[512];
  std::string out;
  std::snprintf(buf, sizeof buf, "%s: %s marker take\n", file.c_str(),
                meta(take, "source_format").c_str());
  out += buf;
  const double samples = static_cast<double>(take.valid.size());
  std::string rate = "unknown";
  if (take.rate_hz > 0) {
    char r[64];
    std::snprintf(r, sizeof r, "%g Hz", take.rate_hz);
    rate = r;
  }
  // Where the units came from: the file, the caller's option, or nothing (mm assumed).
  const std::string source = meta(take, "units_source"), units = meta(take, "original_units");
  const std::string from = source == "assumed"  ? "assumed: the file declares no units"
                           : source == "option" ? "option: " + units
                                                : "file: " + (units.empty() ? "mm" : units);
  std::snprintf(
      buf, sizeof buf,
      "  markers %d, frames %d (the file numbers the first %lld), rate %s, duration %.3f s\n"
      "  units mm (%s), missing %lld marker-frames (%.2f %%)\n",
      take.marker_count(), take.frame_count(), static_cast<long long>(take.first_frame),
      rate.c_str(), take.rate_hz > 0 ? take.frame_count() / take.rate_hz : 0.0, from.c_str(),
      static_cast<long long>(take.missing_count()),
      samples > 0 ? 100.0 * take.missing_count() / samples : 0.0);
  out += buf;
  for (const auto& [k, v] : take.metadata)
    if (k != "source_format" && k != "original_units" && k != "units_source")
      out += "  " + k + ": " + v + meaning(k, v) + "\n";
  out += "  names:";
  for (const auto& n : take.names) out += " " + n;
  out += "\n";
  return out;
}

}  // namespace rigcast
