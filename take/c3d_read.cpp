#include "rigcast/take/c3d_read.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "rigcast/core/huge_pages.h"
#include "rigcast/core/units.h"
#include "rigcast/take/c3d_encoding.h"
#include "rigcast/take/c3d_parameters.h"

namespace rigcast {
namespace {

constexpr size_t kBlock = 512;
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

void warn(std::vector<std::string>* w, std::string msg) {
  if (w) w->push_back(std::move(msg));
}

// Decodes `count` frames of `points` points from `in` into columns [frame0, frame0 + count).
template <bool kFloat, C3dProcessor kProc>
void decode_frames(const uint8_t* in, size_t stride, int count, int points, double scale,
                   int frame0, MarkerTake& take) {
  for (int f = 0; f < count; ++f, in += stride) {
    double* col = take.positions.col(frame0 + f).data();
    uint8_t* valid = take.valid.col(frame0 + f).data();
    const uint8_t* p = in;
    for (int m = 0; m < points; ++m) {
      double x, y, z;
      bool ok;
      if constexpr (kFloat) {
        x = c3d_f32(p, kProc), y = c3d_f32(p + 4, kProc), z = c3d_f32(p + 8, kProc);
        const float residual = c3d_f32(p + 12, kProc);
        ok = residual >= 0 && std::isfinite(x) && std::isfinite(y) && std::isfinite(z);
        p += 16;
      } else {
        x = c3d_i16(p, kProc) * scale, y = c3d_i16(p + 2, kProc) * scale;
        z = c3d_i16(p + 4, kProc) * scale;
        ok = c3d_i16(p + 6, kProc) >= 0;
        p += 8;
      }
      if (ok) {
        col[3 * m] = x, col[3 * m + 1] = y, col[3 * m + 2] = z;
      } else {
        col[3 * m] = col[3 * m + 1] = col[3 * m + 2] = kNaN;
      }
      valid[m] = ok;
    }
  }
}

template <bool kFloat>
void decode_dispatch(C3dProcessor proc, const uint8_t* in, size_t stride, int count, int points,
                     double scale, int frame0, MarkerTake& take) {
  switch (proc) {
    case C3dProcessor::kIntel:
      return decode_frames<kFloat, C3dProcessor::kIntel>(in, stride, count, points, scale, frame0,
                                                         take);
    case C3dProcessor::kDec:
      return decode_frames<kFloat, C3dProcessor::kDec>(in, stride, count, points, scale, frame0,
                                                       take);
    case C3dProcessor::kMips:
      return decode_frames<kFloat, C3dProcessor::kMips>(in, stride, count, points, scale, frame0,
                                                        take);
  }
}

// A 32-bit count split over two unsigned 16-bit words (TRIAL:ACTUAL_*_FIELD).
std::optional<uint64_t> two_word(const C3dParameters& p, const std::string& name) {
  const auto lo = p.count("TRIAL", name, 0), hi = p.count("TRIAL", name, 1);
  if (!lo || *lo > 65535 || (hi && *hi > 65535)) return std::nullopt;
  return *lo + (hi ? *hi * 65536 : 0);
}

// POINT:LABELS, LABELS2, LABELS3, ... concatenated, the first `points` used; unnamed points are
// named PointN and duplicates made unique (both with a warning).
Expected<std::vector<std::string>> point_labels(const C3dParameters& params, int points,
                                                const std::string& file,
                                                std::vector<std::string>* warnings) {
  std::vector<std::string> labels = params.strings("POINT", "LABELS");
  if (const C3dParameter* l = params.find("POINT", "LABELS");
      l && l->type == -1 && !l->dims.empty() && l->dims[0] == 0)
    return InvalidInput(file + ": offset " + std::to_string(l->offset) +
                        ": POINT:LABELS: expected labels of length >= 1, found length 0");
  for (int k = 2; static_cast<int>(labels.size()) < points; ++k) {
    auto more = params.strings("POINT", "LABELS" + std::to_string(k));
    if (more.empty()) break;
    labels.insert(labels.end(), more.begin(), more.end());
  }
  labels.resize(std::min<size_t>(labels.size(), static_cast<size_t>(points)));
  int unnamed = 0;
  for (int m = 0; m < points; ++m) {
    if (m >= static_cast<int>(labels.size())) labels.emplace_back();
    if (labels[m].empty()) {
      labels[m] = "Point" + std::to_string(m + 1);
      ++unnamed;
    }
  }
  if (unnamed)
    warn(warnings, file + ": POINT:LABELS: " + std::to_string(unnamed) +
                       " points have no label; named PointN");
  if (int renamed = make_names_unique(labels))
    warn(warnings, file + ": POINT:LABELS: " + std::to_string(renamed) +
                       " duplicate labels made unique with a _N suffix");
  return labels;
}

// Millimetres per POINT:UNITS (mm when absent or not recognised, with a warning); `units` gets
// the file's own spelling.
double point_unit_mm(const C3dParameters& params, const std::string& file,
                     std::vector<std::string>* warnings, std::string& units) {
  double unit_mm = 1.0;
  units = "mm";
  if (auto u = params.strings("POINT", "UNITS"); !u.empty() && !u[0].empty()) {
    units = u[0];
    if (auto f = mm_per_unit(units); f.ok()) {
      unit_mm = *f;
    } else {
      warn(warnings, file + ": POINT:UNITS '" + units + "' not recognised; assuming mm");
    }
  }
  return unit_mm;
}

// The first block of point data: POINT:DATA_START where it is usable (after the parameters,
// inside the file), else the header's; some writers leave the parameter 0.
uint64_t data_start_block(const C3dParameters& params, uint64_t header_data_start,
                          uint64_t param_block, uint64_t size, const std::string& file,
                          std::vector<std::string>* warnings) {
  uint64_t data_block = header_data_start;
  if (auto d = params.count("POINT", "DATA_START")) {
    const uint64_t p = *d;
    if (p > param_block && (p - 1) * kBlock <= size) {
      if (p != header_data_start)
        warn(warnings, file + ": POINT:DATA_START (" + std::to_string(p) +
                           ") differs from the header (" + std::to_string(header_data_start) +
                           "); using the parameter");
      data_block = p;
    } else if (p != header_data_start) {
      warn(warnings, file + ": POINT:DATA_START (" + std::to_string(p) +
                         ") is not a usable block; using the header's " +
                         std::to_string(header_data_start));
    }
  }
  return data_block;
}

// What the file says about itself, in take.metadata: processor, storage, scale, units, and the
// manufacturer's company and software where given.
void set_c3d_metadata(const C3dParameters& params, int ptype, bool is_float, double scale,
                      const std::string& units, MarkerTake& take) {
  static const char* kProcNames[] = {"", "intel", "dec", "mips"};
  take.metadata["source_format"] = "c3d";
  take.metadata["processor"] = kProcNames[ptype];
  take.metadata["storage"] = is_float ? "float" : "int";
  take.metadata["point_scale"] = std::to_string(scale);
  take.metadata["original_units"] = units;
  const auto declared = params.strings("POINT", "UNITS");
  take.metadata["units_source"] =
      !declared.empty() && !declared[0].empty() && mm_per_unit(declared[0]).ok() ? "file"
                                                                                 : "assumed";
  if (auto c = params.strings("MANUFACTURER", "COMPANY"); !c.empty())
    take.metadata["manufacturer"] = c[0];
  if (auto c = params.strings("MANUFACTURER", "SOFTWARE"); !c.empty())
    take.metadata["software"] = c[0];
}

// The header and POINT:USED disagree. Where the header's layout cannot be in the file and
// POINT:USED x POINT:FRAMES fills it exactly (to the last 512-byte block), the parameters are
// right (points and frames become theirs, frames_differ is dropped); otherwise the header stays
// the authority. `analog_bytes` and `point_bytes` are per frame and per point.
void reconcile_points(const C3dParameters& params, uint64_t used, uint64_t analog_bytes,
                      uint64_t point_bytes, uint64_t bytes, const std::string& file,
                      std::vector<std::string>* warnings, int& points, uint64_t& frames,
                      std::string& frames_differ) {
  const auto pf = params.count("POINT", "FRAMES");
  const auto need = [&](uint64_t p, uint64_t f) -> uint64_t {
    const uint64_t per_frame = p * point_bytes + analog_bytes;
    return f > std::numeric_limits<uint64_t>::max() / std::max<uint64_t>(1, per_frame)
               ? std::numeric_limits<uint64_t>::max()
               : f * per_frame;
  };
  if (pf && *pf > 0 && used <= 65535 && need(static_cast<uint64_t>(points), frames) > bytes &&
      need(used, *pf) <= bytes && bytes - need(used, *pf) < kBlock) {
    warn(warnings, file + ": the header says " + std::to_string(points) + " points x " +
                       std::to_string(frames) + " frames, more than the file holds; POINT:USED (" +
                       std::to_string(used) + ") x POINT:FRAMES (" + std::to_string(*pf) +
                       ") fill it exactly: using them");
    points = static_cast<int>(used);
    frames = *pf;
    frames_differ.clear();
    return;
  }
  warn(warnings, file + ": POINT:USED is " + std::to_string(used) + " but the header says " +
                     std::to_string(points) + " points; using the header's layout");
}

}  // namespace

Expected<MarkerTake> read_c3d(const ByteSource& src, std::vector<std::string>* warnings) {
  const std::string& file = src.name();
  const uint64_t size = src.size();
  if (size < kBlock)
    return InvalidInput(file + ": offset 0: C3D header: expected 512 bytes, the file has " +
                        std::to_string(size));
  uint8_t header[kBlock];
  RIGCAST_RETURN_IF_ERROR(src.read(0, kBlock, header));
  if (header[1] != 0x50)
    return InvalidInput(file + ": offset 1: C3D key: expected 80 (0x50), found " +
                        std::to_string(header[1]) + " (not a C3D file)");
  const uint64_t param_block = header[0];
  if (param_block < 2)
    return InvalidInput(file + ": offset 0: parameter block: expected >= 2, found " +
                        std::to_string(param_block));
  const uint64_t param_start = (param_block - 1) * kBlock;
  if (param_start + 4 > size)
    return InvalidInput(file + ": offset 0: parameter block " + std::to_string(param_block) +
                        " starts past the end of the file (" + std::to_string(size) + " bytes)");
  uint8_t phead[4];
  RIGCAST_RETURN_IF_ERROR(src.read(param_start, 4, phead));
  const int ptype = phead[3] - 83;
  if (ptype < 1 || ptype > 3)
    return InvalidInput(file + ": offset " + std::to_string(param_start + 3) +
                        ": processor type: expected 84 (Intel), 85 (DEC) or 86 (MIPS), found " +
                        std::to_string(phead[3]));
  const auto proc = static_cast<C3dProcessor>(ptype);

  // Parameters may fill up to 255 blocks; never read past the file.
  const uint64_t section_end = std::min<uint64_t>(size, param_start + 255 * kBlock);
  std::vector<uint8_t> section(static_cast<size_t>(section_end - param_start - 4));
  RIGCAST_RETURN_IF_ERROR(src.read(param_start + 4, section.size(), section.data()));
  auto parsed = parse_c3d_parameters(section, proc, param_start + 4, file);
  if (!parsed.ok()) return parsed.status();
  const C3dParameters& params = *parsed;

  const int header_points = c3d_u16(header + 2, proc);
  const uint64_t analog_per_frame = c3d_u16(header + 4, proc);
  const uint64_t header_first = c3d_u16(header + 6, proc);
  const uint64_t header_last = c3d_u16(header + 8, proc);
  const double header_scale = c3d_f32(header + 12, proc);
  const uint64_t header_data_start = c3d_u16(header + 16, proc);
  const double header_rate = c3d_f32(header + 20, proc);

  const auto used = params.count("POINT", "USED");
  int points = header_points;
  if (points == 0 || (used && *used == 0))
    return InvalidInput(file + ": POINT:USED: expected at least 1 3D point, found 0 (" +
                        (analog_per_frame ? "an analog-only file" : "no point data") + ")");

  const double scale = params.number("POINT", "SCALE").value_or(header_scale);
  if (!std::isfinite(scale) || scale == 0)
    return InvalidInput(file + ": POINT:SCALE: expected a finite non-zero number, found " +
                        std::to_string(scale));
  const bool is_float = scale < 0;
  const double rate = params.number("POINT", "RATE").value_or(header_rate);
  if (!std::isfinite(rate) || rate < 0)
    return InvalidInput(file + ": POINT:RATE: expected a finite rate >= 0 Hz, found " +
                        std::to_string(rate));

  const uint64_t data_block =
      data_start_block(params, header_data_start, param_block, size, file, warnings);
  if (data_block <= param_block)
    return InvalidInput(file +
                        ": offset 16: data start block: expected a block after the "
                        "parameters (>= " +
                        std::to_string(param_block + 1) + "), found " + std::to_string(data_block));
  const uint64_t data_offset = (data_block - 1) * kBlock;
  if (data_offset > size)
    return InvalidInput(file + ": POINT:DATA_START: block " + std::to_string(data_block) +
                        " (offset " + std::to_string(data_offset) +
                        ") starts past the end of the file (" + std::to_string(size) + " bytes)");

  // Frame count and first frame.
  uint64_t first = header_first;
  uint64_t frames = header_last >= header_first ? header_last - header_first + 1 : 0;
  const auto actual_start = two_word(params, "ACTUAL_START_FIELD");
  const auto actual_end = two_word(params, "ACTUAL_END_FIELD");
  const auto long_frames = params.count("POINT", "LONG_FRAMES");
  if (actual_start && actual_end && *actual_end >= *actual_start) {
    first = *actual_start;
    frames = *actual_end - *actual_start + 1;
  } else if (long_frames && *long_frames > frames) {
    frames = *long_frames;
  }
  std::string frames_differ;  // said unless the parameters' layout is taken below
  if (auto pf = params.count("POINT", "FRAMES");
      pf && *pf != frames && !(actual_start && actual_end && *actual_end >= *actual_start) &&
      !(long_frames && *long_frames > frames))
    frames_differ = file + ": POINT:FRAMES (" + std::to_string(*pf) +
                    ") differs from the header's frame range (" + std::to_string(frames) +
                    "); using the header";

  const uint64_t word = is_float ? 4 : 2;
  if (used && *used != static_cast<uint64_t>(header_points))
    reconcile_points(params, *used, analog_per_frame * word, (4 * word), size - data_offset, file,
                     warnings, points, frames, frames_differ);
  if (!frames_differ.empty()) warn(warnings, frames_differ);
  const uint64_t stride = (4 * static_cast<uint64_t>(points) + analog_per_frame) * word;
  const uint64_t available = (size - data_offset) / stride;
  if (frames > available) {
    warn(warnings, file + ": truncated: the header says " + std::to_string(frames) +
                       " frames, the file holds " + std::to_string(available) + "; keeping " +
                       std::to_string(available));
    frames = available;
  }
  // Before any per-point work: a header may claim 65,535 points that the file cannot hold.
  if (frames == 0)
    return InvalidInput(file + ": frames: expected at least 1 frame of " + std::to_string(points) +
                        " points (" + std::to_string(stride) + " bytes each) after offset " +
                        std::to_string(data_offset) + ", the file has " +
                        std::to_string(size - data_offset) + " bytes there");
  if (frames > static_cast<uint64_t>(std::numeric_limits<int>::max()))
    return InvalidInput(file + ": frames: expected at most 2^31-1, found " +
                        std::to_string(frames));

  auto labels = point_labels(params, points, file, warnings);
  if (!labels.ok()) return labels.status();

  std::string units = "mm";
  const double unit_mm = point_unit_mm(params, file, warnings, units);

  MarkerTake take;
  take.names = std::move(*labels);
  take.rate_hz = rate;
  take.first_frame = static_cast<int64_t>(first);
  take.positions.resize(3 * static_cast<Eigen::Index>(points), static_cast<Eigen::Index>(frames));
  take.valid.resize(points, static_cast<Eigen::Index>(frames));
  advise_huge_pages(take.positions);

  // Stream the data in chunks of about 4 MiB.
  const int chunk = static_cast<int>(std::max<uint64_t>(1, (4u << 20) / stride));
  std::vector<uint8_t> buf;
  for (uint64_t f0 = 0; f0 < frames; f0 += static_cast<uint64_t>(chunk)) {
    const int n = static_cast<int>(std::min<uint64_t>(static_cast<uint64_t>(chunk), frames - f0));
    buf.resize(static_cast<size_t>(n) * stride);
    RIGCAST_RETURN_IF_ERROR(src.read(data_offset + f0 * stride, buf.size(), buf.data()));
    if (is_float)
      decode_dispatch<true>(proc, buf.data(), stride, n, points, 0, static_cast<int>(f0), take);
    else
      decode_dispatch<false>(proc, buf.data(), stride, n, points, scale, static_cast<int>(f0),
                             take);
  }
  if (unit_mm != 1.0) take.positions *= unit_mm;

  set_c3d_metadata(params, ptype, is_float, scale, units, take);
  return take;
}

}  // namespace rigcast
