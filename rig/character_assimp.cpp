#include "rigcast/rig/character_assimp.h"

#include <assimp/config.h>
#include <assimp/postprocess.h>
#include <assimp/scene.h>

#include <Eigen/SVD>
#include <algorithm>
#include <assimp/Importer.hpp>
#include <cctype>
#include <cstring>
#include <filesystem>
#include <map>
#include <unordered_map>
#include <utility>
#include <vector>

namespace rigcast {
namespace {

Eigen::Matrix4d to_eigen(const aiMatrix4x4& m) {
  Eigen::Matrix4d e;
  e << m.a1, m.a2, m.a3, m.a4, m.b1, m.b2, m.b3, m.b4, m.c1, m.c2, m.c3, m.c4, m.d1, m.d2, m.d3,
      m.d4;
  return e;
}

struct Influence {
  int joint;
  float weight;
};

struct Welded {
  std::vector<int> remap;   // aiMesh vertex -> welded vertex
  std::vector<int> unique;  // welded vertex -> first aiMesh vertex
};

uint64_t mix(uint64_t h, const void* p, size_t n) {
  const unsigned char* b = static_cast<const unsigned char*>(p);
  for (size_t i = 0; i < n; ++i) h = (h ^ b[i]) * 1099511628211ull;
  return h;
}

// Merges vertices whose position, anim positions and influences are bitwise equal.
Welded weld(const aiMesh* m, const std::vector<std::vector<Influence>>& infl) {
  Welded w;
  w.remap.resize(m->mNumVertices);
  std::unordered_map<uint64_t, std::vector<int>> buckets;
  auto anim_pos = [&](unsigned k, unsigned v) -> const aiVector3D* {
    const aiAnimMesh* a = m->mAnimMeshes[k];
    return a->mVertices ? &a->mVertices[v] : &m->mVertices[v];
  };
  auto same = [&](unsigned a, unsigned b) {
    if (std::memcmp(&m->mVertices[a], &m->mVertices[b], sizeof(aiVector3D)) != 0) return false;
    for (unsigned k = 0; k < m->mNumAnimMeshes; ++k)
      if (std::memcmp(anim_pos(k, a), anim_pos(k, b), sizeof(aiVector3D)) != 0) return false;
    if (infl[a].size() != infl[b].size()) return false;
    for (size_t i = 0; i < infl[a].size(); ++i)
      if (infl[a][i].joint != infl[b][i].joint || infl[a][i].weight != infl[b][i].weight)
        return false;
    return true;
  };
  for (unsigned v = 0; v < m->mNumVertices; ++v) {
    uint64_t h = mix(1469598103934665603ull, &m->mVertices[v], sizeof(aiVector3D));
    for (unsigned k = 0; k < m->mNumAnimMeshes; ++k) h = mix(h, anim_pos(k, v), sizeof(aiVector3D));
    auto& bucket = buckets[h];
    int found = -1;
    for (int u : bucket)
      if (same(static_cast<unsigned>(w.unique[u]), v)) {
        found = u;
        break;
      }
    if (found < 0) {
      found = static_cast<int>(w.unique.size());
      w.unique.push_back(static_cast<int>(v));
      bucket.push_back(found);
    }
    w.remap[v] = found;
  }
  return w;
}

std::vector<std::string> target_names(const aiMesh* m) {
  std::vector<std::string> names;
  for (unsigned k = 0; k < m->mNumAnimMeshes; ++k) {
    std::string n = m->mAnimMeshes[k]->mName.C_Str();
    names.push_back(n.empty() ? "target_" + std::to_string(k) : n);
  }
  return names;
}

class Converter {
 public:
  Converter(const aiScene* s, std::string path) : s_(s), path_(std::move(path)) {}

  Expected<Character> run(const std::string& format) {
    c_.file = path_;
    c_.format = format;
    add_node(s_->mRootNode, -1);
    for (size_t i = 0; i < c_.nodes.size(); ++i) name_to_node_.emplace(c_.nodes[i].name, i);
    for (size_t i = 0; i < ai_nodes_.size(); ++i) RIGCAST_RETURN_IF_ERROR(attach_meshes(i));
    for (unsigned a = 0; a < s_->mNumAnimations; ++a) {
      std::string n = s_->mAnimations[a]->mName.C_Str();
      c_.animations.push_back(n.empty() ? "animation_" + std::to_string(a) : n);
    }
    for (size_t i = 0; i < c_.nodes.size(); ++i)
      if (c_.nodes[i].mesh >= 0) c_.meshes[c_.nodes[i].mesh].nodes.push_back(static_cast<int>(i));
    if (Status st = c_.Validate(); !st.ok()) return InvalidInput(path_ + ": " + st.message());
    return std::move(c_);
  }

 private:
  int add_node(const aiNode* n, int parent) {
    const int index = static_cast<int>(c_.nodes.size());
    c_.nodes.emplace_back();
    ai_nodes_.push_back(n);
    CharacterNode node;
    node.name = n->mName.C_Str();
    node.parent = parent;
    set_local_transform(to_eigen(n->mTransformation), &node);
    if (!node.translation.allFinite() || !node.scale.allFinite() ||
        !node.rotation.coeffs().allFinite()) {
      node.translation.setZero();
      node.rotation.setIdentity();
      node.scale.setOnes();
    }
    c_.nodes[index] = std::move(node);
    for (unsigned i = 0; i < n->mNumChildren; ++i) {
      const int ch = add_node(n->mChildren[i], index);
      c_.nodes[index].children.push_back(ch);
    }
    return index;
  }

  Status attach_meshes(size_t node_index) {
    const aiNode* n = ai_nodes_[node_index];
    // Group the node's aiMeshes by their target names.
    std::vector<std::vector<unsigned>> groups;
    std::vector<std::vector<std::string>> group_names;
    for (unsigned i = 0; i < n->mNumMeshes; ++i) {
      const unsigned mi = n->mMeshes[i];
      if (mi >= s_->mNumMeshes)
        return InvalidInput(path_ + ": node '" + c_.nodes[node_index].name +
                            "': expected mesh indices < " + std::to_string(s_->mNumMeshes) +
                            ", found " + std::to_string(mi));
      if (s_->mMeshes[mi]->mNumVertices == 0 || !s_->mMeshes[mi]->mVertices) continue;
      auto names = target_names(s_->mMeshes[mi]);
      auto it = std::find(group_names.begin(), group_names.end(), names);
      if (it == group_names.end()) {
        groups.push_back({mi});
        group_names.push_back(std::move(names));
      } else {
        groups[it - group_names.begin()].push_back(mi);
      }
    }
    for (size_t g = 0; g < groups.size(); ++g) {
      int target_node = static_cast<int>(node_index);
      if (g > 0) {  // a synthetic child carries each further group
        CharacterNode extra;
        extra.name = c_.nodes[node_index].name + "#" + std::to_string(g);
        extra.parent = static_cast<int>(node_index);
        target_node = static_cast<int>(c_.nodes.size());
        c_.nodes.push_back(std::move(extra));
        c_.nodes[node_index].children.push_back(target_node);
      }
      auto cached = mesh_of_group_.find(groups[g]);
      int mesh_index, skin_index;
      if (cached != mesh_of_group_.end()) {
        std::tie(mesh_index, skin_index) = cached->second;
      } else {
        RIGCAST_RETURN_IF_ERROR(build_mesh(groups[g], &mesh_index, &skin_index));
        mesh_of_group_[groups[g]] = {mesh_index, skin_index};
      }
      c_.nodes[target_node].mesh = mesh_index;
      c_.nodes[target_node].skin = skin_index;
    }
    return Status::Ok();
  }

  Status build_mesh(const std::vector<unsigned>& group, int* mesh_index, int* skin_index) {
    CharacterMesh mesh;
    const aiMesh* first = s_->mMeshes[group[0]];
    mesh.name = first->mName.length ? first->mName.C_Str() : "mesh_" + std::to_string(group[0]);
    const auto names = target_names(first);
    // The skin: union of the primitives' bones.
    CharacterSkin skin;
    std::map<std::string, int> joint_of;
    for (unsigned mi : group) {
      const aiMesh* m = s_->mMeshes[mi];
      for (unsigned b = 0; b < m->mNumBones; ++b) {
        const aiBone* bone = m->mBones[b];
        const std::string bn = bone->mName.C_Str();
        if (joint_of.count(bn)) continue;
        auto node = name_to_node_.find(bn);
        if (node == name_to_node_.end())
          return InvalidInput(path_ + ": mesh '" + mesh.name + "': bone '" + bn +
                              "': expected a node of that name, found none");
        joint_of[bn] = static_cast<int>(skin.joints.size());
        skin.joints.push_back(static_cast<int>(node->second));
        skin.inverse_bind.push_back(to_eigen(bone->mOffsetMatrix));
      }
    }
    const bool skinned = !skin.joints.empty();
    std::vector<Eigen::Vector3d> pos;
    std::vector<std::vector<Eigen::Vector3d>> deltas(names.size());
    std::vector<Eigen::Vector4i> joints;
    std::vector<Eigen::Vector4d> weights;
    std::vector<int> tris;
    for (unsigned mi : group) {
      const aiMesh* m = s_->mMeshes[mi];
      const int offset = static_cast<int>(pos.size());
      mesh.primitive_offsets.push_back(offset);
      std::vector<std::vector<Influence>> infl(m->mNumVertices);
      for (unsigned b = 0; b < m->mNumBones; ++b) {
        const aiBone* bone = m->mBones[b];
        const int j = joint_of.at(bone->mName.C_Str());
        for (unsigned k = 0; k < bone->mNumWeights; ++k) {
          const aiVertexWeight& vw = bone->mWeights[k];
          if (vw.mVertexId >= m->mNumVertices)
            return InvalidInput(path_ + ": mesh '" + mesh.name + "': bone '" + bone->mName.C_Str() +
                                "': expected vertex ids < " + std::to_string(m->mNumVertices) +
                                ", found " + std::to_string(vw.mVertexId));
          if (vw.mWeight > 0) infl[vw.mVertexId].push_back({j, vw.mWeight});
        }
      }
      for (auto& list : infl)
        std::sort(list.begin(), list.end(), [](const Influence& a, const Influence& b) {
          return a.weight != b.weight ? a.weight > b.weight : a.joint < b.joint;
        });
      for (unsigned k = 0; k < m->mNumAnimMeshes; ++k)
        if (m->mAnimMeshes[k]->mVertices && m->mAnimMeshes[k]->mNumVertices != m->mNumVertices)
          return InvalidInput(path_ + ": mesh '" + mesh.name + "': target '" + names[k] +
                              "': expected " + std::to_string(m->mNumVertices) +
                              " vertices, found " +
                              std::to_string(m->mAnimMeshes[k]->mNumVertices));
      const Welded w = weld(m, infl);
      for (int v : w.unique) {
        const aiVector3D& p = m->mVertices[v];
        pos.emplace_back(p.x, p.y, p.z);
        for (unsigned k = 0; k < m->mNumAnimMeshes; ++k) {
          const aiAnimMesh* a = m->mAnimMeshes[k];
          const aiVector3D d = a->mVertices ? a->mVertices[v] - p : aiVector3D(0, 0, 0);
          deltas[k].emplace_back(d.x, d.y, d.z);
        }
        if (skinned) {
          Eigen::Vector4i jj = Eigen::Vector4i::Zero();
          Eigen::Vector4d ww = Eigen::Vector4d::Zero();
          for (size_t i = 0; i < infl[v].size() && i < 4; ++i) {
            jj[i] = infl[v][i].joint;
            ww[i] = infl[v][i].weight;
          }
          if (ww.sum() > 0) ww /= ww.sum();
          joints.push_back(jj);
          weights.push_back(ww);
        }
      }
      for (unsigned f = 0; f < m->mNumFaces; ++f) {
        const aiFace& face = m->mFaces[f];
        if (face.mNumIndices != 3) continue;  // points and lines
        for (int k = 0; k < 3; ++k) {
          if (face.mIndices[k] >= m->mNumVertices)
            return InvalidInput(path_ + ": mesh '" + mesh.name + "': face " + std::to_string(f) +
                                ": expected vertex indices < " + std::to_string(m->mNumVertices) +
                                ", found " + std::to_string(face.mIndices[k]));
          tris.push_back(offset + w.remap[face.mIndices[k]]);
        }
      }
    }
    const Eigen::Index v = static_cast<Eigen::Index>(pos.size());
    mesh.neutral.resize(3, v);
    for (Eigen::Index i = 0; i < v; ++i) mesh.neutral.col(i) = pos[i];
    for (size_t k = 0; k < names.size(); ++k) {
      MorphTarget t;
      t.name = names[k];
      t.deltas.resize(3, v);
      for (Eigen::Index i = 0; i < v; ++i) t.deltas.col(i) = deltas[k][i];
      mesh.targets.push_back(std::move(t));
    }
    mesh.triangles = Eigen::Map<const Eigen::Matrix3Xi>(tris.data(), 3,
                                                        static_cast<Eigen::Index>(tris.size() / 3));
    *skin_index = -1;
    if (skinned) {
      mesh.joints.resize(4, v);
      mesh.weights.resize(4, v);
      for (Eigen::Index i = 0; i < v; ++i) {
        mesh.joints.col(i) = joints[i];
        mesh.weights.col(i) = weights[i];
      }
      for (size_t s = 0; s < c_.skins.size() && *skin_index < 0; ++s)
        if (c_.skins[s].joints == skin.joints && c_.skins[s].inverse_bind == skin.inverse_bind)
          *skin_index = static_cast<int>(s);
      if (*skin_index < 0) {
        skin.name = mesh.name;
        *skin_index = static_cast<int>(c_.skins.size());
        c_.skins.push_back(std::move(skin));
      }
    }
    *mesh_index = static_cast<int>(c_.meshes.size());
    c_.meshes.push_back(std::move(mesh));
    return Status::Ok();
  }

  const aiScene* s_;
  std::string path_;
  Character c_;
  std::vector<const aiNode*> ai_nodes_;
  std::multimap<std::string, size_t> name_to_node_;
  std::map<std::vector<unsigned>, std::pair<int, int>> mesh_of_group_;
};

}  // namespace

Expected<Character> load_assimp_character(const std::string& path) {
  try {
    std::error_code ec;
    if (!std::filesystem::is_regular_file(path, ec))
      return IoError(path + ": cannot open: no such file");
    Assimp::Importer importer;
    importer.SetPropertyBool(AI_CONFIG_IMPORT_FBX_PRESERVE_PIVOTS, false);
    const aiScene* scene = importer.ReadFile(path, aiProcess_Triangulate);
    if (!scene || !scene->mRootNode) {
      std::string err = importer.GetErrorString();
      for (char& ch : err)
        if (ch == '\n' || ch == '\r') ch = ';';
      return InvalidInput(path + ": Assimp: expected a readable 3D file, found: " + err);
    }
    std::string ext = std::filesystem::path(path).extension().string();
    if (!ext.empty()) ext = ext.substr(1);
    for (char& ch : ext) ch = static_cast<char>(std::tolower(static_cast<unsigned char>(ch)));
    return assimp_scene_character(*scene, path, ext.empty() ? "assimp" : ext);
  } catch (const std::bad_alloc&) {
    return Internal(path + ": out of memory while loading the file with Assimp");
  } catch (const std::exception& e) {
    return InvalidInput(path + ": Assimp: expected a readable 3D file, found: " + e.what());
  }
}

Expected<Character> assimp_scene_character(const aiScene& scene, const std::string& path,
                                           const std::string& format) {
  if (!scene.mRootNode) return InvalidInput(path + ": expected a scene with a root node");
  try {
    Converter conv(&scene, path);
    return conv.run(format);
  } catch (const std::bad_alloc&) {
    return Internal(path + ": out of memory while converting the Assimp scene");
  } catch (const std::exception& e) {
    return InvalidInput(path + ": expected a convertible Assimp scene, found: " + e.what());
  }
}

}  // namespace rigcast
