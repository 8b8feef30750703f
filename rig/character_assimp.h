// Characters from anything Assimp 5.2 reads (FBX, DAE, OBJ, ...), with morph targets and bones.
//
// What becomes of the file:
// - the aiNode hierarchy -> nodes (each aiNode transformation decomposed into T * R * S; FBX
//   pivot helper nodes are folded away with AI_CONFIG_IMPORT_FBX_PRESERVE_PIVOTS = false);
// - the aiMeshes one aiNode instantiates (Assimp splits one FBX mesh by material) become the
//   primitives of ONE CharacterMesh, in aiNode order, when they have the same morph-target
//   names; otherwise each further group becomes its own CharacterMesh on a synthetic child node
//   "<node>#<k>" with an identity transform. The mesh is named after its first aiMesh;
// - vertices: Assimp unrolls FBX polygon corners into separate vertices. rigcast welds them back
//   per primitive, merging only vertices whose position, every morph-target position and bone
//   influences are bitwise equal (normals and UVs are not modelled, so they are ignored), which
//   keeps the morph correspondence exact. aiProcess_JoinIdenticalVertices is not used;
// - aiMesh::mAnimMeshes -> targets named after the anim mesh, delta = anim position - base;
// - aiBones -> one skin per CharacterMesh (joints = the union of its primitives' bones, matched
//   to nodes by name; inverse_bind = aiBone::mOffsetMatrix); identical skins are shared;
//   the 4 largest influences per vertex are kept and renormalized;
// - animation names.
// Nothing is baked: no aiProcess_PreTransformVertices; triangulation only.
#pragma once

#include <string>

#include "rigcast/core/status.h"
#include "rigcast/rig/character.h"

struct aiScene;

namespace rigcast {

Expected<Character> load_assimp_character(const std::string& path);

// The conversion alone, for a scene Assimp returned (or a test built): its pointers and counts
// must be consistent, as Assimp's are; its values (indices, vertex ids, names, numbers) are not
// trusted. `path` names the source in messages; `format` becomes Character::format.
Expected<Character> assimp_scene_character(const aiScene& scene, const std::string& path,
                                           const std::string& format);

}  // namespace rigcast
