// PNG files of RGB images without a zlib dependency: the image data go into one deflate block
// with the fixed Huffman codes whose only matches are runs of a repeated byte (distance 1),
// which every PNG reader accepts and which keeps mostly-black frames small. Used for the
// PNG-sequence fallback of `perception render` when ffmpeg is not installed.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "rigcast/core/status.h"
#include "rigcast/media/image.h"

namespace rigcast {

// The bytes of an 8-bit RGB PNG of `image`.
std::vector<uint8_t> png_bytes(const Image& image);
// Writes it atomically.
Status write_png(const Image& image, const std::string& path);
// Reads an 8-bit RGB, non-interlaced PNG as png_bytes writes them (stored or fixed-Huffman
// deflate blocks only; no filters): for tests and checks.
Expected<Image> read_png(const std::string& path);

}  // namespace rigcast
