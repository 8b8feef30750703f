#include "rigcast/retarget/solve/blendshape_solve.h"

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <limits>
#include <memory>
#include <new>
#include <span>
#include <string>
#include <type_traits>
#include <utility>

#include "rigcast/retarget/solve/clip_pcg.h"
#include "rigcast/retarget/solve/spd_sweep.h"

namespace rigcast {
namespace {

std::string num(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.6g", v);
  return buf;
}
std::string str(Eigen::Index v) { return std::to_string(v); }

// The clip's markers with every missing sample replaced by the solver's offset, so that its
// residual (and hence its contribution to Df' r) is exactly zero; and the missing markers per
// frame.
struct Frames {
  Eigen::Index first = 0;  // clip frame of column 0 (for messages)
  // 3N x T: the clip's columns themselves, or (with markers missing) a copy in which the missing
  // samples are set to the offset, so that their residual is zero.
  Eigen::Map<const Eigen::MatrixXd> y{nullptr, 0, 0};
  Eigen::MatrixXd copy;
  std::vector<int> off;      // T + 1 offsets into `missing`
  std::vector<int> missing;  // marker indices
  std::span<const int> of(Eigen::Index t) const {
    return {missing.data() + off[t], static_cast<size_t>(off[t + 1] - off[t])};
  }
};

// Frames [first, first + frames) of targets (3N x T); fr.y may point into targets, which must
// outlive its use.
Status prepare_frames(const BlendshapeSolver& bs, const Eigen::MatrixXd& targets,
                      Eigen::Index first, Eigen::Index frames, Frames& fr) {
  const int n = bs.markers;
  if (targets.rows() != 3 * n)
    return InvalidInput("targets: expected 3N rows = " + str(3 * n) + " (N = " + str(n) +
                        " markers, as in D), found " + str(targets.rows()));
  const double* cols = targets.data() + first * targets.rows();
  fr.off.assign(frames + 1, 0);
  fr.missing.clear();
  // Frames are scanned marker by marker only when some sample is not finite: the common case
  // takes one pass without the bookkeeping.
  const bool all_finite = Eigen::Map<const Eigen::MatrixXd>(cols, 3 * n, frames).allFinite();
  for (Eigen::Index t = 0; t < frames && !all_finite; ++t) {
    for (int m = 0; m < n; ++m) {
      bool missing = false;
      for (int c = 0; c < 3; ++c) {
        const double v = cols[t * 3 * n + 3 * m + c];
        if (std::isinf(v))
          return InvalidInput("targets: frame " + str(fr.first + t) + ", marker " + str(m) +
                              ": coordinate " + str(c) +
                              " is infinite (expected finite mm, or NaN for missing)");
        missing |= std::isnan(v);
      }
      if (missing) fr.missing.push_back(m);
    }
    fr.off[t + 1] = static_cast<int>(fr.missing.size());
  }
  if (fr.missing.empty()) {
    new (&fr.y) Eigen::Map<const Eigen::MatrixXd>(cols, 3 * n, frames);
    return Status::Ok();
  }
  fr.copy = targets.middleCols(first, frames);
  for (Eigen::Index t = 0; t < frames; ++t)
    for (int m : fr.of(t))
      for (int c = 0; c < 3; ++c) fr.copy(3 * m + c, t) = bs.offset(3 * m + c);
  new (&fr.y) Eigen::Map<const Eigen::MatrixXd>(fr.copy.data(), 3 * n, frames);
  return Status::Ok();
}

Status singular_frame(const BlendshapeSolver& bs, Eigen::Index t, size_t missing) {
  return InvalidInput("targets: frame " + str(t) + ": with " + str(missing) + " of " +
                      str(bs.markers) + " markers missing the " + str(bs.solved_count()) +
                      " solved targets are not determined (expected fewer missing markers, or "
                      "l2 > 0)");
}

// Independent frames (s = 0), or the warm start of the clip solve. W: Kf x T in/out.
Status solve_frames(const BlendshapeSolver& bs, const Frames& fr, Eigen::MatrixXd& w,
                    Eigen::Matrix<int8_t, Eigen::Dynamic, Eigen::Dynamic>& state, int& max_iters) {
  const int kf = bs.solved_count();
  const Eigen::Index frames = fr.y.cols();
  w.noalias() = bs.op[0].Q * fr.y;  // = P Df' y: all frames in one product
  w.colwise() -= bs.ph;
  state.setZero(kf, frames);
  BoundedLsqWorkspace ws(kf, 3 * bs.markers);
  Eigen::Matrix<int8_t, Eigen::Dynamic, 1> warm =
      Eigen::Matrix<int8_t, Eigen::Dynamic, 1>::Zero(kf);
  max_iters = 0;
  for (Eigen::Index t = 0; t < frames; ++t) {
    const int it = bounded_lsq_frame(bs.op[0], fr.of(t), bs.lo.data(), bs.hi.data(), &w(0, t),
                                     &w(0, t), warm.data(), ws);
    if (it < 0) return singular_frame(bs, fr.first + t, fr.of(t).size());
    max_iters = std::max(max_iters, it);
    state.col(t) = warm;  // and the next frame starts from this active set
  }
  return Status::Ok();
}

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

using State = Eigen::Matrix<int8_t, Eigen::Dynamic, Eigen::Dynamic>;

// An allocator whose value-less construct leaves T default-initialised: for vectors that are
// written before they are read, resize then skips the zeroing pass (the active lists' buffers:
// 7 MB a window on bench_blendshape_solve).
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
// run time); on bench_blendshape_solve's rig a window takes ~7 outer and ~24 CG iterations, and
// the kernels run at the machine's compute rate rather than its memory bandwidth (fusing them
// further, or not storing q, measured slower).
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
    // relative to lambda + 4 s): looser ones (1e-5) left ~50 bounds per window on
    // bench_blendshape_solve for the double phase to move, and 1.4x the CG iterations.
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
  // bench_blendshape_solve's rig it is closer to the solution than the per-frame bounded
  // solutions (at most 7 outer iterations per window instead of 8) and costs less than they do.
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
      // for that rough step; should its check still find changes, the double loop goes on. On
      // bench_blendshape_solve's goal case it saves a step in 4 of 5 windows (1.04x).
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
  // double solve that follows starts there and only finishes it; on bench_blendshape_solve it
  // then takes 0-3 CG iterations instead of 8 (s = 5 with masks: 3 in all instead of 24).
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

// Frames per window core of a long clip (see blendshape_solve) and the most context frames.
constexpr Eigen::Index kWindowFrames = 4096;
constexpr int kMaxOverlap = 20000;

// Above this condition number of Df'Df + l2 the clip is solved by BandedClip first (see there).
constexpr double kBandedConditioning = 1e3;

// The coupled clip (s > 0), primary method: a primal-dual active-set iteration over the whole clip
// in which every face problem (active weights held at their bounds) is solved exactly. In the free
// weights the clip Hessian is block tridiagonal in time: frame t's block is the masked, bounded
// Df'Df + l2 + c_t s restricted to its free set F_t, and the coupling of frames t and t+1 is -s
// on the targets free in both. One block elimination over time (block Thomas, on explicit
// inverses of the pivot blocks, see face_solve) solves it in O(sum_t |F_t|^3), independent of the
// conditioning of D'D + l2, which is what defeats iterative methods on real rigs (many nearly
// collinear targets, small l2, many active bounds: there the eigenbasis preconditioner of
// ClipSolver stopped matching and a 175-target clip hit the outer iteration cap and then ~2400
// Gauss-Seidel sweeps, 125-160 s). Costs: |F_t|^3 / 2 multiply-adds per frame and per outer
// iteration (frames before the first changed state are not redone), sum_t |F_t|^2 doubles of
// storage; the outer iteration starts from one Gauss-Seidel sweep over the per-frame solutions
// and converges monotonically in practice (~6-10 on such rigs); a cycling safeguard moves only
// the worst violations once their number stops falling. Finite: if the active set still moves
// after max_iterations, ClipSolver and then Gauss-Seidel take over from the warm start.
class BandedClip {
 public:
  BandedClip(const BlendshapeSolver& bs, const Frames& fr) : bs_(bs), fr_(fr) {
    kf_ = bs.solved_count();
    t_ = fr.y.cols();
    s_ = bs.s;
    g_.noalias() = bs.op[0].Dt * fr.y;  // missing samples have zero residual: g leaves them out
    g_.colwise() -= bs.h;
  }

  int monotone_iterations = 0;  // of the last solve

  // w, state: the warm start (per-frame solution) in, the solution out. Returns the iterations;
  // `converged` false if the active set still moved after max_iterations (w then unchanged).
  int solve(Eigen::MatrixXd& w, State& state, bool& converged) {
    const double grad_tol = std::max(100 * bs_.settings.tolerance * bs_.tau, bs_.op[0].grad_tol);
    const double w_tol = 1e-9;
    Eigen::MatrixXd x(kf_, t_), grad(kf_, t_);
    int best = std::numeric_limits<int>::max(), stall = 0;
    converged = false;
    int it = 0;
    if (bs_.settings.primal_dual_iterations == 0) {
      x = w;
      clamp(x);
      it = monotone(x, state, 0, converged);
      monotone_iterations = it + 1;
      if (converged) w = x;
      return it + 1;
    }
    for (; it < bs_.settings.max_iterations; ++it) {
      if (!face_solve(state, x)) return it + 1;
      gradient(x, grad);
      int n = 0;
      for (Eigen::Index t = 0; t < t_; ++t)
        for (int i = 0; i < kf_; ++i) {
          int8_t& st = state(i, t);
          if (st) {
            const double mu = grad(i, t);
            if (st < 0 ? mu < -grad_tol : mu > grad_tol) st = 0, ++n;
          } else if (x(i, t) < bs_.lo(i) - w_tol) {
            st = -1, ++n;
          } else if (x(i, t) > bs_.hi(i) + w_tol) {
            st = 1, ++n;
          }
        }
      if (n == 0) {
        converged = true;
        break;
      }
      // The primal-dual step can cycle when the clip Hessian is not an M-matrix (nearly
      // collinear targets): once the number of violations stops falling, continue with the
      // monotone method from the projection of this face solution.
      if (n < best) best = n, stall = 0;
      if (++stall > 2 || it + 1 >= bs_.settings.primal_dual_iterations) {
        clamp(x);
        const int first = it + 1;
        it = monotone(x, state, first, converged);
        monotone_iterations = it + 1 - first;
        break;
      }
    }
    if (converged) {
      clamp(x);
      w = x;
    }
    return it + 1;
  }

 private:
  void clamp(Eigen::MatrixXd& x) const {
    for (Eigen::Index t = 0; t < t_; ++t) x.col(t) = x.col(t).cwiseMax(bs_.lo).cwiseMin(bs_.hi);
  }

  // Half the clip objective (up to a constant) at x, given grad = Htilde x - g: x'(grad - g) / 2.
  double objective(const Eigen::MatrixXd& x, const Eigen::MatrixXd& grad) const {
    return 0.5 * (x.cwiseProduct(grad - g_)).sum();
  }

  // Projected Newton with exact face solves (after Bertsekas; cf. Moré & Toraldo): from a
  // feasible x, hold the bounds whose gradient pushes outward, solve that face exactly, and
  // search along the projection of the step with an Armijo test. Every step lowers the
  // objective, so it cannot cycle; it ends with a face solution that is feasible and whose held
  // bounds all have multipliers of the right sign (the KKT point). x: feasible in, the solution
  // out. Returns the iteration count reached.
  int monotone(Eigen::MatrixXd& x, State& state, int it, bool& converged) {
    const double grad_tol = std::max(100 * bs_.settings.tolerance * bs_.tau, bs_.op[0].grad_tol);
    const double w_tol = 1e-9;
    Eigen::MatrixXd grad(kf_, t_), xf(kf_, t_), xa(kf_, t_), ga(kf_, t_);
    gradient(x, grad);
    double f = objective(x, grad);
    for (; it < bs_.settings.max_iterations; ++it) {
      for (Eigen::Index t = 0; t < t_; ++t)
        for (int i = 0; i < kf_; ++i) {
          const double v = x(i, t), g = grad(i, t);
          state(i, t) = v <= bs_.lo(i) && g >= 0 ? -1 : v >= bs_.hi(i) && g <= 0 ? 1 : 0;
        }
      if (!face_solve(state, xf)) return it;
      // KKT: the face solution is feasible and its held bounds have the right multipliers.
      gradient(xf, ga);
      bool kkt = true;
      for (Eigen::Index t = 0; t < t_ && kkt; ++t)
        for (int i = 0; i < kf_; ++i) {
          const int8_t st = state(i, t);
          if (st ? (st < 0 ? ga(i, t) < -grad_tol : ga(i, t) > grad_tol)
                 : (xf(i, t) < bs_.lo(i) - w_tol || xf(i, t) > bs_.hi(i) + w_tol)) {
            kkt = false;
            break;
          }
        }
      if (kkt) {
        x = xf;
        converged = true;
        return it;
      }
      // Armijo along the projection arc; the step is a descent direction (see above) even where
      // the projection cuts it, so halving ends.
      double alpha = 1;
      for (int k = 0; k < 40; ++k, alpha *= 0.5) {
        xa = x + alpha * (xf - x);
        clamp(xa);
        gradient(xa, ga);
        const double fa = objective(xa, ga);
        if (fa <= f + 1e-4 * grad.cwiseProduct(xa - x).sum()) break;
      }
      x.swap(xa);
      grad.swap(ga);
      f = objective(x, grad);
    }
    return it;
  }

  double coupling(Eigen::Index t) const { return t_ == 1 ? 0.0 : (t == 0 || t == t_ - 1) ? 1 : 2; }
  double bound(const State& state, int i, Eigen::Index t) const {
    return state(i, t) < 0 ? bs_.lo(i) : state(i, t) > 0 ? bs_.hi(i) : 0.0;
  }

  // gradient() for an x that is mostly zero (a face's bound part with bounds at 0): only the
  // nonzero entries' columns of H are added, instead of the dense Kf x Kf x T product.
  void sparse_gradient(const Eigen::MatrixXd& x, Eigen::MatrixXd& out) {
    out = -g_;
    for (Eigen::Index t = 0; t < t_; ++t) {
      nz_.clear();
      for (int i = 0; i < kf_; ++i)
        if (x(i, t) != 0) nz_.push_back(i);
      if (nz_.empty()) continue;
      const double c = s_ * coupling(t);
      for (int i : nz_) {
        const double b = x(i, t);
        out.col(t) += b * bs_.op[0].H.col(i);
        out(i, t) += c * b;
        if (t > 0) out(i, t - 1) -= s_ * b;
        if (t + 1 < t_) out(i, t + 1) -= s_ * b;
      }
      for (int m : fr_.of(t))
        for (int k = 0; k < 3; ++k) {
          const auto u = bs_.op[0].Dt.col(3 * m + k);
          double ux = 0;
          for (int i : nz_) ux += u(i) * x(i, t);
          out.col(t) -= ux * u;
        }
    }
  }

  // out = Htilde x - g (half the objective's gradient), all frames.
  void gradient(const Eigen::MatrixXd& x, Eigen::MatrixXd& out) const {
    out.noalias() = bs_.op[0].H * x;
    out -= g_;
    for (Eigen::Index t = 0; t < t_; ++t) {
      out.col(t) += s_ * coupling(t) * x.col(t);
      if (t > 0) out.col(t) -= s_ * x.col(t - 1);
      if (t + 1 < t_) out.col(t) -= s_ * x.col(t + 1);
      for (int m : fr_.of(t))
        for (int c = 0; c < 3; ++c) {
          const auto u = bs_.op[0].Dt.col(3 * m + c);
          out.col(t) -= u.dot(x.col(t)) * u;
        }
    }
  }

  // x: the minimiser on the face of `state` (active entries at their bounds). False if a block is
  // not positive definite (cannot happen for an SPD clip Hessian).
  bool face_solve(const State& state, Eigen::MatrixXd& x) {
    const Eigen::MatrixXd& H = bs_.op[0].H;
    const Eigen::MatrixXd& Dt = bs_.op[0].Dt;
    // x := the bound part; rhs = -(gradient at the bound part), restricted to F_t below.
    for (Eigen::Index t = 0; t < t_; ++t)
      for (int i = 0; i < kf_; ++i) x(i, t) = bound(state, i, t);
    sparse_gradient(x, rhs_);
    // Frames before the first one whose state changed since the last solve, less one (its
    // right-hand side sees the neighbour's bounds), keep their forward elimination: it depends
    // on earlier frames only. Late active-set iterations move a few bounds.
    Eigen::Index t0 = 0;
    if (have_prev_) {
      t0 = t_;
      for (Eigen::Index t = 0; t < t_; ++t)
        if (state.col(t) != prev_state_.col(t)) {
          t0 = std::max<Eigen::Index>(0, t - 1);
          break;
        }
    }
    have_prev_ = false;
    free_off_.resize(t_ + 1);
    l_off_.resize(t_ + 1);
    free_off_[0] = 0;
    l_off_[0] = 0;
    free_.resize(free_off_[t0]);
    for (Eigen::Index t = t0; t < t_; ++t) {
      for (int i = 0; i < kf_; ++i)
        if (!state(i, t)) free_.push_back(i);
      free_off_[t + 1] = static_cast<int>(free_.size());
      const int64_t f = free_off_[t + 1] - free_off_[t];
      l_off_[t + 1] = l_off_[t] + f * f;
    }
    l_.resize(static_cast<size_t>(l_off_[t_]));
    u_.resize(free_.size());
    y_.resize(kf_);
    sweep_col_.resize(2 * static_cast<size_t>(kf_));
    std::vector<int> cp, cc;  // positions of the targets free in t-1 and t, in F_{t-1} and F_t
    for (Eigen::Index t = t0; t < t_; ++t) {
      const int* ft = free_.data() + free_off_[t];
      const int f = free_off_[t + 1] - free_off_[t];
      if (f == 0) continue;
      // N_t = -S_t^-1 (lower triangle) and v_t = S_t^-1 y_t, where S_t is the Schur complement of
      // frame t's block and y_t its eliminated right-hand side.
      Eigen::Map<Eigen::MatrixXd> S(l_.data() + l_off_[t], f, f);
      Eigen::Map<Eigen::VectorXd> y(y_.data(), f);
      const double diag = s_ * coupling(t);
      for (int j = 0; j < f; ++j) {
        for (int l = j; l < f; ++l) S(l, j) = H(ft[l], ft[j]);
        S(j, j) += diag;
        y(j) = -rhs_(ft[j], t);
      }
      const auto miss = fr_.of(t);
      if (!miss.empty()) {
        uf_.resize(3 * static_cast<Eigen::Index>(miss.size()), f);
        for (size_t m = 0; m < miss.size(); ++m)
          for (int c = 0; c < 3; ++c)
            for (int j = 0; j < f; ++j) uf_(3 * m + c, j) = Dt(ft[j], 3 * miss[m] + c);
        S.selfadjointView<Eigen::Lower>().rankUpdate(uf_.transpose(), -1.0);
      }
      const int fp = t > 0 ? free_off_[t] - free_off_[t - 1] : 0;
      if (fp > 0) {
        const int* fq = free_.data() + free_off_[t - 1];
        cp.clear();
        cc.clear();
        for (int a = 0, b = 0; a < fp && b < f;) {
          if (fq[a] == ft[b])
            cp.push_back(a++), cc.push_back(b++);
          else if (fq[a] < ft[b])
            ++a;
          else
            ++b;
        }
        // S_t = A_t - s^2 P' S_{t-1}^-1 P and y_t = d_t + s P' v_{t-1} (P: the common targets).
        Eigen::Map<const Eigen::MatrixXd> Np(l_.data() + l_off_[t - 1], fp, fp);
        const double* vp = u_.data() + free_off_[t - 1];
        const double s2 = s_ * s_;
        const int nc = static_cast<int>(cp.size());
        for (int c = 0; c < nc; ++c) {
          const double* np = Np.data() + static_cast<size_t>(cp[c]) * fp;
          double* sc = &S(0, cc[c]);
          for (int e = c; e < nc; ++e) sc[cc[e]] += s2 * np[cp[e]];
          y(cc[c]) += s_ * vp[cp[c]];
        }
      }
      if (!spd_sweep(S.data(), f, sweep_col_.data())) return false;
      Eigen::Map<Eigen::VectorXd>(u_.data() + free_off_[t], f).noalias() =
          -(S.selfadjointView<Eigen::Lower>() * y);
    }
    // Back substitution: x_t = S_t^-1 (y_t + s P x_{t+1}) = v_t - s N_t P x_{t+1}.
    for (Eigen::Index t = t_ - 1; t >= 0; --t) {
      const int* ft = free_.data() + free_off_[t];
      const int f = free_off_[t + 1] - free_off_[t];
      if (f == 0) continue;
      Eigen::Map<const Eigen::MatrixXd> N(l_.data() + l_off_[t], f, f);
      Eigen::Map<const Eigen::VectorXd> v(u_.data() + free_off_[t], f);
      Eigen::Map<Eigen::VectorXd> xt(y_.data(), f);
      xt = v;
      if (t + 1 < t_) {
        Eigen::Map<Eigen::VectorXd> e(sweep_col_.data(), f);
        for (int j = 0; j < f; ++j) e(j) = state(ft[j], t + 1) ? 0.0 : x(ft[j], t + 1);
        xt.noalias() -= s_ * (N.selfadjointView<Eigen::Lower>() * e);
      }
      for (int j = 0; j < f; ++j) x(ft[j], t) = xt(j);
    }
    prev_state_ = state;
    have_prev_ = true;
    return true;
  }

  const BlendshapeSolver& bs_;
  const Frames& fr_;
  int kf_ = 0;
  Eigen::Index t_ = 0;
  double s_ = 0;
  Eigen::MatrixXd g_, rhs_, uf_;
  std::vector<int> free_, free_off_;
  std::vector<int64_t> l_off_;
  std::vector<double> l_, u_, y_, sweep_col_;
  std::vector<int> nz_;
  State prev_state_;  // of the last successful face solve, whose elimination l_, u_ hold
  bool have_prev_ = false;
};

// Projected block Gauss-Seidel over frames (exact per-frame minimisation), in symmetric sweeps
// (forward, then backward): monotone and globally convergent, but slow for weakly determined
// modes. One sweep from the per-frame solutions is BandedClip's start; up to 2000 are the last
// resort should the clip active-set loop fail to settle (rep.converged set if they do).
void gauss_seidel(const BlendshapeSolver& bs, const Frames& fr, Eigen::MatrixXd& w,
                  Eigen::Matrix<int8_t, Eigen::Dynamic, Eigen::Dynamic>& state, int max_sweeps,
                  BlendshapeSolveReport& rep) {
  const int kf = bs.solved_count();
  const Eigen::Index frames = fr.y.cols();
  Eigen::MatrixXd g = bs.op[0].Dt * fr.y;
  g.colwise() -= bs.h;
  BoundedLsqWorkspace ws(kf, 3 * bs.markers);
  Eigen::VectorXd rhs(kf), w0(kf), wn(kf);
  for (int sweep = 0; sweep < max_sweeps; ++sweep) {
    double change = 0;
    for (int dir = 0; dir < 2; ++dir)
      for (Eigen::Index k = 0; k < frames; ++k) {
        const Eigen::Index t = dir ? frames - 1 - k : k;
        const int c = frames == 1 ? 0 : (t == 0 || t == frames - 1) ? 1 : 2;
        rhs = g.col(t);
        if (t > 0) rhs += bs.s * w.col(t - 1);
        if (t + 1 < frames) rhs += bs.s * w.col(t + 1);
        w0.noalias() = bs.op[c].P * rhs;
        bounded_lsq_frame(bs.op[c], fr.of(t), bs.lo.data(), bs.hi.data(), w0.data(), wn.data(),
                          &state(0, t), ws);
        change = std::max(change, (wn - w.col(t)).cwiseAbs().maxCoeff());
        w.col(t) = wn;
      }
    ++rep.inner_iterations;
    if (change < 1e-12) {
      rep.converged = true;
      return;
    }
  }
}

}  // namespace

Expected<BlendshapeSolver> blendshape_precomputation(const Eigen::MatrixXd& D,
                                                     const Eigen::VectorXd& y0,
                                                     const BlendshapeSolverSettings& settings) {
  if (D.rows() == 0 || D.rows() % 3)
    return InvalidInput("D: expected 3N rows (x, y, z per correspondence point), found " +
                        str(D.rows()));
  if (D.cols() == 0) return InvalidInput("D: expected K >= 1 target columns, found 0");
  const int n = static_cast<int>(D.rows() / 3), k = static_cast<int>(D.cols());
  if (y0.size() != D.rows())
    return InvalidInput("y0: expected 3N = " + str(D.rows()) + " rows as in D, found " +
                        str(y0.size()));
  for (Eigen::Index j = 0; j < D.cols(); ++j)
    for (Eigen::Index i = 0; i < D.rows(); ++i)
      if (!std::isfinite(D(i, j)))
        return InvalidInput("D: entry (" + str(i) + ", " + str(j) + ") is not finite");
  if (!y0.allFinite()) return InvalidInput("y0: expected finite coordinates (mm)");
  const BlendshapeSolverSettings& st = settings;
  for (auto [name, v] : {std::pair{"l2", st.l2}, {"l1", st.l1}, {"smoothing", st.smoothing}})
    if (!std::isfinite(v) || v < 0)
      return InvalidInput(std::string(name) + ": expected a finite value >= 0, found " + num(v));
  if (!std::isfinite(st.tolerance) || st.tolerance <= 0)
    return InvalidInput("tolerance: expected a finite value > 0, found " + num(st.tolerance));
  if (st.max_iterations < 1)
    return InvalidInput("max_iterations: expected >= 1, found " + str(st.max_iterations));
  if (st.primal_dual_iterations < 0)
    return InvalidInput("primal_dual_iterations: expected >= 0, found " +
                        str(st.primal_dual_iterations));
  for (auto [name, vec] : {std::pair{"lower_bounds", &st.lower_bounds},
                           {"upper_bounds", &st.upper_bounds},
                           {"fixed", &st.fixed}})
    if (vec->size() != 0 && vec->size() != k)
      return InvalidInput(std::string(name) + ": expected K = " + str(k) +
                          " entries or none, found " + str(vec->size()));

  BlendshapeSolver bs;
  bs.settings = settings;
  bs.markers = n;
  bs.targets = k;
  bs.D = D;
  bs.y0 = y0;
  Eigen::VectorXd lo(k), hi(k);
  for (int j = 0; j < k; ++j) {
    lo(j) = st.lower_bounds.size() ? st.lower_bounds(j) : st.lower;
    hi(j) = st.upper_bounds.size() ? st.upper_bounds(j) : st.upper;
    if (std::isnan(lo(j)) || std::isnan(hi(j)) || lo(j) > hi(j) || lo(j) == INFINITY ||
        hi(j) == -INFINITY)
      return InvalidInput("bounds: target " + str(j) + ": expected lower <= upper, found [" +
                          num(lo(j)) + ", " + num(hi(j)) + "]");
  }
  std::vector<char> wanted(k, st.targets.empty() ? 1 : 0);
  for (int j : st.targets) {
    if (j < 0 || j >= k)
      return InvalidInput("targets: expected indices in [0, " + str(k) + "), found " + str(j));
    if (wanted[j]) return InvalidInput("targets: index " + str(j) + " is listed twice");
    wanted[j] = 1;
  }
  bs.fixed_value = Eigen::VectorXd::Zero(k);
  for (int j = 0; j < k; ++j) {
    const double f = st.fixed.size() ? st.fixed(j) : NAN;
    if (std::isinf(f))
      return InvalidInput("fixed: target " + str(j) + ": expected a finite value or NaN, found " +
                          num(f));
    if (std::isfinite(f))
      bs.fixed_value(j) = f;
    else if (wanted[j] && lo(j) == hi(j))
      bs.fixed_value(j) = lo(j);
    else if (wanted[j])
      bs.solved.push_back(j);
  }
  const int kf = bs.solved_count();
  bs.tau = D.squaredNorm() / k;
  if (!(bs.tau > 0)) return InvalidInput("D: every delta is zero (expected target motion)");
  bs.l2 = st.l2 * bs.tau;
  bs.l1 = st.l1 * bs.tau;
  bs.s = st.smoothing * bs.tau;
  bs.lo.resize(kf);
  bs.hi.resize(kf);
  Eigen::MatrixXd df(3 * n, kf);
  double range = 1.0;
  for (int j = 0; j < kf; ++j) {
    df.col(j) = D.col(bs.solved[j]);
    bs.lo(j) = lo(bs.solved[j]);
    bs.hi(j) = hi(bs.solved[j]);
    if (std::isfinite(bs.hi(j) - bs.lo(j))) range = std::max(range, bs.hi(j) - bs.lo(j));
  }
  bs.offset = y0 + D * bs.fixed_value;
  if (kf == 0) return bs;

  bs.h = df.transpose() * bs.offset;
  bs.h.array() += 0.5 * bs.l1;
  Eigen::MatrixXd h0 = df.transpose() * df;
  h0.diagonal().array() += bs.l2;
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(h0);
  if (eig.info() != Eigen::Success) return Internal("D: eigendecomposition of D'D failed");
  bs.lambda = eig.eigenvalues();
  bs.V = eig.eigenvectors();
  const double lmax = bs.lambda.maxCoeff(), lmin = bs.lambda.minCoeff();
  if (!(lmin > 1e-12 * lmax))
    return InvalidInput("D: the deltas of the " + str(kf) +
                        " solved targets are linearly dependent (smallest eigenvalue of D'D + l2 "
                        "is " +
                        num(lmin / lmax) +
                        " of the largest; expected > 1e-12): set l2 > 0 or drop targets");
  bs.Vt = bs.V.transpose();
  for (int c = 0; c < (bs.s > 0 ? 3 : 1); ++c) {
    const Eigen::VectorXd inv = (bs.lambda.array() + c * bs.s).inverse();
    Eigen::MatrixXd p = bs.V * inv.asDiagonal() * bs.Vt;
    p = 0.5 * (p + p.transpose()).eval();
    Eigen::MatrixXd hc = h0;
    hc.diagonal().array() += c * bs.s;
    bs.op[c] = BoundedLsqOperator::make(df, hc, p, range);
  }
  bs.ph = bs.op[0].P * bs.h;
  bs.DVt = (df * bs.V).transpose();
  bs.vh = bs.Vt * bs.h;
  return bs;
}

namespace {

// Frames [first, first + n) of the clip (the solved targets only, Kf x n into w); iterations
// and convergence are accumulated into rep.
Status solve_range(const BlendshapeSolver& bs, const Eigen::MatrixXd& targets, Eigen::Index first,
                   Eigen::Index n, Eigen::MatrixXd& w, BlendshapeSolveReport& rep) {
  Frames fr;
  fr.first = first;
  RIGCAST_RETURN_IF_ERROR(prepare_frames(bs, targets, first, n, fr));
  Eigen::Matrix<int8_t, Eigen::Dynamic, Eigen::Dynamic> state;
  int iterations = 0;
  const bool coupled = bs.s > 0 && n > 1;
  // Well-conditioned H0: the eigenbasis-preconditioned CG is cheapest. Ill-conditioned (or
  // should CG fail to settle): the exact banded face solves. Gauss-Seidel is the last resort.
  const bool banded_first = bs.lambda.maxCoeff() > kBandedConditioning * bs.lambda.minCoeff();
  if (coupled && !banded_first) {
    // ClipSolver makes its own start (warm_start); only the frames' determinacy is checked.
    if (bs.l2 == 0) {
      BoundedLsqWorkspace ws(bs.solved_count(), 3 * bs.markers);
      for (Eigen::Index t = 0; t < n; ++t)
        if (!fr.of(t).empty() && !bounded_lsq_frame_determined(bs.op[0], fr.of(t), ws))
          return singular_frame(bs, fr.first + t, fr.of(t).size());
    }
  } else {
    RIGCAST_RETURN_IF_ERROR(solve_frames(bs, fr, w, state, iterations));
    if (coupled) {
      // One smoothing sweep brings the per-frame active sets closer to the clip's: on the
      // Rocketbox batch BandedClip then needs fewer face solves (1.15x faster in all).
      BlendshapeSolveReport r;
      gauss_seidel(bs, fr, w, state, 1, r);
    }
  }
  if (coupled) {
    iterations = 0;
    bool converged = false;
    for (int pass = 0; pass < 2; ++pass) {
      if (banded_first == (pass == 0)) {
        BandedClip banded(bs, fr);
        iterations += banded.solve(w, state, converged);
        rep.monotone_iterations += banded.monotone_iterations;
      } else {
        BlendshapeSolveReport r;
        ClipSolver clip(bs, fr);
        if (pass == 0) clip.warm_start(w, state);
        iterations += clip.solve(w, state, r);
        converged = r.converged;
        rep.inner_iterations += r.inner_iterations;
      }
      if (converged) break;
    }
    if (!converged) {
      BlendshapeSolveReport r;
      r.converged = false;
      gauss_seidel(bs, fr, w, state, 2000, r);
      converged = r.converged;
    }
    rep.converged = rep.converged && converged;
  }
  rep.iterations = std::max(rep.iterations, iterations);
  return Status::Ok();
}

}  // namespace

int blendshape_window_overlap(const BlendshapeSolver& bs) {
  if (!(bs.s > 0) || bs.solved_count() == 0) return 0;
  // The clip Hessian's slowest mode (lambda_min) has the Green's function r^|t - t'| with
  // s r^2 - (lambda + 2 s) r + s = 0: frames that far apart move each other by r^overlap.
  const double lambda = std::max(bs.lambda.minCoeff(), 0.0), s = bs.s;
  const double b = lambda + 2 * s;
  const double r = (b - std::sqrt(std::max(b * b - 4 * s * s, 0.0))) / (2 * s);
  if (!(r < 1)) return kMaxOverlap;
  const double frames = std::log(1e-12) / std::log(r);
  return static_cast<int>(std::clamp(std::ceil(2 * frames), 32.0, double(kMaxOverlap)));
}

Status blendshape_solve(const BlendshapeSolver& bs, const Eigen::MatrixXd& targets,
                        Eigen::MatrixXd& weights, BlendshapeSolveReport* report) {
  const auto t0 = std::chrono::steady_clock::now();
  BlendshapeSolveReport rep;
  const int n = bs.markers;
  if (targets.rows() != 3 * n)
    return InvalidInput("targets: expected 3N rows = " + str(3 * n) + " (N = " + str(n) +
                        " markers, as in D), found " + str(targets.rows()));
  const Eigen::Index frames = targets.cols();
  const int kf = bs.solved_count();
  weights.resize(bs.targets, frames);
  weights.colwise() = bs.fixed_value;
  if (kf && frames) {
    // Long clips go in windows, so memory and time stay linear in frames: each window's core
    // is solved with `overlap` frames of context on each side, far enough that the cut changes
    // the core by less than 1e-12 of the signal (see blendshape_window_overlap).
    const Eigen::Index overlap = blendshape_window_overlap(bs);
    const Eigen::Index core = bs.settings.window > 0
                                  ? bs.settings.window
                                  : std::max<Eigen::Index>(kWindowFrames, 8 * overlap);
    Eigen::MatrixXd w;
    for (Eigen::Index c = 0; c < frames;) {
      Eigen::Index e = std::min(frames, c + core);
      if (frames - e < core / 4) e = frames;  // no sliver of a last window
      const Eigen::Index a = std::max<Eigen::Index>(0, c - overlap);
      const Eigen::Index b = std::min(frames, e + overlap);
      RIGCAST_RETURN_IF_ERROR(solve_range(bs, targets, a, b - a, w, rep));
      if (kf == bs.targets)  // every target solved (solved[j] = j)
        weights.middleCols(c, e - c) = w.middleCols(c - a, e - c);
      else
        for (Eigen::Index t = c; t < e; ++t)  // column by column: both are column-major
          for (int j = 0; j < kf; ++j) weights(bs.solved[j], t) = w(j, t - a);
      ++rep.windows;
      c = e;
    }
  }
  rep.solve_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  if (!report) return Status::Ok();

  // Diagnostics (outside the timed solve).
  double sum = 0;
  int64_t count = 0;
  Eigen::MatrixXd fit;
  for (Eigen::Index c = 0; c < frames; c += kWindowFrames) {  // D w in blocks: no 3N x T copy
    const Eigen::Index len = std::min<Eigen::Index>(kWindowFrames, frames - c);
    fit.noalias() = bs.D * weights.middleCols(c, len);
    for (Eigen::Index t = 0; t < len; ++t)
      for (int m = 0; m < bs.markers; ++m) {
        const Eigen::Vector3d y = targets.block<3, 1>(3 * m, c + t);
        if (y.hasNaN()) {
          ++rep.missing_markers;
          continue;
        }
        const double e = (fit.block<3, 1>(3 * m, t) - (y - bs.y0.segment<3>(3 * m))).norm();
        sum += e * e;
        ++count;
        rep.max_error_mm = std::max(rep.max_error_mm, e);
      }
  }
  rep.fit_rmse_mm = count ? std::sqrt(sum / static_cast<double>(count)) : 0.0;
  if (frames >= 3)
    rep.jitter = (weights.rightCols(frames - 2) - 2 * weights.middleCols(1, frames - 2) +
                  weights.leftCols(frames - 2))
                     .cwiseAbs()
                     .mean();
  for (Eigen::Index t = 0; t < frames; ++t)
    for (int j = 0; j < kf; ++j) {
      const double v = weights(bs.solved[j], t);
      rep.active_bounds += v == bs.lo(j) || v == bs.hi(j);
    }
  *report = rep;
  return Status::Ok();
}

}  // namespace rigcast
