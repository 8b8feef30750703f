#include "rigcast/pca/png_image.h"

#include <array>
#include <cstdio>
#include <cstring>

#include "rigcast/io/atomic_file.h"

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

std::vector<uint8_t> png_bytes(const Image& img) {
  std::vector<uint8_t> raw;  // filter byte 0 + RGB per row
  raw.reserve((static_cast<size_t>(img.width) * 3 + 1) * img.height);
  for (int y = 0; y < img.height; ++y) {
    raw.push_back(0);
    const uint8_t* row = img.pixel(0, y);
    raw.insert(raw.end(), row, row + static_cast<size_t>(img.width) * 3);
  }
  std::vector<uint8_t> z{0x78, 0x01};  // zlib header, no compression preset
  uint32_t a = 1, b = 0;               // adler32
  for (uint8_t v : raw) {
    a = (a + v) % 65521;
    b = (b + a) % 65521;
  }
  size_t at = 0;
  do {
    const size_t len = std::min<size_t>(65535, raw.size() - at);
    z.push_back(at + len == raw.size() ? 1 : 0);  // BFINAL, BTYPE = 00 (stored)
    z.push_back(len & 0xFF);
    z.push_back(len >> 8);
    z.push_back(~len & 0xFF);
    z.push_back((~len >> 8) & 0xFF);
    z.insert(z.end(), raw.begin() + at, raw.begin() + at + len);
    at += len;
  } while (at < raw.size());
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

Expected<Image> read_stored_png(const std::string& path) {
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
  for (size_t at = 2; at + 5 <= z.size();) {
    const bool final = z[at] & 1;
    if ((z[at] >> 1) != 0) return InvalidInput(path + ": expected stored deflate blocks");
    const size_t len = z[at + 1] | (z[at + 2] << 8);
    if (at + 5 + len > z.size()) return InvalidInput(path + ": truncated deflate block");
    raw.insert(raw.end(), z.begin() + at + 5, z.begin() + at + 5 + len);
    at += 5 + len;
    if (final) break;
  }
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
