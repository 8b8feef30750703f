#include "rigcast/rig/gltf_meshopt.h"

#include <meshoptimizer.h>

#include <algorithm>
#include <filesystem>
#include <limits>
#include <map>
#include <set>
#include <string_view>
#include <vector>

#include "rigcast/core/byte_source.h"

namespace rigcast::gltf_detail {
namespace {

using nlohmann::json;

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

// The bufferViews that vertex attributes (and morph targets) read: glTF allows byteStride only
// on those, and gltfpack also compresses other data (inverse bind matrices, animation samplers)
// in ATTRIBUTES mode.
std::set<uint64_t> vertex_attribute_views(const json& doc) {
  std::set<uint64_t> vertex_views;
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
  return vertex_views;
}

// Fallback buffers (the ones compressed views decode into), zero-filled to their byteLength;
// refused when they add up to more than `max_decoded` bytes.
Status allocate_fallback_buffers(const json& buffers, const DecodeContext& ctx,
                                 uint64_t max_decoded,
                                 std::map<uint64_t, std::vector<uint8_t>>& decoded) {
  uint64_t decoded_total = 0;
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
  return Status::Ok();
}

}  // namespace

bool uses_meshopt(const json& doc) {
  for (const char* list : {"extensionsUsed", "extensionsRequired"}) {
    auto it = doc.find(list);
    if (it == doc.end() || !it->is_array()) continue;
    for (const json& v : *it)
      if (v.is_string() && v.get_ref<const std::string&>() == kMeshopt) return true;
  }
  return false;
}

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
  std::map<uint64_t, std::vector<uint8_t>> decoded;  // fallback buffer -> its bytes
  std::map<uint64_t, std::vector<uint8_t>> uri_cache;
  RIGCAST_RETURN_IF_ERROR(allocate_fallback_buffers(buffers, ctx, max_decoded, decoded));
  const std::set<uint64_t> vertex_views = vertex_attribute_views(doc);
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

}  // namespace rigcast::gltf_detail
