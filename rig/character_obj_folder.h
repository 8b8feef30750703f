// A face as a folder of same-topology OBJ files (ICT FaceKit, many scanning pipelines): one
// neutral mesh and one OBJ per expression shape.
//
// - The neutral is `neutral` (a file name in the folder) when given, else `neutral.obj`, else
//   the single .obj whose name contains "neutral". It is read with OpenMesh (faces, triangulated
//   as a fan) into a TriMesh; OpenMesh keeps the OBJ's vertex order (checked against the file's
//   own `v` lines; if OpenMesh ever changes the count, rigcast's own strict OBJ reader is used
//   for the faces instead). Vertex positions come from the `v` lines at full double precision
//   (OpenMesh 9's OBJ reader parses floats).
// - Every other .obj in the folder (sorted by name) is a target named after the file stem,
//   delta = shape - neutral. A shape with another vertex count is an error naming the file and
//   both counts.
// - One mesh named after the neutral's stem, one primitive, one node; units as in the files.
#pragma once

#include <string>

#include "rigcast/core/status.h"
#include "rigcast/rig/character.h"

namespace rigcast {

Expected<Character> load_obj_folder_character(const std::string& dir,
                                              const std::string& neutral = "");

}  // namespace rigcast
