#include "rigcast/app/take_summary.h"

#include <cstdio>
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
  std::snprintf(buf, sizeof buf,
                "  markers %d, frames %d (first %lld), rate %s, duration %.3f s\n"
                "  units mm (%s), missing %lld marker-frames (%.2f %%)\n",
                take.marker_count(), take.frame_count(), static_cast<long long>(take.first_frame),
                rate.c_str(), take.rate_hz > 0 ? take.frame_count() / take.rate_hz : 0.0,
                from.c_str(), static_cast<long long>(take.missing_count()),
                samples > 0 ? 100.0 * take.missing_count() / samples : 0.0);
  out += buf;
  for (const auto& [k, v] : take.metadata)
    if (k != "source_format" && k != "original_units" && k != "units_source")
      out += "  " + k + ": " + v + "\n";
  out += "  names:";
  for (const auto& n : take.names) out += " " + n;
  out += "\n";
  return out;
}

}  // namespace rigcast
