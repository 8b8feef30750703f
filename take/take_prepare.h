// A take made ready for a model: read, stabilised onto a recorded head space, and reduced to a
// model's markers in the model's order (a PCA basis's, or a correspondence map's).
#pragma once

#include <string>
#include <vector>

#include "rigcast/core/status.h"
#include "rigcast/take/marker_take.h"
#include "rigcast/take/stabilize.h"
#include "rigcast/take/take_read_options.h"

namespace rigcast {

// Keeps the markers `names`, in that order; an error names the first one the take lacks.
Status reorder_markers(MarkerTake& take, const std::vector<std::string>& names);

// One take prepared as a PCA corpus take is: read, stabilised onto settings.reference (when
// stable markers are set), then reduced to `names` in that order. Errors name missing markers.
Expected<MarkerTake> prepared_take(const std::string& file, const StabilizeSettings& settings,
                                   const std::vector<std::string>& names,
                                   const TakeReadOptions& read, std::vector<std::string>* warnings);

}  // namespace rigcast
