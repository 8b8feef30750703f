// BandedClip: the coupled clip solve (s > 0) with exact banded face solves, for ill-conditioned
// rigs (spd_sweep.h). Internal to blendshape_solve.cpp, which includes it once: the class is
// defined here whole so its members inline there.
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
#include "rigcast/retarget/solve/spd_sweep.h"

namespace rigcast::blendshape_detail {

// The coupled clip (s > 0), primary method: a primal-dual active-set iteration over the whole clip
// in which every face problem (active weights held at their bounds) is solved exactly. In the free
// weights the clip Hessian is block tridiagonal in time: frame t's block is the masked, bounded
// Df'Df + l2 + c_t s restricted to its free set F_t, and the coupling of frames t and t+1 is -s
// on the targets free in both. One block elimination over time (block Thomas, on explicit
// inverses of the pivot blocks, see face_solve) solves it in O(sum_t |F_t|^3), independent of the
// conditioning of D'D + l2, which is what defeats iterative methods on real rigs (many nearly
// collinear targets, small l2, many active bounds: there the eigenbasis preconditioner of
// ClipSolver stops matching, the outer loop hits its cap and Gauss-Seidel needs thousands of
// sweeps). Costs: |F_t|^3 / 2 multiply-adds per frame and per outer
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

}  // namespace rigcast::blendshape_detail
