// Plain wide CSV: one header row, then one row per frame.
//   frame,time,<marker>_x,<marker>_y,<marker>_z,...
// The delimiter is ',' or ';' (found from the header). "frame" and "time" are optional and
// case-insensitive; markers are consecutive _x,_y,_z columns; other columns are ignored.
#pragma once

#include <cstdio>
#include <string>
#include <vector>

#include "rigcast/core/byte_source.h"
#include "rigcast/core/status.h"
#include "rigcast/take/marker_take.h"
#include "rigcast/take/take_read_options.h"

namespace rigcast {

// Reads a wide CSV into a take in mm: positions 3M x n, valid M x n. Units are opt.units (mm
// when empty) times opt.scale. The rate is opt.rate_hz when > 0, else (n-1)/(t_last-t_first)
// from a time column (rounded to 7 significant digits), else 0 with a warning. first_frame is
// the first row's frame column, else 1. Empty or NA (in any of the three coordinates) =
// missing. Every row must have the header's field count. Ignored columns get one warning;
// duplicate marker names are renamed with a warning. metadata: source_format = "csv",
// original_units. Errors: "<file>: line N: <field>: expected X, found Y".
Expected<MarkerTake> read_wide_csv(const ByteSource& src, const TakeReadOptions& opt,
                                   std::vector<std::string>* warnings);

// Writes `take` as "frame,time,<m>_x,<m>_y,<m>_z,..." with ',', frame = first_frame + i,
// time = i / rate_hz (empty when the rate is 0), coordinates in mm in the shortest text that
// reads back to the same double, missing samples as empty fields. Names holding ',', ';', '"'
// or line breaks, a take that fails Validate(), and a failed write are errors.
Status write_wide_csv(const MarkerTake& take, std::FILE* f);

}  // namespace rigcast
