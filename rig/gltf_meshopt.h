// EXT_meshopt_compression (gltfpack's output): compressed bufferViews decoded with
// meshoptimizer into their fallback buffers before tinygltf, which refuses them, sees the
// document. Internal to rig/'s glTF reader.
#pragma once

#include <cstdint>
#include <nlohmann/json.hpp>
#include <string>

#include "rigcast/core/status.h"
#include "rigcast/rig/gltf_container.h"

namespace rigcast::gltf_detail {

constexpr const char* kMeshopt = "EXT_meshopt_compression";

struct DecodeContext {
  std::string name;
  bool binary = false;
  Container container;
  std::string base_dir;  // empty: external files are refused
  bool allow_files = false;
  uint64_t input_size = 0;
};

// True when the document uses EXT_meshopt_compression.
bool uses_meshopt(const nlohmann::json& doc);

// Decodes every compressed bufferView into its (fallback) buffer, which then gets a data URI,
// and removes the extension from the document.
Status decode_meshopt(nlohmann::json& doc, const DecodeContext& ctx);

}  // namespace rigcast::gltf_detail
