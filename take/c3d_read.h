// C3D reader: Intel, DEC and MIPS processor types; integer and float storage.
#pragma once

#include <string>
#include <vector>

#include "rigcast/core/byte_source.h"
#include "rigcast/core/status.h"
#include "rigcast/take/marker_take.h"

namespace rigcast {

// Reads the 3D points of a C3D file into a take in mm (POINT:UNITS converted). A point is
// missing when its residual word is negative or a coordinate is not finite. Analog data is
// skipped. Frame count: TRIAL:ACTUAL_START/END_FIELD, else POINT:LONG_FRAMES, else the header,
// limited to the frames the file really holds (a warning says when the file is truncated).
// Labels: the first POINT:USED of LABELS, LABELS2, ...; duplicates get a suffix (warning).
// Metadata keys: source_format, processor, storage, point_scale, original_units, manufacturer,
// software.
Expected<MarkerTake> read_c3d(const ByteSource& source, std::vector<std::string>* warnings);

}  // namespace rigcast
