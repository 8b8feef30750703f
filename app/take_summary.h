// What `rigcast info` says about a marker take, as text or JSON.
#pragma once

#include <nlohmann/json_fwd.hpp>
#include <string>
#include <vector>

#include "rigcast/take/marker_take.h"

namespace rigcast {

// JSON object: file, format, markers (names), frames, rate_hz, units ("mm"), missing,
// first_frame, duration_s, metadata, warnings.
nlohmann::json take_summary_json(const MarkerTake& take, const std::string& file,
                                 const std::vector<std::string>& warnings);

// The same as a few human-readable lines.
std::string take_summary_text(const MarkerTake& take, const std::string& file);

}  // namespace rigcast
