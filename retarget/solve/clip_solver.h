// ClipSolver: the coupled clip solve (s > 0) in the eigenbasis of Df'Df + l2, with its
// kernels (clip_pcg.h) on 64-byte aligned arrays. Internal to blendshape_solve.cpp, which
// includes it once: the class is defined here whole so its members inline there.
#pragma once

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <memory>
#include <new>
#include <type_traits>
#include <utility>
#include <vector>

#include "rigcast/retarget/solve/blendshape_solve.h"
#include "rigcast/retarget/solve/clip_frames.h"
#include "rigcast/retarget/solve/clip_pcg.h"

namespace rigcast::blendshape_detail {

// A column-major rows x cols array on 64-byte boundaries; with rows a multiple of 64 bytes (the
// clip PCG's padding) every column is, so the AVX-512 kernels' loads never straddle cache lines.
template <class Real>
class AlignedMatrix {
 public:
  using Matrix = Eigen::Matrix<Real, Eigen::Dynamic, Eigen::Dynamic>;
  void resize(Eigen::Index rows, Eigen::Index cols) {
    const size_t n = static_cast<size_t>(rows) * static_cast<size_t>(cols);
    if (n > cap_ || !p_) {
      void* p = std::aligned_alloc(64, (std::max<size_t>(n, 1) * sizeof(Real) + 63) / 64 * 64);
      if (!p) throw std::bad_alloc();
      p_.reset(static_cast<Real*>(p));
      cap_ = n;
    }
    rows_ = rows, cols_ = cols;
  }
  // A copy of m (converted to Real) with rows rows at least (the padding rows zero).
  void assign_padded(const Eigen::MatrixXd& m, Eigen::Index rows) {
    resize(rows, m.cols());
    map().setZero();
    map().topRows(m.rows()) = m.cast<Real>();
  }
  Real* data() { return p_.get(); }
  const Real* data() const { return p_.get(); }
  Eigen::Map<Matrix> map() { return {p_.get(), rows_, cols_}; }

 private:
  struct Free {
    void operator()(Real* p) const { std::free(p); }
  };
  std::unique_ptr<Real, Free> p_;
  size_t cap_ = 0;
  Eigen::Index rows_ = 0, cols_ = 0;
};

// An allocator whose value-less construct leaves T default-initialised: for vectors that are
// written before they are read, resize then skips the zeroing pass (the active lists' buffers,
// megabytes a window).
template <class T>
struct NoInit : std::allocator<T> {
  template <class U>
  struct rebind {
    using other = NoInit<U>;
  };
  NoInit() = default;
  template <class U>
  NoInit(const NoInit<U>&) noexcept {}
  template <class U>
  void construct(U* p) noexcept(std::is_nothrow_default_constructible_v<U>) {
    ::new (static_cast<void*>(p)) U;
  }
  template <class U, class... A>
  void construct(U* p, A&&... a) {
    ::new (static_cast<void*>(p)) U(std::forward<A>(a)...);
  }
};
template <class T>
using Scratch = std::vector<T, NoInit<T>>;

// ClipSolver's arrays in one precision: padded copies of V', V and (Df V)', the right-hand side
// and the PCG's vectors (kp x T each), the problem the kernels see.
template <class Real>
struct ClipArrays {
  const ClipPcgKernelsT<Real>& k = clip_pcg_kernels<Real>();
  int kp = 0;
  AlignedMatrix<Real> vt, v, u, g, z, r, y, p, q, w;
  ClipPcgPivotsT<Real> piv;
  ClipPcgProblemT<Real> pb;
  Scratch<Real> bound, mu;   // written before they are read
  std::vector<Real> lo, hi;  // kp: the bounds widened by w_tol (padding -1, 1)

  void setup(const BlendshapeSolver& bs, const Frames& fr, Eigen::Index t, double w_tol) {
    const int kf = bs.solved_count();
    kp = clip_pcg_padded<Real>(kf);
    vt.assign_padded(bs.Vt, kp);
    v.assign_padded(bs.V, kp);
    u.assign_padded(bs.DVt, kp);
    // Every pass writes whole padded columns before it reads them: no zeroing needed.
    for (AlignedMatrix<Real>* m : {&g, &z, &r, &y, &p, &q, &w}) m->resize(kp, t);
    piv = clip_pcg_pivots<Real>(bs.lambda.data(), kf, bs.s, t);
    piv.attach(pb);
    pb.s = static_cast<Real>(bs.s);
    pb.vt = vt.data();
    pb.u = u.data();
    pb.miss_off = fr.off.data();
    pb.miss = fr.missing.data();
    lo.assign(kp, Real(-1));
    hi.assign(kp, Real(1));
    for (int i = 0; i < kf; ++i) lo[i] = static_cast<Real>(bs.lo(i) - w_tol);
    for (int i = 0; i < kf; ++i) hi[i] = static_cast<Real>(bs.hi(i) + w_tol);
  }
};

// The coupled clip (s > 0), method used first when Df'Df + l2 is well conditioned (<= 1e3;
// otherwise BandedClip below goes first and this is its fallback). In the eigenbasis of H0 = Df'Df
// + l2 I = V diag(lambda) V' the smoothing term is the same for every mode, so without bounds and
// masks the clip Hessian is one tridiagonal matrix per mode (diagonal lambda_k + s c_t,
// off-diagonal -s; c_t = 2 inside, 1 at the ends). Those are solved exactly (Thomas) and
// precondition a projected conjugate-gradient solve in z = V'w coordinates that adds the masks (low
// rank per frame) and keeps the active bounds (w_i = V_i. z, orthonormal rows) fixed. An outer
// primal-dual active-set loop moves bounds in and out over the whole clip until nothing changes.
// The passes over the clip are the kernels of clip_pcg.h (padded columns, SIMD builds chosen at
// run time). They run at the machine's compute rate rather than its memory bandwidth, so fusing
// them further, or recomputing q instead of storing it, does not pay.
//
// From its own start (warm_start) the loop first runs in float: while the active set still moves
// the face solves are rough (10% of the residual), so float's precision is enough and its kernels
// take about half the vectors and bytes. Once a float step changes nothing (or next to nothing,
// see iterate), z goes to double and the loop goes on there (a tight solve, then steps until
// nothing changes), so what it returns is the double solve's, to the same tolerance as without the
// float phase. Most of every tight solve is float too (refine: the residual in double, the
// correction in float).
class ClipSolver {
 public:
  ClipSolver(const BlendshapeSolver& bs, const Frames& fr) : bs_(bs) {
    kf_ = bs.solved_count();
    t_ = fr.y.cols();
    const int n3 = 3 * bs.markers;
    d_.setup(bs, fr, t_, 1e-9);  // feasibility tolerance of a free weight
    // The float phase's tolerances are near float rounding (of w = V z, and of the gradient
    // relative to lambda + 4 s): looser ones leave bounds for the double phase to move, which
    // costs more CG iterations than the float phase saves.
    f_.setup(bs, fr, t_, 1e-7);
    d_.k.product(d_.u.data(), d_.kp, n3, fr.y.data(), n3, t_, d_.g.data(), d_.kp);
    d_.g.map().topRows(kf_).colwise() -= bs.vh;
    f_.g.map().bottomRows(f_.kp - kf_).setZero();
    f_.g.map().topRows(kf_) = d_.g.map().topRows(kf_).cast<float>();
    act_off_.assign(t_ + 1, 0);
    point_at_active();
    thr_ = bs_.settings.tolerance * bs_.tau * std::sqrt(double(kf_) * double(t_));
    grad_tol_ = std::max(100 * bs_.settings.tolerance * bs_.tau, bs_.op[0].grad_tol);
    grad_tol_f_ = std::max(grad_tol_, 1e-8 * (bs_.lambda.maxCoeff() + 4 * bs_.s));
    max_it_ = 20 * kf_ + 200;
  }

  // The start of the clip solve: the unbounded smoothed clip, exact (one tridiagonal solve per
  // mode, masks ignored; in float), clamped to the bounds. w: Kf x T and its active set, out. On
  // smooth clips it is closer to the solution than the per-frame bounded solutions (fewer outer
  // iterations) and costs less than they do.
  void warm_start(Eigen::MatrixXd& w, State& state) {
    act_off_.assign(t_ + 1, 0);  // nothing active: precondition() does not project
    act_.clear();
    point_at_active();
    f_.k.precondition(f_.pb, f_.g.data(), f_.z.data());
    f_.k.product(f_.v.data(), f_.kp, kf_, f_.z.data(), f_.kp, t_, f_.w.data(), f_.kp);
    w.resize(kf_, t_);
    state.resize(kf_, t_);
    const double *lo = bs_.lo.data(), *hi = bs_.hi.data();
    for (Eigen::Index t = 0; t < t_; ++t) {
      const float* wp = f_.w.data() + t * f_.kp;
      double* wt = w.data() + t * kf_;
      int8_t* st = state.data() + t * kf_;
      for (int i = 0; i < kf_; ++i) {
        const double v = wp[i];
        st[i] = static_cast<int8_t>((v >= hi[i]) - (v <= lo[i]));  // lo < hi: one at most
        wt[i] = std::min(std::max(v, lo[i]), hi[i]);
      }
    }
    // z holds the unbounded solution, whose projection onto the face is the clamped start
    // (orthonormal rows: z + sum (b_i - V_i. z) V_i has V_i. z = b_i and the rest unchanged).
    z_is_unbounded_start_ = true;
  }

  // w: Kf x T warm start, state: its active set; both out. Returns the outer iterations.
  int solve(Eigen::MatrixXd& w, State& state, BlendshapeSolveReport& rep) {
    float_phase_ = z_is_unbounded_start_;
    z_is_unbounded_start_ = false;
    build_active(state);
    if (float_phase_) {
      f_.k.project_onto_face(f_.pb, f_.z.data());
    } else {
      d_.k.product(d_.vt.data(), d_.kp, kf_, w.data(), kf_, t_, d_.z.data(), d_.kp);
      d_.k.project_onto_face(d_.pb, d_.z.data());
    }
    return iterate(w, state, rep);
  }

 private:
  // One outer iteration in precision Real: the face solve (to 10% of its residual unless tight),
  // then the primal-dual step. Returns the changes; the state, the active lists and z (moved onto
  // the new face) follow them.
  template <class Real>
  int step(ClipArrays<Real>& a, State& state, bool tight, double grad_tol,
           BlendshapeSolveReport& rep) {
    rep.inner_iterations += a.k.pcg(a.pb, a.g.data(), a.z.data(), a.r.data(), a.y.data(),
                                    a.p.data(), a.q.data(), thr_, tight ? 0.0 : 0.1, max_it_);
    a.k.product(a.v.data(), a.kp, kf_, a.z.data(), a.kp, t_, a.w.data(), a.kp);
    a.k.gradient(a.pb, a.g.data(), a.z.data(), a.r.data());
    a.mu.resize(act_off_[t_]);
    a.k.multipliers(a.pb, a.r.data(), a.mu.data());
    changed_.resize(t_);
    const int changes = a.k.changes(a.pb, kf_, a.w.data(), a.mu.data(), a.lo.data(), a.hi.data(),
                                    static_cast<Real>(grad_tol), state.data(), changed_.data());
    if (changes) {
      build_active(state, changed_.data());
      a.k.project_onto_face(a.pb, a.z.data());
    }
    return changes;
  }

  int iterate(Eigen::MatrixXd& w, State& state, BlendshapeSolveReport& rep) {
    const int max_outer = bs_.settings.max_iterations;
    int outer = 0;
    // Rough solves first (the active set is still moving, a rough inner solve is enough to move
    // it); the loop only ends after a tight solve that changes nothing.
    bool tight = false, done = false;
    if (float_phase_) {
      // Until a step changes nothing or next to nothing (then a tight solve, checked in double),
      // or the changes stop falling (rounding could make a bound with a zero multiplier flip back
      // and forth). Next to nothing: few changes (<= T/256) that fall so fast (c^2 < the last
      // step's) that at that rate the next step would change none. The tight solve then stands in
      // for that rough step; should its check still find changes, the double loop goes on.
      int last = std::numeric_limits<int>::max();
      while (outer < max_outer / 2) {
        ++outer;
        const int changes = step(f_, state, false, grad_tol_f_, rep);
        const bool settled = changes <= t_ / 256 && int64_t{changes} * changes < int64_t{last};
        if (settled) tight = true;
        if (settled || changes >= last) break;
        last = changes;
      }
      float_phase_ = false;
      auto z = d_.z.map();
      z.bottomRows(d_.kp - kf_).setZero();
      z.topRows(kf_) = f_.z.map().topRows(kf_).cast<double>();
      if (!z.allFinite()) z.setZero(), tight = false;  // any point on the face is a start
      d_.k.project_onto_face(d_.pb, d_.z.data());
      if (tight) refine(rep);
    }
    while (outer < max_outer) {
      ++outer;
      const int changes = step(d_, state, tight, grad_tol_, rep);
      if (!changes && tight) {
        done = true;
        break;
      }
      if (!changes) tight = true;
      if (tight && outer < max_outer) refine(rep);  // the next, tight, solve mostly in float too
    }
    // The last step set the active weights to their bounds (and those it made active lie
    // beyond theirs), so clamping gives every weight its value.
    w.resize(kf_, t_);
    const double *lo = bs_.lo.data(), *hi = bs_.hi.data();
    for (Eigen::Index t = 0; t < t_; ++t) {
      const double* wd = d_.w.data() + t * d_.kp;
      double* wt = w.data() + t * kf_;
      for (int i = 0; i < kf_; ++i) wt[i] = std::min(std::max(wd[i], lo[i]), hi[i]);
    }
    rep.converged = done;
    return outer;
  }

  // Most of the tight solve in float: the correction of z for the residual in double, solved in
  // float to 1e-5 of it (float's reach) or thr (mixed-precision iterative refinement). The tight
  // double solve that follows starts there and only finishes it, in a few CG iterations.
  void refine(BlendshapeSolveReport& rep) {
    d_.k.gradient(d_.pb, d_.g.data(), d_.z.data(), d_.r.data());  // H z - g
    // Projected in double: in float the multipliers' part (the size of g) would leave rounding
    // off the face, which CG cannot remove, above thr.
    d_.pb.bound = nullptr;  // onto the face through 0
    d_.k.project_onto_face(d_.pb, d_.r.data());
    d_.pb.bound = d_.bound.data();
    f_.g.map().topRows(kf_) = (-d_.r.map().topRows(kf_)).cast<float>();
    f_.z.map().setZero();  // on the face of the correction: V_i. dz = 0 for the active (i, t)
    rep.inner_iterations += f_.k.pcg(f_.pb, f_.g.data(), f_.z.data(), f_.r.data(), f_.y.data(),
                                     f_.p.data(), f_.q.data(), thr_, 1e-5, 50);
    // dz keeps V_i. dz = 0 to float's rounding of a correction ~1e-4 the size of z: ~1e-12 |z|
    // off the face, far inside the feasibility tolerance; no projection needed.
    const auto dz = f_.z.map().topRows(kf_);
    if (dz.allFinite()) d_.z.map().topRows(kf_) += dz.cast<double>();  // else double does it all
  }

  // The active lists (act_off_, act_, the bounds) from the state. With `changed` (T, from the
  // changes kernel) only the changed frames are read from the state; the lists of the others are
  // copied over from the previous ones, a run at a time (after the first steps few frames change).
  void build_active(const State& state, const uint8_t* changed = nullptr) {
    std::swap(act_off_, prev_off_);
    std::swap(act_, prev_act_);
    std::swap(d_.bound, prev_dbound_);
    std::swap(f_.bound, prev_fbound_);
    if (!changed || prev_off_.size() != static_cast<size_t>(t_ + 1)) changed = nullptr;
    act_off_.resize(t_ + 1);
    act_.resize(static_cast<size_t>(kf_) * t_);
    d_.bound.resize(act_.size());
    if (float_phase_) f_.bound.resize(act_.size());
    int n = 0;
    act_off_[0] = 0;
    const auto add = [&](int i, int8_t st) {
      act_[n] = i;
      const double b = st < 0 ? bs_.lo(i) : bs_.hi(i);
      d_.bound[n] = b;
      if (float_phase_) f_.bound[n] = static_cast<float>(b);
      ++n;
    };
    for (Eigen::Index t = 0; t < t_;) {
      if (changed && !changed[t]) {
        Eigen::Index e = t + 1;
        while (e < t_ && !changed[e]) ++e;
        const int a = prev_off_[t], len = prev_off_[e] - a;
        std::copy_n(prev_act_.begin() + a, len, act_.begin() + n);
        std::copy_n(prev_dbound_.begin() + a, len, d_.bound.begin() + n);
        if (float_phase_) std::copy_n(prev_fbound_.begin() + a, len, f_.bound.begin() + n);
        for (; t < e; ++t) act_off_[t + 1] = prev_off_[t + 1] - a + n;
        n += len;
        continue;
      }
      const int8_t* st = state.data() + t * kf_;
      // Eight states at a time: most are 0 (free).
      int i0 = 0;
      for (; i0 + 8 <= kf_; i0 += 8) {
        uint64_t word;
        std::memcpy(&word, st + i0, 8);
        while (word) {
          const int b = __builtin_ctzll(word) / 8;
          add(i0 + b, st[i0 + b]);
          word &= ~(uint64_t{0xff} << (8 * b));
        }
      }
      for (int i = i0; i < kf_; ++i)
        if (st[i]) add(i, st[i]);
      act_off_[++t] = n;
    }
    point_at_active();
  }

  void point_at_active() {
    d_.pb.act_off = f_.pb.act_off = act_off_.data();
    d_.pb.act = f_.pb.act = act_.data();
    d_.pb.bound = d_.bound.data();
    f_.pb.bound = f_.bound.data();
  }

  const BlendshapeSolver& bs_;
  int kf_ = 0;
  Eigen::Index t_ = 0;
  ClipArrays<double> d_;
  ClipArrays<float> f_;
  double thr_ = 0, grad_tol_ = 0, grad_tol_f_ = 0;
  int max_it_ = 0;
  bool z_is_unbounded_start_ = false;  // set by warm_start for solve
  bool float_phase_ = false;           // the loop is in float (see above)
  std::vector<int> act_off_;
  Scratch<int> act_;
  std::vector<uint8_t> changed_;  // T: the frames the last step changed
  // The lists before the last build_active (swapped with the current ones, so no allocation).
  std::vector<int> prev_off_;
  Scratch<int> prev_act_;
  Scratch<double> prev_dbound_;
  Scratch<float> prev_fbound_;
};

}  // namespace rigcast::blendshape_detail
