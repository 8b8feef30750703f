// What a rig's morph targets mean, as far as a solve needs to know: which are ARKit shapes,
// which are compounds of others (visemes, FACS units and vendor sets on a rig that also has the
// ARKit base) and so held at 0, and which pairs pull the same part opposite ways (antagonists:
// jawLeft/jawRight by name, or any two whose deltas at the markers point apart) and so are
// never both on.
#pragma once

#include <Eigen/Core>
#include <string>
#include <vector>

#include "rigcast/rig/character.h"

namespace rigcast {

struct Antagonist {
  int a = -1, b = -1;  // targets
  // How much of a's delta b cancels, per unit of b: max(0, -d_a.d_b / |d_a|^2) (and the
  // reverse), at the correspondence points.
  double b_in_a = 0, a_in_b = 0;
  bool named = false;  // an ARKit pair; otherwise found by the deltas' directions
};

struct TargetSemantics {
  std::vector<int> arkit;  // K: each target's ARKit shape (arkit_names.h), or -1
  // The rig has the ARKit base: at least half of the 52 move the correspondence points.
  bool arkit_base = false;
  // Targets held at 0, ascending: compounds of the base, and the ARKit shapes face markers
  // cannot see (eyeLook*, tongueOut).
  std::vector<int> compounds;
  std::vector<Antagonist> antagonists;
  bool resolve_antagonists = true;  // the solvers resolve them (solver.antagonists)
  // K: range alignment (blendshape solver's range_mode): the solve's delta of target k is the
  // rig's times range_scale[k], so its weight 1 is the actor's extreme. Empty or 1 = none.
  Eigen::VectorXd range_scale;
};

// D: 3N x K target deltas at the correspondence points (any unit). `solved`: the targets the
// solve may use (those that move a point). With `hold_compounds`, a rig with the ARKit base has
// every other target in `compounds`; on another rig a target is a compound when a non-negative
// combination of the remaining ones matches its delta within 15% (largest deltas tried first).
// Antagonists are the named ARKit pairs and the solved pairs whose deltas' cosine is below
// `opposed` (eyeBlink/eyeWide, eyeLookIn/eyeLookOut, mouthLowerDown/mouthShrugLower), except
// jawOpen with mouthClose, which ARKit combines. -0.9: at -0.6 speech's own combinations (jawOpen
// with mouthPress, brows with blinks) were cut apart.
TargetSemantics target_semantics(const CharacterMesh& mesh, const Eigen::MatrixXd& D,
                                 const std::vector<int>& solved, bool hold_compounds,
                                 double opposed = -0.9);

// Non-negative least squares: argmin |a x - b| subject to x >= 0 (Lawson & Hanson).
Eigen::VectorXd nnls(const Eigen::MatrixXd& a, const Eigen::VectorXd& b);

// weights: K x T, solved. Per frame and antagonist pair with both on, the smaller goes to 0 and
// the larger gives up what the smaller cancelled of it (w_a - b_in_a w_b, not below 0): the
// net motion stays close, and never both pull.
void resolve_antagonists(const std::vector<Antagonist>& pairs, Eigen::MatrixXd& weights);

}  // namespace rigcast
