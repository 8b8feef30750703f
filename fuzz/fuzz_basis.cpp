// libFuzzer entry point for basis JSON (`--basis`): any bytes must give a basis or an error,
// never a crash, a hang or an allocation the input does not justify.
#include <cstddef>
#include <cstdint>
#include <string_view>

#include "rigcast/pca/basis_json.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  (void)rigcast::parse_basis_json(std::string_view(reinterpret_cast<const char*>(data), size),
                                  "fuzz.json");
  return 0;
}
