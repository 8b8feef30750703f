// One frame's box-constrained least squares in normal-equation form,
//   minimise 0.5 w' Ht w - g' w   subject to lo <= w <= hi,
// with Ht = H - D_J' D_J: H (K x K, SPD) is shared by every frame of a clip and D_J holds the rows
// of the 3N x K design D that belong to the frame's missing markers (3 rows per marker).
//
// Everything that depends only on H and D is factorised once (P = H^-1, Q = P D', R = D P D'), so
// a frame with m missing markers costs a 3m x 3m Cholesky (Woodbury) instead of a K x K one, and
// a frame with a active bounds an a x a one (or, when more than half the targets are at a bound,
// one of the free block). The active set is found by a primal-dual active-set iteration
// (Hintermueller, Ito & Kunisch 2003) warm-started from the caller's guess, typically the previous
// frame's; should it ever cycle, a monotone primal active-set method finishes the frame.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <span>

namespace rigcast {

struct BoundedLsqOperator {
  Eigen::MatrixXd Dt;     // K x 3N: the design D transposed (a marker's rows contiguous), mm
  Eigen::MatrixXd H;      // K x K, SPD (mm^2)
  Eigen::MatrixXd P;      // K x K, H^-1
  Eigen::MatrixXd Q;      // K x 3N, P D'
  Eigen::MatrixXd R;      // 3N x 3N, D P D'
  double grad_tol = 0;    // |multiplier| below this counts as 0 (1e-12 x the largest diagonal of H)
  double weight_tol = 0;  // a weight this far outside its bound counts as inside (1e-12 x range)

  // P must be H^-1 (the caller usually has it from an eigendecomposition).
  static BoundedLsqOperator make(const Eigen::MatrixXd& D, const Eigen::MatrixXd& H,
                                 const Eigen::MatrixXd& P, double weight_range);
  int targets() const { return static_cast<int>(H.rows()); }
};

// Scratch for bounded_lsq_frame, sized once per operator shape so the frame loop never allocates.
struct BoundedLsqWorkspace {
  BoundedLsqWorkspace(int targets, int rows);

  Eigen::VectorXi rows;                      // J: design rows of the missing markers
  Eigen::MatrixXd S;                         // Cholesky factor of I - R[J, J]
  Eigen::MatrixXd QJ;                        // Q[:, J]
  Eigen::MatrixXd X;                         // S^-1 Q[A, J]'
  Eigen::MatrixXd PA, PAA, HFF, UF;          // face-solve blocks
  Eigen::VectorXd wu, wf, x, g, mu, rhs, t;  // vectors of length K (or 3N for t)
  Eigen::VectorXi act, fre;                  // working set / free set indices
  bool have_g = false;
  // The factorisation in PAA or HFF is that of this operator's face (form 0: PAA over the active
  // set, 1: HFF over the free set) with no marker missing; consecutive frames of a clip mostly
  // start on the face the previous one ended on, and then reuse it. The operator is recognised
  // by its address: after changing an operator in place, call forget() before reusing ws.
  void forget() { factored_op = nullptr; }
  const BoundedLsqOperator* factored_op = nullptr;
  int factored_form = -1;
  Eigen::VectorXi factored_set;
  int factored_size = -1;
};

// Solves one frame. w0 = P g: the minimiser with neither bounds nor mask (so g = H w0; the linear
// term g must already leave out the missing rows). lo, hi: K bounds (may be +-inf).
// state (K): -1 = at lower bound, +1 = at upper, 0 = free; on entry a warm start, on exit the
// final active set. w (K) receives the solution, inside [lo, hi] exactly.
// Returns the number of active-set iterations (0 when the unbounded minimiser is feasible), or
// -1 when the masked Ht is not positive definite (too many markers missing for K targets).
int bounded_lsq_frame(const BoundedLsqOperator& op, std::span<const int> missing_markers,
                      const double* lo, const double* hi, const double* w0, double* w,
                      int8_t* state, BoundedLsqWorkspace& ws);

// Whether the frame's masked Ht is positive definite, i.e. bounded_lsq_frame would not return -1
// for these missing markers (a 3m x 3m Cholesky; bounded_lsq_frame itself starts with it). On
// return ws.rows holds the missing rows and ws.S the factor of I - R[J, J].
bool bounded_lsq_frame_determined(const BoundedLsqOperator& op,
                                  std::span<const int> missing_markers, BoundedLsqWorkspace& ws);

}  // namespace rigcast
