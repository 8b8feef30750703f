// libFuzzer entry point for rigcast's handling of what Assimp returns (Assimp's own parsers are
// not fuzzed here). The input drives the construction of an aiScene whose pointers and counts are
// consistent, as Assimp's are, but whose values are arbitrary: node trees with repeated names and
// non-finite transforms, mesh references out of range, faces of 1..4 indices pointing anywhere,
// morph targets with other vertex counts or no positions, bones naming missing nodes with vertex
// ids and weights of any value (NaN, inf, negative).
#include <assimp/scene.h>
#include <fuzzer/FuzzedDataProvider.h>

#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "rigcast/rig/character_assimp.h"

namespace {

std::string pick_name(FuzzedDataProvider& in) {
  return "n" + std::to_string(in.ConsumeIntegralInRange<int>(0, 7));  // names collide on purpose
}

float number(FuzzedDataProvider& in) {
  switch (in.ConsumeIntegralInRange<int>(0, 7)) {
    case 0:
      return in.ConsumeFloatingPoint<float>();  // anything, incl. huge values
    case 1:
      return in.ConsumeBool() ? NAN : INFINITY;
    default:
      return static_cast<float>(in.ConsumeIntegralInRange<int>(-8, 8)) * 0.5f;  // collide
  }
}

unsigned index(FuzzedDataProvider& in, unsigned n) {
  return in.ConsumeIntegralInRange<int>(0, 9) == 0 ? in.ConsumeIntegral<unsigned>()
                                                   : in.ConsumeIntegralInRange<unsigned>(0, n);
}

aiMesh* make_mesh(FuzzedDataProvider& in) {
  auto* m = new aiMesh();
  m->mName = aiString(pick_name(in));
  m->mNumVertices = in.ConsumeIntegralInRange<unsigned>(0, 24);
  if (m->mNumVertices) {
    m->mVertices = new aiVector3D[m->mNumVertices];
    for (unsigned v = 0; v < m->mNumVertices; ++v)
      m->mVertices[v] = aiVector3D(number(in), number(in), number(in));
  }
  m->mNumFaces = in.ConsumeIntegralInRange<unsigned>(0, 16);
  if (m->mNumFaces) {
    m->mFaces = new aiFace[m->mNumFaces];
    for (unsigned f = 0; f < m->mNumFaces; ++f) {
      aiFace& face = m->mFaces[f];
      face.mNumIndices = in.ConsumeIntegralInRange<unsigned>(1, 4);
      face.mIndices = new unsigned[face.mNumIndices];
      for (unsigned k = 0; k < face.mNumIndices; ++k) face.mIndices[k] = index(in, m->mNumVertices);
    }
  }
  m->mNumAnimMeshes = in.ConsumeIntegralInRange<unsigned>(0, 3);
  if (m->mNumAnimMeshes) {
    m->mAnimMeshes = new aiAnimMesh*[m->mNumAnimMeshes];
    for (unsigned k = 0; k < m->mNumAnimMeshes; ++k) {
      auto* a = new aiAnimMesh();
      if (in.ConsumeBool()) a->mName = aiString(pick_name(in));
      a->mNumVertices = in.ConsumeIntegralInRange<int>(0, 7) == 0
                            ? in.ConsumeIntegralInRange<unsigned>(0, 24)
                            : m->mNumVertices;
      if (a->mNumVertices && in.ConsumeIntegralInRange<int>(0, 5) != 0) {
        a->mVertices = new aiVector3D[a->mNumVertices];
        for (unsigned v = 0; v < a->mNumVertices; ++v)
          a->mVertices[v] = aiVector3D(number(in), number(in), number(in));
      }
      m->mAnimMeshes[k] = a;
    }
  }
  m->mNumBones = in.ConsumeIntegralInRange<unsigned>(0, 3);
  if (m->mNumBones) {
    m->mBones = new aiBone*[m->mNumBones];
    for (unsigned b = 0; b < m->mNumBones; ++b) {
      auto* bone = new aiBone();
      bone->mName = aiString(pick_name(in));
      for (unsigned r = 0; r < 4; ++r)
        for (unsigned c = 0; c < 4; ++c) bone->mOffsetMatrix[r][c] = r == c ? 1.f : number(in);
      bone->mNumWeights = in.ConsumeIntegralInRange<unsigned>(0, 12);
      if (bone->mNumWeights) {
        bone->mWeights = new aiVertexWeight[bone->mNumWeights];
        for (unsigned w = 0; w < bone->mNumWeights; ++w) {
          bone->mWeights[w].mVertexId = index(in, m->mNumVertices);
          bone->mWeights[w].mWeight = number(in);
        }
      }
      m->mBones[b] = bone;
    }
  }
  return m;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  FuzzedDataProvider in(data, size);
  auto scene = std::make_unique<aiScene>();
  scene->mNumMeshes = in.ConsumeIntegralInRange<unsigned>(0, 4);
  if (scene->mNumMeshes) {
    scene->mMeshes = new aiMesh*[scene->mNumMeshes];
    for (unsigned i = 0; i < scene->mNumMeshes; ++i) scene->mMeshes[i] = make_mesh(in);
  }
  // A node tree: each node hangs under an earlier one.
  std::vector<aiNode*> nodes = {new aiNode(pick_name(in))};
  scene->mRootNode = nodes[0];
  const int count = in.ConsumeIntegralInRange<int>(0, 12);
  std::vector<std::vector<aiNode*>> children(1 + count);
  for (int i = 0; i < count; ++i) {
    auto* n = new aiNode(pick_name(in));
    const int parent = in.ConsumeIntegralInRange<int>(0, static_cast<int>(nodes.size()) - 1);
    n->mParent = nodes[parent];
    children[parent].push_back(n);
    nodes.push_back(n);
  }
  for (size_t i = 0; i < nodes.size(); ++i) {
    aiNode* n = nodes[i];
    if (in.ConsumeBool())
      for (unsigned r = 0; r < 4; ++r)
        for (unsigned c = 0; c < 4; ++c) n->mTransformation[r][c] = number(in);
    n->mNumMeshes = in.ConsumeIntegralInRange<unsigned>(0, 2);
    if (n->mNumMeshes) {
      n->mMeshes = new unsigned[n->mNumMeshes];
      for (unsigned k = 0; k < n->mNumMeshes; ++k) n->mMeshes[k] = index(in, scene->mNumMeshes);
    }
    if (!children[i].empty()) {
      n->mNumChildren = static_cast<unsigned>(children[i].size());
      n->mChildren = new aiNode*[n->mNumChildren];
      for (unsigned k = 0; k < n->mNumChildren; ++k) n->mChildren[k] = children[i][k];
    }
  }
  scene->mNumAnimations = in.ConsumeIntegralInRange<unsigned>(0, 2);
  if (scene->mNumAnimations) {
    scene->mAnimations = new aiAnimation*[scene->mNumAnimations];
    for (unsigned a = 0; a < scene->mNumAnimations; ++a) {
      scene->mAnimations[a] = new aiAnimation();
      if (in.ConsumeBool()) scene->mAnimations[a]->mName = aiString(pick_name(in));
    }
  }
  auto c = rigcast::assimp_scene_character(*scene, "fuzz.fbx", "fbx");
  if (c.ok() && !c->Validate().ok()) __builtin_trap();  // a loader must return valid characters
  return 0;
}
