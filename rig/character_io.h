// Loading any character rigcast reads, and describing it (`rigcast info CHAR --json`).
#pragma once

#include <nlohmann/json_fwd.hpp>
#include <string>

#include "rigcast/core/status.h"
#include "rigcast/rig/character.h"

namespace rigcast {

// A directory -> load_obj_folder_character(path, neutral); .gltf / .glb (or a file that starts
// with the GLB magic) -> load_gltf_character; anything else -> load_assimp_character (FBX, DAE,
// OBJ, ...).
Expected<Character> load_character(const std::string& path, const std::string& neutral = "");

// True for a folder (OBJ shapes) or a file whose extension names a character format (.glb,
// .gltf, .fbx, .dae, .obj, in any case): how `rigcast info` tells characters from takes.
bool is_character_path(const std::string& path);

// JSON object: file, format, nodes (count), meshes [{name, vertices, triangles,
// primitives: [{offset, vertices}], morph_targets: [names], skinned}], skins [{name, joints:
// [names]}], joints (the joint names of all skins, first occurrence order), animations (names).
nlohmann::json character_summary_json(const Character& c);

}  // namespace rigcast
