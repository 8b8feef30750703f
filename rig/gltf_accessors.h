// glTF accessors read through their bufferViews with every count, offset and stride checked
// (GltfReader), for the converter in character_gltf.cpp. Internal to rig/.
#pragma once

#include <tiny_gltf.h>

#include <Eigen/Core>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <initializer_list>
#include <limits>
#include <string>
#include <utility>
#include <vector>

#include "rigcast/core/status.h"

namespace rigcast::gltf_detail {

inline int component_size(int type) {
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

inline int component_count(int type) {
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

inline const char* type_name(int type) {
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

inline double read_component(const uint8_t* p, int type, bool normalized) {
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

}  // namespace rigcast::gltf_detail
