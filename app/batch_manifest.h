// The manifest of `rigcast batch`: which dialogue lines go onto which characters, and where the
// animations go. Plain JSON, written by hand or by a pipeline script:
//
// {
//   "format": "rigcast-batch", "version": 1,          // optional; checked when present
//   "characters": [                                   // at least one; names unique
//     {"name": "male08",                              // [A-Za-z0-9_.-]+, used in output names
//      "file": "characters/male08.glb",               // .glb/.gltf, .fbx/.dae/.obj, OBJ folder
//      "neutral": "neutral.obj",                      // optional: OBJ folders' neutral shape
//      "map": "characters/male08.map.json",           // correspondence map
//      "solver": {"type": "blendshape", "l2": 0, "l1": 0, "smoothing": 0,   // optional:
//                 "targets": ["jawOpen"], "bounds": {"jawOpen": [0, 1]},    // overrides the
//                 "fixed": {"eyeBlink_L": 0}},                              // map's "solver"
//                 (any setting a registered solver declares: `rigcast map schema`)
//      "any_character": false}                        // optional: the map may be one made for
//                                                     // another character (its made_for)
//   ],
//   "basis": "basis.json", "speaker": "cheeks",       // optional defaults for "params" lines
//   "lines": [                                        // at least one; names unique
//     {"name": "cheeks",                              // default: the file's stem
//      "take": "takes/cheeks.c3d",                    // a marker take (C3D, TRC, CSV), or
//      "rate_hz": 60},                                // optional: overrides the take's rate
//     {"params": "pca/line_0001.f32",                 // an HTS float32 PCA parameter file
//      "basis": "basis.json", "speaker": "cheeks",    // (its sidecar P.f32.json gives k, rate)
//      "static_only": false,                          // static + deltas: use the static part
//      "characters": ["male08"]}                      // optional: only these (default: all)
//   ],
//   "output": {"mode": "per_character",               // one .glb per character holding all its
//                                                     // lines as animations (default), or
//                                                     // "per_line": one file per (line, char.)
//              "folder": "out",                       // default: the manifest's folder
//              "name": "{character}.glb",             // default; per_line:
//                                                     // "{character}/{line}.glb"
//              "max_error": 0.01}                     // optional: keyframe reduction (retarget
//                                                     // --max-error); default 0, every frame
// }
//
// Relative paths are resolved against the manifest's folder; "${NAME}" in a path is replaced by
// the environment variable NAME (an error when unset), so one manifest serves a workstation and a
// cluster's scratch space. Errors name the file, the JSON path and what was expected versus
// found: "batch.json: lines[3].take: expected a string, found 12".
#pragma once

#include <map>
#include <set>
#include <string>
#include <vector>

#include "rigcast/core/status.h"
#include "rigcast/retarget/solver_settings.h"

namespace rigcast {

struct BatchCharacter {
  std::string name, file, neutral, map;  // paths resolved
  bool any_character = false;            // the map may be one made for another character
  // Overrides of the map's solver settings; only the keys present in the manifest apply.
  std::string solver_type;
  std::set<std::string> solver_keys;  // the settings the manifest gives (declared ones only)
  SolverSettings solver;              // their values
};

struct BatchLine {
  std::string name;
  std::string take;    // a marker take, or
  std::string params;  // a PCA parameter file with:
  std::string basis, speaker;
  bool static_only = false;
  double rate_hz = 0;                   // > 0: overrides the input's rate
  std::vector<std::string> characters;  // empty = every character
};

enum class BatchOutputMode { kPerCharacter, kPerLine };

struct BatchManifest {
  std::vector<BatchCharacter> characters;
  std::vector<BatchLine> lines;
  BatchOutputMode mode = BatchOutputMode::kPerCharacter;
  std::string folder;        // resolved
  std::string name_pattern;  // "{character}" and (per_line) "{line}"; ends in .glb or .gltf
  // output.max_error: keyframe reduction as retarget --max-error (0: a key every frame)
  double max_error = 0;
  std::string file;  // the manifest as given (for messages)
};

Expected<BatchManifest> parse_batch_manifest(const std::string& text, const std::string& file);
Expected<BatchManifest> load_batch_manifest(const std::string& path);

// The output file of (line, character) under the manifest's pattern (per_character: `line` is
// ignored).
std::string batch_output_path(const BatchManifest& manifest, const std::string& line,
                              const std::string& character);

}  // namespace rigcast
