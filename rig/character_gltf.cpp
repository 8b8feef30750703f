#include "rigcast/rig/character_gltf.h"

#include <meshoptimizer.h>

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

static_assert(std::endian::native == std::endian::little, "glTF buffers are little-endian");

namespace rigcast {
namespace {

using nlohmann::json;

constexpr uint32_t kGlbMagic = 0x46546C67;  // "glTF"
constexpr uint32_t kChunkJson = 0x4E4F534A;
constexpr uint32_t kChunkBin = 0x004E4942;
constexpr const char* kMeshopt = "EXT_meshopt_compression";

uint32_t le32(const uint8_t* p) {
  uint32_t v;
  std::memcpy(&v, p, 4);
  return v;
}

struct Container {
  std::string_view json;
  std::span<const uint8_t> bin;
  bool has_bin = false;
};

Expected<Container> parse_container(std::span<const uint8_t> bytes, const std::string& name,
                                    bool binary) {
  Container c;
  if (!binary) {
    c.json = std::string_view(reinterpret_cast<const char*>(bytes.data()), bytes.size());
    return c;
  }
  if (bytes.size() < 20)
    return InvalidInput(name + ": offset 0: expected a GLB header of 20 bytes, found " +
                        std::to_string(bytes.size()) + " bytes");
  if (le32(bytes.data()) != kGlbMagic)
    return InvalidInput(name + ": offset 0: expected GLB magic 'glTF', found another signature");
  if (le32(bytes.data() + 4) != 2)
    return InvalidInput(name + ": offset 4: expected GLB version 2, found " +
                        std::to_string(le32(bytes.data() + 4)));
  const uint64_t length = le32(bytes.data() + 8);
  if (length > bytes.size() || length < 20)
    return InvalidInput(name + ": offset 8: expected a GLB length of at most " +
                        std::to_string(bytes.size()) + " bytes (the file), found " +
                        std::to_string(length));
  const uint64_t json_len = le32(bytes.data() + 12);
  if (le32(bytes.data() + 16) != kChunkJson)
    return InvalidInput(name + ": offset 16: expected the JSON chunk first, found chunk type " +
                        std::to_string(le32(bytes.data() + 16)));
  if (json_len > length - 20)
    return InvalidInput(name + ": offset 12: expected a JSON chunk of at most " +
                        std::to_string(length - 20) + " bytes, found " + std::to_string(json_len));
  c.json = std::string_view(reinterpret_cast<const char*>(bytes.data() + 20), json_len);
  uint64_t off = 20 + json_len;
  off = (off + 3) & ~uint64_t{3};
  if (off + 8 <= length) {
    const uint64_t bin_len = le32(bytes.data() + off);
    const uint32_t type = le32(bytes.data() + off + 4);
    if (type == kChunkBin) {
      if (bin_len > length - off - 8)
        return InvalidInput(
            name + ": offset " + std::to_string(off) + ": expected a BIN chunk of at most " +
            std::to_string(length - off - 8) + " bytes, found " + std::to_string(bin_len));
      c.bin = bytes.subspan(off + 8, bin_len);
      c.has_bin = true;
    }
  }
  return c;
}

// ---- small JSON helpers that never throw ------------------------------------------------------

bool get_count(const json& o, const char* key, uint64_t* out) {
  auto it = o.find(key);
  if (it == o.end() || !it->is_number_integer()) return false;
  if (it->is_number_unsigned()) {
    *out = it->get<uint64_t>();
    return true;
  }
  const int64_t v = it->get<int64_t>();
  if (v < 0) return false;
  *out = static_cast<uint64_t>(v);
  return true;
}

std::string json_found(const json& o, const char* key) {
  auto it = o.find(key);
  if (it == o.end()) return "nothing";
  std::string s = it->dump();
  if (s.size() > 40) s = s.substr(0, 40) + "...";
  return s;
}

// ---- base64 ------------------------------------------------------------------------------------

std::string base64_encode(std::span<const uint8_t> in) {
  static const char* kAlphabet = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  out.reserve((in.size() + 2) / 3 * 4);
  size_t i = 0;
  for (; i + 3 <= in.size(); i += 3) {
    const uint32_t v = (uint32_t{in[i]} << 16) | (uint32_t{in[i + 1]} << 8) | in[i + 2];
    out += kAlphabet[v >> 18];
    out += kAlphabet[(v >> 12) & 63];
    out += kAlphabet[(v >> 6) & 63];
    out += kAlphabet[v & 63];
  }
  if (i < in.size()) {
    uint32_t v = uint32_t{in[i]} << 16;
    if (i + 1 < in.size()) v |= uint32_t{in[i + 1]} << 8;
    out += kAlphabet[v >> 18];
    out += kAlphabet[(v >> 12) & 63];
    out += i + 1 < in.size() ? kAlphabet[(v >> 6) & 63] : '=';
    out += '=';
  }
  return out;
}

bool base64_decode(std::string_view in, std::vector<uint8_t>* out) {
  out->clear();
  out->reserve(in.size() / 4 * 3);
  uint32_t acc = 0;
  int bits = 0;
  for (char ch : in) {
    int v;
    if (ch >= 'A' && ch <= 'Z')
      v = ch - 'A';
    else if (ch >= 'a' && ch <= 'z')
      v = ch - 'a' + 26;
    else if (ch >= '0' && ch <= '9')
      v = ch - '0' + 52;
    else if (ch == '+' || ch == '-')
      v = 62;
    else if (ch == '/' || ch == '_')
      v = 63;
    else if (ch == '=')
      break;
    else
      return false;
    acc = (acc << 6) | static_cast<uint32_t>(v);
    bits += 6;
    if (bits >= 8) {
      bits -= 8;
      out->push_back(static_cast<uint8_t>((acc >> bits) & 0xFF));
    }
  }
  return true;
}

// ---- EXT_meshopt_compression -------------------------------------------------------------------

struct DecodeContext {
  std::string name;
  bool binary = false;
  Container container;
  std::string base_dir;  // empty: external files are refused
  bool allow_files = false;
  uint64_t input_size = 0;
};

// The bytes of buffer `index` as the file stores them (GLB BIN chunk, data URI or file).
Status source_buffer_bytes(const json& buffers, uint64_t index, const DecodeContext& ctx,
                           std::map<uint64_t, std::vector<uint8_t>>* cache,
                           std::span<const uint8_t>* out) {
  const std::string where = ctx.name + ": buffers[" + std::to_string(index) + "]";
  const json& b = buffers[index];
  uint64_t byte_length = 0;
  if (!b.is_object() || !get_count(b, "byteLength", &byte_length))
    return InvalidInput(where + ": expected an object with byteLength, found " + b.dump());
  auto uri = b.find("uri");
  if (uri == b.end()) {
    if (!(ctx.binary && index == 0 && ctx.container.has_bin))
      return InvalidInput(where + ": expected a uri or the GLB BIN chunk, found neither");
    if (byte_length > ctx.container.bin.size())
      return InvalidInput(where + ": expected byteLength <= the BIN chunk's " +
                          std::to_string(ctx.container.bin.size()) + " bytes, found " +
                          std::to_string(byte_length));
    *out = ctx.container.bin.first(byte_length);
    return Status::Ok();
  }
  if (!uri->is_string())
    return InvalidInput(where + ": uri: expected a string, found " + uri->dump());
  auto cached = cache->find(index);
  if (cached == cache->end()) {
    const std::string& s = uri->get_ref<const std::string&>();
    std::vector<uint8_t> data;
    if (s.rfind("data:", 0) == 0) {
      const size_t comma = s.find(";base64,");
      if (comma == std::string::npos ||
          !base64_decode(std::string_view(s).substr(comma + 8), &data))
        return InvalidInput(where + ": uri: expected a base64 data URI, found a malformed one");
    } else {
      if (!ctx.allow_files)
        return InvalidInput(where + ": uri: expected an embedded buffer, found the external '" + s +
                            "'");
      auto src = open_file_source((std::filesystem::path(ctx.base_dir) / s).string());
      if (!src.ok()) return src.status();
      data.resize((*src)->size());
      RIGCAST_RETURN_IF_ERROR((*src)->read(0, data.size(), data.data()));
    }
    cached = cache->emplace(index, std::move(data)).first;
  }
  if (byte_length > cached->second.size())
    return InvalidInput(where + ": expected byteLength <= the " +
                        std::to_string(cached->second.size()) + " bytes of its uri, found " +
                        std::to_string(byte_length));
  *out = std::span<const uint8_t>(cached->second).first(byte_length);
  return Status::Ok();
}

bool is_fallback(const json& buffer) {
  if (!buffer.is_object()) return false;
  auto ext = buffer.find("extensions");
  if (ext == buffer.end() || !ext->is_object()) return false;
  auto m = ext->find(kMeshopt);
  if (m == ext->end() || !m->is_object()) return false;
  auto f = m->find("fallback");
  return f != m->end() && f->is_boolean() && f->get<bool>();
}

void erase_extension(json& o, const char* ext_name) {
  auto ext = o.find("extensions");
  if (ext == o.end() || !ext->is_object()) return;
  ext->erase(ext_name);
  if (ext->empty()) o.erase("extensions");
}

void erase_from_list(json& doc, const char* list, const char* value) {
  auto it = doc.find(list);
  if (it == doc.end() || !it->is_array()) return;
  json kept = json::array();
  for (const json& v : *it)
    if (!(v.is_string() && v.get_ref<const std::string&>() == value)) kept.push_back(v);
  if (kept.empty())
    doc.erase(list);
  else
    *it = std::move(kept);
}

bool uses_meshopt(const json& doc) {
  for (const char* list : {"extensionsUsed", "extensionsRequired"}) {
    auto it = doc.find(list);
    if (it == doc.end() || !it->is_array()) continue;
    for (const json& v : *it)
      if (v.is_string() && v.get_ref<const std::string&>() == kMeshopt) return true;
  }
  return false;
}

// Decodes every compressed bufferView into its (fallback) buffer, which then gets a data URI,
// and removes the extension from the document.
Status decode_meshopt(json& doc, const DecodeContext& ctx) {
  json empty = json::array();
  auto bviews_it = doc.find("bufferViews");
  auto buffers_it = doc.find("buffers");
  json& views = bviews_it != doc.end() ? *bviews_it : empty;
  json& buffers = buffers_it != doc.end() ? *buffers_it : empty;
  if (!views.is_array() || !buffers.is_array())
    return InvalidInput(ctx.name + ": bufferViews / buffers: expected arrays, found other JSON");
  // Meshopt's codecs compress at most ~64:1; allow 80:1 over the whole input.
  const uint64_t max_decoded = 80 * ctx.input_size + (1u << 20);
  uint64_t decoded_total = 0;
  std::map<uint64_t, std::vector<uint8_t>> decoded;  // fallback buffer -> its bytes
  std::map<uint64_t, std::vector<uint8_t>> uri_cache;
  for (size_t i = 0; i < buffers.size(); ++i) {
    if (!is_fallback(buffers[i])) continue;
    uint64_t len = 0;
    if (!get_count(buffers[i], "byteLength", &len))
      return InvalidInput(ctx.name + ": buffers[" + std::to_string(i) +
                          "]: expected byteLength, found " + json_found(buffers[i], "byteLength"));
    decoded_total += len;
    if (decoded_total > max_decoded)
      return InvalidInput(ctx.name + ": buffers[" + std::to_string(i) +
                          "]: expected fallback buffers of at most " + std::to_string(max_decoded) +
                          " bytes in all, found " + std::to_string(decoded_total));
    decoded[i].assign(len, 0);
  }
  // glTF allows byteStride only on views of vertex attributes; gltfpack also compresses other
  // data (inverse bind matrices, animation samplers) in ATTRIBUTES mode.
  std::set<uint64_t> vertex_views;
  {
    auto accessors_it = doc.find("accessors");
    auto meshes_it = doc.find("meshes");
    auto view_of = [&](const json& acc_index) {
      if (accessors_it == doc.end() || !accessors_it->is_array() || !acc_index.is_number_unsigned())
        return;
      const uint64_t a = acc_index.get<uint64_t>();
      if (a >= accessors_it->size() || !(*accessors_it)[a].is_object()) return;
      uint64_t v = 0;
      if (get_count((*accessors_it)[a], "bufferView", &v)) vertex_views.insert(v);
    };
    if (meshes_it != doc.end() && meshes_it->is_array())
      for (const json& mesh : *meshes_it) {
        if (!mesh.is_object() || !mesh.contains("primitives") || !mesh["primitives"].is_array())
          continue;
        for (const json& prim : mesh["primitives"]) {
          if (!prim.is_object()) continue;
          if (prim.contains("attributes") && prim["attributes"].is_object())
            for (const auto& [name, acc] : prim["attributes"].items()) view_of(acc);
          if (prim.contains("targets") && prim["targets"].is_array())
            for (const json& t : prim["targets"])
              if (t.is_object())
                for (const auto& [name, acc] : t.items()) view_of(acc);
        }
      }
  }
  for (size_t i = 0; i < views.size(); ++i) {
    json& bv = views[i];
    if (!bv.is_object()) continue;
    auto exts = bv.find("extensions");
    if (exts == bv.end() || !exts->is_object() || !exts->contains(kMeshopt)) continue;
    const json& e = (*exts)[kMeshopt];
    const std::string where = ctx.name + ": bufferViews[" + std::to_string(i) + "]." + kMeshopt;
    uint64_t parent = 0, parent_offset = 0, parent_length = 0;
    if (!get_count(bv, "buffer", &parent) || parent >= buffers.size())
      return InvalidInput(where + ": expected the view's buffer < " +
                          std::to_string(buffers.size()) + ", found " + json_found(bv, "buffer"));
    if (bv.contains("byteOffset") && !get_count(bv, "byteOffset", &parent_offset))
      return InvalidInput(where + ": expected byteOffset >= 0, found " +
                          json_found(bv, "byteOffset"));
    if (!get_count(bv, "byteLength", &parent_length))
      return InvalidInput(where + ": expected byteLength, found " + json_found(bv, "byteLength"));
    auto target = decoded.find(parent);
    if (target == decoded.end()) {
      // The view's buffer holds the uncompressed bytes already: use them.
      erase_extension(bv, kMeshopt);
      continue;
    }
    if (!e.is_object()) return InvalidInput(where + ": expected an object, found " + e.dump());
    uint64_t src_buffer = 0, src_offset = 0, src_length = 0, stride = 0, count = 0;
    if (!get_count(e, "buffer", &src_buffer) || src_buffer >= buffers.size())
      return InvalidInput(where + ": buffer: expected an index < " +
                          std::to_string(buffers.size()) + ", found " + json_found(e, "buffer"));
    if (e.contains("byteOffset") && !get_count(e, "byteOffset", &src_offset))
      return InvalidInput(where + ": byteOffset: expected >= 0, found " +
                          json_found(e, "byteOffset"));
    if (!get_count(e, "byteLength", &src_length))
      return InvalidInput(where + ": byteLength: expected >= 0, found " +
                          json_found(e, "byteLength"));
    if (!get_count(e, "byteStride", &stride))
      return InvalidInput(where + ": byteStride: expected > 0, found " +
                          json_found(e, "byteStride"));
    if (!get_count(e, "count", &count) || count == 0)
      return InvalidInput(where + ": count: expected > 0, found " + json_found(e, "count"));
    auto mode_it = e.find("mode");
    const std::string mode =
        mode_it != e.end() && mode_it->is_string() ? mode_it->get<std::string>() : "";
    std::string filter = "NONE";
    if (auto f = e.find("filter"); f != e.end())
      filter = f->is_string() ? f->get<std::string>() : "?";
    if (mode == "ATTRIBUTES") {
      if (stride == 0 || stride > 256 || stride % 4 != 0)
        return InvalidInput(where +
                            ": byteStride: expected a multiple of 4 in [4, 256] for "
                            "ATTRIBUTES, found " +
                            std::to_string(stride));
    } else if (mode == "TRIANGLES" || mode == "INDICES") {
      if (stride != 2 && stride != 4)
        return InvalidInput(where + ": byteStride: expected 2 or 4 for " + mode + ", found " +
                            std::to_string(stride));
      if (mode == "TRIANGLES" && count % 3 != 0)
        return InvalidInput(where + ": count: expected a multiple of 3 for TRIANGLES, found " +
                            std::to_string(count));
      if (filter != "NONE")
        return InvalidInput(where + ": filter: expected NONE for " + mode + ", found " + filter);
    } else {
      return InvalidInput(where + ": mode: expected ATTRIBUTES, TRIANGLES or INDICES, found " +
                          json_found(e, "mode"));
    }
    if (filter == "OCTAHEDRAL" && stride != 4 && stride != 8)
      return InvalidInput(where + ": byteStride: expected 4 or 8 for OCTAHEDRAL, found " +
                          std::to_string(stride));
    if (filter == "QUATERNION" && stride != 8)
      return InvalidInput(where + ": byteStride: expected 8 for QUATERNION, found " +
                          std::to_string(stride));
    if (filter != "NONE" && filter != "OCTAHEDRAL" && filter != "QUATERNION" &&
        filter != "EXPONENTIAL")
      return InvalidInput(where +
                          ": filter: expected NONE, OCTAHEDRAL, QUATERNION or "
                          "EXPONENTIAL, found " +
                          json_found(e, "filter"));
    std::vector<uint8_t>& dst = target->second;
    if (count > parent_length / stride)
      return InvalidInput(where + ": expected count * byteStride <= the view's byteLength " +
                          std::to_string(parent_length) + ", found " + std::to_string(count) +
                          " * " + std::to_string(stride));
    if (parent_offset > dst.size() || parent_length > dst.size() - parent_offset)
      return InvalidInput(where + ": expected the view inside its buffer of " +
                          std::to_string(dst.size()) + " bytes, found bytes [" +
                          std::to_string(parent_offset) + ", " +
                          std::to_string(parent_offset + parent_length) + ")");
    std::span<const uint8_t> src;
    RIGCAST_RETURN_IF_ERROR(source_buffer_bytes(buffers, src_buffer, ctx, &uri_cache, &src));
    if (src_offset > src.size() || src_length > src.size() - src_offset)
      return InvalidInput(where + ": expected the compressed range inside buffer " +
                          std::to_string(src_buffer) + " of " + std::to_string(src.size()) +
                          " bytes, found bytes [" + std::to_string(src_offset) + ", " +
                          std::to_string(src_offset + src_length) + ")");
    const size_t n = static_cast<size_t>(count * stride);
    std::vector<uint32_t> tmp((n + 3) / 4);  // 4-byte aligned for the filters
    const unsigned char* in = src.data() + src_offset;
    int rc;
    if (mode == "ATTRIBUTES") {
      rc = meshopt_decodeVertexBuffer(tmp.data(), count, stride, in, src_length);
      if (rc == 0 && filter == "OCTAHEDRAL") meshopt_decodeFilterOct(tmp.data(), count, stride);
      if (rc == 0 && filter == "QUATERNION") meshopt_decodeFilterQuat(tmp.data(), count, stride);
      if (rc == 0 && filter == "EXPONENTIAL") meshopt_decodeFilterExp(tmp.data(), count, stride);
    } else if (mode == "TRIANGLES") {
      rc = meshopt_decodeIndexBuffer(tmp.data(), count, stride, in, src_length);
    } else {
      rc = meshopt_decodeIndexSequence(tmp.data(), count, stride, in, src_length);
    }
    if (rc != 0)
      return InvalidInput(where + ": expected a valid meshopt " + mode + " stream of " +
                          std::to_string(count) + " elements, found a corrupt one (error " +
                          std::to_string(rc) + ")");
    std::memcpy(dst.data() + parent_offset, tmp.data(), n);
    erase_extension(bv, kMeshopt);
    if (mode == "ATTRIBUTES" && vertex_views.count(i))
      bv["byteStride"] = stride;
    else
      bv.erase("byteStride");
  }
  for (auto& [index, bytes] : decoded) {
    json& b = buffers[index];
    erase_extension(b, kMeshopt);
    b["uri"] = "data:application/octet-stream;base64," + base64_encode(bytes);
    b["byteLength"] = bytes.size();
  }
  erase_from_list(doc, "extensionsUsed", kMeshopt);
  erase_from_list(doc, "extensionsRequired", kMeshopt);
  return Status::Ok();
}

std::vector<uint8_t> build_glb(const std::string& json_text, const Container& c) {
  std::vector<uint8_t> out;
  const uint32_t json_len = static_cast<uint32_t>((json_text.size() + 3) & ~size_t{3});
  const uint32_t bin_len = static_cast<uint32_t>((c.bin.size() + 3) & ~size_t{3});
  const uint32_t total = 12 + 8 + json_len + (c.has_bin ? 8 + bin_len : 0);
  out.reserve(total);
  auto put32 = [&](uint32_t v) {
    uint8_t b[4];
    std::memcpy(b, &v, 4);
    out.insert(out.end(), b, b + 4);
  };
  put32(kGlbMagic);
  put32(2);
  put32(total);
  put32(json_len);
  put32(kChunkJson);
  out.insert(out.end(), json_text.begin(), json_text.end());
  out.resize(20 + json_len, ' ');
  if (c.has_bin) {
    put32(bin_len);
    put32(kChunkBin);
    out.insert(out.end(), c.bin.begin(), c.bin.end());
    out.resize(total, 0);
  }
  return out;
}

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

// ---- accessors ----------------------------------------------------------------------------------

int component_size(int type) {
  switch (type) {
    case TINYGLTF_COMPONENT_TYPE_BYTE:
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE:
      return 1;
    case TINYGLTF_COMPONENT_TYPE_SHORT:
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT:
      return 2;
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT:
    case TINYGLTF_COMPONENT_TYPE_FLOAT:
      return 4;
    default:
      return 0;
  }
}

int component_count(int type) {
  switch (type) {
    case TINYGLTF_TYPE_SCALAR:
      return 1;
    case TINYGLTF_TYPE_VEC2:
      return 2;
    case TINYGLTF_TYPE_VEC3:
      return 3;
    case TINYGLTF_TYPE_VEC4:
      return 4;
    case TINYGLTF_TYPE_MAT4:
      return 16;
    default:
      return 0;
  }
}

const char* type_name(int type) {
  switch (type) {
    case TINYGLTF_TYPE_SCALAR:
      return "SCALAR";
    case TINYGLTF_TYPE_VEC2:
      return "VEC2";
    case TINYGLTF_TYPE_VEC3:
      return "VEC3";
    case TINYGLTF_TYPE_VEC4:
      return "VEC4";
    case TINYGLTF_TYPE_MAT2:
      return "MAT2";
    case TINYGLTF_TYPE_MAT3:
      return "MAT3";
    case TINYGLTF_TYPE_MAT4:
      return "MAT4";
    default:
      return "unknown";
  }
}

double read_component(const uint8_t* p, int type, bool normalized) {
  switch (type) {
    case TINYGLTF_COMPONENT_TYPE_BYTE: {
      const double v = static_cast<int8_t>(*p);
      return normalized ? std::max(v / 127.0, -1.0) : v;
    }
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE:
      return normalized ? *p / 255.0 : *p;
    case TINYGLTF_COMPONENT_TYPE_SHORT: {
      int16_t s;
      std::memcpy(&s, p, 2);
      return normalized ? std::max(s / 32767.0, -1.0) : s;
    }
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT: {
      uint16_t s;
      std::memcpy(&s, p, 2);
      return normalized ? s / 65535.0 : s;
    }
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT: {
      uint32_t s;
      std::memcpy(&s, p, 4);
      return normalized ? s / 4294967295.0 : s;
    }
    default: {
      float f;
      std::memcpy(&f, p, 4);
      return f;
    }
  }
}

class GltfReader {
 public:
  GltfReader(const tinygltf::Model& m, std::string name) : m_(m), name_(std::move(name)) {
    for (const auto& b : m_.buffers) total_bytes_ += b.data.size();
  }

  // Reads accessor `index` into `out` (components x count). `component_types` lists the
  // allowed component types; `expected_count` < 0 means any count.
  Status read(int index, int type, std::initializer_list<int> component_types,
              int64_t expected_count, const std::string& what, Eigen::MatrixXd* out) const {
    const std::string where = name_ + ": " + what + ": accessor " + std::to_string(index);
    if (index < 0 || index >= static_cast<int>(m_.accessors.size()))
      return InvalidInput(name_ + ": " + what + ": expected an accessor index < " +
                          std::to_string(m_.accessors.size()) + ", found " + std::to_string(index));
    const tinygltf::Accessor& a = m_.accessors[index];
    if (a.type != type)
      return InvalidInput(where + ": expected type " + type_name(type) + ", found " +
                          type_name(a.type));
    if (std::find(component_types.begin(), component_types.end(), a.componentType) ==
        component_types.end())
      return InvalidInput(where + ": expected another componentType, found " +
                          std::to_string(a.componentType));
    if (a.normalized && (a.componentType == TINYGLTF_COMPONENT_TYPE_FLOAT ||
                         a.componentType == TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT))
      return InvalidInput(where +
                          ": expected normalized only for 8/16-bit integers, found it "
                          "on componentType " +
                          std::to_string(a.componentType));
    if (expected_count >= 0 && a.count != static_cast<uint64_t>(expected_count))
      return InvalidInput(where + ": expected count " + std::to_string(expected_count) +
                          ", found " + std::to_string(a.count));
    const int ncomp = component_count(type);
    const uint64_t csize = component_size(a.componentType);
    const uint64_t elem = csize * ncomp;
    const uint64_t count = a.count;
    if (a.bufferView < 0 && count > total_bytes_ + 4096)
      return InvalidInput(where + ": expected a count the file's " + std::to_string(total_bytes_) +
                          " buffer bytes justify, found " + std::to_string(count) +
                          " without a bufferView");
    if (a.bufferView >= 0) {
      std::span<const uint8_t> view;
      uint64_t stride = 0;
      RIGCAST_RETURN_IF_ERROR(view_bytes(a.bufferView, where, &view, &stride));
      if (stride == 0) stride = elem;
      if (stride < elem)
        return InvalidInput(where + ": expected byteStride >= " + std::to_string(elem) +
                            ", found " + std::to_string(stride));
      if (count > 0 &&
          (a.byteOffset > view.size() || count - 1 > (view.size() - a.byteOffset) / stride ||
           (count - 1) * stride + elem > view.size() - a.byteOffset))
        return InvalidInput(where + ": expected " + std::to_string(count) + " elements of " +
                            std::to_string(elem) + " bytes, stride " + std::to_string(stride) +
                            " from offset " + std::to_string(a.byteOffset) + " inside bufferView " +
                            std::to_string(a.bufferView) + " of " + std::to_string(view.size()) +
                            " bytes, found them past its end");
      out->resize(ncomp, static_cast<Eigen::Index>(count));
      const uint8_t* base = view.data() + a.byteOffset;
      for (uint64_t i = 0; i < count; ++i)
        for (int c = 0; c < ncomp; ++c)
          (*out)(c, static_cast<Eigen::Index>(i)) =
              read_component(base + i * stride + c * csize, a.componentType, a.normalized);
    } else {
      out->setZero(ncomp, static_cast<Eigen::Index>(count));
    }
    if (a.sparse.isSparse) {
      const int n = a.sparse.count;
      if (n < 1 || static_cast<uint64_t>(n) > count)
        return InvalidInput(where + ": sparse.count: expected 1.." + std::to_string(count) +
                            ", found " + std::to_string(n));
      const int itype = a.sparse.indices.componentType;
      if (itype != TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE &&
          itype != TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT &&
          itype != TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT)
        return InvalidInput(where +
                            ": sparse.indices.componentType: expected an unsigned "
                            "integer type, found " +
                            std::to_string(itype));
      std::span<const uint8_t> iview, vview;
      uint64_t unused;
      RIGCAST_RETURN_IF_ERROR(
          view_bytes(a.sparse.indices.bufferView, where + " sparse.indices", &iview, &unused));
      RIGCAST_RETURN_IF_ERROR(
          view_bytes(a.sparse.values.bufferView, where + " sparse.values", &vview, &unused));
      const uint64_t isize = component_size(itype);
      const int64_t ioff = a.sparse.indices.byteOffset, voff = a.sparse.values.byteOffset;
      if (ioff < 0 || static_cast<uint64_t>(ioff) > iview.size() ||
          (iview.size() - ioff) / isize < static_cast<uint64_t>(n))
        return InvalidInput(where + ": sparse.indices: expected " + std::to_string(n) +
                            " indices inside bufferView " +
                            std::to_string(a.sparse.indices.bufferView) + " of " +
                            std::to_string(iview.size()) + " bytes, found them past its end");
      if (voff < 0 || static_cast<uint64_t>(voff) > vview.size() ||
          (vview.size() - voff) / elem < static_cast<uint64_t>(n))
        return InvalidInput(where + ": sparse.values: expected " + std::to_string(n) +
                            " values inside bufferView " +
                            std::to_string(a.sparse.values.bufferView) + " of " +
                            std::to_string(vview.size()) + " bytes, found them past its end");
      for (int k = 0; k < n; ++k) {
        const uint64_t idx =
            static_cast<uint64_t>(read_component(iview.data() + ioff + k * isize, itype, false));
        if (idx >= count)
          return InvalidInput(where + ": sparse.indices[" + std::to_string(k) + "]: expected < " +
                              std::to_string(count) + ", found " + std::to_string(idx));
        for (int c = 0; c < ncomp; ++c)
          (*out)(c, static_cast<Eigen::Index>(idx)) = read_component(
              vview.data() + voff + k * elem + c * csize, a.componentType, a.normalized);
      }
    }
    if (!out->allFinite()) return InvalidInput(where + ": expected finite values, found NaN/inf");
    return Status::Ok();
  }

  const std::string& name() const { return name_; }
  // The most elements any accessor may claim: what the buffers could hold, plus slack.
  uint64_t max_count() const { return total_bytes_ + 4096; }
  // Dense expansion (sparse targets, zero-initialised accessors) is allowed up to this many bytes.
  uint64_t max_expanded_bytes() const { return 64 * total_bytes_ + (64u << 20); }

 private:
  Status view_bytes(int index, const std::string& where, std::span<const uint8_t>* out,
                    uint64_t* stride) const {
    if (index < 0 || index >= static_cast<int>(m_.bufferViews.size()))
      return InvalidInput(where + ": expected a bufferView index < " +
                          std::to_string(m_.bufferViews.size()) + ", found " +
                          std::to_string(index));
    const tinygltf::BufferView& bv = m_.bufferViews[index];
    if (bv.buffer < 0 || bv.buffer >= static_cast<int>(m_.buffers.size()))
      return InvalidInput(where + ": bufferView " + std::to_string(index) +
                          ": expected a buffer index < " + std::to_string(m_.buffers.size()) +
                          ", found " + std::to_string(bv.buffer));
    const auto& data = m_.buffers[bv.buffer].data;
    if (bv.byteOffset > data.size() || bv.byteLength > data.size() - bv.byteOffset)
      return InvalidInput(where + ": bufferView " + std::to_string(index) +
                          ": expected bytes inside buffer " + std::to_string(bv.buffer) + " of " +
                          std::to_string(data.size()) + " bytes, found [" +
                          std::to_string(bv.byteOffset) + ", " +
                          std::to_string(bv.byteOffset + bv.byteLength) + ")");
    *out = std::span<const uint8_t>(data).subspan(bv.byteOffset, bv.byteLength);
    *stride = bv.byteStride;
    return Status::Ok();
  }

  const tinygltf::Model& m_;
  std::string name_;
  uint64_t total_bytes_ = 0;
};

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
    // Triangles.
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
        return InvalidInput(r.name() + ": " + pwhere +
                            ": expected a multiple of 3 indices, found " + std::to_string(ni));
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
