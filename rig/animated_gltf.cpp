#include "rigcast/rig/animated_gltf.h"

#include <cmath>
#include <cstring>
#include <filesystem>
#include <map>
#include <nlohmann/json.hpp>
#include <sstream>

#include "rigcast/core/atomic_file.h"
#include "rigcast/rig/character_source.h"

namespace rigcast {
namespace {

// Appends typed data to buffer 0 of a model, one bufferView per accessor, 4-byte aligned.
class BufferWriter {
 public:
  explicit BufferWriter(tinygltf::Model& m) : m_(m) {
    if (m_.buffers.empty()) m_.buffers.emplace_back();
  }
  int view(const void* bytes, size_t n, int target = 0, int stride = 0) {
    auto& data = m_.buffers[0].data;
    data.resize((data.size() + 3) & ~size_t{3}, 0);
    tinygltf::BufferView v;
    v.buffer = 0;
    v.byteOffset = data.size();
    v.byteLength = n;
    v.target = target;
    v.byteStride = static_cast<size_t>(stride);
    const auto* p = static_cast<const unsigned char*>(bytes);
    data.insert(data.end(), p, p + n);
    m_.bufferViews.push_back(v);
    return static_cast<int>(m_.bufferViews.size()) - 1;
  }
  // A float accessor of `count` elements of `components` values each (column-major input).
  int floats(const float* values, size_t count, int type, int components, bool minmax,
             int target = 0) {
    tinygltf::Accessor a;
    a.bufferView = view(values, count * components * sizeof(float), target);
    a.componentType = TINYGLTF_COMPONENT_TYPE_FLOAT;
    a.count = count;
    a.type = type;
    if (minmax && count) {
      a.minValues.assign(components, std::numeric_limits<double>::infinity());
      a.maxValues.assign(components, -std::numeric_limits<double>::infinity());
      for (size_t i = 0; i < count; ++i)
        for (int c = 0; c < components; ++c) {
          const double v = values[i * components + c];
          a.minValues[c] = std::min(a.minValues[c], v);
          a.maxValues[c] = std::max(a.maxValues[c], v);
        }
    }
    m_.accessors.push_back(a);
    return static_cast<int>(m_.accessors.size()) - 1;
  }
  int integers(const void* values, size_t count, int component_type, int type, int components,
               int target = 0) {
    const size_t width = component_type == TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT ? 4 : 2;
    tinygltf::Accessor a;
    a.bufferView = view(values, count * components * width, target);
    a.componentType = component_type;
    a.count = count;
    a.type = type;
    m_.accessors.push_back(a);
    return static_cast<int>(m_.accessors.size()) - 1;
  }

 private:
  tinygltf::Model& m_;
};

// All buffers become one (buffer 0): a GLB holds a single binary chunk, and a .gltf then needs a
// single .bin beside it.
void merge_buffers(tinygltf::Model& m) {
  if (m.buffers.size() <= 1) {
    if (m.buffers.size() == 1) m.buffers[0].uri.clear();
    return;
  }
  std::vector<size_t> base(m.buffers.size());
  std::vector<unsigned char> all;
  for (size_t b = 0; b < m.buffers.size(); ++b) {
    all.resize((all.size() + 15) & ~size_t{15}, 0);
    base[b] = all.size();
    all.insert(all.end(), m.buffers[b].data.begin(), m.buffers[b].data.end());
  }
  for (auto& v : m.bufferViews) {
    if (v.buffer < 0 || v.buffer >= static_cast<int>(base.size())) continue;
    v.byteOffset += base[v.buffer];
    v.buffer = 0;
  }
  tinygltf::Buffer one = m.buffers[0];
  one.uri.clear();
  one.data = std::move(all);
  m.buffers.assign(1, std::move(one));
}

std::vector<float> to_floats(const Eigen::MatrixXd& m) {  // column-major = frame after frame
  std::vector<float> out(static_cast<size_t>(m.size()));
  for (Eigen::Index i = 0; i < m.size(); ++i) out[i] = static_cast<float>(m.data()[i]);
  return out;
}

Eigen::Matrix3Xd vertex_normals(const CharacterMesh& mesh) {
  Eigen::Matrix3Xd n = Eigen::Matrix3Xd::Zero(3, mesh.neutral.cols());
  for (Eigen::Index f = 0; f < mesh.triangles.cols(); ++f) {
    const int a = mesh.triangles(0, f), b = mesh.triangles(1, f), c = mesh.triangles(2, f);
    const Eigen::Vector3d fn = (mesh.neutral.col(b) - mesh.neutral.col(a))
                                   .cross(mesh.neutral.col(c) - mesh.neutral.col(a));
    n.col(a) += fn, n.col(b) += fn, n.col(c) += fn;
  }
  for (Eigen::Index v = 0; v < n.cols(); ++v) {
    const double len = n.col(v).norm();
    n.col(v) = len > 0 ? Eigen::Vector3d(n.col(v) / len) : Eigen::Vector3d::UnitZ();
  }
  return n;
}

// A glTF document for a character that did not come from glTF (FBX, DAE, OBJ folder).
Expected<tinygltf::Model> model_from_character(const Character& c) {
  tinygltf::Model m;
  m.asset.version = "2.0";
  m.asset.generator = "rigcast";
  BufferWriter bw(m);
  // Skinned meshes are instanced by extra root nodes without a transform: glTF ignores a skinned
  // node's own transform, and validators warn when it has one.
  std::vector<int> skinned_instance_nodes;
  for (size_t i = 0; i < c.nodes.size(); ++i) {
    const CharacterNode& cn = c.nodes[i];
    tinygltf::Node n;
    n.name = cn.name;
    n.children = cn.children;
    if (!cn.translation.isZero(0))
      n.translation = {cn.translation.x(), cn.translation.y(), cn.translation.z()};
    if (!cn.rotation.coeffs().isApprox(Eigen::Quaterniond::Identity().coeffs(), 0))
      n.rotation = {cn.rotation.x(), cn.rotation.y(), cn.rotation.z(), cn.rotation.w()};
    if (!cn.scale.isOnes(0)) n.scale = {cn.scale.x(), cn.scale.y(), cn.scale.z()};
    const bool skinned = cn.mesh >= 0 && cn.skin >= 0;
    if (cn.mesh >= 0 && !skinned) n.mesh = cn.mesh;
    m.nodes.push_back(n);
    if (skinned) skinned_instance_nodes.push_back(static_cast<int>(i));
  }
  for (const CharacterMesh& cm : c.meshes) {
    tinygltf::Mesh mesh;
    mesh.name = cm.name;
    tinygltf::Primitive prim;
    prim.mode = TINYGLTF_MODE_TRIANGLES;
    const size_t nv = static_cast<size_t>(cm.neutral.cols());
    const std::vector<float> pos = to_floats(cm.neutral);
    prim.attributes["POSITION"] =
        bw.floats(pos.data(), nv, TINYGLTF_TYPE_VEC3, 3, true, TINYGLTF_TARGET_ARRAY_BUFFER);
    const std::vector<float> nrm = to_floats(vertex_normals(cm));
    prim.attributes["NORMAL"] =
        bw.floats(nrm.data(), nv, TINYGLTF_TYPE_VEC3, 3, false, TINYGLTF_TARGET_ARRAY_BUFFER);
    if (cm.joints.cols() == static_cast<Eigen::Index>(nv) && nv) {
      std::vector<uint16_t> j(4 * nv);
      std::vector<float> w(4 * nv);
      for (size_t v = 0; v < nv; ++v) {
        double sum = 0;
        for (int k = 0; k < 4; ++k) sum += std::max(0.0, cm.weights(k, v));
        for (int k = 0; k < 4; ++k) {
          const double wk = sum > 0 ? std::max(0.0, cm.weights(k, v)) / sum : (k == 0 ? 1.0 : 0.0);
          w[4 * v + k] = static_cast<float>(wk);
          j[4 * v + k] = wk > 0 ? static_cast<uint16_t>(cm.joints(k, v)) : 0;
        }
      }
      prim.attributes["JOINTS_0"] =
          bw.integers(j.data(), nv, TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT, TINYGLTF_TYPE_VEC4, 4,
                      TINYGLTF_TARGET_ARRAY_BUFFER);
      prim.attributes["WEIGHTS_0"] =
          bw.floats(w.data(), nv, TINYGLTF_TYPE_VEC4, 4, false, TINYGLTF_TARGET_ARRAY_BUFFER);
    }
    std::vector<uint32_t> idx(static_cast<size_t>(cm.triangles.size()));
    for (Eigen::Index i = 0; i < cm.triangles.size(); ++i)
      idx[i] = static_cast<uint32_t>(cm.triangles.data()[i]);
    if (!idx.empty())
      prim.indices = bw.integers(idx.data(), idx.size(), TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT,
                                 TINYGLTF_TYPE_SCALAR, 1, TINYGLTF_TARGET_ELEMENT_ARRAY_BUFFER);
    tinygltf::Value::Array names;
    for (const MorphTarget& t : cm.targets) {
      const std::vector<float> d = to_floats(t.deltas);
      std::map<std::string, int> target;
      target["POSITION"] =
          bw.floats(d.data(), nv, TINYGLTF_TYPE_VEC3, 3, true, TINYGLTF_TARGET_ARRAY_BUFFER);
      prim.targets.push_back(target);
      names.emplace_back(t.name);
      mesh.weights.push_back(0.0);
    }
    mesh.primitives.push_back(prim);
    if (!names.empty()) {
      tinygltf::Value::Object extras;
      extras["targetNames"] = tinygltf::Value(names);
      mesh.extras = tinygltf::Value(extras);
    }
    m.meshes.push_back(mesh);
  }
  for (const CharacterSkin& cs : c.skins) {
    tinygltf::Skin s;
    s.name = cs.name;
    s.joints = cs.joints;
    s.skeleton = cs.skeleton;
    std::vector<float> ibm(16 * cs.joints.size());
    for (size_t j = 0; j < cs.joints.size(); ++j) {
      const Eigen::Matrix4d ib =
          j < cs.inverse_bind.size() ? cs.inverse_bind[j] : Eigen::Matrix4d::Identity();
      for (int k = 0; k < 16; ++k) ibm[16 * j + k] = static_cast<float>(ib.data()[k]);
    }
    s.inverseBindMatrices = bw.floats(ibm.data(), cs.joints.size(), TINYGLTF_TYPE_MAT4, 16, false);
    m.skins.push_back(s);
  }
  tinygltf::Scene scene;
  for (size_t i = 0; i < c.nodes.size(); ++i)
    if (c.nodes[i].parent < 0) scene.nodes.push_back(static_cast<int>(i));
  for (int ni : skinned_instance_nodes) {
    tinygltf::Node inst;
    inst.name = c.nodes[ni].name + " (skinned mesh)";
    inst.mesh = c.nodes[ni].mesh;
    inst.skin = c.nodes[ni].skin;
    m.nodes.push_back(inst);
    scene.nodes.push_back(static_cast<int>(m.nodes.size()) - 1);
  }
  m.scenes.push_back(scene);
  m.defaultScene = 0;
  return m;
}

// glTF node a character node's channels go to. For converted characters a skinned mesh's
// weights live on its instance node, appended after the character's nodes.
int target_node(const tinygltf::Model& m, const Character& c, int node, bool converted) {
  if (!converted || node < 0 || node >= static_cast<int>(c.nodes.size())) return node;
  const CharacterNode& cn = c.nodes[node];
  if (cn.mesh < 0 || cn.skin < 0) return node;
  for (size_t i = c.nodes.size(); i < m.nodes.size(); ++i)
    if (m.nodes[i].mesh == cn.mesh && m.nodes[i].skin == cn.skin) return static_cast<int>(i);
  return node;
}

// An ostream straight into a FILE*: tinygltf writes the GLB into the temporary file without an
// in-memory copy of the whole document.
class FileStreamBuf final : public std::streambuf {
 public:
  explicit FileStreamBuf(std::FILE* f) : f_(f) {}

 protected:
  std::streamsize xsputn(const char* s, std::streamsize n) override {
    return static_cast<std::streamsize>(std::fwrite(s, 1, static_cast<size_t>(n), f_));
  }
  int_type overflow(int_type c) override {
    if (traits_type::eq_int_type(c, traits_type::eof())) return traits_type::not_eof(c);
    return std::fputc(c, f_) == EOF ? traits_type::eof() : c;
  }

 private:
  std::FILE* f_;
};

bool keep_image(const std::string*, const std::string*, const tinygltf::Image*, bool, std::string*,
                void*) {
  return false;  // never re-encode: images keep their bytes (bufferView) or their uri
}

}  // namespace

Status AnimationClip::Validate() const {
  if (name.empty()) return InvalidInput("clip: expected a name");
  if (!(rate_hz > 0) || !std::isfinite(rate_hz))
    return InvalidInput("clip '" + name + "': rate_hz: expected > 0");
  if (frames < 1) return InvalidInput("clip '" + name + "': frames: expected >= 1");
  for (const auto& w : weights)
    if (w.node < 0 || w.values.cols() != frames || !w.values.allFinite())
      return InvalidInput("clip '" + name + "': weights of node " + std::to_string(w.node) +
                          ": expected " + std::to_string(frames) + " finite columns");
  for (const auto& r : rotations) {
    if (r.node < 0 || r.values.cols() != frames || !r.values.allFinite())
      return InvalidInput("clip '" + name + "': rotation of node " + std::to_string(r.node) +
                          ": expected " + std::to_string(frames) + " finite columns");
    for (Eigen::Index t = 0; t < r.values.cols(); ++t)
      if (std::abs(r.values.col(t).norm() - 1) > 1e-6)
        return InvalidInput("clip '" + name + "': rotation of node " + std::to_string(r.node) +
                            " frame " + std::to_string(t) + ": expected a unit quaternion");
  }
  for (const auto& tr : translations)
    if (tr.node < 0 || tr.values.cols() != frames || !tr.values.allFinite())
      return InvalidInput("clip '" + name + "': translation of node " + std::to_string(tr.node) +
                          ": expected " + std::to_string(frames) + " finite columns");
  auto keys_ok = [&](const std::vector<int>& k) {
    if (k.empty()) return true;
    if (k.front() != 0 || k.back() != frames - 1) return false;
    for (size_t i = 1; i < k.size(); ++i)
      if (k[i] <= k[i - 1]) return false;
    return true;
  };
  bool keys = true;
  for (const auto& w : weights) keys = keys && keys_ok(w.keys);
  for (const auto& r : rotations) keys = keys && keys_ok(r.keys);
  for (const auto& tr : translations) keys = keys && keys_ok(tr.keys);
  if (!keys)
    return InvalidInput("clip '" + name + "': keys: expected frames rising from 0 to " +
                        std::to_string(frames - 1));
  return Status::Ok();
}

Status write_animated_gltf(const Character& c, const std::vector<AnimationClip>& clips,
                           const std::string& path) {
  const std::filesystem::path out(path);
  const std::string ext = out.extension().string();
  const bool binary = ext == ".glb" || ext == ".GLB";
  if (!binary && ext != ".gltf" && ext != ".GLTF")
    return InvalidInput(path + ": extension: expected .glb or .gltf");
  const bool converted = !(c.source && c.source->has_gltf);
  tinygltf::Model m;
  if (!converted) {
    m = c.source->gltf;
  } else {
    auto built = model_from_character(c);
    if (!built.ok()) return built.status();
    m = std::move(*built);
  }
  merge_buffers(m);
  BufferWriter bw(m);
  for (const AnimationClip& clip : clips) {
    if (Status s = clip.Validate(); !s.ok()) return InvalidInput(path + ": " + s.message());
    tinygltf::Animation anim;
    anim.name = clip.name;
    // One time accessor per distinct key set (every frame, or what keyframe reduction kept).
    std::map<std::vector<int>, int> inputs;
    auto input_of = [&](const std::vector<int>& keys) {
      auto it = inputs.find(keys);
      if (it != inputs.end()) return it->second;
      std::vector<float> times;
      if (keys.empty())
        for (int t = 0; t < clip.frames; ++t) times.push_back(static_cast<float>(t / clip.rate_hz));
      else
        for (int t : keys) times.push_back(static_cast<float>(t / clip.rate_hz));
      const int input = bw.floats(times.data(), times.size(), TINYGLTF_TYPE_SCALAR, 1, true);
      inputs.emplace(keys, input);
      return input;
    };
    auto add = [&](int node, const std::string& path_name, const Eigen::MatrixXd& all, int type,
                   int components, const std::vector<int>& keys) -> Status {
      const int gnode = target_node(m, c, node, converted);
      if (gnode < 0 || gnode >= static_cast<int>(m.nodes.size()))
        return InvalidInput(path + ": clip '" + clip.name + "': node " + std::to_string(node) +
                            ": expected an index below " + std::to_string(m.nodes.size()));
      Eigen::MatrixXd kept;
      if (!keys.empty()) {
        kept.resize(all.rows(), static_cast<Eigen::Index>(keys.size()));
        for (size_t i = 0; i < keys.size(); ++i)
          kept.col(static_cast<Eigen::Index>(i)) = all.col(keys[i]);
      }
      const std::vector<float> v = to_floats(keys.empty() ? all : kept);
      tinygltf::AnimationSampler s;
      s.input = input_of(keys);
      s.output = bw.floats(v.data(), v.size() / components, type, components, false);
      s.interpolation = "LINEAR";
      anim.samplers.push_back(s);
      tinygltf::AnimationChannel ch;
      ch.sampler = static_cast<int>(anim.samplers.size()) - 1;
      ch.target_node = gnode;
      ch.target_path = path_name;
      anim.channels.push_back(ch);
      return Status::Ok();
    };
    for (const auto& w : clip.weights) {
      const int gnode = target_node(m, c, w.node, converted);
      if (gnode >= 0 && gnode < static_cast<int>(m.nodes.size())) {
        const int mesh = m.nodes[gnode].mesh;
        const size_t k = mesh >= 0 && !m.meshes[mesh].primitives.empty()
                             ? m.meshes[mesh].primitives[0].targets.size()
                             : 0;
        if (k != static_cast<size_t>(w.values.rows()))
          return InvalidInput(path + ": clip '" + clip.name + "': weights of node '" +
                              m.nodes[gnode].name + "': expected " + std::to_string(k) +
                              " morph targets, found " + std::to_string(w.values.rows()));
      }
      RIGCAST_RETURN_IF_ERROR(add(w.node, "weights", w.values, TINYGLTF_TYPE_SCALAR, 1, w.keys));
    }
    for (const auto& r : clip.rotations)
      RIGCAST_RETURN_IF_ERROR(add(r.node, "rotation", r.values, TINYGLTF_TYPE_VEC4, 4, r.keys));
    for (const auto& tr : clip.translations)
      RIGCAST_RETURN_IF_ERROR(
          add(tr.node, "translation", tr.values, TINYGLTF_TYPE_VEC3, 3, tr.keys));
    m.animations.push_back(std::move(anim));
  }
  m.buffers[0].uri.clear();
  std::vector<unsigned char> bin;
  if (!binary) bin.swap(m.buffers[0].data);  // goes to the .bin; the JSON is patched below
  tinygltf::TinyGLTF writer;
  writer.SetImageWriter(&keep_image, nullptr);
  if (binary) {
    return write_file_atomic(path, [&](std::FILE* f) -> Status {
      FileStreamBuf buf(f);
      std::ostream os(&buf);
      if (!writer.WriteGltfSceneToStream(&m, os, false, true) || !os.good())
        return IoError(path + ": writing the GLB failed");
      return Status::Ok();
    });
  }
  std::ostringstream os;
  if (!writer.WriteGltfSceneToStream(&m, os, true, false))
    return Internal(path + ": tinygltf could not serialise the document");
  // tinygltf's stream writer embeds buffers as data URIs; point buffer 0 at the .bin instead.
  nlohmann::json j = nlohmann::json::parse(os.str(), nullptr, false);
  if (j.is_discarded() || !j.contains("buffers"))
    return Internal(path + ": tinygltf wrote an unreadable document");
  const std::string bin_name = out.stem().string() + ".bin";
  j["buffers"][0] = {{"byteLength", bin.size()}, {"uri", bin_name}};
  const std::string doc = j.dump(2, ' ', false, nlohmann::json::error_handler_t::replace) + "\n";
  const std::string bin_path = (out.parent_path() / bin_name).string();
  RIGCAST_RETURN_IF_ERROR(write_file_atomic(bin_path, [&](std::FILE* f) -> Status {
    return std::fwrite(bin.data(), 1, bin.size(), f) == bin.size()
               ? Status::Ok()
               : IoError(bin_path + ": write failed");
  }));
  return write_file_atomic(path, [&](std::FILE* f) -> Status {
    return std::fwrite(doc.data(), 1, doc.size(), f) == doc.size()
               ? Status::Ok()
               : IoError(path + ": write failed");
  });
}

}  // namespace rigcast
