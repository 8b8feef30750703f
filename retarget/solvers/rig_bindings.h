// What the rig solvers share: turning a binding (character + map + mesh) into the settings of
// the solve behind them, and turning solved values into animation channels. Internal to the
// solvers in retarget/*_rig_solver.cpp.
#pragma once

#include <Eigen/Core>
#include <vector>

#include "rigcast/retarget/rig_solver.h"
#include "rigcast/retarget/solve/blendshape_solve.h"
#include "rigcast/retarget/solve/bone_solve.h"
#include "rigcast/retarget/target_semantics.h"
#include "rigcast/rig/animation_clip.h"

namespace rigcast {

// The blendshape solve over the map's mesh's targets (map settings, unobservable targets held
// at 0). Errors name the map file and field.
// held: K flags or nullptr; a flagged target is held at 0 unless the map lists it in
// solver.targets.
// semantics: optional out, what the targets mean (target_semantics.h); with the map's
// hold_compounds (default on) a rig with the ARKit base solves its ARKit shapes only.
Expected<BlendshapeSolver> blendshape_binding(const RigBinding& binding,
                                              const std::vector<uint8_t>* held = nullptr,
                                              TargetSemantics* semantics = nullptr);

// After a solve: antagonists resolved (the map's "antagonists", default on) and the fit of the
// weights that are written, in the report (mesh units converted). targets: 3N x T, mesh units.
void finish_blendshape_weights(const RigBinding& binding, const BlendshapeSolver& solver,
                               const TargetSemantics& semantics, const Eigen::MatrixXd& targets,
                               Eigen::MatrixXd& weights, ClipReport& report);

// weights: K x T for the bound mesh's targets (moved into the clip: long clips are big). Adds a
// weights channel for every node of the bound mesh and of every other mesh with targets of the
// same names.
void weight_channels(const RigBinding& binding, Eigen::MatrixXd&& weights, AnimationClip& clip);

// Fills the report's weight statistics (active, at the bound, antagonists, compound share)
// from the bound mesh's K x T weights.
void weight_statistics(const TargetSemantics& semantics, const Eigen::MatrixXd& weights,
                       ClipReport& report);

// The fit of weights as the character shows them: y0 + d w (d: 3N x K, w: K x T) against
// targets (3N x T, NaN = missing), into report's fit_rmse_mm and max_error_mm (mm per unit).
void shape_fit(const Eigen::VectorXd& y0, const Eigen::MatrixXd& d, const Eigen::MatrixXd& w,
               const Eigen::MatrixXd& targets, double mm, ClipReport& report);

// Fills report's fit numbers from mesh-unit values (mm = the map's mesh_unit_mm).
inline void set_fit(ClipReport& report, double mm, double rmse, double max_error, double jitter,
                    Eigen::Index frames) {
  report.fit_rmse_mm = rmse * mm;
  report.max_error_mm = max_error * mm;
  report.jitter = jitter;
  report.frames = static_cast<int>(frames);
}

// The bone solve of the map's "solver.joints". used_all: every marker is in the data term
// (otherwise only the markers that drive a joint: named, or mostly skinned to it).
Expected<BoneSolver> bone_binding(const RigBinding& binding, bool used_all);

// dofs: P x T. Adds a rotation channel (and a translation channel where solved) per joint.
void bone_channels(const BoneSolver& solver, const Eigen::MatrixXd& dofs, AnimationClip& clip);

}  // namespace rigcast
