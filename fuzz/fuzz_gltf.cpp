// libFuzzer entry point for the glTF / GLB character loader (incl. EXT_meshopt_compression).
#include <cstddef>
#include <cstdint>

#include "rigcast/rig/character_gltf.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  // The first byte picks the container, so one corpus covers GLB and JSON.
  const bool binary = size >= 4 && data[0] == 'g' && data[1] == 'l' && data[2] == 'T';
  auto c = rigcast::load_gltf_character_from_memory({data, size}, "fuzz.glb", binary);
  if (c.ok() && !c->Validate().ok()) __builtin_trap();  // a loader must return valid characters
  return 0;
}
