#include "rigcast/media/png_image.h"

#include <array>
#include <cstdio>
#include <cstring>

#include "rigcast/core/atomic_file.h"

namespace rigcast {
namespace {

const std::array<uint32_t, 256>& crc_table() {
  static const std::array<uint32_t, 256> t = [] {
    std::array<uint32_t, 256> a{};
    for (uint32_t n = 0; n < 256; ++n) {
      uint32_t c = n;
      for (int k = 0; k < 8; ++k) c = c & 1 ? 0xEDB88320u ^ (c >> 1) : c >> 1;
      a[n] = c;
    }
    return a;
  }();
  return t;
}

uint32_t crc32(const uint8_t* p, size_t n, uint32_t crc = 0) {
  crc = ~crc;
  for (size_t i = 0; i < n; ++i) crc = crc_table()[(crc ^ p[i]) & 0xFF] ^ (crc >> 8);
  return ~crc;
}

void be32(std::vector<uint8_t>& o, uint32_t v) {
  for (int s = 24; s >= 0; s -= 8) o.push_back(static_cast<uint8_t>(v >> s));
}

void chunk(std::vector<uint8_t>& o, const char* type, const std::vector<uint8_t>& data) {
  be32(o, static_cast<uint32_t>(data.size()));
  const size_t start = o.size();
  o.insert(o.end(), type, type + 4);
  o.insert(o.end(), data.begin(), data.end());
  be32(o, crc32(o.data() + start, o.size() - start));
}

}  // namespace

namespace {

// Deflate output, bits packed from the least significant end (RFC 1951, 3.1.1).
struct BitWriter {
  std::vector<uint8_t>* out;
  uint32_t acc = 0;
  int bits = 0;
  void put(uint32_t value, int n) {  // n low bits of value, LSB first
    acc |= value << bits;
    bits += n;
    while (bits >= 8) {
      out->push_back(static_cast<uint8_t>(acc));
      acc >>= 8;
      bits -= 8;
    }
  }
  void huffman(uint32_t code, int n) {  // Huffman codes go most significant bit first
    uint32_t r = 0;
    for (int i = 0; i < n; ++i) r |= ((code >> i) & 1) << (n - 1 - i);
    put(r, n);
  }
  void flush() {
    if (bits > 0) out->push_back(static_cast<uint8_t>(acc));
    acc = 0;
    bits = 0;
  }
};

// RFC 1951, 3.2.5: length codes 257..285.
constexpr int kLenBase[29] = {3,  4,  5,  6,  7,  8,  9,  10, 11,  13,  15,  17,  19,  23, 27,
                              31, 35, 43, 51, 59, 67, 83, 99, 115, 131, 163, 195, 227, 258};
constexpr int kLenExtra[29] = {0, 0, 0, 0, 0, 0, 0, 0, 1, 1, 1, 1, 2, 2, 2,
                               2, 3, 3, 3, 3, 4, 4, 4, 4, 5, 5, 5, 5, 0};
constexpr int kDistBase[30] = {1,    2,    3,    4,    5,    7,    9,    13,    17,    25,
                               33,   49,   65,   97,   129,  193,  257,  385,   513,   769,
                               1025, 1537, 2049, 3073, 4097, 6145, 8193, 12289, 16385, 24577};
constexpr int kDistExtra[30] = {0, 0, 0, 0, 1, 1, 2, 2,  3,  3,  4,  4,  5,  5,  6,
                                6, 7, 7, 8, 8, 9, 9, 10, 10, 11, 11, 12, 12, 13, 13};

void fixed_symbol(BitWriter& w, int sym) {
  if (sym < 144)
    w.huffman(0x30 + sym, 8);
  else if (sym < 256)
    w.huffman(0x190 + sym - 144, 9);
  else if (sym < 280)
    w.huffman(sym - 256, 7);
  else
    w.huffman(0xC0 + sym - 280, 8);
}

// One fixed-Huffman block whose only matches are runs (distance 1): the rendered frames are
// mostly black, so this makes them ~100 times smaller than stored blocks, with no zlib.
std::vector<uint8_t> deflate_runs(const std::vector<uint8_t>& raw) {
  std::vector<uint8_t> out;
  BitWriter w{&out};
  w.put(1, 1);  // BFINAL
  w.put(1, 2);  // BTYPE = 01, fixed Huffman codes
  size_t i = 0;
  while (i < raw.size()) {
    fixed_symbol(w, raw[i]);
    size_t run = 0;
    while (i + 1 + run < raw.size() && raw[i + 1 + run] == raw[i] && run < 258) ++run;
    if (run >= 3) {
      int code = 28;
      while (kLenBase[code] > static_cast<int>(run)) --code;
      fixed_symbol(w, 257 + code);
      w.put(static_cast<uint32_t>(run - kLenBase[code]), kLenExtra[code]);
      w.huffman(0, 5);  // distance code 0 = distance 1
      i += 1 + run;
    } else {
      ++i;
    }
  }
  fixed_symbol(w, 256);  // end of block
  w.flush();
  return out;
}

struct BitReader {
  const std::vector<uint8_t>& in;
  size_t pos = 0;  // in bits
  bool fail = false;
  uint32_t get(int n) {
    uint32_t v = 0;
    for (int i = 0; i < n; ++i, ++pos) {
      if (pos / 8 >= in.size()) {
        fail = true;
        return 0;
      }
      v |= ((in[pos / 8] >> (pos % 8)) & 1u) << i;
    }
    return v;
  }
  uint32_t huffman_bit() { return get(1); }
};

int read_fixed_symbol(BitReader& r) {
  uint32_t code = 0;
  for (int i = 0; i < 7; ++i) code = (code << 1) | r.huffman_bit();
  if (code <= 23) return 256 + static_cast<int>(code);
  code = (code << 1) | r.huffman_bit();
  if (code >= 0x30 && code <= 0xBF) return static_cast<int>(code - 0x30);
  if (code >= 0xC0 && code <= 0xC7) return 280 + static_cast<int>(code - 0xC0);
  code = (code << 1) | r.huffman_bit();
  return 144 + static_cast<int>(code - 0x190);
}

// Inflates stored and fixed-Huffman blocks (what png_bytes writes); false on anything else.
bool inflate_simple(const std::vector<uint8_t>& z, std::vector<uint8_t>& out) {
  BitReader r{z, 16};  // after the 2-byte zlib header
  bool final = false;
  while (!final && !r.fail) {
    final = r.get(1);
    const uint32_t type = r.get(2);
    if (type == 0) {
      r.pos = (r.pos + 7) / 8 * 8;
      const uint32_t len = r.get(16);
      r.get(16);
      for (uint32_t i = 0; i < len && !r.fail; ++i) out.push_back(static_cast<uint8_t>(r.get(8)));
    } else if (type == 1) {
      while (!r.fail) {
        const int sym = read_fixed_symbol(r);
        if (sym < 256) {
          out.push_back(static_cast<uint8_t>(sym));
        } else if (sym == 256) {
          break;
        } else {
          if (sym > 285) return false;
          const int len = kLenBase[sym - 257] + static_cast<int>(r.get(kLenExtra[sym - 257]));
          uint32_t dcode = 0;
          for (int i = 0; i < 5; ++i) dcode = (dcode << 1) | r.huffman_bit();
          if (dcode > 29) return false;
          const size_t dist = kDistBase[dcode] + r.get(kDistExtra[dcode]);
          if (dist > out.size()) return false;
          for (int i = 0; i < len; ++i) out.push_back(out[out.size() - dist]);
        }
      }
    } else {
      return false;
    }
  }
  return !r.fail;
}

}  // namespace

std::vector<uint8_t> png_bytes(const Image& img) {
  std::vector<uint8_t> raw;  // filter byte 0 + RGB per row
  raw.reserve((static_cast<size_t>(img.width) * 3 + 1) * img.height);
  for (int y = 0; y < img.height; ++y) {
    raw.push_back(0);
    const uint8_t* row = img.pixel(0, y);
    raw.insert(raw.end(), row, row + static_cast<size_t>(img.width) * 3);
  }
  std::vector<uint8_t> z{0x78, 0x01};  // zlib header: deflate, 32K window, fastest
  uint32_t a = 1, b = 0;               // adler32
  for (uint8_t v : raw) {
    a = (a + v) % 65521;
    b = (b + a) % 65521;
  }
  const std::vector<uint8_t> d = deflate_runs(raw);
  z.insert(z.end(), d.begin(), d.end());
  be32(z, (b << 16) | a);
  std::vector<uint8_t> o{0x89, 'P', 'N', 'G', '\r', '\n', 0x1A, '\n'};
  std::vector<uint8_t> ihdr;
  be32(ihdr, img.width);
  be32(ihdr, img.height);
  ihdr.insert(ihdr.end(), {8, 2, 0, 0, 0});  // 8 bit, RGB, deflate, no filter set, no interlace
  chunk(o, "IHDR", ihdr);
  chunk(o, "IDAT", z);
  chunk(o, "IEND", {});
  return o;
}

Status write_png(const Image& image, const std::string& path) {
  const std::vector<uint8_t> bytes = png_bytes(image);
  return write_file_atomic(path, [&](std::FILE* f) {
    if (std::fwrite(bytes.data(), 1, bytes.size(), f) != bytes.size())
      return IoError(path + ": write failed");
    return Status::Ok();
  });
}

Expected<Image> read_png(const std::string& path) {
  std::FILE* f = std::fopen(path.c_str(), "rb");
  if (!f) return IoError(path + ": cannot open for reading");
  std::vector<uint8_t> d;
  uint8_t buf[65536];
  size_t got;
  while ((got = std::fread(buf, 1, sizeof buf, f)) > 0) d.insert(d.end(), buf, buf + got);
  std::fclose(f);
  auto u32 = [&](size_t at) {
    return (uint32_t(d[at]) << 24) | (uint32_t(d[at + 1]) << 16) | (uint32_t(d[at + 2]) << 8) |
           d[at + 3];
  };
  if (d.size() < 8 || std::memcmp(d.data(), "\x89PNG\r\n\x1a\n", 8) != 0)
    return InvalidInput(path + ": not a PNG file");
  Image img;
  std::vector<uint8_t> z;
  for (size_t at = 8; at + 12 <= d.size();) {
    const uint32_t len = u32(at);
    if (at + 12 + len > d.size()) return InvalidInput(path + ": truncated chunk");
    const std::string type(d.begin() + at + 4, d.begin() + at + 8);
    if (type == "IHDR") {
      img.width = static_cast<int>(u32(at + 8));
      img.height = static_cast<int>(u32(at + 12));
      if (d[at + 16] != 8 || d[at + 17] != 2) return InvalidInput(path + ": expected 8-bit RGB");
    } else if (type == "IDAT") {
      z.insert(z.end(), d.begin() + at + 8, d.begin() + at + 8 + len);
    }
    at += 12 + len;
  }
  std::vector<uint8_t> raw;
  if (z.size() < 6 || !inflate_simple(z, raw))
    return InvalidInput(path + ": expected stored or fixed-Huffman deflate data");
  const size_t stride = static_cast<size_t>(img.width) * 3 + 1;
  if (img.width <= 0 || img.height <= 0 || raw.size() != stride * img.height)
    return InvalidInput(path + ": image data size does not match the header");
  Image out(img.width, img.height);
  for (int y = 0; y < img.height; ++y) {
    if (raw[y * stride] != 0) return InvalidInput(path + ": expected filter type 0");
    std::memcpy(out.pixel(0, y), &raw[y * stride + 1], stride - 1);
  }
  return out;
}

}  // namespace rigcast
