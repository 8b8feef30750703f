// `rigcast map init`: a first correspondence map from a few landmarks. A similarity transform
// (rotation, translation, uniform scale; Umeyama) is fitted from the landmark markers of a
// neutral frame to their vertices, every marker is carried over with it and snapped to the
// closest point of the character's neutral surface.
#pragma once

#include <string>
#include <utility>
#include <vector>

#include "rigcast/core/status.h"
#include "rigcast/retarget/correspondence_map.h"

namespace rigcast {

struct MapInitOptions {
  std::string markers;  // neutral take
  int frame = 0;        // its neutral frame (a note names a clearly more neutral one)
  std::string character;
  std::string neutral;  // OBJ-folder characters: the neutral shape
  std::string mesh;     // empty = the mesh with the most morph targets
  std::vector<std::pair<std::string, int>> landmarks;  // marker -> vertex, >= 3
  // Recorded in the map; empty = chosen (stable_markers on the upper face), {"none"} = none.
  std::vector<std::string> stabilize;
  std::string drop;  // regex of markers to leave out of the map (e.g. eyelids)
  std::string out;
  std::string preview;  // optional: a PNG of the map's points on the neutral face
};

Status map_init(const MapInitOptions& options, std::vector<std::string>* log);

}  // namespace rigcast
