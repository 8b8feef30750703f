// The GLB container: its JSON and BIN chunks, read (parse_container) and written back
// (build_glb). Internal to rig/'s glTF reader.
#pragma once

#include <cstdint>
#include <cstring>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "rigcast/core/status.h"

namespace rigcast::gltf_detail {

constexpr uint32_t kGlbMagic = 0x46546C67;  // "glTF"
constexpr uint32_t kChunkJson = 0x4E4F534A;
constexpr uint32_t kChunkBin = 0x004E4942;

inline uint32_t le32(const uint8_t* p) {
  uint32_t v;
  std::memcpy(&v, p, 4);
  return v;
}

struct Container {
  std::string_view json;
  std::span<const uint8_t> bin;
  bool has_bin = false;
};

// A GLB's chunks (binary), or the whole input as the JSON (not binary); errors name `name`.
Expected<Container> parse_container(std::span<const uint8_t> bytes, const std::string& name,
                                    bool binary);

// A GLB of `json_text` and c's BIN chunk (when it has one), each padded to 4 bytes.
std::vector<uint8_t> build_glb(const std::string& json_text, const Container& c);

}  // namespace rigcast::gltf_detail
