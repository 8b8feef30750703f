#include "rigcast/rig/character_gltf.h"

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <limits>
#include <map>
#include <memory>
#include <nlohmann/json.hpp>
#include <set>
#include <string_view>
#include <utility>
#include <vector>

#include "rigcast/core/byte_source.h"
#include "rigcast/rig/character_source.h"
#include "rigcast/rig/gltf_accessors.h"
#include "rigcast/rig/gltf_container.h"
#include "rigcast/rig/gltf_meshopt.h"

static_assert(std::endian::native == std::endian::little, "glTF buffers are little-endian");

namespace rigcast {
namespace {

using namespace gltf_detail;
using nlohmann::json;

// ---- tinygltf callbacks -------------------------------------------------------------------------

bool keep_image_as_is(tinygltf::Image* image, const int, std::string*, std::string*, int, int,
                      const unsigned char*, int, void*) {
  image->as_is = true;
  return true;
}
bool no_file_exists(const std::string&, void*) { return false; }
std::string same_path(const std::string& p, void*) { return p; }
bool no_read(std::vector<unsigned char>*, std::string* err, const std::string& p, void*) {
  if (err) *err += "external file '" + p + "' refused when loading from memory\n";
  return false;
}
bool no_write(std::string*, const std::string&, const std::vector<unsigned char>&, void*) {
  return false;
}

std::string one_line(std::string s) {
  while (!s.empty() && (s.back() == '\n' || s.back() == ' ')) s.pop_back();
  for (char& ch : s)
    if (ch == '\n' || ch == '\r') ch = ';';
  if (s.size() > 300) s = s.substr(0, 300) + "...";
  return s;
}

constexpr std::initializer_list<int> kPositionTypes = {
    TINYGLTF_COMPONENT_TYPE_FLOAT, TINYGLTF_COMPONENT_TYPE_BYTE,
    TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE, TINYGLTF_COMPONENT_TYPE_SHORT,
    TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT};

// A matrix node as T * R * S (a negative determinant is carried by scale.x).
void decompose(const std::vector<double>& m, CharacterNode* node) {
  Eigen::Matrix4d mat;
  for (int c = 0; c < 4; ++c)
    for (int r = 0; r < 4; ++r) mat(r, c) = m[c * 4 + r];  // glTF matrices are column-major
  set_local_transform(mat, node);
}

Status convert_nodes(const tinygltf::Model& m, const std::string& name, Character* c) {
  const int n = static_cast<int>(m.nodes.size());
  c->nodes.resize(m.nodes.size());
  for (int i = 0; i < n; ++i) {
    const tinygltf::Node& src = m.nodes[i];
    CharacterNode& node = c->nodes[i];
    const std::string where = name + ": nodes[" + std::to_string(i) + "]";
    node.name = src.name;
    if (!src.matrix.empty()) {
      if (src.matrix.size() != 16)
        return InvalidInput(where + ".matrix: expected 16 numbers, found " +
                            std::to_string(src.matrix.size()));
      decompose(src.matrix, &node);
    } else {
      if (!src.translation.empty()) {
        if (src.translation.size() != 3)
          return InvalidInput(where + ".translation: expected 3 numbers, found " +
                              std::to_string(src.translation.size()));
        node.translation =
            Eigen::Vector3d(src.translation[0], src.translation[1], src.translation[2]);
      }
      if (!src.rotation.empty()) {
        if (src.rotation.size() != 4)
          return InvalidInput(where + ".rotation: expected 4 numbers, found " +
                              std::to_string(src.rotation.size()));
        node.rotation =
            Eigen::Quaterniond(src.rotation[3], src.rotation[0], src.rotation[1], src.rotation[2]);
        if (!(node.rotation.norm() > 1e-12) || !node.rotation.coeffs().allFinite())
          return InvalidInput(where + ".rotation: expected a unit quaternion, found norm " +
                              std::to_string(node.rotation.norm()));
        node.rotation.normalize();
      }
      if (!src.scale.empty()) {
        if (src.scale.size() != 3)
          return InvalidInput(where + ".scale: expected 3 numbers, found " +
                              std::to_string(src.scale.size()));
        node.scale = Eigen::Vector3d(src.scale[0], src.scale[1], src.scale[2]);
      }
    }
    if (!node.translation.allFinite() || !node.scale.allFinite() ||
        !node.rotation.coeffs().allFinite())
      return InvalidInput(where + ": expected a finite transform, found NaN/inf");
    if (src.mesh < -1 || src.mesh >= static_cast<int>(m.meshes.size()))
      return InvalidInput(where + ".mesh: expected < " + std::to_string(m.meshes.size()) +
                          ", found " + std::to_string(src.mesh));
    if (src.skin < -1 || src.skin >= static_cast<int>(m.skins.size()))
      return InvalidInput(where + ".skin: expected < " + std::to_string(m.skins.size()) +
                          ", found " + std::to_string(src.skin));
    node.mesh = src.mesh;
    node.skin = src.skin;
    for (int ch : src.children) {
      if (ch < 0 || ch >= n || ch == i)
        return InvalidInput(where + ".children: expected node indices < " + std::to_string(n) +
                            " other than itself, found " + std::to_string(ch));
      if (c->nodes[ch].parent != -1)
        return InvalidInput(where + ".children: expected each node to have one parent, found " +
                            std::to_string(ch) + " also a child of node " +
                            std::to_string(c->nodes[ch].parent));
      c->nodes[ch].parent = i;
      node.children.push_back(ch);
    }
  }
  for (int i = 0; i < n; ++i) {
    int steps = 0;
    for (int p = i; p >= 0; p = c->nodes[p].parent)
      if (++steps > n)
        return InvalidInput(name + ": nodes[" + std::to_string(i) +
                            "]: expected a tree, found a cycle of parents");
  }
  return Status::Ok();
}

Status convert_skins(const tinygltf::Model& m, const GltfReader& r, Character* c) {
  for (size_t s = 0; s < m.skins.size(); ++s) {
    const tinygltf::Skin& src = m.skins[s];
    const std::string where = r.name() + ": skins[" + std::to_string(s) + "]";
    CharacterSkin skin;
    skin.name = src.name;
    for (int j : src.joints) {
      if (j < 0 || j >= static_cast<int>(m.nodes.size()))
        return InvalidInput(where + ".joints: expected node indices < " +
                            std::to_string(m.nodes.size()) + ", found " + std::to_string(j));
      skin.joints.push_back(j);
    }
    if (src.skeleton < -1 || src.skeleton >= static_cast<int>(m.nodes.size()))
      return InvalidInput(where + ".skeleton: expected a node index, found " +
                          std::to_string(src.skeleton));
    skin.skeleton = src.skeleton;
    skin.inverse_bind.assign(skin.joints.size(), Eigen::Matrix4d::Identity());
    if (src.inverseBindMatrices >= 0) {
      Eigen::MatrixXd ibm;
      RIGCAST_RETURN_IF_ERROR(r.read(src.inverseBindMatrices, TINYGLTF_TYPE_MAT4,
                                     {TINYGLTF_COMPONENT_TYPE_FLOAT},
                                     static_cast<int64_t>(skin.joints.size()),
                                     "skins[" + std::to_string(s) + "].inverseBindMatrices", &ibm));
      for (size_t j = 0; j < skin.joints.size(); ++j)
        skin.inverse_bind[j] = Eigen::Map<const Eigen::Matrix4d>(ibm.col(j).data());
    }
    c->skins.push_back(std::move(skin));
  }
  return Status::Ok();
}

// A primitive's triangles (lists, strips and fans; degenerate ones at strip and fan joins
// dropped), its vertices numbered from `offset`, appended to `tris`.
Status primitive_triangles(const tinygltf::Primitive& prim, const GltfReader& r, int64_t pv,
                           Eigen::Index offset, const std::string& pwhere, Eigen::MatrixXd& buf,
                           std::vector<int>& tris) {
  std::vector<int64_t> idx;
  if (prim.indices >= 0) {
    RIGCAST_RETURN_IF_ERROR(
        r.read(prim.indices, TINYGLTF_TYPE_SCALAR,
               {TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE, TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT,
                TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT},
               -1, pwhere + ".indices", &buf));
    idx.resize(buf.cols());
    for (Eigen::Index i = 0; i < buf.cols(); ++i) {
      idx[i] = static_cast<int64_t>(buf(0, i));
      if (idx[i] >= pv)
        return InvalidInput(r.name() + ": " + pwhere + ".indices[" + std::to_string(i) +
                            "]: expected < " + std::to_string(pv) + " vertices, found " +
                            std::to_string(idx[i]));
    }
  } else {
    idx.resize(pv);
    for (int64_t i = 0; i < pv; ++i) idx[i] = i;
  }
  const int mode = prim.mode < 0 ? TINYGLTF_MODE_TRIANGLES : prim.mode;
  auto add = [&](int64_t a, int64_t b, int64_t c) {
    if (a == b || b == c || a == c) return;  // degenerate (strip/fan joins)
    tris.push_back(static_cast<int>(offset + a));
    tris.push_back(static_cast<int>(offset + b));
    tris.push_back(static_cast<int>(offset + c));
  };
  const size_t ni = idx.size();
  if (mode == TINYGLTF_MODE_TRIANGLES) {
    if (ni % 3 != 0)
      return InvalidInput(r.name() + ": " + pwhere + ": expected a multiple of 3 indices, found " +
                          std::to_string(ni));
    for (size_t i = 0; i + 2 < ni; i += 3) {
      tris.push_back(static_cast<int>(offset + idx[i]));
      tris.push_back(static_cast<int>(offset + idx[i + 1]));
      tris.push_back(static_cast<int>(offset + idx[i + 2]));
    }
  } else if (mode == TINYGLTF_MODE_TRIANGLE_STRIP) {
    for (size_t i = 0; i + 2 < ni; ++i)
      i % 2 == 0 ? add(idx[i], idx[i + 1], idx[i + 2]) : add(idx[i + 1], idx[i], idx[i + 2]);
  } else if (mode == TINYGLTF_MODE_TRIANGLE_FAN) {
    for (size_t i = 1; i + 1 < ni; ++i) add(idx[0], idx[i], idx[i + 1]);
  }
  return Status::Ok();
}

Status convert_mesh(const tinygltf::Model& m, const GltfReader& r, int mi, CharacterMesh* out) {
  const tinygltf::Mesh& mesh = m.meshes[mi];
  const std::string mwhere = "meshes[" + std::to_string(mi) + "]";
  out->name = mesh.name.empty() ? "mesh_" + std::to_string(mi) : mesh.name;
  if (mesh.primitives.empty())
    return InvalidInput(r.name() + ": " + mwhere + ": expected primitives, found none");
  const size_t ntargets = mesh.primitives[0].targets.size();
  bool skinned = false;
  uint64_t total = 0;
  for (size_t p = 0; p < mesh.primitives.size(); ++p) {
    const auto& prim = mesh.primitives[p];
    if (prim.targets.size() != ntargets)
      return InvalidInput(r.name() + ": " + mwhere + ".primitives[" + std::to_string(p) +
                          "]: expected " + std::to_string(ntargets) +
                          " morph targets as in primitive 0, found " +
                          std::to_string(prim.targets.size()));
    auto pos = prim.attributes.find("POSITION");
    if (pos == prim.attributes.end())
      return InvalidInput(r.name() + ": " + mwhere + ".primitives[" + std::to_string(p) +
                          "]: expected a POSITION attribute, found none");
    if (pos->second < 0 || pos->second >= static_cast<int>(m.accessors.size()))
      return InvalidInput(r.name() + ": " + mwhere + ".primitives[" + std::to_string(p) +
                          "].POSITION: expected an accessor index < " +
                          std::to_string(m.accessors.size()) + ", found " +
                          std::to_string(pos->second));
    const uint64_t count = m.accessors[pos->second].count;
    if (count > r.max_count())
      return InvalidInput(r.name() + ": " + mwhere + ".primitives[" + std::to_string(p) +
                          "].POSITION: expected a count the file's buffers justify (at most " +
                          std::to_string(r.max_count()) + "), found " + std::to_string(count));
    total += count;
    skinned = skinned || prim.attributes.count("JOINTS_0") || prim.attributes.count("WEIGHTS_0");
  }
  if (total > static_cast<uint64_t>(std::numeric_limits<int>::max()))
    return InvalidInput(r.name() + ": " + mwhere + ": expected fewer than 2^31 vertices, found " +
                        std::to_string(total));
  // (targets + neutral + joints/weights) x 3 doubles per vertex, checked without overflow.
  if (total > 0 && ntargets + 3 > r.max_expanded_bytes() / (total * 3 * sizeof(double)))
    return InvalidInput(
        r.name() + ": " + mwhere + ": expected at most " + std::to_string(r.max_expanded_bytes()) +
        " bytes of dense vertices and targets for these buffers, found " + std::to_string(total) +
        " vertices x " + std::to_string(ntargets) + " targets");
  const Eigen::Index v = static_cast<Eigen::Index>(total);
  out->neutral.resize(3, v);
  out->targets.resize(ntargets);
  std::vector<std::string> names;
  auto extras_names = mesh.extras.Get("targetNames");
  if (mesh.extras.IsObject() && extras_names.IsArray() && extras_names.ArrayLen() == ntargets) {
    for (size_t k = 0; k < ntargets; ++k)
      names.push_back(extras_names.Get(static_cast<int>(k)).IsString()
                          ? extras_names.Get(static_cast<int>(k)).Get<std::string>()
                          : "target_" + std::to_string(k));
  }
  for (size_t k = 0; k < ntargets; ++k) {
    out->targets[k].name = k < names.size() ? names[k] : "target_" + std::to_string(k);
    out->targets[k].deltas.setZero(3, v);
  }
  if (skinned) {
    out->joints.setZero(4, v);
    out->weights.setZero(4, v);
  }
  std::vector<int> tris;
  Eigen::MatrixXd buf;
  Eigen::Index offset = 0;
  for (size_t p = 0; p < mesh.primitives.size(); ++p) {
    const auto& prim = mesh.primitives[p];
    const std::string pwhere = mwhere + ".primitives[" + std::to_string(p) + "]";
    const int pos = prim.attributes.at("POSITION");
    const int64_t pv = static_cast<int64_t>(m.accessors[pos].count);
    out->primitive_offsets.push_back(static_cast<int>(offset));
    RIGCAST_RETURN_IF_ERROR(
        r.read(pos, TINYGLTF_TYPE_VEC3, kPositionTypes, pv, pwhere + ".POSITION", &buf));
    out->neutral.middleCols(offset, pv) = buf;
    for (size_t k = 0; k < ntargets; ++k) {
      auto t = prim.targets[k].find("POSITION");
      if (t == prim.targets[k].end()) continue;
      RIGCAST_RETURN_IF_ERROR(r.read(t->second, TINYGLTF_TYPE_VEC3, kPositionTypes, pv,
                                     pwhere + ".targets[" + std::to_string(k) + "].POSITION",
                                     &buf));
      out->targets[k].deltas.middleCols(offset, pv) = buf;
    }
    if (skinned) {
      auto j = prim.attributes.find("JOINTS_0");
      auto w = prim.attributes.find("WEIGHTS_0");
      if (j != prim.attributes.end() && w != prim.attributes.end()) {
        RIGCAST_RETURN_IF_ERROR(
            r.read(j->second, TINYGLTF_TYPE_VEC4,
                   {TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE, TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT},
                   pv, pwhere + ".JOINTS_0", &buf));
        out->joints.middleCols(offset, pv) = buf.cast<int>();
        RIGCAST_RETURN_IF_ERROR(
            r.read(w->second, TINYGLTF_TYPE_VEC4,
                   {TINYGLTF_COMPONENT_TYPE_FLOAT, TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE,
                    TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT},
                   pv, pwhere + ".WEIGHTS_0", &buf));
        for (Eigen::Index i = 0; i < pv; ++i) {
          const double sum = buf.col(i).sum();
          if (buf.col(i).minCoeff() < 0)
            return InvalidInput(r.name() + ": " + pwhere + ".WEIGHTS_0: vertex " +
                                std::to_string(i) + ": expected weights >= 0, found " +
                                std::to_string(buf.col(i).minCoeff()));
          out->weights.col(offset + i) =
              sum > 0 ? Eigen::Vector4d(buf.col(i) / sum) : Eigen::Vector4d::Zero();
        }
      }
    }
    RIGCAST_RETURN_IF_ERROR(primitive_triangles(prim, r, pv, offset, pwhere, buf, tris));
    offset += pv;
  }
  out->triangles = Eigen::Map<const Eigen::Matrix3Xi>(tris.data(), 3,
                                                      static_cast<Eigen::Index>(tris.size() / 3));
  return Status::Ok();
}

Expected<Character> convert(tinygltf::Model model, const std::string& name, bool binary) {
  Character c;
  c.file = name;
  c.format = binary ? "glb" : "gltf";
  RIGCAST_RETURN_IF_ERROR(convert_nodes(model, name, &c));
  GltfReader reader(model, name);
  RIGCAST_RETURN_IF_ERROR(convert_skins(model, reader, &c));
  c.meshes.resize(model.meshes.size());
  for (size_t i = 0; i < model.meshes.size(); ++i)
    RIGCAST_RETURN_IF_ERROR(convert_mesh(model, reader, static_cast<int>(i), &c.meshes[i]));
  for (size_t i = 0; i < c.nodes.size(); ++i)
    if (c.nodes[i].mesh >= 0) c.meshes[c.nodes[i].mesh].nodes.push_back(static_cast<int>(i));
  for (size_t i = 0; i < model.animations.size(); ++i)
    c.animations.push_back(model.animations[i].name.empty() ? "animation_" + std::to_string(i)
                                                            : model.animations[i].name);
  if (Status s = c.Validate(); !s.ok()) return InvalidInput(name + ": " + s.message());
  auto source = std::make_shared<CharacterSource>();
  source->gltf = std::move(model);
  source->has_gltf = true;
  c.source = std::move(source);
  return c;
}

Expected<Character> load(std::span<const uint8_t> bytes, const std::string& name, bool binary,
                         const std::string& base_dir, bool allow_files) {
  try {
    if (bytes.size() >= std::numeric_limits<unsigned int>::max())
      return InvalidInput(name + ": expected a glTF file under 4 GiB, found " +
                          std::to_string(bytes.size()) + " bytes");
    auto container = parse_container(bytes, name, binary);
    if (!container.ok()) return container.status();
    json doc = json::parse(container->json.begin(), container->json.end(), nullptr, false);
    if (doc.is_discarded() || !doc.is_object())
      return InvalidInput(name + ": JSON: expected a glTF JSON object, found malformed JSON");
    std::vector<uint8_t> rewritten;
    std::string rewritten_text;
    std::span<const uint8_t> to_load = bytes;
    if (uses_meshopt(doc)) {
      DecodeContext ctx{name, binary, *container, base_dir, allow_files, bytes.size()};
      RIGCAST_RETURN_IF_ERROR(decode_meshopt(doc, ctx));
      rewritten_text = doc.dump();
      if (binary) {
        rewritten = build_glb(rewritten_text, *container);
        to_load = rewritten;
      } else {
        to_load = std::span<const uint8_t>(reinterpret_cast<const uint8_t*>(rewritten_text.data()),
                                           rewritten_text.size());
      }
    }
    tinygltf::TinyGLTF loader;
    loader.SetImageLoader(&keep_image_as_is, nullptr);
    if (!allow_files)
      loader.SetFsCallbacks({&no_file_exists, &same_path, &no_read, &no_write, nullptr});
    tinygltf::Model model;
    std::string err, warn;
    const bool ok =
        binary ? loader.LoadBinaryFromMemory(&model, &err, &warn, to_load.data(),
                                             static_cast<unsigned int>(to_load.size()), base_dir)
               : loader.LoadASCIIFromString(&model, &err, &warn,
                                            reinterpret_cast<const char*>(to_load.data()),
                                            static_cast<unsigned int>(to_load.size()), base_dir);
    if (!ok)
      return InvalidInput(name + ": glTF: expected a loadable document, found: " +
                          one_line(err.empty() ? warn : err));
    return convert(std::move(model), name, binary);
  } catch (const std::bad_alloc&) {
    return Internal(name + ": out of memory while loading the glTF document");
  } catch (const std::exception& e) {
    return InvalidInput(name +
                        ": glTF: expected a well-formed document, found: " + one_line(e.what()));
  } catch (...) {
    return InvalidInput(name + ": glTF: expected a well-formed document, found an unknown error");
  }
}

}  // namespace

Expected<Character> load_gltf_character_from_memory(std::span<const uint8_t> bytes,
                                                    const std::string& name, bool binary) {
  return load(bytes, name, binary, "", false);
}

Expected<Character> load_gltf_character(const std::string& path) {
  auto src = open_file_source(path);
  if (!src.ok()) return src.status();
  std::vector<uint8_t> bytes((*src)->size());
  RIGCAST_RETURN_IF_ERROR((*src)->read(0, bytes.size(), bytes.data()));
  const bool binary = bytes.size() >= 4 && le32(bytes.data()) == kGlbMagic;
  std::string dir = std::filesystem::path(path).parent_path().string();
  if (dir.empty()) dir = ".";
  auto c = load(bytes, path, binary, dir, true);
  return c;
}

}  // namespace rigcast
