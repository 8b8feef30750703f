// basis.json: a PcaBasis on disk, as JSON that loads back bit-exactly (every double is written
// in the shortest form that reads back to the same value).
//
// Format (version 1; all lengths are checked on load, every number must be finite):
//   {
//     "format": "rigcast.pca_basis",   fixed
//     "version": 1,
//     "units": "mm",                    lengths are mm (eigenvalues mm^2, U unitless)
//     "markers": [M names],             in order; the frame vector is x1 y1 z1 x2 y2 z2 ...
//     "dimension": d,                   = 3M
//     "speakers": [names],              speakers whose frames built U, in order
//     "means": [{"speaker": name, "frames": n, "mean": [d numbers]}, ...]   one per speaker
//     "eigenvalues": [d numbers],       decreasing, >= 0: eigenvalues of the summed scatter
//     "u_columns": [[d numbers], ...],  d entries: entry j is column j of U (principal
//                                        direction j); U must be orthonormal to 1e-8
//     "stabilization": {
//       "stable_markers": [S names],    empty = the data were not stabilised
//       "reference": [[x, y, z], ...]   S points, mm, head space; [] when not recorded
//     }
//   }
#pragma once

#include <string>
#include <string_view>

#include "rigcast/core/status.h"
#include "rigcast/pca/basis.h"

namespace rigcast {

// The JSON text of `basis`. Errors: inconsistent shapes or non-finite numbers in `basis`.
Expected<std::string> basis_json(const PcaBasis& basis);

// Parses basis JSON; `source` names the input in messages (a path). Errors name the source and
// the field ("u_columns[3]: expected 99 numbers, found 98").
Expected<PcaBasis> parse_basis_json(std::string_view text, const std::string& source);

// Writes `basis` to `path` atomically (temporary file + rename).
Status save_basis(const PcaBasis& basis, const std::string& path);

// Reads and validates a basis file.
Expected<PcaBasis> load_basis(const std::string& path);

}  // namespace rigcast
