// libFuzzer entry point for correspondence maps (`--map`): any bytes must give a map or an error;
// a map that parses must also survive being written back and parsed again.
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <string>

#include "rigcast/retarget/correspondence_map.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  auto map = rigcast::parse_correspondence_map(text, "fuzz.map.json");
  if (!map.ok()) return 0;
  auto again = rigcast::parse_correspondence_map(rigcast::correspondence_map_json(*map).dump(),
                                                 "fuzz.map.json");
  if (!again.ok()) std::abort();  // what rigcast writes it must read
  return 0;
}
