// libFuzzer entry point for the CSV readers (plain wide CSV and OptiTrack Motive): every input
// goes through both, so each sees the other's header shapes too.
#include <cstddef>
#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "rigcast/core/byte_source.h"
#include "rigcast/take/motive_csv.h"
#include "rigcast/take/wide_csv.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  auto src = rigcast::memory_source(std::span<const uint8_t>(data, size), "fuzz.csv");
  std::vector<std::string> warnings;
  (void)rigcast::read_wide_csv(*src, rigcast::TakeReadOptions{}, &warnings);
  (void)rigcast::read_motive_csv(*src, rigcast::TakeReadOptions{}, &warnings);
  return 0;
}
