// The inner solve of the smoothed clip (ClipSolver, blendshape_solve.cpp): projected
// preconditioned conjugate gradients in the mode basis z = V'w of H0 = Df'Df + l2 I =
// V diag(lambda) V', where the clip Hessian without masks and bounds is one tridiagonal matrix per
// mode (diagonal lambda_k + s c_t with c_t = 1 at the ends and 2 inside, off-diagonal -s). Those
// tridiagonals, solved exactly, are the preconditioner; the masked markers (low rank per frame)
// enter the products; the active bounds (w_i = V_i. z_t, orthonormal rows) are projected out.
//
// Everything here is a streaming pass over K x T arrays that do not fit in cache, so the passes
// are fused (three per CG iteration) and the loops run over columns padded to a multiple of 64
// bytes in vector arithmetic. The kernels are built three times, portable (SSE2 on x86-64), for
// AVX2 and for AVX-512, and chosen at run time; all do the same operations in the same order (no
// FMA, sums over 64 bytes of lanes), so results are bitwise the same on every machine.
#pragma once

#include <cstdint>
#include <vector>

namespace rigcast {

// The kernels come in double and in float (Real). Float halves the vectors and the memory
// traffic of every pass; ClipSolver uses it to find the active set (rough inner solves) and
// double for the solve it returns.
//
// Padded mode count for k modes: the column stride of every array below, a multiple of 64 bytes
// (8 doubles, 16 floats).
template <class Real = double>
inline int clip_pcg_padded(int k) {
  constexpr int lanes = 64 / sizeof(Real);
  return (k + lanes - 1) / lanes * lanes;
}

// One clip (window) of T frames. Column arrays are kp x T, column-major, stride kp; their padding
// rows are zero and stay zero. Not owned.
template <class Real = double>
struct ClipPcgProblemT {
  int kp = 0;          // padded mode count (clip_pcg_padded<Real>)
  int64_t frames = 0;  // T >= 2
  Real s = 0;          // effective smoothing, > 0
  // Inverse Thomas pivots of the per-mode tridiagonals: column t for t < head, then one column
  // for every later inner frame (the recurrence has reached its fixed point), then the last frame.
  const Real* m_head = nullptr;    // kp x head
  int64_t head = 0;                // 1 <= head <= T - 1
  const Real* m_steady = nullptr;  // kp
  const Real* m_last = nullptr;    // kp
  const Real* diag_end = nullptr;  // kp: lambda + s, the Hessian's diagonal at t = 0, T-1
  const Real* diag_in = nullptr;   // kp: lambda + 2 s, inside
  const Real* vt = nullptr;        // kp x kp: column i = row i of V (padded with zeros)
  const Real* u = nullptr;         // kp x 3N: column j = (Df V)' e_j, the mode loads of row j
  // Frame t's active targets: act[act_off[t] .. act_off[t+1]), their bounds in bound[...].
  const int* act_off = nullptr;  // T + 1
  const int* act = nullptr;
  const Real* bound = nullptr;
  // Frame t's missing markers: miss[miss_off[t] .. miss_off[t+1]).
  const int* miss_off = nullptr;  // T + 1
  const int* miss = nullptr;
};
using ClipPcgProblem = ClipPcgProblemT<double>;

// The Hessian's diagonals and the inverse Thomas pivots of a clip of `frames` >= 2 frames with
// modes lambda (k of them) and smoothing s > 0 (computed in double, stored as Real); attach()
// points a problem at them.
template <class Real = double>
struct ClipPcgPivotsT {
  int kp = 0;
  int64_t frames = 0, head = 0;
  std::vector<Real> diag_end, diag_in, m_head, m_steady, m_last;
  void attach(ClipPcgProblemT<Real>& pb) const;
};
using ClipPcgPivots = ClipPcgPivotsT<double>;
template <class Real = double>
ClipPcgPivotsT<Real> clip_pcg_pivots(const double* lambda, int k, double s, int64_t frames);

template <class Real = double>
struct ClipPcgKernelsT {
  using Problem = ClipPcgProblemT<Real>;
  // y(:, t) = a x(:, t) for t < cols. a: rows x inner, column-major, leading dimension rows
  // (a multiple of 64 bytes); x: inner x cols, leading dimension ldx; y: rows x cols, leading
  // dimension ldy >= rows.
  void (*product)(const Real* a, int rows, int inner, const Real* x, int64_t ldx, int64_t cols,
                  Real* y, int64_t ldy);
  // y = Pi M r: M the unmasked, unbounded clip Hessian's inverse, Pi the projection off the
  // active rows. Returns <r, y>.
  double (*precondition)(const Problem& pb, const Real* r, Real* y);
  // Projected PCG on z (on the face on entry; g the right-hand side) until ||r|| <= max(thr,
  // rel ||r_0||) or max_it iterations, r, y, p, q scratch (kp x T each). Returns the iterations.
  int (*pcg)(const Problem& pb, const Real* g, Real* z, Real* r, Real* y, Real* p, Real* q,
             double thr, double rel, int max_it);
  // out = H z - g (the gradient in z, not projected).
  void (*gradient)(const Problem& pb, const Real* g, const Real* z, Real* out);
  // Moves z onto the face: V_i. z_t = bound for every active (i, t); with pb.bound null, onto
  // the face through 0 (every bound 0: z's components along the active rows removed).
  void (*project_onto_face)(const Problem& pb, Real* z);
  // mu[j] = V_i. r_t for every active entry j = (i, t), in the order of act.
  void (*multipliers)(const Problem& pb, const Real* r, Real* mu);
  // The primal-dual active-set step: a free weight out of [lo, hi] becomes active at that bound
  // (state -1 / 1), an active one whose multiplier mu (as from `multipliers`) exceeds grad_tol
  // the wrong way becomes free (0). w: kp x T (the weights V z; the active ones are set to their
  // bounds); lo, hi: kp, the bounds widened by the feasibility tolerance (padding: -1, 1); state:
  // kf x T; changed: T, out, 1 for the frames whose state changed, 0 for the others. Returns the
  // changes.
  int (*changes)(const Problem& pb, int kf, Real* w, const Real* mu, const Real* lo, const Real* hi,
                 Real grad_tol, int8_t* state, uint8_t* changed);
};
using ClipPcgKernels = ClipPcgKernelsT<double>;

// The build for this CPU; and every build, exposed for tests (the AVX2 and AVX-512 builds are
// the portable one where theirs is not built or this CPU lacks the instructions). Real: double
// or float.
template <class Real = double>
const ClipPcgKernelsT<Real>& clip_pcg_kernels();
template <class Real = double>
const ClipPcgKernelsT<Real>& clip_pcg_portable_kernels();
template <class Real = double>
const ClipPcgKernelsT<Real>& clip_pcg_avx2_kernels();
template <class Real = double>
const ClipPcgKernelsT<Real>& clip_pcg_avx512_kernels();
bool clip_pcg_avx2_available();
bool clip_pcg_avx512_available();

}  // namespace rigcast
