// C3D writer. Default: Intel processor, float storage, the form every reader accepts.
#pragma once

#include <cstdio>

#include "rigcast/core/status.h"
#include "rigcast/take/c3d_encoding.h"
#include "rigcast/take/marker_take.h"

namespace rigcast {

struct C3dWriteOptions {
  C3dProcessor processor = C3dProcessor::kIntel;
  bool integer = false;  // int16 storage: coordinates quantised to multiples of `scale`
  double scale = 0.0;    // int storage step in mm; 0 = max |coordinate| / 32000
};

// Writes POINT (USED, SCALE, RATE, DATA_START, FRAMES, LABELS[2..], UNITS "mm", LONG_FRAMES
// when frames > 65535), ANALOG (USED 0), TRIAL (ACTUAL_START_FIELD / ACTUAL_END_FIELD) and
// MANUFACTURER. Missing samples get residual -1 and zero coordinates. Needs rate_hz > 0.
Status write_c3d(const MarkerTake& take, std::FILE* out, const C3dWriteOptions& options = {});

}  // namespace rigcast
