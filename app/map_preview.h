// What a correspondence map says: its points on the character's neutral face, each labelled
// with its marker's name, from the front and in profile. Look at it before trusting a map.
#pragma once

#include <string>

#include "rigcast/core/status.h"
#include "rigcast/retarget/correspondence_map.h"
#include "rigcast/rig/character.h"

namespace rigcast {

struct MapPreviewOptions {
  int view_width = 700, view_height = 700;  // pixels of one view
};

// Writes the preview of `map` on `character` to `path` (PNG): two views side by side.
Status write_map_preview(const Character& character, const CorrespondenceMap& map,
                         const std::string& path, const MapPreviewOptions& options = {});

struct MapPreviewCommand {
  std::string character, neutral, map, out;
};
// `rigcast map preview`: loads the character and the map, then write_map_preview.
Status map_preview(const MapPreviewCommand& options, std::vector<std::string>* log);

}  // namespace rigcast
