// A character rig as rigcast's solvers see it, whatever file it came from (glTF/GLB, FBX/DAE/OBJ
// through Assimp, or a folder of same-topology OBJ shapes): meshes with their neutral vertices,
// morph targets as dense deltas, skinning, and the node hierarchy.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <memory>
#include <string>
#include <vector>

#include "rigcast/core/status.h"

namespace rigcast {

struct CharacterNode {
  std::string name;
  int parent = -1;  // index into Character::nodes; -1 = a root
  std::vector<int> children;
  // Local rest transform, T * R * S as glTF composes it (units of the file).
  Eigen::Vector3d translation = Eigen::Vector3d::Zero();
  Eigen::Quaterniond rotation = Eigen::Quaterniond::Identity();
  Eigen::Vector3d scale = Eigen::Vector3d::Ones();
  int mesh = -1;  // index into Character::meshes
  int skin = -1;  // index into Character::skins
};

struct CharacterSkin {
  std::string name;
  std::vector<int> joints;                    // node indices
  std::vector<Eigen::Matrix4d> inverse_bind;  // one per joint (identity when the file has none)
  int skeleton = -1;                          // node index or -1
};

struct MorphTarget {
  std::string name;
  Eigen::Matrix3Xd deltas;  // 3 x V, mesh space: shape - neutral (sparse files expanded)
};

struct CharacterMesh {
  std::string name;
  // 3 x V, mesh space, file units: the vertices of all primitives, primitive 0's first.
  Eigen::Matrix3Xd neutral;
  std::vector<int> primitive_offsets;  // first vertex of each primitive in `neutral`
  Eigen::Matrix3Xi triangles;          // 3 x F, indices into `neutral`
  std::vector<MorphTarget> targets;    // K morph targets in file order
  // Skinning (empty when the mesh is not skinned): 4 influences per vertex.
  Eigen::Matrix4Xi joints;   // 4 x V, indices into the skin's joint list
  Eigen::Matrix4Xd weights;  // 4 x V, rows sum to 1 where skinned
  std::vector<int> nodes;    // nodes that instantiate this mesh
};

// Opaque pass-through of the source file's own representation (e.g. the decoded glTF document),
// so that writers can keep everything rigcast does not model byte for byte.
struct CharacterSource;

struct Character {
  std::string file;
  std::string format;  // "gltf", "glb", "fbx", "dae", "obj", "obj-folder", ...
  std::vector<CharacterNode> nodes;
  std::vector<CharacterMesh> meshes;
  std::vector<CharacterSkin> skins;
  std::vector<std::string> animations;  // names of the animations the file already has
  std::shared_ptr<const CharacterSource> source;

  // Index of the node / mesh with this name, -1 if none.
  int find_node(const std::string& name) const;
  int find_mesh(const std::string& name) const;

  // Rules: node parents and children agree and form a forest; mesh, skin and joint indices are
  // in range; every mesh's triangles index its vertices; every target has the mesh's vertex
  // count; joints/weights are empty or 4 x V. Returns the first rule broken.
  Status Validate() const;
};

// Sets the node's translation, rotation and scale from a 4 x 4 local matrix as T * R * S: a
// negative determinant is carried by scale.x, shear (not representable) is orthonormalised away.
void set_local_transform(const Eigen::Matrix4d& matrix, CharacterNode* node);

// World (model-space) rest transform of node `n`: the product of the local transforms from the
// root down.
Eigen::Affine3d node_world_transform(const Character& c, int n);

}  // namespace rigcast
