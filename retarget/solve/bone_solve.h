// Joint rotations (and translations) from marker motion in mesh space, for a whole clip, through
// the character's linear-blend skinning:
//
//   p_i(theta) = B^-1 sum_k w_ik G_k(theta) IBM_k v_i + e_i
//   minimise over theta_1..theta_T   sum_t sum_{i in U, valid} |p_i(theta_t) - y_it|^2
//                                   + l2 |theta_t|^2 + s |theta_t - theta_{t-1}|^2
//   subject to                       hinge limits
//
// v_i (mesh space) is correspondence point i on the neutral mesh (plus, for the hybrid solver,
// that frame's blendshape offset), w_ik and IBM_k its skin weights and inverse bind matrices,
// G_k(theta) the world transform of joint k with the driven joints posed (the rest of the
// hierarchy at rest), B the bind transform of the mesh (the skinning matrix of the point set's
// main joint at rest), so that p_i is in mesh space like the targets, and e_i the rest residual
// (v_i - p_i(0)), zero when the rest pose is the bind pose, which makes the rest pose reproduce
// the neutral points exactly. U is the set of points that drive the joints.
//
// A driven joint's local transform is T (t0 + tau) * R0 * R(theta) * S, with R0, t0, S its rest
// values and R(theta) = exp(theta) (3 dof, rotation vector in the joint's rest frame) or a hinge
// R(a * axis) with a in [min, max] (1 dof); tau (3 dof, parent's units) only where allowed.
// Solved by Gauss-Newton per frame (warm-started from the previous frame), then, for s > 0,
// over the whole clip (block-tridiagonal in time, one P x P factor per frame, P = dofs), so the
// smoothing is non-causal as in the blendshape solver; limits by projection with an active set.
//
// Scaling as in blendshape_solve.h: tau_b = trace(J0'J0) / P (mm^2 per rad^2 at rest) multiplies
// l2 and s, so the settings are dimensionless and carry across characters.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <vector>

#include "rigcast/core/status.h"
#include "rigcast/rig/character.h"

namespace rigcast {

struct BoneJoint {
  int node = -1;  // a node of the character that is a joint of the mesh's skin (or above one)
  bool hinge = false;
  Eigen::Vector3d axis = Eigen::Vector3d::UnitX();  // hinge axis, unit, joint rest frame
  double min_rad = -M_PI, max_rad = M_PI;           // hinge limits
  bool translate = false;
};

struct BoneSolverSettings {
  std::vector<BoneJoint> joints;  // the driven joints (<= 64)
  double l2 = 0;                  // ridge toward the rest pose, x tau_b; >= 0
  double smoothing = 0;           // s, x tau_b; >= 0
  int max_iterations = 30;        // Gauss-Newton iterations per frame, and over the clip (s > 0)
  // Stop when the largest step (rad, or parent units) falls below: 1e-6 rad is 6e-5 degrees,
  // and the error left after such a Gauss-Newton step is far smaller.
  double tolerance = 1e-6;
};

// One skinning influence of a correspondence point.
struct SkinInfluence {
  int joint = -1;  // index into the skin's joints
  double weight = 0;
};

// What bone_precomputation prepares once per character, mesh and settings. Treat as opaque.
struct BoneSolver {
  BoneSolverSettings settings;
  int points = 0;  // N
  int dofs = 0;    // P
  // The nodes whose world transforms the points depend on, parents first.
  std::vector<int> nodes;
  std::vector<int> parent_slot;              // index into `nodes`, or -1 (parent is fixed)
  std::vector<Eigen::Matrix4d> fixed_above;  // world transform of a slot's fixed parent
  std::vector<Eigen::Vector3d> t0, s0;       // rest local translation and scale per slot
  std::vector<Eigen::Quaterniond> r0;        // rest local rotation per slot
  std::vector<int> driven_of_slot;           // index into settings.joints, or -1
  std::vector<int> slot_of_driven;           // per driven joint
  std::vector<int> dof_offset;               // per driven joint: first dof; rotation then tau
  std::vector<uint64_t> driven_above;        // per slot: bit j = driven joint j is it or above
  // Influences of the points: an entry (a skin joint: its slot and IBM) and a weight.
  std::vector<int> infl_offset;  // N + 1
  std::vector<int> infl_entry;
  std::vector<double> infl_weight;
  std::vector<int> entry_slot;                                 // per entry
  std::vector<Eigen::Matrix4d> entry_ibm;                      // per entry
  Eigen::Matrix4d bind_inverse = Eigen::Matrix4d::Identity();  // B^-1
  Eigen::Matrix3Xd rest;                                       // 3 x N, mesh space: v_i
  Eigen::Matrix3Xd rest_error;                                 // 3 x N: e_i
  std::vector<uint8_t> used;  // N: point i drives the joints (in U)
  double tau = 0, l2 = 0, s = 0;
};

struct BoneSolveReport {
  double fit_rmse_mm = 0;      // RMS |p_i - y_i| over the valid samples of the used points (units
  double max_error_mm = 0;     // of the mesh; the caller converts)
  double jitter = 0;           // mean |second difference| of the dofs
  int iterations = 0;          // largest per-frame Gauss-Newton count, plus clip iterations
  double mean_iterations = 0;  // per-frame Gauss-Newton iterations, mean over frames
  bool converged = true;
  int active_limits = 0;  // hinge samples that ended at a limit
  int missing_markers = 0;
};

// mesh: index into character.meshes, skinned. rest: 3 x N mesh-space correspondence points;
// skin: their influences (skin joint indices of the mesh's skin, weights summing to 1).
// used: N flags, the points in the data term (at least one). Errors: no skin, a joint that is
// not in the hierarchy above a skin joint, no used point depending on a driven joint, bad limits.
Expected<BoneSolver> bone_precomputation(const Character& character, int mesh,
                                         const Eigen::Matrix3Xd& rest,
                                         const std::vector<std::vector<SkinInfluence>>& skin,
                                         const std::vector<uint8_t>& used,
                                         const BoneSolverSettings& settings);

// targets: 3N x T, mesh space (NaN = missing). rest_offsets: 3N x T or nullptr, added to the
// rest points per frame (the hybrid solver's blendshape offsets). dofs: P x T in/out: in = the
// warm start when `warm` (else ignored), out = the solution. report: optional.
Status bone_solve(const BoneSolver& solver, const Eigen::MatrixXd& targets,
                  const Eigen::MatrixXd* rest_offsets, Eigen::MatrixXd& dofs, bool warm,
                  BoneSolveReport* report = nullptr);

// A frame's pose from its dofs (P): world transforms per slot (4 x 4 each, out, caller-owned,
// `nodes.size()` of them), and the points (3 x N, mesh space) with optional offsets (3 x N).
void bone_pose(const BoneSolver& solver, const double* dofs, Eigen::Matrix4d* world,
               const double* offsets, Eigen::Matrix3Xd* points);

// The local rotation (x, y, z, w) and translation of driven joint j for the dofs of one frame.
Eigen::Quaterniond bone_local_rotation(const BoneSolver& solver, int j, const double* dofs);
Eigen::Vector3d bone_local_translation(const BoneSolver& solver, int j, const double* dofs);

// Per point, the 3 x 3 linear part of its blended skinning matrix in mesh space, B^-1 sum_k w_ik
// (G_k IBM_k).linear, given a frame's world transforms (from bone_pose). out: 9 x N col-major.
void bone_point_linear(const BoneSolver& solver, const Eigen::Matrix4d* world, double* out);

}  // namespace rigcast
