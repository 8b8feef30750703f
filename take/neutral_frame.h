// The most neutral frame of a take: the one nearest the take's median pose, head motion aside.
// A capture rarely starts at rest (the bundled speech take's frame 0 has the right mouth corner
// 3.2 mm up and the jaw 2.4 mm to the side), and a map built on such a frame reads that
// offset into every other frame as an expression.
#pragma once

#include <string>

#include "rigcast/core/status.h"
#include "rigcast/take/marker_take.h"

namespace rigcast {

struct NeutralFrame {
  int frame = -1;
  double distance_mm = 0;  // RMS over the markers, from the median pose
  // The same for the frame asked about (-1 when it lacks one of the markers).
  double asked_distance_mm = -1;
};

// Over the markers seen in at least half the frames: the frames that have them all (at most
// 4096 of them, evenly spread, on a long take) are aligned rigidly (Kabsch) onto a reference
// pose, the reference replaced by the per-coordinate median of the aligned frames (three rounds,
// from the first such frame), and the frame nearest that median (over all such frames) returned,
// with the distance of frame `asked` for comparison. The median is rest only where the take is
// mostly at rest (speech); a range-of-motion take is not. Errors (naming `file`): fewer than 3 such
// markers, or no frame has them all.
Expected<NeutralFrame> neutral_frame(const MarkerTake& take, const std::string& file,
                                     int asked = 0);

}  // namespace rigcast
