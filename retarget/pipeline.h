// The retarget pipeline: a character bound to its correspondence map (RBF warp and rig solver,
// prepared once), then each clip stabilised, warped into the character and solved.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "rigcast/core/status.h"
#include "rigcast/retarget/correspondence_map.h"
#include "rigcast/retarget/rbf_warp.h"
#include "rigcast/retarget/rig_solver.h"
#include "rigcast/rig/animation_clip.h"
#include "rigcast/rig/character.h"
#include "rigcast/take/marker_take.h"
#include "rigcast/take/stabilize.h"

namespace rigcast {

// A character bound to a map: the RBF warp from source neutral markers to the mesh points and
// the chosen solver, prepared once and reused for every clip.
struct RetargetRig {
  // Held by pointer: the binding and the solver point at them, and the rig is moved around.
  std::shared_ptr<const Character> character;
  std::shared_ptr<const CorrespondenceMap> map;
  RigBinding binding;
  std::unique_ptr<RigSolver> solver;
  RbfWarp warp;                       // source neutral markers (mm) -> mesh points
  Eigen::Matrix3Xd source_neutral;    // 3 x N, mm: the markers' neutral positions
  Eigen::Matrix3Xd stable_reference;  // 3 x S, mm: the neutral frame's stable markers
  std::vector<std::string> stable;    // markers clips are stabilised on (empty = none)
  bool head_space = false;            // clips come stabilised (a PCA basis's head space)
};

// Loads the character and map and binds them (solver_type empty = the map's). With
// `head_space` (a PCA basis's stabilisation), the neutral take is brought into the basis's head
// space and clips are taken to be there already (reconstructed from parameters).
Expected<RetargetRig> retarget_rig(const std::string& character, const std::string& neutral,
                                   const std::string& map, const std::string& solver_type,
                                   const StabilizeSettings* head_space = nullptr);
// The same from a loaded character and map: `rigcast batch` loads a character once and binds it
// twice when it has both captured and PCA lines (two head spaces), and edits the map's solver
// settings from its manifest.
Expected<RetargetRig> retarget_rig(std::shared_ptr<const Character> character,
                                   CorrespondenceMap map, const std::string& solver_type,
                                   const StabilizeSettings* head_space = nullptr);

// One clip: the take's map markers, stabilised onto the neutral frame when the map says so,
// warped into the mesh and solved. `take` keeps its own markers; missing ones are gaps. Taken
// by value: it is stabilised and reordered in place (move it in when it is not needed after).
// With `warped`, it also gets the warped markers the solve fitted (3N x T, mesh space, NaN =
// missing): what a preview draws on the face.
Status retarget_clip(const RetargetRig& rig, MarkerTake take, const std::string& name,
                     AnimationClip& clip, ClipReport& report, Eigen::MatrixXd* warped = nullptr);

}  // namespace rigcast
