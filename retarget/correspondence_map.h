// A character's correspondence map: which point of the character's neutral surface each marker
// drives, where the source neutral pose comes from, and the warp and solver settings. Plain JSON
// for a person (or the Blender add-on) to review and edit; fields rigcast does not know are kept
// on a round trip.
//
// {
//   "format": "rigcast-map", "version": 1,
//   "mesh": "Head",                  // mesh name (or index) the markers sit on
//   "mesh_unit_mm": 10,              // millimetres per mesh unit (reports are in mm)
//   "markers": [                     // one per marker, in solve order
//     {"name": "Chin", "vertex": 1234},              // a vertex (counted across primitives)
//     {"name": "Lip", "triangle": 77, "barycentric": [0.2, 0.3, 0.5]}  // or a surface point
//   ],
//   "neutral": {"take": "neutral.c3d", "frame": 0},  // relative to the map's folder
//          or {"positions": {"Chin": [x, y, z], ...}} // mm
//   "stabilize": ["ForeHead_M", ...],  // optional: remove head motion onto the neutral frame
//   "rbf": {"kernel": "linear", "shape": 0, "lambda": 0},  // linear|cubic|gaussian|multiquadric
//   "solver": {"type": "blendshape", "targets": ["jawOpen", ...], "l2": 0, "l1": 0,
//              "smoothing": 0, "bounds": {"jawOpen": [0, 1]}, "fixed": {"eyeBlink_L": 0}},
//   "target_names": {"jawOpen": "AK_25_JawOpen"},     // optional remapping: map name -> mesh name
//   "reference": {"character": "ref.glb",             // optional: semantic transfer (below)
//                 "map": "ref.map.json",              // relative to this map's folder
//                 "multipliers": {"jawOpen": 1.2},    // optional, by ARKit name: w = m w_ref + o,
//                 "offsets": {"mouthClose": -0.05}}   // then clamped to [0, 1]
//   "head_joint": "Bip01 Head",                      // optional: the joint the actor's head
//                                                    // rotation (what stabilize takes out) drives
//   "made_for": {"character": "face.glb",            // optional (map init writes it): what
//                "mesh_vertices": 4000,              // the map was made for, and a few of the
//                "vertices": {"0": [x, y, z], ...}}  // mesh's neutral vertices (mesh units)
// }
//
// Binding checks "made_for": a character whose mesh has another vertex count, or whose recorded
// vertices sit more than 5 mm from where they were, is refused (a map made for another face
// lands its markers anywhere), unless the caller says any_character.
//
// Semantic transfer: with a "reference", a take is solved once on the reference character (a
// blendshape solve with the reference map) and its ARKit weights are copied by name to this
// character's ARKit targets (sides of split shapes take the shape's weight; a split reference
// gives the mean of its sides), as Audio2Face drives many characters from one solve. Targets
// that are not ARKit shapes stay at 0. Without it the character is its own reference.
//
// Which keys "solver" may hold, their types, defaults and ranges, is what the registered solvers
// declare (rig_solver.h; `rigcast map schema --json` prints it). The "bone" and "hybrid" solvers
// read the driven joints from "solver":
//   "joints": [{"name": "Bip01 MJaw",                // a node of the character (a skin joint)
//               "hinge": {"axis": [0, 0, 1], "min": -5, "max": 25},  // optional: 1 dof, degrees,
//                                                    // axis in the joint's rest frame
//               "translate": false,                  // optional: also solve its translation
//               "markers": ["Chin", "Jaw_L"]}]       // optional: the markers that drive it;
//                                                    // default: those whose point is mostly
//                                                    // (>= 0.5) skinned to it or below it
#pragma once

#include <Eigen/Core>
#include <map>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "rigcast/core/status.h"
#include "rigcast/retarget/solver_settings.h"

namespace rigcast {

struct MarkerCorrespondence {
  std::string name;
  int vertex = -1;    // >= 0: a vertex of the mesh
  int triangle = -1;  // >= 0: a triangle of the mesh, with barycentric weights
  Eigen::Vector3d barycentric = Eigen::Vector3d::Zero();
};

struct ReferenceRig {
  std::string character, map;                          // as written (relative to the map's folder)
  std::map<std::string, double> multipliers, offsets;  // by ARKit name (arkit_names.h)
  bool empty() const { return character.empty(); }
};

// What a map was made for: the character file's name, its mesh's vertex count and a
// fingerprint of the mesh (a few neutral vertices, mesh units). Empty (mesh_vertices < 0) in maps
// made by hand or before it was recorded: those are not checked.
struct MapOrigin {
  std::string character;
  int mesh_vertices = -1;
  std::map<int, Eigen::Vector3d> vertices;
  bool empty() const { return mesh_vertices < 0; }
};

// The origin of a map made on `mesh` (3 x V, mesh units) of the character file `character`:
// 16 vertices evenly spread over its indices.
MapOrigin map_origin(const std::string& character, const Eigen::Matrix3Xd& mesh);

// Whether a character's mesh (3 x V, mesh units) is the one `origin` records: an error naming
// both files when not (`map_file` the map's, `character` the one given).
Status check_map_origin(const MapOrigin& origin, const Eigen::Matrix3Xd& mesh, double mesh_unit_mm,
                        const std::string& map_file, const std::string& character,
                        const std::string& mesh_name);

struct CorrespondenceMap {
  std::string mesh;  // name, or a decimal index
  double mesh_unit_mm = 1.0;
  std::vector<MarkerCorrespondence> markers;
  std::string neutral_take;  // as written (relative to the map's folder)
  int neutral_frame = 0;
  std::map<std::string, Eigen::Vector3d> neutral_positions;  // mm, when given inline
  std::vector<std::string> stabilize;
  std::string rbf_kernel = "linear";
  double rbf_shape = 0, rbf_lambda = 0;
  std::string solver_type = "blendshape";
  // Every setting the registered solvers declare (rig_solver.h): the file's values, the
  // declared defaults for the rest ("targets", "l2", "l1", "smoothing", "bounds", "fixed",
  // "joints", ...).
  SolverSettings solver = default_solver_settings();
  std::map<std::string, std::string> target_names;  // map name -> mesh target name
  ReferenceRig reference;                           // empty: the character is its own
  MapOrigin made_for;                               // empty: not recorded (not checked)
  std::string head_joint;                           // empty: the head stays still
  bool any_character = false;  // not in the file: the caller's leave to skip the made_for check
  nlohmann::json document;     // the file as read: unknown fields survive a save
  // Read from the file: what it holds that rigcast ignores but probably meant, one line each
  // ("map.json: solver.smothing: not a setting of any solver (did you mean 'smoothing'?);
  // ignored").
  std::vector<std::string> warnings;
  std::string file;  // where it was read from (for relative paths and messages)

  // The mesh target name for a name used in the map (after target_names remapping).
  std::string mesh_target(const std::string& name) const;
  // neutral_take resolved against the map's folder.
  std::string neutral_take_path() const;
  // A path of the map's (reference.character, ...) resolved against the map's folder.
  std::string resolve(const std::string& path) const;
};

// Errors name the file and the field: "map.json: markers[3].vertex: expected an integer >= 0".
Expected<CorrespondenceMap> parse_correspondence_map(const std::string& text,
                                                     const std::string& file);
Expected<CorrespondenceMap> load_correspondence_map(const std::string& path);
// The document with every modelled field updated from `map`; written atomically.
nlohmann::json correspondence_map_json(const CorrespondenceMap& map);
Status save_correspondence_map(const CorrespondenceMap& map, const std::string& path);

}  // namespace rigcast
