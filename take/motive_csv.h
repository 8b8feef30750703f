// OptiTrack Motive CSV exports (format versions 1.2x), read only.
//
// Layout: line 1 key,value pairs ("Format Version,1.23,Take Name,...,Export Frame Rate,120,...,
// Total Exported Frames,N,...,Length Units,Millimeters,..."), a blank line, then header rows
// labelled in their first or second cell: Type (Rigid Body, Rigid Body Marker, Marker, Bone,
// ...), Name, ID, optionally Parent; a row with both label cells empty naming the property of
// each column (Rotation, Position, Mean Marker Error, Marker Quality); the axis row
// "Frame,Time (Seconds),X,Y,Z,..."; then one row per frame, an empty cell = occluded.
#pragma once

#include <string>
#include <vector>

#include "rigcast/core/byte_source.h"
#include "rigcast/core/status.h"
#include "rigcast/take/marker_take.h"
#include "rigcast/take/take_read_options.h"

namespace rigcast {

// Reads the columns whose Type is "Marker" and whose property is "Position", grouped as
// consecutive X,Y,Z triples by name, into a take in mm: positions 3M x n, valid M x n. Rigid
// bodies, their markers and bones are skipped with one warning. The rate is Export Frame Rate
// (else Capture Frame Rate) unless opt.rate_hz > 0; units are Length Units unless opt.units is
// set, times opt.scale; first_frame is the first row's Frame. Every data row must have the
// axis row's field count. A Total Exported Frames that disagrees with the rows is a warning.
// metadata: source_format = "motive-csv", original_units, take_name, motive_format_version.
// Errors: "<file>: line N: <field>: expected X, found Y".
Expected<MarkerTake> read_motive_csv(const ByteSource& src, const TakeReadOptions& opt,
                                     std::vector<std::string>* warnings);

}  // namespace rigcast
