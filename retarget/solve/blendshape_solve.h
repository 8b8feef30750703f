// Blendshape weights from marker motion in character space, for a whole clip:
//
//   minimise over w_1..w_T   sum_t |M_t (D w_t - (y_t - y0))|^2
//                                  + l2 |w_t|^2 + l1 1'w_t + s |w_t - w_{t-1}|^2
//   subject to               lo <= w_t <= hi
//
// D (3N x K) holds the targets' deltas at the N correspondence points, y0 (3N) the neutral
// correspondence points, y_t (3N) frame t's markers already warped into character space (see
// rbf_warp.h), and M_t drops the 3 rows of every marker missing in frame t (the frame is still
// solved). With lo >= 0 the l1 term is the L1 norm of w_t.
//
// Scaling, so one set of settings carries across characters: with tau = trace(D'D) / K, the mean
// squared norm of a target's delta (mm^2), the solver uses
//   l2_eff = l2 * tau,   l1_eff = l1 * tau,   s_eff = s * tau,
// i.e. it minimises tau * [ data / tau + l2 |w|^2 + l1 1'w + s |dw|^2 ]. All three settings are
// dimensionless; scaling a character (D, y0 and y by one factor) leaves the weights unchanged.
// (For a target whose delta has norm^2 tau, l1 lowers its weight by l1 / 2 and so zeroes weights
// below that.)
//
// s > 0 couples the frames: the clip is solved as one problem (no lag: the solution of the
// time-reversed clip is the time-reversed solution). s = 0 solves frames independently.
#pragma once

#include <Eigen/Core>
#include <vector>

#include "rigcast/core/status.h"
#include "rigcast/retarget/solve/bounded_lsq.h"

namespace rigcast {

struct BlendshapeSolverSettings {
  double l2 = 0.0;         // ridge on the weights, x tau (see above); >= 0
  double l1 = 0.0;         // linear (L1 for lo >= 0) term, x tau; >= 0
  double smoothing = 0.0;  // s: squared first difference in time, x tau; >= 0
  double lower = 0.0;      // bounds of every target, unless given per target below (+-inf ok)
  double upper = 1.0;
  Eigen::VectorXd lower_bounds;  // K or empty: per-target lower bounds
  Eigen::VectorXd upper_bounds;  // K or empty: per-target upper bounds
  std::vector<int> targets;      // the targets solved (0-based); empty = all. Others are 0
                                 // unless `fixed` gives them a value.
  Eigen::VectorXd fixed;         // K or empty: a finite entry holds that target at the value,
                                 // NaN = solved. A target with lower == upper is fixed too.
  // s > 0 only: the clip solve stops when the active set no longer changes after an inner solve
  // in which the RMS (over targets x frames) of half the objective's gradient on the free
  // weights, divided by tau, fell below `tolerance`.
  double tolerance = 1e-11;
  int max_iterations = 50;  // active-set iterations over the clip (s > 0)
  // s > 0, ill-conditioned rigs: primal-dual active-set iterations before the solve continues
  // with the monotone projected Newton method (it also switches when the primal-dual step
  // stalls). 0 = monotone from the start. Both end at the same KKT point; the default is fastest.
  int primal_dual_iterations = 50;
  // Frames per window core for long clips (0 = automatic: max(4096, 8 x the overlap)). Each
  // window is solved with blendshape_window_overlap() frames of context on either side.
  int window = 0;
};

// What blendshape_precomputation factorises once per character and settings. Treat as opaque.
struct BlendshapeSolver {
  BlendshapeSolverSettings settings;
  int markers = 0;                        // N
  int targets = 0;                        // K
  std::vector<int> solved;                // Kf indices of the solved targets, ascending
  Eigen::VectorXd fixed_value;            // K, the value of every target not solved
  Eigen::VectorXd lo, hi;                 // Kf bounds of the solved targets
  Eigen::MatrixXd D;                      // 3N x K, mm
  Eigen::VectorXd y0;                     // 3N, mm, character space
  Eigen::VectorXd offset;                 // 3N, y0 + D w_fixed: the residual is y_t - offset
  double tau = 0, l2 = 0, l1 = 0, s = 0;  // tau (mm^2) and the effective (scaled) settings
  Eigen::VectorXd h;                      // Kf, Df' offset + l1/2: the frame's g = Df' y_t - h
  Eigen::VectorXd ph;                     // Kf, P h
  BoundedLsqOperator op[3];               // per-frame Hessians Df'Df + l2 + c s I for c = 0, 1, 2
  // s > 0: H0 = V diag(lambda) V' decouples the smoothing into one tridiagonal system per mode.
  Eigen::MatrixXd V;       // Kf x Kf, orthonormal eigenvectors of Df'Df + l2 I
  Eigen::MatrixXd Vt;      // V'
  Eigen::VectorXd lambda;  // Kf eigenvalues
  Eigen::MatrixXd DVt;     // Kf x 3N, (Df V)'
  Eigen::VectorXd vh;      // Kf, V' h

  int solved_count() const { return static_cast<int>(solved.size()); }
};

struct BlendshapeSolveReport {
  double fit_rmse_mm = 0;    // RMS distance |D w_t - (y_t - y0)| over the valid marker samples
  double max_error_mm = 0;   // the largest such distance
  double jitter = 0;         // mean |w_{t+1} - 2 w_t + w_{t-1}| over targets and frames
  int iterations = 0;        // s = 0: most active-set iterations of any frame; s > 0: over the clip
  int inner_iterations = 0;  // s > 0: conjugate-gradient iterations in total
  bool converged = true;     // s > 0: reached `tolerance` within max_iterations
  int active_bounds = 0;     // solved weights that ended at a bound
  int missing_markers = 0;   // marker samples treated as missing
  int windows = 0;           // windows the clip was solved in
  int monotone_iterations = 0;  // s > 0: of these, iterations of the monotone fallback (see .cpp)
  double solve_seconds = 0;
};

// D: 3N x K target deltas at the correspondence points (mm, character space, rows x1 y1 z1 x2...).
// y0: 3N neutral correspondence points (mm, character space).
// Errors: shapes, non-finite entries, invalid settings, linearly dependent solved targets with
// l2 = 0 (the solution would not be unique).
Expected<BlendshapeSolver> blendshape_precomputation(const Eigen::MatrixXd& D,
                                                     const Eigen::VectorXd& y0,
                                                     const BlendshapeSolverSettings& settings);

// Frames of context on each side of a window (s > 0): frames that far apart influence each other
// by less than 1e-12 (relative) through the smoothing term, so windows match the whole-clip solve
// to that level. 0 when s = 0.
int blendshape_window_overlap(const BlendshapeSolver& solver);

// targets: 3N x T (mm, character space); a marker with a NaN coordinate is missing in that frame.
// weights: K x T out. report: optional.
// Errors: shape; an infinite coordinate; a frame whose remaining markers cannot determine the
// solved targets (l2 = 0 and too many markers missing).
Status blendshape_solve(const BlendshapeSolver& solver, const Eigen::MatrixXd& targets,
                        Eigen::MatrixXd& weights, BlendshapeSolveReport* report = nullptr);

}  // namespace rigcast
