// `rigcast retarget`: marker takes (or PCA parameter files) onto one character through its
// correspondence map, written as an animated glTF with one animation per clip.
#pragma once

#include <functional>
#include <string>
#include <vector>

#include "rigcast/core/status.h"
#include "rigcast/retarget/pipeline.h"
#include "rigcast/take/take_read_options.h"

namespace rigcast {

struct RetargetOptions {
  std::string character;
  std::string neutral;  // OBJ-folder characters: the neutral shape's file name
  std::string map;
  std::vector<std::string> takes;   // marker takes, one clip each (named after the file stem)
  std::vector<std::string> params;  // or PCA parameter files (with basis + speaker)
  // or ARKit curves (Live Link Face CSV), put on the character by ARKit name: no solve, and
  // the map (optional) only for its target_names
  std::vector<std::string> weights;
  std::string basis, speaker;
  bool static_only = false;
  std::string solver;          // overrides the map's solver type when set
  bool any_character = false;  // use the map on a character other than the one it was made for
  // A head or neck joint the actor's head rotation (what the map's stabilisation takes out)
  // drives, so the character is not frozen from the neck up; empty: none.
  std::string head_joint;
  // > 0: keyframe reduction, each channel within this of the solve at every frame (weights in
  // weight units, rotations in degrees, translations in mm); 0: a key every frame. glTF only.
  double max_error = 0;
  std::string out;          // .glb or .gltf
  std::string report;       // optional JSON report (+ an HTML page beside it, R.html)
  std::string preview_dir;  // optional: a contact sheet per clip, <preview_dir>/<clip>.png
  TakeReadOptions read;
  // Long work, for the caller to show: per clip, frames done of `total`, and what is being done
  // ("2/3 animface_cheeks: solving"; "writing OUT").
  std::function<void(const std::string& stage, int64_t done, int64_t total)> progress;
};

Status retarget(const RetargetOptions& options, std::vector<std::string>* log);

}  // namespace rigcast
