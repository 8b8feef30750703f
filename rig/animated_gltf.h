// Writes a character with added animation clips as glTF 2.0 (.glb, or .gltf + .bin). The
// character's own asset is kept whole (meshes, materials, textures, skins, hierarchy, extras,
// existing animations) when it came from glTF; other sources (FBX, OBJ) are converted. Output
// is deterministic and atomic.
#pragma once

#include <string>
#include <vector>

#include "rigcast/core/status.h"
#include "rigcast/rig/animation_clip.h"
#include "rigcast/rig/character.h"

namespace rigcast {

// `path` ends in .glb or .gltf (the .gltf's buffer goes to <stem>.bin beside it). Each clip
// becomes one animation named after it: one time accessor per clip (t = i / rate), LINEAR
// samplers, `weights` / `rotation` / `translation` channels.
Status write_animated_gltf(const Character& character, const std::vector<AnimationClip>& clips,
                           const std::string& path);

}  // namespace rigcast
