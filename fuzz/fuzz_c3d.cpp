// libFuzzer entry point for the C3D reader.
#include <cstddef>
#include <cstdint>

#include "rigcast/take/c3d_read.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  auto src = rigcast::memory_source({data, size}, "fuzz.c3d");
  std::vector<std::string> warnings;
  auto take = rigcast::read_c3d(*src, &warnings);
  if (take.ok() && !take->Validate().ok()) __builtin_trap();  // a reader must return valid takes
  return 0;
}
