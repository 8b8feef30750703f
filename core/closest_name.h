// "Did you mean": the known name nearest a misspelt one, for messages about typos.
#pragma once

#include <string>
#include <vector>

namespace rigcast {

// The candidate within `max_edits` (Levenshtein, case-insensitive) of `name`, the nearest
// first; empty when none is that close.
std::string closest_name(const std::string& name, const std::vector<std::string>& candidates,
                         int max_edits = 2);

}  // namespace rigcast
