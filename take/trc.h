// OpenSim / Motion Analysis TRC ("PathFileType 4", tab separated) marker files.
//
// Layout: line 1 "PathFileType 4 (X/Y/Z) <name>"; line 2 the keys DataRate CameraRate
// NumFrames NumMarkers Units OrigDataRate OrigDataStartFrame OrigNumFrames; line 3 their values;
// line 4 "Frame# Time M1 _ _ M2 _ _ ..."; line 5 "_ _ X1 Y1 Z1 X2 ..."; an optional blank line;
// then one row per frame: "frame time x1 y1 z1 ...", an empty field (or NaN) = missing.
#pragma once

#include <cstdio>
#include <string>
#include <vector>

#include "rigcast/core/byte_source.h"
#include "rigcast/core/status.h"
#include "rigcast/take/marker_take.h"
#include "rigcast/take/take_read_options.h"

namespace rigcast {

// Reads a TRC file into a take in mm: positions 3M x n (x1 y1 z1 x2 ... per column), valid
// M x n. Units come from the Units value (opt.units overrides it), times opt.scale; the rate is
// DataRate unless opt.rate_hz > 0; first_frame is the first data row's Frame#. Frames are the
// rows present (NumFrames is only checked, with a warning when it disagrees). Duplicate marker
// names are renamed with a warning. metadata: source_format = "trc", original_units = the units
// the numbers were read in. Errors: "<file>: line N: <field>: expected X, found Y".
Expected<MarkerTake> read_trc(const ByteSource& src, const TakeReadOptions& opt,
                              std::vector<std::string>* warnings);

// Writes `take` as TRC in mm, rate and first frame as in the take, every coordinate in the
// shortest text that reads back to the same double; missing samples are empty fields. The name
// on line 1 is metadata["take_name"] when set. Names containing tabs or line breaks, or a take
// that fails Validate(), are errors; so is a failed write.
Status write_trc(const MarkerTake& take, std::FILE* f);

}  // namespace rigcast
