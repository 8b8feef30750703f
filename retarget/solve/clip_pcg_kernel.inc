// The kernels of clip_pcg.h, included by clip_pcg.cpp (the portable build), clip_pcg_avx2.cpp and
// clip_pcg_avx512.cpp (the same source built with -mavx2, or -mavx512f and 8-wide vectors, chosen
// at run time): RIGCAST_CLIP_PCG_TABLE names the table of entry points. GCC/Clang vector types
// only, no inline functions with external linkage (Eigen, the standard library), so the linker
// cannot mix the builds up. Every operation is elementwise and every reduction has a fixed order
// (no FMA in any build), so all builds compute the same bits.
#include <cstddef>
#include <cstdint>
#include <utility>

#include "rigcast/retarget/solve/clip_pcg.h"

// Vector arguments of inlined, internal functions only (GCC reports it at the end of the unit, so
// the setting is not popped).
#pragma GCC diagnostic ignored "-Wpsabi"

namespace rigcast {
namespace {

// Vectors of kBytes: 64 for the AVX-512 build, 32 for the others (two SSE2 registers per vector
// in the portable one). Sums run over 64 bytes of lanes (8 doubles, 16 floats) in every build
// (two vectors of 32 bytes, or one of 64), and the columns are padded to a multiple of 64 bytes,
// so all builds add in the same order.
#if RIGCAST_CLIP_PCG_WIDTH == 8
constexpr int kBytes = 64;
#else
constexpr int kBytes = 32;
#endif

template <class R>
struct Simd;
template <>
struct Simd<double> {
  typedef double vec __attribute__((vector_size(kBytes)));
  typedef double vecu __attribute__((vector_size(kBytes), aligned(8), may_alias));
  typedef int64_t veci __attribute__((vector_size(kBytes)));
};
template <>
struct Simd<float> {
  typedef float vec __attribute__((vector_size(kBytes)));
  typedef float vecu __attribute__((vector_size(kBytes), aligned(4), may_alias));
  typedef int32_t veci __attribute__((vector_size(kBytes)));
};
template <class R>
constexpr int W = kBytes / sizeof(R);  // lanes per vector
template <class R>
constexpr int L = 64 / sizeof(R);  // lanes per sum, and the column padding
template <class R>
using vec = typename Simd<R>::vec;

// Sanitized builds keep one, runtime, column length, rolled loops and the compiler's own inlining:
// instrumented, the eight fixed lengths of each kernel took GCC and Clang over 10 minutes per unit.
#if defined(__SANITIZE_ADDRESS__) || defined(__SANITIZE_UNDEFINED__)
#define RIGCAST_CLIP_PCG_FIXED 0
#elif defined(__has_feature)
#if __has_feature(address_sanitizer) || __has_feature(undefined_behavior_sanitizer)
#define RIGCAST_CLIP_PCG_FIXED 0
#endif
#endif
#ifndef RIGCAST_CLIP_PCG_FIXED
#define RIGCAST_CLIP_PCG_FIXED 1
#endif

// The loops over a column: with its length fixed (see Clip) they unroll completely.
#if RIGCAST_CLIP_PCG_FIXED
#define RIGCAST_INLINE [[gnu::always_inline]] inline
#define RIGCAST_UNROLL _Pragma("GCC unroll 8")
#else
#define RIGCAST_INLINE inline
#define RIGCAST_UNROLL
#endif

template <class R>
RIGCAST_INLINE vec<R> ld(const R* p) {
  return *reinterpret_cast<const typename Simd<R>::vecu*>(p);
}
template <class R>
RIGCAST_INLINE void st(R* p, vec<R> v) {
  *reinterpret_cast<typename Simd<R>::vecu*>(p) = v;
}
template <class R>
RIGCAST_INLINE vec<R> splat(R x) {
  return vec<R>{} + x;
}

// Vectors of n lanes, and their sum by halves: lanes i and i + n/2 first (the adds SIMD does).
template <class R, int n>
struct Lanes {
  typedef R type __attribute__((vector_size(n * sizeof(R))));
};
template <class R, int n, size_t... I>
RIGCAST_INLINE typename Lanes<R, n / 2>::type low_half(typename Lanes<R, n>::type v,
                                                       std::index_sequence<I...>) {
  return __builtin_shufflevector(v, v, I...);
}
template <class R, int n, size_t... I>
RIGCAST_INLINE typename Lanes<R, n / 2>::type high_half(typename Lanes<R, n>::type v,
                                                        std::index_sequence<I...>) {
  return __builtin_shufflevector(v, v, (I + n / 2)...);
}
template <class R, int n>
RIGCAST_INLINE typename Lanes<R, n / 2>::type fold(typename Lanes<R, n>::type v) {
  return low_half<R, n>(v, std::make_index_sequence<n / 2>()) +
         high_half<R, n>(v, std::make_index_sequence<n / 2>());
}
template <class R, int n>
RIGCAST_INLINE R halves(typename Lanes<R, n>::type v) {
  if constexpr (n == 1) {
    return v[0];
  } else {
    return halves<R, n / 2>(fold<R, n>(v));
  }
}

// L lanes of partial sums.
template <class R>
struct Acc {
  static constexpr int kParts = L<R> / W<R>;  // vectors per sum
  vec<R> p[kParts] = {};
  // Adds a[0..L) * b[0..L).
  RIGCAST_INLINE void add(const R* a, const R* b) {
    for (int q = 0; q < kParts; ++q) p[q] += ld(a + W<R> * q) * ld(b + W<R> * q);
  }
  // By halves of the L lanes (64 bytes: in two vectors of 32, or one of 64).
  RIGCAST_INLINE R sum() const {
    if constexpr (kParts == 1) {
      return halves<R, L<R>>(p[0]);
    } else {
      return halves<R, L<R> / 2>(p[0] + p[1]);
    }
  }
};

// a . b over kp (a multiple of L) entries.
template <class R>
RIGCAST_INLINE R dot(const R* a, const R* b, int kp) {
  Acc<R> s;
  RIGCAST_UNROLL
  for (int j = 0; j < kp; j += L<R>) s.add(a + j, b + j);
  return s.sum();
}

// x += c v.
template <class R>
RIGCAST_INLINE void axpy(R c, const R* v, R* x, int kp) {
  const vec<R> cv = splat(c);
  RIGCAST_UNROLL
  for (int j = 0; j < kp; j += W<R>) st(x + j, ld(x + j) + cv * ld(v + j));
}

// x -= sum_a (v_a . x) v_a, or with c given (c_a = b_a - v_a . x): x += sum_a c_a v_a, for N
// rows at once: the chunks of x stay in registers while the rows pass by, so neither the dot
// products nor the updates wait on each other.
template <class R, int N, bool kBound>
RIGCAST_INLINE void project_rows(const R* const* v, const R* b, R* x, int kp) {
  Acc<R> acc[N];
  RIGCAST_UNROLL
  for (int j = 0; j < kp; j += L<R>) {
#pragma GCC unroll 8
    for (int a = 0; a < N; ++a) acc[a].add(v[a] + j, x + j);
  }
  R c[N];
#pragma GCC unroll 8
  for (int a = 0; a < N; ++a) c[a] = kBound ? b[a] - acc[a].sum() : -acc[a].sum();
  RIGCAST_UNROLL
  for (int j = 0; j < kp; j += W<R>) {
    vec<R> xj = ld(x + j);
#pragma GCC unroll 8
    for (int a = 0; a < N; ++a) xj += splat(c[a]) * ld(v[a] + j);
    st(x + j, xj);
  }
}

// project_rows over any number of rows, in groups of up to 8. Most frames of a face rig have at
// most 8 active rows: for them one dispatch and no loop. The switch is written twice on purpose:
// sharing one (a helper, or whole groups then the rest) costs the fast path its inlining.
template <class R, bool kBound>
RIGCAST_INLINE void project_all(const R* vt, const int* rows, const R* b, int n, R* x, int kp) {
  if (n <= 8) {
    const R* v[8];
    for (int a = 0; a < n; ++a) v[a] = vt + static_cast<int64_t>(rows[a]) * kp;
    switch (n) {
      case 0:
        return;
      case 1:
        return project_rows<R, 1, kBound>(v, b, x, kp);
      case 2:
        return project_rows<R, 2, kBound>(v, b, x, kp);
      case 3:
        return project_rows<R, 3, kBound>(v, b, x, kp);
      case 4:
        return project_rows<R, 4, kBound>(v, b, x, kp);
      case 5:
        return project_rows<R, 5, kBound>(v, b, x, kp);
      case 6:
        return project_rows<R, 6, kBound>(v, b, x, kp);
      case 7:
        return project_rows<R, 7, kBound>(v, b, x, kp);
      default:
        return project_rows<R, 8, kBound>(v, b, x, kp);
    }
  }
  for (int j0 = 0; j0 < n; j0 += 8) {
    const R* v[8];
    const int g = n - j0 < 8 ? n - j0 : 8;
    for (int a = 0; a < g; ++a) v[a] = vt + static_cast<int64_t>(rows[j0 + a]) * kp;
    const R* bg = kBound ? b + j0 : nullptr;
    switch (g) {
      case 1:
        project_rows<R, 1, kBound>(v, bg, x, kp);
        break;
      case 2:
        project_rows<R, 2, kBound>(v, bg, x, kp);
        break;
      case 3:
        project_rows<R, 3, kBound>(v, bg, x, kp);
        break;
      case 4:
        project_rows<R, 4, kBound>(v, bg, x, kp);
        break;
      case 5:
        project_rows<R, 5, kBound>(v, bg, x, kp);
        break;
      case 6:
        project_rows<R, 6, kBound>(v, bg, x, kp);
        break;
      case 7:
        project_rows<R, 7, kBound>(v, bg, x, kp);
        break;
      default:
        project_rows<R, 8, kBound>(v, bg, x, kp);
        break;
    }
  }
}

// The column length: KP > 0 fixes it at compile time (the loops over a column unroll fully and
// keep it in registers), KP = 0 takes pb.kp.
template <int KP>
struct ColumnLength {
  static constexpr int kp = KP;
  explicit ColumnLength(int) {}
};
template <>
struct ColumnLength<0> {
  int kp;
  explicit ColumnLength(int k) : kp(k) {}
};

template <int K>
struct Kp {
  static constexpr int value = K;
};

// f(Kp<kp>()) for the column lengths of up to 64 modes, f(Kp<0>()) for longer ones.
template <class R, int K = L<R>, class F>
RIGCAST_INLINE auto with_kp(int kp, const F& f) {
  if constexpr (K > 64 || !RIGCAST_CLIP_PCG_FIXED) {
    return f(Kp<0>());
  } else {
    if (kp == K) return f(Kp<K>());
    return with_kp<R, K + L<R>>(kp, f);
  }
}

// Sums over frames are kept in double in both precisions.
template <class R, int KP>
struct Clip : ColumnLength<KP> {
  using ColumnLength<KP>::kp;
  static constexpr int w = W<R>;
  const ClipPcgProblemT<R>& pb;
  int64_t frames;
  R s;
  explicit Clip(const ClipPcgProblemT<R>& p)
      : ColumnLength<KP>(p.kp), pb(p), frames(p.frames), s(p.s) {}

  R* col(R* a, int64_t t) const { return a + t * kp; }
  const R* col(const R* a, int64_t t) const { return a + t * kp; }
  const R* m(int64_t t) const {
    return t < pb.head ? pb.m_head + t * kp : t == frames - 1 ? pb.m_last : pb.m_steady;
  }
  const R* active_row(int j) const { return pb.vt + static_cast<int64_t>(pb.act[j]) * kp; }

  // Removes the components of x (frame t) along the frame's active rows of V. The rows are
  // orthonormal, so subtracting every component at once is the exact projection.
  RIGCAST_INLINE void project(R* x, int64_t t) const {
    const int b = pb.act_off[t];
    project_all<R, false>(pb.vt, pb.act + b, nullptr, pb.act_off[t + 1] - b, x, kp);
  }

  // out = (H x)_t: diag(lambda + s c_t) x_t - s (x_{t-1} + x_{t+1}) - the missing rows' loads.
  RIGCAST_INLINE void apply(const R* x, int64_t t, R* out) const {
    const R* xt = col(x, t);
    const R* d = t == 0 || t == frames - 1 ? pb.diag_end : pb.diag_in;
    const vec<R> sv = splat(s);
    if (t > 0 && t + 1 < frames) {
      const R *xp = col(x, t - 1), *xn = col(x, t + 1);
      RIGCAST_UNROLL
      for (int j = 0; j < kp; j += w)
        st(out + j, ld(d + j) * ld(xt + j) - sv * ld(xp + j) - sv * ld(xn + j));
    } else {
      const R* xo = col(x, t == 0 ? 1 : t - 1);
      RIGCAST_UNROLL
      for (int j = 0; j < kp; j += w) st(out + j, ld(d + j) * ld(xt + j) - sv * ld(xo + j));
    }
    for (int i = pb.miss_off[t]; i < pb.miss_off[t + 1]; ++i)
      for (int c = 0; c < 3; ++c) {
        const R* u = pb.u + (3 * static_cast<int64_t>(pb.miss[i]) + c) * kp;
        axpy(-dot(u, xt, kp), u, out, kp);
      }
  }

  // The forward half of the tridiagonal solves, frame t: y_t = r_t + s m_{t-1} y_{t-1}.
  RIGCAST_INLINE void forward(const R* r, R* y, int64_t t) const {
    R* yt = col(y, t);
    const R* rt = col(r, t);
    if (t == 0) {
      RIGCAST_UNROLL
      for (int j = 0; j < kp; j += w) st(yt + j, ld(rt + j));
      return;
    }
    const R *yp = col(y, t - 1), *mp = m(t - 1);
    const vec<R> sv = splat(s);
    RIGCAST_UNROLL
    for (int j = 0; j < kp; j += w) st(yt + j, ld(rt + j) + sv * (ld(mp + j) * ld(yp + j)));
  }

  // The backward half, then the projection; returns <r, y>.
  double backward(const R* r, R* y) const {
    const vec<R> sv = splat(s);
    {
      R* yt = col(y, frames - 1);
      const R* mt = m(frames - 1);
      RIGCAST_UNROLL
      for (int j = 0; j < kp; j += w) st(yt + j, ld(mt + j) * ld(yt + j));
    }
    double ry = 0;
    for (int64_t t = frames - 2; t >= 0; --t) {
      R* yt = col(y, t);
      R* yn = col(y, t + 1);
      const R* mt = m(t);
      RIGCAST_UNROLL
      for (int j = 0; j < kp; j += w) st(yt + j, ld(mt + j) * (ld(yt + j) + sv * ld(yn + j)));
      project(yn, t + 1);  // no longer needed unprojected
      ry += dot(col(r, t + 1), yn, kp);
    }
    project(y, 0);
    ry += dot(r, y, kp);
    return ry;
  }
};

template <class R, int KP>
double precondition(const ClipPcgProblemT<R>& pb, const R* r, R* y) {
  const Clip<R, KP> c(pb);
  for (int64_t t = 0; t < c.frames; ++t) c.forward(r, y, t);
  return c.backward(r, y);
}

template <class R, int KP>
int pcg(const ClipPcgProblemT<R>& pb, const R* g, R* z, R* r, R* y, R* p, R* q, double thr,
        double rel, int max_it) {
  const Clip<R, KP> c(pb);
  constexpr int w = W<R>;
  const int kp = c.kp;
  const int64_t frames = c.frames;
  // r = Pi (g - H z), fused with the forward sweep of y = M r.
  double rr = 0;
  for (int64_t t = 0; t < frames; ++t) {
    R* rt = c.col(r, t);
    c.apply(z, t, rt);
    const R* gt = c.col(g, t);
    RIGCAST_UNROLL
    for (int j = 0; j < kp; j += w) st(rt + j, ld(gt + j) - ld(rt + j));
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
    R* pt = c.col(p, t);
    const R* yt = c.col(y, t);
    if (first) {
      RIGCAST_UNROLL
      for (int j = 0; j < kp; j += w) st(pt + j, ld(yt + j));
    } else {
      const vec<R> bv = splat(static_cast<R>(beta));
      RIGCAST_UNROLL
      for (int j = 0; j < kp; j += w) st(pt + j, ld(yt + j) + bv * ld(pt + j));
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
      R* qt = c.col(q, t);
      c.apply(p, t, qt);
      c.project(qt, t);
      pq += dot(qt, c.col(p, t), kp);
    }
    if (!(pq > 0)) break;
    const double alpha = rho / pq;
    const vec<R> av = splat(static_cast<R>(alpha));
    // z += alpha p, r -= alpha q, and the forward sweep of the next y.
    rr = 0;
    for (int64_t t = 0; t < frames; ++t) {
      R *zt = c.col(z, t), *rt = c.col(r, t);
      const R *pt = c.col(p, t), *qt = c.col(q, t);
      RIGCAST_UNROLL
      for (int j = 0; j < kp; j += w) {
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

template <class R, int KP>
void gradient(const ClipPcgProblemT<R>& pb, const R* g, const R* z, R* out) {
  const Clip<R, KP> c(pb);
  for (int64_t t = 0; t < c.frames; ++t) {
    R* ot = c.col(out, t);
    c.apply(z, t, ot);
    const R* gt = c.col(g, t);
    RIGCAST_UNROLL
    for (int j = 0; j < c.kp; j += W<R>) st(ot + j, ld(ot + j) - ld(gt + j));
  }
}

template <class R, int KP>
void project_onto_face(const ClipPcgProblemT<R>& pb, R* z) {
  const Clip<R, KP> c(pb);
  if (!pb.bound) {
    for (int64_t t = 0; t < c.frames; ++t) c.project(c.col(z, t), t);
    return;
  }
  for (int64_t t = 0; t < c.frames; ++t) {
    const int b = pb.act_off[t];
    project_all<R, true>(pb.vt, pb.act + b, pb.bound + b, pb.act_off[t + 1] - b, c.col(z, t), c.kp);
  }
}

template <class R, int KP>
void multipliers(const ClipPcgProblemT<R>& pb, const R* r, R* mu) {
  const Clip<R, KP> c(pb);
  for (int64_t t = 0; t < c.frames; ++t)
    for (int j = pb.act_off[t]; j < pb.act_off[t + 1]; ++j)
      mu[j] = dot(c.active_row(j), c.col(r, t), c.kp);
}

template <class R, int KP>
int changes(const ClipPcgProblemT<R>& pb, int kf, R* w, const R* mu, const R* lo, const R* hi,
            R grad_tol, int8_t* state, uint8_t* changed) {
  const Clip<R, KP> c(pb);
  int n = 0;
  for (int64_t t = 0; t < c.frames; ++t) {
    const int n0 = n;
    R* wt = c.col(w, t);
    int8_t* st = state + t * kf;
    // Active weights are at their bounds (V z has them there up to rounding), so that a frame
    // whose free weights are all within the widened bounds is passed over in vector compares.
    const int a0 = pb.act_off[t], a1 = pb.act_off[t + 1];
    for (int j = a0; j < a1; ++j) wt[pb.act[j]] = pb.bound[j];
    typename Simd<R>::veci out = {};
    RIGCAST_UNROLL
    for (int j = 0; j < c.kp; j += W<R>)
      out |= (ld(wt + j) < ld(lo + j)) | (ld(wt + j) > ld(hi + j));
    int64_t any = 0;
    for (int i = 0; i < W<R>; ++i) any |= out[i];
    if (any) {
      for (int i = 0; i < kf; ++i) {
        const int8_t out_by = static_cast<int8_t>((wt[i] > hi[i]) - (wt[i] < lo[i]));  // lo < hi
        const bool add = !st[i] && out_by;
        st[i] = add ? out_by : st[i];
        n += add;
      }
    }
    // Active weights whose multiplier has the wrong sign are freed (act lists only weights that
    // were active before this step). With s = -1 or 1 the test is s mu > grad_tol (exact), and
    // without a branch: which multipliers fail is no pattern a predictor learns.
    for (int j = a0; j < a1; ++j) {
      int8_t& s = st[pb.act[j]];
      const bool wrong = static_cast<R>(s) * mu[j] > grad_tol;
      s = wrong ? int8_t{0} : s;
      n += wrong;
    }
    changed[t] = n != n0;
  }
  return n;
}

// Rows [r0, r0 + W C) of F columns of y = a x: each entry summed over the inner index in order.
template <class R, int C, int F>
RIGCAST_INLINE void product_block(const R* a, int rows, int inner, const R* x, int64_t ldx, R* y,
                                  int64_t ldy, int r0) {
  constexpr int w = W<R>;
  vec<R> acc[F][C];
#pragma GCC unroll 4
  for (int f = 0; f < F; ++f)
#pragma GCC unroll 16
    for (int c = 0; c < C; ++c) acc[f][c] = vec<R>{};
  for (int k = 0; k < inner; ++k) {
    const R* ak = a + static_cast<int64_t>(k) * rows + r0;
#pragma GCC unroll 4
    for (int f = 0; f < F; ++f) {
      const vec<R> xs = splat(x[f * ldx + k]);
#pragma GCC unroll 16
      for (int c = 0; c < C; ++c) acc[f][c] += ld(ak + w * c) * xs;
    }
  }
#pragma GCC unroll 4
  for (int f = 0; f < F; ++f)
#pragma GCC unroll 16
    for (int c = 0; c < C; ++c) st(y + f * ldy + r0 + w * c, acc[f][c]);
}

// Blocks of up to kMaxC vectors (52 or 64 rows: a paper-sized rig in one block), one frame at a
// time or two where registers allow: the block's accumulators stay in registers over the whole
// inner loop, and with that many independent sums there is no wait on the adds.
constexpr int kMaxC = kBytes == 64 ? 8 : 13;
template <class R, int C>
RIGCAST_INLINE void product_rows(const R* a, int rows, int inner, const R* x, int64_t ldx,
                                 int64_t cols, R* y, int64_t ldy, int r0) {
  constexpr int F = C <= (kBytes == 64 ? 12 : 6) ? 2 : 1;
  int64_t t = 0;
  for (; t + F <= cols; t += F)
    product_block<R, C, F>(a, rows, inner, x + t * ldx, ldx, y + t * ldy, ldy, r0);
  for (; t < cols; ++t)
    product_block<R, C, 1>(a, rows, inner, x + t * ldx, ldx, y + t * ldy, ldy, r0);
}

template <class R, int C>
RIGCAST_INLINE void product_dispatch(int c, const R* a, int rows, int inner, const R* x,
                                     int64_t ldx, int64_t cols, R* y, int64_t ldy, int r0) {
  if constexpr (C > 1) {
    if (c < C) return product_dispatch<R, C - 1>(c, a, rows, inner, x, ldx, cols, y, ldy, r0);
  }
  product_rows<R, C>(a, rows, inner, x, ldx, cols, y, ldy, r0);
}

template <class R>
void product(const R* a, int rows, int inner, const R* x, int64_t ldx, int64_t cols, R* y,
             int64_t ldy) {
  const int nv = rows / W<R>, blocks = (nv + kMaxC - 1) / kMaxC;
  for (int b = 0, v0 = 0; b < blocks; ++b) {
    const int c = (nv - v0) / (blocks - b);  // even blocks
    product_dispatch<R, kMaxC>(c, a, rows, inner, x, ldx, cols, y, ldy, W<R> * v0);
    v0 += c;
  }
}

#undef RIGCAST_INLINE
#undef RIGCAST_UNROLL
#undef RIGCAST_CLIP_PCG_FIXED

// The entry points: each dispatches on the column length once per call.
template <class R>
struct Entry {
  using P = ClipPcgProblemT<R>;
  static double precondition(const P& pb, const R* r, R* y) {
    return with_kp<R>(
        pb.kp, [&](auto k) { return ::rigcast::precondition<R, decltype(k)::value>(pb, r, y); });
  }
  static int pcg(const P& pb, const R* g, R* z, R* r, R* y, R* p, R* q, double thr, double rel,
                 int max_it) {
    return with_kp<R>(pb.kp, [&](auto k) {
      return ::rigcast::pcg<R, decltype(k)::value>(pb, g, z, r, y, p, q, thr, rel, max_it);
    });
  }
  static void gradient(const P& pb, const R* g, const R* z, R* out) {
    with_kp<R>(pb.kp, [&](auto k) { ::rigcast::gradient<R, decltype(k)::value>(pb, g, z, out); });
  }
  static void project_onto_face(const P& pb, R* z) {
    with_kp<R>(pb.kp, [&](auto k) { ::rigcast::project_onto_face<R, decltype(k)::value>(pb, z); });
  }
  static void multipliers(const P& pb, const R* r, R* mu) {
    with_kp<R>(pb.kp, [&](auto k) { ::rigcast::multipliers<R, decltype(k)::value>(pb, r, mu); });
  }
  static int changes(const P& pb, int kf, R* w, const R* mu, const R* lo, const R* hi, R grad_tol,
                     int8_t* state, uint8_t* changed) {
    return with_kp<R>(pb.kp, [&](auto k) {
      return ::rigcast::changes<R, decltype(k)::value>(pb, kf, w, mu, lo, hi, grad_tol, state,
                                                       changed);
    });
  }
};

template <class R>
constexpr ClipPcgKernelsT<R> table() {
  return {product<R>,         Entry<R>::precondition,      Entry<R>::pcg,
          Entry<R>::gradient, Entry<R>::project_onto_face, Entry<R>::multipliers,
          Entry<R>::changes};
}

}  // namespace

// One build's tables, both precisions.
struct ClipPcgBuild {
  ClipPcgKernelsT<double> d;
  ClipPcgKernelsT<float> f;
};

extern const ClipPcgBuild RIGCAST_CLIP_PCG_TABLE;
const ClipPcgBuild RIGCAST_CLIP_PCG_TABLE = {table<double>(), table<float>()};

}  // namespace rigcast
