// Which markers move with the skull: the set whose pairwise distances change least over a take
// (a rigid body keeps them). Stabilisation fits each frame on such markers.
#pragma once

#include <string>
#include <vector>

#include "rigcast/core/status.h"
#include "rigcast/take/marker_take.h"

namespace rigcast {

struct StableMarkerChoice {
  std::vector<std::string> markers;  // in the order of `candidates`
  // Per chosen marker: RMS over the take of the change of its distances to the other chosen
  // markers (about their mean), mm.
  std::vector<double> distance_change_mm;
};

// Among `candidates` (names of the take's markers), the largest set of at most `most` that
// starts from the most rigid triple and adds markers whose distance changes stay within
// `tolerance_mm` (RMS) of every chosen one. A set still thin (second extent under half the
// first, e.g. a row across the forehead) then takes the candidates that widen it most, within
// max(4 tolerance, twice the set's worst change), until it is not. Frames where a marker is missing
// do not count for its pairs; a pair seen together in fewer than half the frames (or in fewer than
// 2) cannot be chosen. Errors: fewer than 3 candidates, a name the take lacks, or no triple with
// frames where all three are seen.
Expected<StableMarkerChoice> stable_markers(const MarkerTake& take,
                                            const std::vector<std::string>& candidates,
                                            double tolerance_mm = 0.5, int most = 6);

}  // namespace rigcast
