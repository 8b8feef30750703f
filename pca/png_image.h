// PNG files of RGB images without a zlib dependency: the image data go into stored (not
// compressed) deflate blocks, which every PNG reader accepts. Used for the PNG-sequence
// fallback of `perception render` when ffmpeg is not installed.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "rigcast/io/status.h"
#include "rigcast/pca/marker_render.h"

namespace rigcast {

// The bytes of an 8-bit RGB PNG of `image`.
std::vector<uint8_t> png_bytes(const Image& image);
// Writes it atomically.
Status write_png(const Image& image, const std::string& path);
// Reads an 8-bit RGB, non-interlaced PNG written by png_bytes (stored deflate only): for tests.
Expected<Image> read_stored_png(const std::string& path);

}  // namespace rigcast
