#include "rigcast/take/c3d_write.h"

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <vector>

#include "rigcast/take/c3d_parameters.h"

namespace rigcast {
namespace {

constexpr size_t kBlock = 512;

std::vector<int16_t> two_words(uint64_t v) {
  return {static_cast<int16_t>(static_cast<uint16_t>(v & 0xffff)),
          static_cast<int16_t>(static_cast<uint16_t>(v >> 16))};
}

Status put(std::FILE* out, const void* data, size_t n) {
  if (n && std::fwrite(data, 1, n, out) != n)
    return IoError(std::string("C3D write failed: ") + std::strerror(errno));
  return Status::Ok();
}

}  // namespace

Status write_c3d(const MarkerTake& take, std::FILE* out, const C3dWriteOptions& opt) {
  RIGCAST_RETURN_IF_ERROR(take.Validate());
  const int points = take.marker_count();
  const uint64_t frames = static_cast<uint64_t>(take.frame_count());
  if (points < 1 || points > 65535)
    return InvalidInput("C3D: markers: expected 1..65535, found " + std::to_string(points));
  if (!(take.rate_hz > 0))
    return InvalidInput(
        "C3D: rate_hz: expected > 0 (the take's frame rate is unknown; pass option 'rate')");
  if (take.first_frame < 0 || take.first_frame + static_cast<int64_t>(frames) > 0xffffffffLL)
    return InvalidInput("C3D: first_frame: expected 0 .. 2^32 - frames, found " +
                        std::to_string(take.first_frame));
  for (const auto& n : take.names)
    if (n.size() > 255)
      return InvalidInput("C3D: marker '" + n.substr(0, 32) +
                          "...': labels hold at most 255 chars");
  const C3dProcessor proc = opt.processor;

  double scale = opt.scale;
  if (opt.integer && scale <= 0) {
    double max_abs = 0;
    for (Eigen::Index f = 0; f < take.positions.cols(); ++f)
      for (int m = 0; m < points; ++m)
        if (take.valid(m, f))
          max_abs = std::max(max_abs, take.positions.block<3, 1>(3 * m, f).cwiseAbs().maxCoeff());
    scale = max_abs > 0 ? max_abs / 32000.0 : 1.0;
  }
  const float header_scale = opt.integer ? static_cast<float>(scale) : -1.0f;
  if (opt.integer) scale = header_scale;  // quantise with the step a reader will see

  // Parameters. Labels in chunks that fit a parameter's 255-entry, 16-bit-offset limits.
  const uint64_t first = static_cast<uint64_t>(take.first_frame);
  const uint64_t last = frames ? first + frames - 1 : first;
  C3dParameterWriter pw(proc);
  pw.group(1, "POINT");
  pw.group(2, "ANALOG");
  pw.group(3, "TRIAL");
  pw.group(4, "MANUFACTURER");
  pw.int16s(1, "USED", {static_cast<int16_t>(static_cast<uint16_t>(points))}, true);
  pw.floats(1, "SCALE", {header_scale}, true);
  pw.floats(1, "RATE", {static_cast<float>(take.rate_hz)}, true);
  pw.int16s(1, "FRAMES",
            {static_cast<int16_t>(static_cast<uint16_t>(std::min<uint64_t>(frames, 65535)))}, true);
  if (frames > 65535) pw.floats(1, "LONG_FRAMES", {static_cast<float>(frames)}, true);
  size_t longest = 1;
  for (const auto& n : take.names) longest = std::max(longest, n.size());
  const size_t per_chunk = std::min<size_t>(255, std::max<size_t>(1, 30000 / longest));
  for (size_t at = 0, k = 1; at < take.names.size(); at += per_chunk, ++k) {
    std::vector<std::string> chunk(
        take.names.begin() + at, take.names.begin() + std::min(take.names.size(), at + per_chunk));
    pw.strings(1, k == 1 ? "LABELS" : "LABELS" + std::to_string(k), chunk);
  }
  pw.string(1, "UNITS", "mm");
  pw.int16s(2, "USED", {0}, true);
  pw.floats(2, "RATE", {static_cast<float>(take.rate_hz)}, true);
  pw.int16s(3, "ACTUAL_START_FIELD", two_words(first));
  pw.int16s(3, "ACTUAL_END_FIELD", two_words(last));
  pw.string(4, "COMPANY", "rigcast");
  pw.string(4, "SOFTWARE", "rigcast");

  // DATA_START depends on the section's size, which DATA_START's own entry is part of: add it
  // with a placeholder, then patch it.
  pw.int16s(1, "DATA_START", {0}, true);
  std::vector<uint8_t> entries = pw.bytes();
  const size_t param_blocks = (4 + entries.size() + kBlock - 1) / kBlock;
  if (param_blocks > 255) return InvalidInput("C3D: too many labels for the parameter section");
  const uint64_t data_block = 2 + param_blocks;
  if (data_block > 65535) return InvalidInput("C3D: parameter section too large");
  {
    // The last entry is DATA_START: its 2 data bytes end one byte (the description length)
    // before the end.
    uint8_t* v = entries.data() + entries.size() - 3;
    c3d_put_u16(v, static_cast<uint16_t>(data_block), proc);
  }

  // Header (block 1).
  uint8_t header[kBlock] = {};
  header[0] = 2;
  header[1] = 0x50;
  c3d_put_u16(header + 2, static_cast<uint16_t>(points), proc);
  c3d_put_u16(header + 4, 0, proc);
  c3d_put_u16(header + 6, static_cast<uint16_t>(std::min<uint64_t>(first, 65535)), proc);
  c3d_put_u16(header + 8, static_cast<uint16_t>(std::min<uint64_t>(last, 65535)), proc);
  c3d_put_u16(header + 10, 0, proc);
  c3d_put_f32(header + 12, header_scale, proc);
  c3d_put_u16(header + 16, static_cast<uint16_t>(data_block), proc);
  c3d_put_u16(header + 18, 0, proc);
  c3d_put_f32(header + 20, static_cast<float>(take.rate_hz), proc);
  RIGCAST_RETURN_IF_ERROR(put(out, header, kBlock));

  std::vector<uint8_t> section(param_blocks * kBlock, 0);
  section[0] = 1;
  section[1] = 0x50;
  section[2] = static_cast<uint8_t>(param_blocks);
  section[3] = static_cast<uint8_t>(83 + static_cast<int>(proc));
  std::memcpy(section.data() + 4, entries.data(), entries.size());
  RIGCAST_RETURN_IF_ERROR(put(out, section.data(), section.size()));

  // Data, frame by frame, padded to a whole block.
  const size_t word = opt.integer ? 2 : 4;
  std::vector<uint8_t> row(static_cast<size_t>(points) * 4 * word);
  uint64_t written = 0;
  for (uint64_t f = 0; f < frames; ++f) {
    const double* col = take.positions.col(static_cast<Eigen::Index>(f)).data();
    uint8_t* p = row.data();
    for (int m = 0; m < points; ++m) {
      const bool ok = take.valid(m, static_cast<Eigen::Index>(f)) != 0;
      if (opt.integer) {
        for (int c = 0; c < 3; ++c) {
          const double q = ok ? std::round(col[3 * m + c] / scale) : 0.0;
          c3d_put_i16(p + 2 * c, static_cast<int16_t>(std::clamp(q, -32768.0, 32767.0)), proc);
        }
        c3d_put_i16(p + 6, ok ? 0 : -1, proc);
        p += 8;
      } else {
        for (int c = 0; c < 3; ++c)
          c3d_put_f32(p + 4 * c, ok ? static_cast<float>(col[3 * m + c]) : 0.0f, proc);
        c3d_put_f32(p + 12, ok ? 0.0f : -1.0f, proc);
        p += 16;
      }
    }
    RIGCAST_RETURN_IF_ERROR(put(out, row.data(), row.size()));
    written += row.size();
  }
  const std::vector<uint8_t> pad((kBlock - written % kBlock) % kBlock, 0);
  return put(out, pad.data(), pad.size());
}

}  // namespace rigcast
