// libFuzzer entry point for batch manifests (`rigcast batch`): any bytes must give a manifest or
// an error, never a crash, a hang or an allocation the input does not justify.
#include <cstddef>
#include <cstdint>
#include <string>

#include "rigcast/app/batch_manifest.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  (void)rigcast::parse_batch_manifest(std::string(reinterpret_cast<const char*>(data), size),
                                      "/fuzz/batch.json");
  return 0;
}
