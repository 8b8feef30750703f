// The marker take: one capture (or one synthesized utterance) of M markers over n frames.
// Everything rigcast reads is converted into this model, in millimetres, on load.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "rigcast/core/status.h"

namespace rigcast {

using ValidityMask = Eigen::Array<uint8_t, Eigen::Dynamic, Eigen::Dynamic>;

struct MarkerTake {
  std::vector<std::string> names;  // M marker names, unique, in file order
  double rate_hz = 0.0;            // frames per second; 0 = unknown (e.g. a CSV without time)
  int64_t first_frame = 1;         // number of the first frame as the source counts it
  // 3M x n, mm, column = frame, rows x1 y1 z1 x2 y2 z2 ... (the paper's layout).
  // A missing sample holds NaN in all three rows, never 0.
  Eigen::MatrixXd positions;
  ValidityMask valid;  // M x n, 1 = a measured position, 0 = missing (occluded, residual < 0, NA)
  // Free-form provenance: "source_format", "original_units", "manufacturer", ...
  std::map<std::string, std::string> metadata;

  int marker_count() const { return static_cast<int>(names.size()); }
  int frame_count() const { return static_cast<int>(positions.cols()); }
  int64_t missing_count() const;  // marker-frames without a valid position

  // Rules: names non-empty and unique; positions is 3M x n and valid is M x n; valid(m, f) is 1
  // exactly when the three coordinates of marker m in frame f are finite; rate_hz is finite and
  // >= 0. Returns the first rule broken.
  Status Validate() const;
};

// Allocates an M x n take with every sample missing (NaN, valid = 0).
MarkerTake make_empty_take(std::vector<std::string> names, int frames);

// Marks sample (m, f) missing: NaN coordinates and valid = 0.
void set_missing(MarkerTake& take, int marker, int frame);

// Sets valid from the positions: a sample is valid when its coordinates are finite.
void update_validity(MarkerTake& take);

// Renames duplicates "A", "A" -> "A", "A_2" (then "A_3", ...), skipping names already taken.
// Returns the number of names changed.
int make_names_unique(std::vector<std::string>& names);

// Keeps markers whose name does not fully match `regex` (ECMAScript). Bad regex -> error.
Status drop_markers(MarkerTake& take, const std::string& regex);

}  // namespace rigcast
