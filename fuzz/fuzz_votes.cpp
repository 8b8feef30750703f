// libFuzzer entry point for the perceptual test's votes CSV parser (and, when it parses, the
// analysis that consumes it: bins, pairs, Wilcoxon tests, the choice of k).
#include <cstddef>
#include <cstdint>
#include <string_view>

#include "rigcast/perception/vote_analysis.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  auto votes = rigcast::parse_votes(text, "fuzz.csv");
  if (votes.ok() && votes->size() < 5000) (void)rigcast::vote_analysis(*votes, {});
  return 0;
}
