// Which markers enter the PCA: all but those dropped by exact name or by regular expression.
#pragma once

#include <string>
#include <vector>

#include "rigcast/core/status.h"
#include "rigcast/pca/speaker.h"
#include "rigcast/take/marker_take.h"

namespace rigcast {

struct MarkerSelection {
  std::vector<std::string> drop_names;  // exact names; a name the take lacks is an error
  std::string drop_regex;               // ECMAScript, full match (io's drop_markers); empty = none
};

// Removes the selected markers from `take` (names, positions and validity rows).
Status select_markers(MarkerTake& take, const MarkerSelection& selection);

// The same selection applied to every take of every speaker.
Status select_markers(std::vector<Speaker>& speakers, const MarkerSelection& selection);

}  // namespace rigcast
