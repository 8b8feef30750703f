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

#include "rigcast/retarget/solve/banded_clip.h"
#include "rigcast/retarget/solve/clip_frames.h"
#include "rigcast/retarget/solve/clip_solver.h"

namespace rigcast {
namespace {

using namespace blendshape_detail;

// Frames per window core of a long clip (see blendshape_solve) and the most context frames.
constexpr Eigen::Index kWindowFrames = 4096;
constexpr int kMaxOverlap = 20000;

// Above this condition number of Df'Df + l2 the clip is solved by BandedClip first (see there).
constexpr double kBandedConditioning = 1e3;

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
      // One smoothing sweep brings the per-frame active sets closer to the clip's, so BandedClip
      // needs fewer face solves.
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
