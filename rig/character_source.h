// The pass-through half of a Character: the source file's own document, kept so that writers
// can reproduce everything rigcast does not model (materials, textures, extras) byte for byte.
//
// Include only where the glTF document is needed: this header includes <tiny_gltf.h> (Debian's
// libtinygltf-dev; the library is linked PRIVATE to rigcast::io, so a consumer that includes
// this header needs tinygltf's headers too).
#pragma once

#include <tiny_gltf.h>

#include "rigcast/rig/character.h"

namespace rigcast {

struct CharacterSource {
  // The decoded glTF document. For gltfpack files (EXT_meshopt_compression) this is the
  // document after decoding: the compressed bufferViews point at plain bytes in their former
  // fallback buffer (a base64 data URI), and EXT_meshopt_compression is no longer used or
  // required. KHR_mesh_quantization stays (the accessors are still quantized). Images are
  // not decoded (Image::as_is = true, Image::image empty): their bytes stay where the file had
  // them (bufferView or uri).
  tinygltf::Model gltf;
  bool has_gltf = false;
};

}  // namespace rigcast
