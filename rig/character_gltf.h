// glTF 2.0 / GLB characters, read with tinygltf. Files written by gltfpack
// (EXT_meshopt_compression, KHR_mesh_quantization) are decoded with meshoptimizer first.
//
// What becomes of the file:
// - one CharacterMesh per glTF mesh; its primitives' vertices are concatenated in order
//   (primitive_offsets), triangles come from the indices (or are implicit; strips and fans are
//   converted; points and lines give no triangles);
// - neutral = POSITION, targets = the morph targets' POSITION deltas (sparse accessors
//   expanded), named from mesh.extras.targetNames ("target_<k>" when absent);
// - integer attributes are read as the file stores them: normalized ones are mapped to [-1, 1]
//   / [0, 1], others taken as integers. Quantized files (KHR_mesh_quantization) therefore keep
//   their quantized mesh space, and the dequantization lives in the instancing node's transform,
//   exactly as glTF defines it;
// - JOINTS_0 / WEIGHTS_0 -> joints / weights (weights renormalized to sum 1);
// - nodes (a matrix is decomposed into T * R * S), skins with their inverse bind matrices,
//   animation names;
// - Character::source holds the decoded tinygltf::Model (see character_source.h).
//
// Nothing in the file is trusted: every accessor range is checked against its buffer view and
// buffer, and no exception escapes.
#pragma once

#include <cstdint>
#include <span>
#include <string>

#include "rigcast/core/status.h"
#include "rigcast/rig/character.h"

namespace rigcast {

// Loads a .gltf (JSON; buffers as data URIs or files next to it) or .glb file; the container is
// detected from the content.
Expected<Character> load_gltf_character(const std::string& path);

// The same from memory (tests, fuzzers). `name` is used in messages and as Character::file;
// `binary` selects GLB over JSON. External (non data:) URIs are refused.
Expected<Character> load_gltf_character_from_memory(std::span<const uint8_t> bytes,
                                                    const std::string& name, bool binary);

}  // namespace rigcast
