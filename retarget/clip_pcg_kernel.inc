// The kernels of clip_pcg.h, included by clip_pcg.cpp (the portable build), clip_pcg_avx2.cpp and
// clip_pcg_avx512.cpp (the same source built with -mavx2, or -mavx512f and 8-wide vectors, chosen
// at run time): RIGCAST_CLIP_PCG_TABLE names the table of entry points. GCC/Clang vector types
// only, no inline functions with external linkage (Eigen, the standard library), so the linker
// cannot mix the builds up. Every operation is elementwise and every reduction has a fixed order
// (no FMA in any build), so all builds compute the same bits.
#include <cstdint>

#include "rigcast/retarget/clip_pcg.h"

// Vector arguments of inlined, internal functions only (GCC reports it at the end of the unit, so
// the setting is not popped).
#pragma GCC diagnostic ignored "-Wpsabi"

namespace rigcast {
namespace {

// W doubles per vector: 8 for the AVX-512 build, 4 for the others (two SSE2 registers per vector
// in the portable one). Sums run over 8 lanes in every build (two vectors of 4, or one of 8), and
// the columns are padded to a multiple of 8, so all builds add in the same order.
#if RIGCAST_CLIP_PCG_WIDTH == 8
constexpr int W = 8;
#else
constexpr int W = 4;
#endif
typedef double vec __attribute__((vector_size(8 * W)));
typedef double vecu __attribute__((vector_size(8 * W), aligned(8), may_alias));
typedef int64_t veci __attribute__((vector_size(8 * W)));
constexpr int kParts = 8 / W;  // vectors per 8 lanes

#define RIGCAST_INLINE [[gnu::always_inline]] inline

RIGCAST_INLINE vec ld(const double* p) { return *reinterpret_cast<const vecu*>(p); }
RIGCAST_INLINE void st(double* p, vec v) { *reinterpret_cast<vecu*>(p) = v; }
RIGCAST_INLINE vec splat(double x) { return vec{} + x; }

// Eight lanes of partial sums.
struct Acc8 {
  vec p[kParts] = {};
  // Adds a[0..8) * b[0..8).
  RIGCAST_INLINE void add(const double* a, const double* b) {
    for (int q = 0; q < kParts; ++q) p[q] += ld(a + W * q) * ld(b + W * q);
  }
  // Lanes i and i + 4 first, then pairwise.
  RIGCAST_INLINE double sum() const {
    double l[4];
    for (int i = 0; i < 4; ++i) {
      if constexpr (W == 8) {
        l[i] = p[0][i] + p[0][i + 4];
      } else {
        l[i] = p[0][i] + p[kParts - 1][i];
      }
    }
    return (l[0] + l[1]) + (l[2] + l[3]);
  }
};

// a . b over kp (a multiple of 8) doubles.
RIGCAST_INLINE double dot(const double* a, const double* b, int kp) {
  Acc8 s;
  for (int j = 0; j < kp; j += 8) s.add(a + j, b + j);
  return s.sum();
}

// x += c v.
RIGCAST_INLINE void axpy(double c, const double* v, double* x, int kp) {
  const vec cv = splat(c);
  for (int j = 0; j < kp; j += W) st(x + j, ld(x + j) + cv * ld(v + j));
}

// x -= sum_a (v_a . x) v_a, or with c given (c_a = b_a - v_a . x): x += sum_a c_a v_a, for N
// rows at once: the chunks of x stay in registers while the rows pass by, so neither the dot
// products nor the updates wait on each other.
template <int N, bool kBound>
RIGCAST_INLINE void project_rows(const double* const* v, const double* b, double* x, int kp) {
  Acc8 acc[N];
  for (int j = 0; j < kp; j += 8) {
#pragma GCC unroll 8
    for (int a = 0; a < N; ++a) acc[a].add(v[a] + j, x + j);
  }
  double c[N];
#pragma GCC unroll 8
  for (int a = 0; a < N; ++a) c[a] = kBound ? b[a] - acc[a].sum() : -acc[a].sum();
  for (int j = 0; j < kp; j += W) {
    vec xj = ld(x + j);
#pragma GCC unroll 8
    for (int a = 0; a < N; ++a) xj += splat(c[a]) * ld(v[a] + j);
    st(x + j, xj);
  }
}

// project_rows over any number of rows, in groups of up to 8.
template <bool kBound>
RIGCAST_INLINE void project_all(const double* vt, const int* rows, const double* b, int n,
                                double* x, int kp) {
  for (int j0 = 0; j0 < n; j0 += 8) {
    const double* v[8];
    const int g = n - j0 < 8 ? n - j0 : 8;
    for (int a = 0; a < g; ++a) v[a] = vt + static_cast<int64_t>(rows[j0 + a]) * kp;
    const double* bg = kBound ? b + j0 : nullptr;
    switch (g) {
      case 1:
        project_rows<1, kBound>(v, bg, x, kp);
        break;
      case 2:
        project_rows<2, kBound>(v, bg, x, kp);
        break;
      case 3:
        project_rows<3, kBound>(v, bg, x, kp);
        break;
      case 4:
        project_rows<4, kBound>(v, bg, x, kp);
        break;
      case 5:
        project_rows<5, kBound>(v, bg, x, kp);
        break;
      case 6:
        project_rows<6, kBound>(v, bg, x, kp);
        break;
      case 7:
        project_rows<7, kBound>(v, bg, x, kp);
        break;
      default:
        project_rows<8, kBound>(v, bg, x, kp);
        break;
    }
  }
}

struct Clip {
  const ClipPcgProblem& pb;
  int kp;
  int64_t frames;
  double s;
  explicit Clip(const ClipPcgProblem& p) : pb(p), kp(p.kp), frames(p.frames), s(p.s) {}

  double* col(double* a, int64_t t) const { return a + t * kp; }
  const double* col(const double* a, int64_t t) const { return a + t * kp; }
  const double* m(int64_t t) const {
    return t < pb.head ? pb.m_head + t * kp : t == frames - 1 ? pb.m_last : pb.m_steady;
  }
  const double* active_row(int j) const { return pb.vt + static_cast<int64_t>(pb.act[j]) * kp; }

  // Removes the components of x (frame t) along the frame's active rows of V. The rows are
  // orthonormal, so subtracting every component at once is the exact projection.
  RIGCAST_INLINE void project(double* x, int64_t t) const {
    const int b = pb.act_off[t];
    project_all<false>(pb.vt, pb.act + b, nullptr, pb.act_off[t + 1] - b, x, kp);
  }

  // out = (H x)_t: diag(lambda + s c_t) x_t - s (x_{t-1} + x_{t+1}) - the missing rows' loads.
  RIGCAST_INLINE void apply(const double* x, int64_t t, double* out) const {
    const double* xt = col(x, t);
    const double* d = t == 0 || t == frames - 1 ? pb.diag_end : pb.diag_in;
    const vec sv = splat(s);
    if (t > 0 && t + 1 < frames) {
      const double *xp = col(x, t - 1), *xn = col(x, t + 1);
      for (int j = 0; j < kp; j += W)
        st(out + j, ld(d + j) * ld(xt + j) - sv * ld(xp + j) - sv * ld(xn + j));
    } else {
      const double* xo = col(x, t == 0 ? 1 : t - 1);
      for (int j = 0; j < kp; j += W) st(out + j, ld(d + j) * ld(xt + j) - sv * ld(xo + j));
    }
    for (int i = pb.miss_off[t]; i < pb.miss_off[t + 1]; ++i)
      for (int c = 0; c < 3; ++c) {
        const double* u = pb.u + (3 * static_cast<int64_t>(pb.miss[i]) + c) * kp;
        axpy(-dot(u, xt, kp), u, out, kp);
      }
  }

  // The forward half of the tridiagonal solves, frame t: y_t = r_t + s m_{t-1} y_{t-1}.
  RIGCAST_INLINE void forward(const double* r, double* y, int64_t t) const {
    double* yt = col(y, t);
    const double* rt = col(r, t);
    if (t == 0) {
      for (int j = 0; j < kp; j += W) st(yt + j, ld(rt + j));
      return;
    }
    const double *yp = col(y, t - 1), *mp = m(t - 1);
    const vec sv = splat(s);
    for (int j = 0; j < kp; j += W) st(yt + j, ld(rt + j) + sv * (ld(mp + j) * ld(yp + j)));
  }

  // The backward half, then the projection; returns <r, y>.
  double backward(const double* r, double* y) const {
    const vec sv = splat(s);
    {
      double* yt = col(y, frames - 1);
      const double* mt = m(frames - 1);
      for (int j = 0; j < kp; j += W) st(yt + j, ld(mt + j) * ld(yt + j));
    }
    double ry = 0;
    for (int64_t t = frames - 2; t >= 0; --t) {
      double* yt = col(y, t);
      double* yn = col(y, t + 1);
      const double* mt = m(t);
      for (int j = 0; j < kp; j += W) st(yt + j, ld(mt + j) * (ld(yt + j) + sv * ld(yn + j)));
      project(yn, t + 1);  // no longer needed unprojected
      ry += dot(col(r, t + 1), yn, kp);
    }
    project(y, 0);
    ry += dot(r, y, kp);
    return ry;
  }
};

double precondition(const ClipPcgProblem& pb, const double* r, double* y) {
  const Clip c(pb);
  for (int64_t t = 0; t < c.frames; ++t) c.forward(r, y, t);
  return c.backward(r, y);
}

int pcg(const ClipPcgProblem& pb, const double* g, double* z, double* r, double* y, double* p,
        double* q, double thr, double rel, int max_it) {
  const Clip c(pb);
  const int kp = c.kp;
  const int64_t frames = c.frames;
  // r = Pi (g - H z), fused with the forward sweep of y = M r.
  double rr = 0;
  for (int64_t t = 0; t < frames; ++t) {
    double* rt = c.col(r, t);
    c.apply(z, t, rt);
    const double* gt = c.col(g, t);
    for (int j = 0; j < kp; j += W) st(rt + j, ld(gt + j) - ld(rt + j));
    c.project(rt, t);
    rr += dot(rt, rt, kp);
    c.forward(r, y, t);
  }
  const double r0 = __builtin_sqrt(rr);
  const double stop = thr > rel * r0 ? thr : rel * r0;
  if (r0 <= stop) return 0;
  double rho = c.backward(r, y);
  double beta = 0;
  bool first = true;
  // p_t = y_t + beta p_t, one frame ahead of its use in H p.
  const auto next_p = [&](int64_t t) {
    double* pt = c.col(p, t);
    const double* yt = c.col(y, t);
    if (first) {
      for (int j = 0; j < kp; j += W) st(pt + j, ld(yt + j));
    } else {
      const vec bv = splat(beta);
      for (int j = 0; j < kp; j += W) st(pt + j, ld(yt + j) + bv * ld(pt + j));
    }
  };
  int it = 0;
  while (it < max_it) {
    ++it;
    // q = Pi H p and <p, q>, with p updated on the way.
    double pq = 0;
    next_p(0);
    for (int64_t t = 0; t < frames; ++t) {
      if (t + 1 < frames) next_p(t + 1);
      double* qt = c.col(q, t);
      c.apply(p, t, qt);
      c.project(qt, t);
      pq += dot(qt, c.col(p, t), kp);
    }
    if (!(pq > 0)) break;
    const double alpha = rho / pq;
    const vec av = splat(alpha);
    // z += alpha p, r -= alpha q, and the forward sweep of the next y.
    rr = 0;
    for (int64_t t = 0; t < frames; ++t) {
      double *zt = c.col(z, t), *rt = c.col(r, t);
      const double *pt = c.col(p, t), *qt = c.col(q, t);
      for (int j = 0; j < kp; j += W) {
        st(zt + j, ld(zt + j) + av * ld(pt + j));
        st(rt + j, ld(rt + j) - av * ld(qt + j));
      }
      rr += dot(rt, rt, kp);
      c.forward(r, y, t);
    }
    if (__builtin_sqrt(rr) <= stop) break;
    const double rho_new = c.backward(r, y);
    beta = rho_new / rho;
    rho = rho_new;
    first = false;
  }
  return it;
}

void gradient(const ClipPcgProblem& pb, const double* g, const double* z, double* out) {
  const Clip c(pb);
  for (int64_t t = 0; t < c.frames; ++t) {
    double* ot = c.col(out, t);
    c.apply(z, t, ot);
    const double* gt = c.col(g, t);
    for (int j = 0; j < c.kp; j += W) st(ot + j, ld(ot + j) - ld(gt + j));
  }
}

void project_onto_face(const ClipPcgProblem& pb, double* z) {
  const Clip c(pb);
  for (int64_t t = 0; t < c.frames; ++t) {
    const int b = pb.act_off[t];
    project_all<true>(pb.vt, pb.act + b, pb.bound + b, pb.act_off[t + 1] - b, c.col(z, t), c.kp);
  }
}

void multipliers(const ClipPcgProblem& pb, const double* r, double* mu) {
  const Clip c(pb);
  for (int64_t t = 0; t < c.frames; ++t)
    for (int j = pb.act_off[t]; j < pb.act_off[t + 1]; ++j)
      mu[j] = dot(c.active_row(j), c.col(r, t), c.kp);
}

int changes(const ClipPcgProblem& pb, int kf, const double* w, const double* mu, const double* lo,
            const double* hi, double grad_tol, int8_t* state) {
  const Clip c(pb);
  int n = 0;
  for (int64_t t = 0; t < c.frames; ++t) {
    const double* wt = c.col(w, t);
    int8_t* st = state + t * kf;
    // Free weights out of bounds. Active ones sit on their bound (to rounding), so a frame whose
    // weights are all within the widened bounds has nothing to add.
    veci out = {};
    for (int j = 0; j < c.kp; j += W) out |= (ld(wt + j) < ld(lo + j)) | (ld(wt + j) > ld(hi + j));
    int64_t any = 0;
    for (int i = 0; i < W; ++i) any |= out[i];
    if (any) {
      for (int i = 0; i < kf; ++i)
        if (!st[i] && (wt[i] < lo[i] || wt[i] > hi[i])) st[i] = wt[i] < lo[i] ? -1 : 1, ++n;
    }
    // Active weights whose multiplier has the wrong sign are freed (act lists only weights that
    // were active before this step).
    for (int j = pb.act_off[t]; j < pb.act_off[t + 1]; ++j) {
      int8_t& s = st[pb.act[j]];
      if (s < 0 ? mu[j] < -grad_tol : mu[j] > grad_tol) s = 0, ++n;
    }
  }
  return n;
}

// Rows [r0, r0 + W C) of F columns of y = a x: each entry summed over the inner index in order.
template <int C, int F>
RIGCAST_INLINE void product_block(const double* a, int rows, int inner, const double* x,
                                  int64_t ldx, double* y, int64_t ldy, int r0) {
  vec acc[F][C];
#pragma GCC unroll 4
  for (int f = 0; f < F; ++f)
#pragma GCC unroll 16
    for (int c = 0; c < C; ++c) acc[f][c] = vec{};
  for (int k = 0; k < inner; ++k) {
    const double* ak = a + static_cast<int64_t>(k) * rows + r0;
#pragma GCC unroll 4
    for (int f = 0; f < F; ++f) {
      const vec xs = splat(x[f * ldx + k]);
#pragma GCC unroll 16
      for (int c = 0; c < C; ++c) acc[f][c] += ld(ak + W * c) * xs;
    }
  }
#pragma GCC unroll 4
  for (int f = 0; f < F; ++f)
#pragma GCC unroll 16
    for (int c = 0; c < C; ++c) st(y + f * ldy + r0 + W * c, acc[f][c]);
}

// Blocks of up to kMaxC vectors (52 or 64 rows: a paper-sized rig in one block), one frame at a
// time or two where registers allow: the block's accumulators stay in registers over the whole
// inner loop, and with that many independent sums there is no wait on the adds.
constexpr int kMaxC = W == 8 ? 8 : 13;
template <int C>
RIGCAST_INLINE void product_rows(const double* a, int rows, int inner, const double* x, int64_t ldx,
                                 int64_t cols, double* y, int64_t ldy, int r0) {
  constexpr int F = C <= (W == 8 ? 12 : 6) ? 2 : 1;
  int64_t t = 0;
  for (; t + F <= cols; t += F)
    product_block<C, F>(a, rows, inner, x + t * ldx, ldx, y + t * ldy, ldy, r0);
  for (; t < cols; ++t) product_block<C, 1>(a, rows, inner, x + t * ldx, ldx, y + t * ldy, ldy, r0);
}

template <int C>
RIGCAST_INLINE void product_dispatch(int c, const double* a, int rows, int inner, const double* x,
                                     int64_t ldx, int64_t cols, double* y, int64_t ldy, int r0) {
  if constexpr (C > 1) {
    if (c < C) return product_dispatch<C - 1>(c, a, rows, inner, x, ldx, cols, y, ldy, r0);
  }
  product_rows<C>(a, rows, inner, x, ldx, cols, y, ldy, r0);
}

void product(const double* a, int rows, int inner, const double* x, int64_t ldx, int64_t cols,
             double* y, int64_t ldy) {
  const int nv = rows / W, blocks = (nv + kMaxC - 1) / kMaxC;
  for (int b = 0, v0 = 0; b < blocks; ++b) {
    const int c = (nv - v0) / (blocks - b);  // even blocks
    product_dispatch<kMaxC>(c, a, rows, inner, x, ldx, cols, y, ldy, W * v0);
    v0 += c;
  }
}

#undef RIGCAST_INLINE

}  // namespace

extern const ClipPcgKernels RIGCAST_CLIP_PCG_TABLE;
const ClipPcgKernels RIGCAST_CLIP_PCG_TABLE = {product,           precondition, pcg,    gradient,
                                               project_onto_face, multipliers,  changes};

}  // namespace rigcast
