// libFuzzer entry point for the TRC reader: any bytes must give a take or an error, never a
// crash, a hang or an allocation the input does not justify.
#include <cstddef>
#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "rigcast/core/byte_source.h"
#include "rigcast/take/trc.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  auto src = rigcast::memory_source(std::span<const uint8_t>(data, size), "fuzz.trc");
  std::vector<std::string> warnings;
  (void)rigcast::read_trc(*src, rigcast::TakeReadOptions{}, &warnings);
  return 0;
}
