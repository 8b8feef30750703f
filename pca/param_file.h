// PCA parameter trajectories as speech synthesizers exchange them: HTS-style raw little-endian
// float32, one frame per row of `columns` values (k static values, optionally followed by k
// deltas and k delta-deltas), plus a JSON sidecar `<file>.json` that says what they are.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <string>

#include "rigcast/core/status.h"

namespace rigcast {

struct ParamFileInfo {
  int k = 0;        // static dimensions
  int columns = 0;  // values per frame in the file: k, 2k or 3k
  double rate_hz = 0;
  int64_t frames = 0;
  int64_t first_frame = 1;
  std::string speaker;     // basis speaker whose mean reconstructs them; empty = own mean
  std::string basis_hash;  // basis_hash() of the basis file that made them
  std::string source;      // the take they were projected from
};

// Writes `params` (columns x T) to `path` and the sidecar to `path + ".json"`, each atomically.
Status write_param_file(const std::string& path, const Eigen::MatrixXd& params,
                        const ParamFileInfo& info);

// Reads a raw float32 file of `columns` values per frame into a columns x T matrix. Errors: a
// size that is not a whole number of frames, no frames, a non-finite value (named by frame and
// column).
Expected<Eigen::MatrixXd> read_param_file(const std::string& path, int columns);

// Reads `path + ".json"`; an IoError when there is none.
Expected<ParamFileInfo> read_param_sidecar(const std::string& param_path);

// "fnv1a64:<16 hex digits>" of a file's bytes: ties parameters to the basis that made them.
Expected<std::string> basis_hash(const std::string& basis_path);

}  // namespace rigcast
