// Number encodings of the three C3D processor types: Intel (little-endian IEEE), DEC (VAX
// F-floats, little-endian integers) and MIPS/SGI (big-endian IEEE).
#pragma once

#include <cstdint>
#include <cstring>

namespace rigcast {

enum class C3dProcessor : uint8_t { kIntel = 1, kDec = 2, kMips = 3 };  // file byte = 83 + value

inline uint16_t c3d_u16(const uint8_t* p, C3dProcessor proc) {
  return proc == C3dProcessor::kMips ? static_cast<uint16_t>(p[0] << 8 | p[1])
                                     : static_cast<uint16_t>(p[1] << 8 | p[0]);
}
inline int16_t c3d_i16(const uint8_t* p, C3dProcessor proc) {
  return static_cast<int16_t>(c3d_u16(p, proc));
}

inline float c3d_f32(const uint8_t* p, C3dProcessor proc) {
  uint8_t b[4];
  float v;
  if (proc == C3dProcessor::kMips) {
    b[0] = p[3], b[1] = p[2], b[2] = p[1], b[3] = p[0];
  } else if (proc == C3dProcessor::kDec) {
    // VAX F: 16-bit words swapped, exponent bias 128 and hidden bit 0.1 -> IEEE value * 4.
    b[0] = p[2], b[1] = p[3], b[2] = p[0], b[3] = p[1];
    std::memcpy(&v, b, 4);
    return v * 0.25f;
  } else {
    std::memcpy(b, p, 4);
  }
  std::memcpy(&v, b, 4);
  return v;
}

inline void c3d_put_u16(uint8_t* p, uint16_t v, C3dProcessor proc) {
  if (proc == C3dProcessor::kMips) {
    p[0] = static_cast<uint8_t>(v >> 8), p[1] = static_cast<uint8_t>(v);
  } else {
    p[0] = static_cast<uint8_t>(v), p[1] = static_cast<uint8_t>(v >> 8);
  }
}
inline void c3d_put_i16(uint8_t* p, int16_t v, C3dProcessor proc) {
  c3d_put_u16(p, static_cast<uint16_t>(v), proc);
}

inline void c3d_put_f32(uint8_t* p, float v, C3dProcessor proc) {
  uint8_t b[4];
  if (proc == C3dProcessor::kDec) v *= 4.0f;
  std::memcpy(b, &v, 4);
  switch (proc) {
    case C3dProcessor::kIntel:
      std::memcpy(p, b, 4);
      break;
    case C3dProcessor::kMips:
      p[0] = b[3], p[1] = b[2], p[2] = b[1], p[3] = b[0];
      break;
    case C3dProcessor::kDec:
      // VAX has no negative zero or denormals: anything that tiny is written as 0.
      if ((b[3] & 0x7f) == 0 && (b[2] & 0x80) == 0) {
        std::memset(p, 0, 4);
      } else {
        p[0] = b[2], p[1] = b[3], p[2] = b[0], p[3] = b[1];
      }
      break;
  }
}

}  // namespace rigcast
