// The retarget pipeline: a character bound to its correspondence map (RBF warp and rig solver,
// prepared once), then each clip stabilised, warped into the character and solved.
#pragma once

#include <atomic>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "rigcast/core/status.h"
#include "rigcast/retarget/correspondence_map.h"
#include "rigcast/retarget/rbf_warp.h"
#include "rigcast/retarget/rig_solver.h"
#include "rigcast/retarget/target_semantics.h"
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
  // Semantic transfer (the map's "reference"): the reference character bound to its map solves
  // each clip; its ARKit weights are copied by name. Then `solver` is null and, per target of
  // the bound mesh, copy_shape is the ARKit shape it takes (-1: none, held at 0) with its
  // multiplier and offset; copy_deltas (3N x K, mesh units) give the fit.
  std::shared_ptr<const RetargetRig> reference;
  std::vector<int> copy_shape;
  Eigen::VectorXd copy_multiplier, copy_offset;
  Eigen::MatrixXd copy_deltas;
  TargetSemantics copy_semantics;  // for the report's weight statistics

  // The solver's type, or "reference" for semantic transfer.
  std::string solver_type() const { return solver ? solver->type() : "reference"; }
};

class ReferenceShare;

// Loads the character and map and binds them (solver_type empty = the map's). With
// `head_space` (a PCA basis's stabilisation), the neutral take is brought into the basis's head
// space and clips are taken to be there already (reconstructed from parameters).
Expected<RetargetRig> retarget_rig(const std::string& character, const std::string& neutral,
                                   const std::string& map, const std::string& solver_type,
                                   const StabilizeSettings* head_space = nullptr);
// The same from a loaded character and map: `rigcast batch` loads a character once and binds it
// twice when it has both captured and PCA lines (two head spaces), and edits the map's solver
// settings from its manifest.
// With `share`, a map's reference rig is bound once for every character that names it.
Expected<RetargetRig> retarget_rig(std::shared_ptr<const Character> character,
                                   CorrespondenceMap map, const std::string& solver_type,
                                   const StabilizeSettings* head_space = nullptr,
                                   ReferenceShare* share = nullptr);

// One clip: the take's map markers, stabilised onto the neutral frame when the map says so,
// warped into the mesh and solved. `take` keeps its own markers; missing ones are gaps. Taken
// by value: it is stabilised and reordered in place (move it in when it is not needed after).
// With `warped`, it also gets the warped markers the solve fitted (3N x T, mesh space, NaN =
// missing): what a preview draws on the face.
// With `share` and a reference rig, the clip is solved on the reference once for every
// character that names it: `name` identifies the clip (a batch line's name).
// With `progress`, the clip's work is reported as done of T (its frames): warping counts the
// first half (every few thousand frames), solving the second (all at once when done).
using ClipProgress = std::function<void(const char* stage, int64_t done, int64_t total)>;
Status retarget_clip(const RetargetRig& rig, MarkerTake take, const std::string& name,
                     AnimationClip& clip, ClipReport& report, Eigen::MatrixXd* warped = nullptr,
                     ReferenceShare* share = nullptr, const ClipProgress& progress = {});

// The work semantic transfer shares across characters (rigcast batch: hundreds of characters
// naming one reference): each reference rig bound once, each clip solved on it once. Safe to
// use from many threads.
class ReferenceShare {
 public:
  struct Clip {
    Eigen::MatrixXd curves;  // 52 x T ARKit weights (NaN rows: shapes the reference lacks)
    ClipReport report;       // the reference's solve
  };
  // The reference rig for (character, map) files in `head_space`; bound by `bind` the first
  // time.
  Expected<std::shared_ptr<const RetargetRig>> rig(
      const std::string& character, const std::string& map, const StabilizeSettings* head_space,
      const std::function<Expected<RetargetRig>()>& bind);
  // Clip `name` on `reference`, solved by `solve` the first time.
  Expected<std::shared_ptr<const Clip>> clip(const RetargetRig* reference, const std::string& name,
                                             const std::function<Expected<Clip>()>& solve);
  // Drops the clips named `name` (every character that needs them has them).
  void forget(const std::string& name);
  int clips_solved() const { return clips_solved_; }  // clips solved on them so far

 private:
  struct Pending;
  std::shared_ptr<Pending> slot(std::map<std::string, std::shared_ptr<Pending>>& table,
                                const std::string& key);
  std::mutex mu_;
  std::map<std::string, std::shared_ptr<Pending>> rigs_, clips_;
  std::atomic<int> clips_solved_{0};
};

}  // namespace rigcast
