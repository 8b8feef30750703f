#include "rigcast/rig/gltf_container.h"

namespace rigcast::gltf_detail {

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

}  // namespace rigcast::gltf_detail
