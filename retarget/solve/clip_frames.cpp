#include "rigcast/retarget/solve/clip_frames.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <new>

#include "rigcast/retarget/solve/bounded_lsq.h"

namespace rigcast::blendshape_detail {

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

}  // namespace rigcast::blendshape_detail
