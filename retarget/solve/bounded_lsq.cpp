#include "rigcast/retarget/solve/bounded_lsq.h"

#include <algorithm>
#include <cmath>

namespace rigcast {
namespace {

// In-place lower Cholesky of the leading n x n block of a (no allocation, small n). False when a
// pivot is not clearly positive (relative to the diagonal it started from). Left-looking by
// columns, so that every inner loop runs down a contiguous column (and vectorises).
bool cholesky(Eigen::MatrixXd& a, int n) {
  const Eigen::Index lda = a.outerStride();
  double* base = a.data();
  for (int j = 0; j < n; ++j) {
    double* __restrict cj = base + j * lda;
    const double d0 = cj[j];
    for (int k = 0; k < j; ++k) {
      const double* __restrict ck = base + k * lda;
      const double l = ck[j];
      for (int i = j; i < n; ++i) cj[i] -= l * ck[i];
    }
    double d = cj[j];
    if (!(d > 1e-13 * std::abs(d0)) || !(d > 0)) return false;
    d = std::sqrt(d);
    cj[j] = d;
    const double inv = 1 / d;
    for (int i = j + 1; i < n; ++i) cj[i] *= inv;
  }
  return true;
}

// Solves (L L') x = b for the leading n x n factor; x holds b on entry.
void cholesky_solve(const Eigen::MatrixXd& l, int n, double* __restrict x) {
  const Eigen::Index lda = l.outerStride();
  const double* base = l.data();
  for (int k = 0; k < n; ++k) {  // L y = b, by columns
    const double* __restrict ck = base + k * lda;
    const double v = x[k] / ck[k];
    x[k] = v;
    for (int i = k + 1; i < n; ++i) x[i] -= v * ck[i];
  }
  for (int i = n - 1; i >= 0; --i) {  // L' x = y: row i of L' is column i of L
    const double* __restrict ci = base + i * lda;
    double v = x[i];
    for (int k = i + 1; k < n; ++k) v -= ci[k] * x[k];
    x[i] = v / ci[i];
  }
}

double bound_value(int8_t s, int i, const double* lo, const double* hi) {
  return s < 0 ? lo[i] : hi[i];
}

// Whether ws already holds the factorisation of this face (form 0: over the active set, 1: over
// the free set; `set`: its n indices); if not, records that the caller is about to make it.
// Faces of frames with missing markers (nj > 0) are never reused.
bool reuse_factor(const BoundedLsqOperator& op, int nj, int form, const Eigen::VectorXi& set, int n,
                  BoundedLsqWorkspace& ws) {
  if (nj == 0 && ws.factored_op == &op && ws.factored_form == form && ws.factored_size == n &&
      ws.factored_set.head(n) == set.head(n))
    return true;
  if (nj) {
    ws.factored_op = nullptr;
    return false;
  }
  ws.factored_op = &op;
  ws.factored_form = form;
  ws.factored_size = n;
  ws.factored_set.head(n) = set.head(n);
  return false;
}

// Minimiser on the face {w_i = bound for state_i != 0}: fills ws.wf (K) and ws.mu (gradient of
// the objective at the active entries, in ws.act order).
void face_solve(const BoundedLsqOperator& op, int nj, const double* lo, const double* hi,
                const double* w0, const int8_t* state, BoundedLsqWorkspace& ws) {
  const int k = op.targets();
  int a = 0, f = 0;
  for (int i = 0; i < k; ++i) (state[i] ? ws.act(a++) : ws.fre(f++)) = i;
  if (a == 0) {
    ws.wf = ws.wu;
    return;
  }
  if (a <= f) {
    // Multiplier form: w = wu + Pt[:, A] mu with Pt[A, A] mu = b_A - wu_A, Pt = Ht^-1.
    if (!reuse_factor(op, nj, 0, ws.act, a, ws)) {
      for (int j = 0; j < a; ++j) ws.PA.col(j) = op.P.col(ws.act(j));
      if (nj) {
        for (int j = 0; j < a; ++j) {
          for (int r = 0; r < nj; ++r) ws.X(r, j) = ws.QJ(ws.act(j), r);
          cholesky_solve(ws.S, nj, &ws.X(0, j));
        }
        ws.PA.leftCols(a).noalias() += ws.QJ.leftCols(nj) * ws.X.topLeftCorner(nj, a);
      }
      for (int j = 0; j < a; ++j)
        for (int l = 0; l <= j; ++l) ws.PAA(j, l) = ws.PA(ws.act(j), l);
      // Pt[A, A] is a principal block of an SPD matrix: positive definite.
      if (!cholesky(ws.PAA, a)) ws.factored_op = nullptr;
    }
    for (int j = 0; j < a; ++j)
      ws.mu(j) = bound_value(state[ws.act(j)], ws.act(j), lo, hi) - ws.wu(ws.act(j));
    cholesky_solve(ws.PAA, a, ws.mu.data());
    ws.wf = ws.wu;
    ws.wf.noalias() += ws.PA.leftCols(a) * ws.mu.head(a);
    for (int j = 0; j < a; ++j) ws.wf(ws.act(j)) = bound_value(state[ws.act(j)], ws.act(j), lo, hi);
    return;
  }
  // Free-block form: Ht[F, F] w_F = g_F - Ht[F, A] b_A; mu_A = (Ht w - g)_A.
  if (!ws.have_g) {
    ws.g.noalias() = op.H * Eigen::Map<const Eigen::VectorXd>(w0, k);
    ws.have_g = true;
  }
  for (int i = 0; i < k; ++i) ws.wf(i) = state[i] ? bound_value(state[i], i, lo, hi) : 0.0;
  // t = U w_A-part (U = D[J, :]), for the masked correction of the right-hand side.
  for (int r = 0; r < nj; ++r) {
    double v = 0;
    for (int j = 0; j < a; ++j) v += op.Dt(ws.act(j), ws.rows(r)) * ws.wf(ws.act(j));
    ws.t(r) = v;
  }
  for (int j = 0; j < f; ++j) {
    const int i = ws.fre(j);
    double v = ws.g(i);
    for (int l = 0; l < a; ++l) v -= op.H(i, ws.act(l)) * ws.wf(ws.act(l));
    for (int r = 0; r < nj; ++r) v += op.Dt(i, ws.rows(r)) * ws.t(r);
    ws.rhs(j) = v;
  }
  if (!reuse_factor(op, nj, 1, ws.fre, f, ws)) {
    for (int j = 0; j < f; ++j)
      for (int l = 0; l <= j; ++l) ws.HFF(j, l) = op.H(ws.fre(j), ws.fre(l));
    if (nj) {
      for (int r = 0; r < nj; ++r)
        for (int j = 0; j < f; ++j) ws.UF(r, j) = op.Dt(ws.fre(j), ws.rows(r));
      // Lower triangle only, by hand: a product into a triangular view may need a temporary.
      for (int j = 0; j < f; ++j)
        for (int l = 0; l <= j; ++l)
          ws.HFF(j, l) -= ws.UF.col(j).head(nj).dot(ws.UF.col(l).head(nj));
    }
    if (!cholesky(ws.HFF, f)) ws.factored_op = nullptr;  // a principal block of the SPD Ht
  }
  cholesky_solve(ws.HFF, f, ws.rhs.data());
  for (int j = 0; j < f; ++j) ws.wf(ws.fre(j)) = ws.rhs(j);
  for (int r = 0; r < nj; ++r) {
    ws.t(r) = op.Dt.col(ws.rows(r)).dot(ws.wf);
  }
  for (int j = 0; j < a; ++j) {
    const int i = ws.act(j);
    double v = op.H.col(i).dot(ws.wf) - ws.g(i);  // H symmetric: row i = column i
    for (int r = 0; r < nj; ++r) v -= op.Dt(i, ws.rows(r)) * ws.t(r);
    ws.mu(j) = v;
  }
}

bool wrong_sign(int8_t s, double mu, double tol) { return s < 0 ? mu < -tol : mu > tol; }

}  // namespace

BoundedLsqOperator BoundedLsqOperator::make(const Eigen::MatrixXd& D, const Eigen::MatrixXd& H,
                                            const Eigen::MatrixXd& P, double weight_range) {
  BoundedLsqOperator op;
  op.Dt = D.transpose();
  op.H = H;
  op.P = P;
  op.Q.noalias() = P * D.transpose();
  op.R.noalias() = D * op.Q;
  op.grad_tol = 1e-12 * (H.size() ? H.diagonal().maxCoeff() : 1.0);
  op.weight_tol = 1e-12 * std::max(1.0, weight_range);
  return op;
}

BoundedLsqWorkspace::BoundedLsqWorkspace(int k, int rows_) {
  rows.resize(rows_);
  S.resize(rows_, rows_);
  QJ.resize(k, rows_);
  X.resize(rows_, k);
  PA.resize(k, k);
  PAA.resize(k, k);
  HFF.resize(k, k);
  UF.resize(rows_, k);
  for (Eigen::VectorXd* v : {&wu, &wf, &x, &g, &mu, &rhs}) v->resize(k);
  t.resize(rows_);
  act.resize(k);
  fre.resize(k);
  factored_set.resize(k);
}

bool bounded_lsq_frame_determined(const BoundedLsqOperator& op,
                                  std::span<const int> missing_markers, BoundedLsqWorkspace& ws) {
  // I - R_JJ is SPD exactly when Ht is; its pivots measure how much of H the mask removes.
  const int nj = 3 * static_cast<int>(missing_markers.size());
  for (size_t m = 0; m < missing_markers.size(); ++m)
    for (int c = 0; c < 3; ++c) ws.rows(3 * m + c) = 3 * missing_markers[m] + c;
  for (int r = 0; r < nj; ++r)
    for (int c = 0; c <= r; ++c) ws.S(r, c) = (r == c ? 1.0 : 0.0) - op.R(ws.rows(r), ws.rows(c));
  return cholesky(ws.S, nj);
}

int bounded_lsq_frame(const BoundedLsqOperator& op, std::span<const int> missing_markers,
                      const double* lo, const double* hi, const double* w0, double* w,
                      int8_t* state, BoundedLsqWorkspace& ws) {
  const int k = op.targets();
  const Eigen::Map<const Eigen::VectorXd> w0v(w0, k);
  ws.have_g = false;

  // Mask: wu = Ht^-1 g = w0 + Q_J S^-1 (D_J w0), S = I - R[J, J] (Woodbury).
  const int nj = 3 * static_cast<int>(missing_markers.size());
  ws.wu = w0v;
  if (nj) {
    if (!bounded_lsq_frame_determined(op, missing_markers, ws)) return -1;  // factors ws.S
    for (int r = 0; r < nj; ++r) {
      ws.QJ.col(r) = op.Q.col(ws.rows(r));
      ws.t(r) = op.Dt.col(ws.rows(r)).dot(w0v);
    }
    cholesky_solve(ws.S, nj, ws.t.data());
    ws.wu.noalias() += ws.QJ.leftCols(nj) * ws.t.head(nj);
  }

  auto feasible = [&](const Eigen::VectorXd& v, const int8_t* st) {
    for (int i = 0; i < k; ++i)
      if (!st[i] && (v(i) < lo[i] - op.weight_tol || v(i) > hi[i] + op.weight_tol)) return false;
    return true;
  };
  auto finish = [&](const Eigen::VectorXd& v) {
    for (int i = 0; i < k; ++i)
      w[i] = state[i] ? bound_value(state[i], i, lo, hi) : std::clamp(v(i), lo[i], hi[i]);
  };

  // Most frames: the unbounded minimiser is feasible, hence optimal.
  bool any_warm = false;
  for (int i = 0; i < k; ++i) any_warm |= state[i] != 0;
  {
    bool ok = true;
    for (int i = 0; i < k && ok; ++i)
      ok = ws.wu(i) >= lo[i] - op.weight_tol && ws.wu(i) <= hi[i] + op.weight_tol;
    if (ok) {
      for (int i = 0; i < k; ++i) state[i] = 0;
      finish(ws.wu);
      return 0;
    }
  }
  if (!any_warm)
    for (int i = 0; i < k; ++i) state[i] = ws.wu(i) < lo[i] ? -1 : ws.wu(i) > hi[i] ? 1 : 0;

  // Primal-dual active set: move every violated bound in, every wrong-signed multiplier out.
  const int max_pdas = 30;
  int it = 0;
  for (; it < max_pdas; ++it) {
    face_solve(op, nj, lo, hi, w0, state, ws);
    int changes = 0, a = 0;
    for (int i = 0; i < k; ++i) {
      if (state[i]) {
        if (wrong_sign(state[i], ws.mu(a++), op.grad_tol)) state[i] = 0, ++changes;
      } else if (ws.wf(i) < lo[i] - op.weight_tol) {
        state[i] = -1, ++changes;
      } else if (ws.wf(i) > hi[i] + op.weight_tol) {
        state[i] = 1, ++changes;
      }
    }
    if (!changes) {
      finish(ws.wf);
      return it + 1;
    }
  }

  // Fallback (PDAS cycled): primal active set from a feasible point; the objective decreases
  // monotonically, so it terminates.
  face_solve(op, nj, lo, hi, w0, state, ws);
  for (int i = 0; i < k; ++i) {
    ws.x(i) = std::clamp(ws.wf(i), lo[i], hi[i]);
    state[i] = ws.x(i) == lo[i] ? -1 : ws.x(i) == hi[i] ? 1 : 0;
  }
  for (int guard = 0; guard < 10 * k + 20; ++guard, ++it) {
    face_solve(op, nj, lo, hi, w0, state, ws);
    if (!feasible(ws.wf, state)) {
      double alpha = 1.0;
      int block = -1;
      for (int i = 0; i < k; ++i) {
        if (state[i]) continue;
        const double d = ws.wf(i) - ws.x(i);
        if (ws.wf(i) < lo[i] && d < 0 && (lo[i] - ws.x(i)) / d < alpha)
          alpha = (lo[i] - ws.x(i)) / d, block = i;
        if (ws.wf(i) > hi[i] && d > 0 && (hi[i] - ws.x(i)) / d < alpha)
          alpha = (hi[i] - ws.x(i)) / d, block = i;
      }
      ws.x += std::max(alpha, 0.0) * (ws.wf - ws.x);
      if (block >= 0) {
        state[block] = ws.wf(block) < lo[block] ? -1 : 1;
        ws.x(block) = bound_value(state[block], block, lo, hi);
      }
      continue;
    }
    ws.x = ws.wf;
    int worst = -1, a = 0;
    double worst_mu = 0;
    for (int i = 0; i < k; ++i) {
      if (!state[i]) continue;
      const double m = state[i] < 0 ? -ws.mu(a) : ws.mu(a);  // > 0 means wrong sign
      ++a;
      if (m > op.grad_tol && m > worst_mu) worst_mu = m, worst = i;
    }
    if (worst < 0) break;
    state[worst] = 0;
  }
  finish(ws.x);
  return it + 1;
}

}  // namespace rigcast
