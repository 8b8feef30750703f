#include "rigcast/core/closest_name.h"

#include <algorithm>
#include <cctype>

namespace rigcast {
namespace {

int edits(const std::string& a, const std::string& b) {
  std::vector<int> prev(b.size() + 1), cur(b.size() + 1);
  for (size_t j = 0; j <= b.size(); ++j) prev[j] = static_cast<int>(j);
  for (size_t i = 1; i <= a.size(); ++i) {
    cur[0] = static_cast<int>(i);
    for (size_t j = 1; j <= b.size(); ++j) {
      const bool same = std::tolower(static_cast<unsigned char>(a[i - 1])) ==
                        std::tolower(static_cast<unsigned char>(b[j - 1]));
      cur[j] = std::min({prev[j] + 1, cur[j - 1] + 1, prev[j - 1] + (same ? 0 : 1)});
    }
    std::swap(prev, cur);
  }
  return prev[b.size()];
}

}  // namespace

std::string closest_name(const std::string& name, const std::vector<std::string>& candidates,
                         int max_edits) {
  std::string best;
  int best_edits = max_edits + 1;
  for (const auto& c : candidates) {
    // Long names only: a 64-character key against 64-character candidates stays cheap.
    if (c.size() > 64 || name.size() > 64) continue;
    const int e = edits(name, c);
    if (e < best_edits) best_edits = e, best = c;
  }
  return best;
}

}  // namespace rigcast
