// The one interface where rig types truly vary. A RigSolver is bound once to a character and
// its correspondence map (precomputing whatever it can), then turns clips of warped marker
// positions into animation channels. Solvers are listed in an explicit registry.
//
// Adding a solver: write retarget/solvers/<type>_rig_solver.cpp with a factory and the
// settings it reads,
//   Expected<std::unique_ptr<RigSolver>> make_<type>_rig_solver(const RigBinding&);
//   std::vector<SettingSpec> <type>_solver_settings();
// declare both in rig_solver.cpp and add one line {"<type>", "...", &make_<type>_rig_solver,
// <type>_solver_settings()} to the registry there (or call add_rig_solver, as
// tests/retarget/rig_solver_test.cpp does). Maps choose a solver with "solver": {"type":
// "<type>"}, the CLI with --solver; the solver reads its settings from binding.map->solver.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <limits>
#include <memory>
#include <string>
#include <vector>

#include "rigcast/core/status.h"
#include "rigcast/retarget/correspondence_map.h"
#include "rigcast/retarget/solver_settings.h"
#include "rigcast/rig/animation_clip.h"
#include "rigcast/rig/character.h"
#include "rigcast/rig/keyframe_reduction.h"

namespace rigcast {

// What a solver binds to; the character and map outlive the solver.
struct RigBinding {
  const Character* character = nullptr;
  const CorrespondenceMap* map = nullptr;
  int mesh = -1;            // the map's mesh in the character
  Eigen::Matrix3Xd points;  // 3 x N, mesh space: the markers' neutral points on that mesh
  // 3N x R, mesh space (NaN = missing): the actor's range of motion, warped (the map's
  // solver.range_takes, or its neutral take); empty = none. Solvers that align their ranges to
  // the actor's read it once, when they are made.
  Eigen::MatrixXd range;
};

struct ClipReport {
  std::string name;
  int frames = 0;
  double fit_rmse_mm = 0;    // RMS distance at the correspondence points, mm
  double max_error_mm = 0;   // the largest such distance, mm
  double jitter = 0;         // mean |second difference| of the solved channels
  double solve_seconds = 0;  // the solve alone, no I/O
  // Without stabilisation: how far the take's head moves (the largest RMS displacement of the
  // neutral markers under each frame's rigid fit, mm); NaN when the clip was stabilised.
  double head_motion_mm = std::numeric_limits<double>::quiet_NaN();
  // Solvers with blendshape weights: what the weights look like, beside the fit (a wrong
  // answer can fit better). NaN (0 for the count) for solvers without weights.
  double active_per_frame = std::numeric_limits<double>::quiet_NaN();    // mean count > 0.05
  double at_bound_per_frame = std::numeric_limits<double>::quiet_NaN();  // mean count >= 0.99
  int at_bound_max = 0;                                                  // most in one frame
  // Max over frames and antagonist pairs (target_semantics.h) of min(w_a, w_b).
  double antagonists = std::numeric_limits<double>::quiet_NaN();
  // On a rig with the ARKit base: the share of all weight on targets that are not ARKit
  // shapes (visemes, FACS, ...); NaN on other rigs.
  double compound_share = std::numeric_limits<double>::quiet_NaN();
  // With stabilisation: per frame, the actor's head rotation away from the neutral pose, in
  // the bound mesh's space (what stabilising took out; the Live Link CSV's head columns).
  // Empty without stabilisation.
  std::vector<Eigen::Quaterniond> head_rotation;
  // With keyframe reduction (retarget --max-error): the keys kept and the largest deviation
  // measured; keys_before 0 without it.
  KeyReport keys;
};

class RigSolver {
 public:
  virtual ~RigSolver() = default;
  virtual const char* type() const = 0;
  // targets: 3N x T, mesh space of the bound mesh, the warped markers of one clip (NaN =
  // missing). Fills clip's channels (name, rate and frames are set by the caller).
  virtual Status solve(const Eigen::MatrixXd& targets, AnimationClip& clip,
                       ClipReport& report) const = 0;
};

using RigSolverFactory = Expected<std::unique_ptr<RigSolver>> (*)(const RigBinding&);

struct RigSolverEntry {
  std::string type;
  std::string description;
  RigSolverFactory make = nullptr;
  // What a map's "solver" object may hold for this type, declared once, here: the map parser
  // and writer, batch overrides, --help and `rigcast map schema` all read it.
  std::vector<SettingSpec> settings;
};

// Every solver rigcast has, in a fixed order, then those added with add_rig_solver.
const std::vector<RigSolverEntry>& rig_solver_registry();

// Adds a solver type (a test's, a plugin's); call it before any map is read. Refused when the
// type is registered already, or when a setting has the name of another type's setting but not
// its type, default or range (a map's "solver" keys mean one thing whatever the type).
Status add_rig_solver(RigSolverEntry entry);

// Every registered type's settings, each name once, in registry order.
std::vector<SettingSpec> all_solver_settings();

// {"format": "rigcast-map-schema", "version": 1, "solvers": [{"type", "description",
// "settings": [setting_spec_json...]}]}: what `rigcast map schema --json` prints.
nlohmann::json rig_solver_schema();

// The solver of `type` bound to `binding`; an error lists the types there are.
Expected<std::unique_ptr<RigSolver>> make_rig_solver(const std::string& type,
                                                     const RigBinding& binding);

}  // namespace rigcast
