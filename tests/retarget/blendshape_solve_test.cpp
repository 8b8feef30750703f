// Blendshape solve: identity on rig-generated motion, masks, bounds, fixed targets, smoothing
// (jitter, time symmetry), and checks against independent implementations (normal equations,
// a dense solve of the whole clip, KKT conditions).
#include "rigcast/retarget/solve/blendshape_solve.h"

#include <gtest/gtest.h>

#include <Eigen/Cholesky>
#include <cmath>
#include <random>
#include <string>
#include <vector>

namespace rigcast {
namespace {

struct Rig {
  Eigen::MatrixXd D;   // 3N x K, mm
  Eigen::VectorXd y0;  // 3N, mm
};

Rig random_rig(int markers, int targets, unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> n(0, 1);
  Rig r;
  r.D.resize(3 * markers, targets);
  for (Eigen::Index i = 0; i < r.D.size(); ++i) r.D.data()[i] = 3.0 * n(rng);  // ~5 mm deltas
  r.y0.resize(3 * markers);
  for (Eigen::Index i = 0; i < r.y0.size(); ++i) r.y0(i) = 50.0 * n(rng);
  return r;
}

// Smooth weights in [lo, hi] (about a quarter of them clamped at a bound), K x T.
Eigen::MatrixXd smooth_weights(int targets, int frames, unsigned seed, double lo = -0.25,
                               double hi = 1.25, bool clamp = true) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(0, 1);
  Eigen::MatrixXd w(targets, frames);
  for (int k = 0; k < targets; ++k) {
    const double f1 = 0.02 + 0.1 * u(rng), f2 = 0.05 + 0.2 * u(rng);
    const double p1 = 6.3 * u(rng), p2 = 6.3 * u(rng);
    for (int t = 0; t < frames; ++t) {
      const double v =
          lo + (hi - lo) * (0.5 + 0.35 * std::sin(f1 * t + p1) + 0.15 * std::sin(f2 * t + p2));
      w(k, t) = clamp ? std::clamp(v, 0.0, 1.0) : v;
    }
  }
  return w;
}

Eigen::MatrixXd motion(const Rig& r, const Eigen::MatrixXd& w) {
  return (r.D * w).colwise() + r.y0;  // 3N x T, character space
}

void add_noise(Eigen::MatrixXd& y, double sigma_mm, unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> n(0, sigma_mm);
  for (Eigen::Index i = 0; i < y.size(); ++i) y.data()[i] += n(rng);
}

// Removes `count` random markers from every `every`-th frame.
void drop_markers(Eigen::MatrixXd& y, int count, int every, unsigned seed) {
  std::mt19937 rng(seed);
  const int n = static_cast<int>(y.rows() / 3);
  for (Eigen::Index t = 0; t < y.cols(); t += every) {
    std::vector<int> idx(n);
    for (int i = 0; i < n; ++i) idx[i] = i;
    std::shuffle(idx.begin(), idx.end(), rng);
    for (int j = 0; j < count; ++j) y.block(3 * idx[j], t, 3, 1).setConstant(NAN);
  }
}

BlendshapeSolver precompute(const Rig& r, const BlendshapeSolverSettings& s) {
  auto bs = blendshape_precomputation(r.D, r.y0, s);
  EXPECT_TRUE(bs.ok()) << bs.status().message();
  return bs.ok() ? std::move(bs).value() : BlendshapeSolver{};
}

Eigen::MatrixXd solve(const BlendshapeSolver& bs, const Eigen::MatrixXd& y,
                      BlendshapeSolveReport* rep = nullptr) {
  Eigen::MatrixXd w;
  Status st = blendshape_solve(bs, y, w, rep);
  EXPECT_TRUE(st.ok()) << st.message();
  return w;
}

// Gradient of the clip objective (in mm^2), written out from its definition for the checks.
Eigen::MatrixXd objective_gradient(const Rig& r, const Eigen::MatrixXd& y, const Eigen::MatrixXd& w,
                                   double l2, double l1, double s) {
  const Eigen::Index frames = y.cols();
  Eigen::MatrixXd g(w.rows(), frames);
  for (Eigen::Index t = 0; t < frames; ++t) {
    Eigen::VectorXd res = r.D * w.col(t) - (y.col(t) - r.y0);
    for (Eigen::Index i = 0; i < res.size(); ++i)
      if (std::isnan(y(i - i % 3, t)) || std::isnan(y(i - i % 3 + 1, t)) ||
          std::isnan(y(i - i % 3 + 2, t)))
        res(i) = 0;  // missing marker: its rows drop out
    g.col(t) = 2 * r.D.transpose() * res + 2 * l2 * w.col(t);
    g.col(t).array() += l1;
    if (t > 0) g.col(t) += 2 * s * (w.col(t) - w.col(t - 1));
    if (t + 1 < frames) g.col(t) += 2 * s * (w.col(t) - w.col(t + 1));
  }
  return g;
}

// KKT for lo <= w <= hi: gradient ~0 at free weights, >= 0 at lower bounds, <= 0 at upper.
// Returns the worst violation divided by tau (the gradient of a unit weight change is ~2 tau).
double kkt_violation(const Eigen::MatrixXd& g, const Eigen::MatrixXd& w, double lo, double hi,
                     double tau, int* at_bounds = nullptr) {
  double worst = 0;
  int bounds = 0;
  for (Eigen::Index t = 0; t < w.cols(); ++t)
    for (Eigen::Index k = 0; k < w.rows(); ++k) {
      const double v = w(k, t), gr = g(k, t) / tau;
      if (v == lo)
        worst = std::max(worst, -gr), ++bounds;
      else if (v == hi)
        worst = std::max(worst, gr), ++bounds;
      else
        worst = std::max(worst, std::abs(gr));
    }
  if (at_bounds) *at_bounds = bounds;
  return worst;
}

double tau_of(const Rig& r) { return r.D.squaredNorm() / static_cast<double>(r.D.cols()); }

TEST(BlendshapeSolve, IdentityRecoversTheRigsOwnWeights) {
  const Rig rig = random_rig(33, 52, 1);
  const Eigen::MatrixXd truth = smooth_weights(52, 300, 2);
  ASSERT_GT((truth.array() == 0).count() + (truth.array() == 1).count(), 1000);  // at bounds
  BlendshapeSolver bs = precompute(rig, {});
  BlendshapeSolveReport rep;
  const Eigen::MatrixXd w = solve(bs, motion(rig, truth), &rep);
  const double err = (w - truth).cwiseAbs().maxCoeff();
  std::cout << "identity: max weight error " << err << ", fit RMSE " << rep.fit_rmse_mm << " mm, "
            << rep.active_bounds << " weights at a bound\n";
  EXPECT_LT(err, 1e-3);
  EXPECT_LT(rep.fit_rmse_mm, 1e-9);
  EXPECT_EQ(rep.missing_markers, 0);
}

TEST(BlendshapeSolve, IdentityHoldsWithTwentyPercentOfTheMarkersMissing) {
  const Rig rig = random_rig(33, 52, 3);
  const Eigen::MatrixXd truth = smooth_weights(52, 300, 4);
  Eigen::MatrixXd y = motion(rig, truth);
  drop_markers(y, 7, 3, 5);  // 7 of 33 (21 %) missing in every third frame
  // s = 0: the brief's identity. Light smoothing (the clip solver, masks included) stays within
  // 0.02 too; stronger smoothing biases the clamped corners of the truth, as it should.
  for (double s : {0.0, 0.01}) {
    BlendshapeSolverSettings st;
    st.smoothing = s;
    BlendshapeSolver bs = precompute(rig, st);
    BlendshapeSolveReport rep;
    const Eigen::MatrixXd w = solve(bs, y, &rep);
    const double err = (w - truth).cwiseAbs().maxCoeff();
    std::cout << "20% missing, s = " << s << ": max weight error " << err << "\n";
    EXPECT_EQ(rep.missing_markers, 7 * 100);
    EXPECT_LT(err, 0.02);
    if (s == 0) {
      EXPECT_LT(err, 1e-6);  // exact data: the masked per-frame solve is exact
    }
  }
}

TEST(BlendshapeSolve, BoundsAreRespectedExactly) {
  const Rig rig = random_rig(33, 52, 6);
  // Weights beyond [0, 1] and noise: many bounds become active.
  Eigen::MatrixXd y = motion(rig, smooth_weights(52, 200, 7, -0.6, 1.6, false));
  add_noise(y, 1.0, 8);
  drop_markers(y, 3, 2, 9);
  for (double s : {0.0, 1.0}) {
    BlendshapeSolverSettings st;
    st.smoothing = s;
    st.lower_bounds = Eigen::VectorXd::Zero(52);
    st.upper_bounds = Eigen::VectorXd::Ones(52);
    st.lower_bounds(3) = 0.2;
    st.upper_bounds(3) = 0.5;
    st.lower_bounds(9) = -1;
    BlendshapeSolver bs = precompute(rig, st);
    BlendshapeSolveReport rep;
    const Eigen::MatrixXd w = solve(bs, y, &rep);
    for (int k = 0; k < 52; ++k) {
      EXPECT_GE(w.row(k).minCoeff(), st.lower_bounds(k)) << k;
      EXPECT_LE(w.row(k).maxCoeff(), st.upper_bounds(k)) << k;
    }
    EXPECT_GT(rep.active_bounds, 2000);
    EXPECT_GT((w.row(3).array() == 0.2).count() + (w.row(3).array() == 0.5).count(), 0);
    EXPECT_LT(w.row(9).minCoeff(), 0.0);  // its own lower bound, not the default
    EXPECT_TRUE(rep.converged);
  }
}

TEST(BlendshapeSolve, FixedAndExcludedTargetsStayPut) {
  const Rig rig = random_rig(33, 52, 10);
  const Eigen::MatrixXd truth = smooth_weights(52, 100, 11);
  BlendshapeSolverSettings st;
  st.smoothing = 0.2;
  st.fixed = Eigen::VectorXd::Constant(52, NAN);
  st.fixed(5) = truth(5, 0);  // held at a given value
  st.fixed(6) = 0.75;
  st.lower_bounds = Eigen::VectorXd::Zero(52);
  st.upper_bounds = Eigen::VectorXd::Ones(52);
  st.lower_bounds(8) = st.upper_bounds(8) = 0.4;  // lower == upper: fixed too
  for (int k = 0; k < 52; ++k)
    if (k != 7) st.targets.push_back(k);  // 7 not solved: held at 0
  BlendshapeSolver bs = precompute(rig, st);
  EXPECT_EQ(bs.solved_count(), 48);
  const Eigen::MatrixXd w = solve(bs, motion(rig, truth));
  EXPECT_TRUE((w.row(5).array() == truth(5, 0)).all());
  EXPECT_TRUE((w.row(6).array() == 0.75).all());
  EXPECT_TRUE((w.row(7).array() == 0.0).all());
  EXPECT_TRUE((w.row(8).array() == 0.4).all());
}

TEST(BlendshapeSolve, UnconstrainedSolutionEqualsTheNormalEquations) {
  // Independent implementation: (D'D + l2 I) w = D'(y - y0) - l1 / 2 per frame, by LDLT.
  const Rig rig = random_rig(12, 9, 12);
  Eigen::MatrixXd y = motion(rig, smooth_weights(9, 40, 13, 0.3, 0.7, false));
  add_noise(y, 0.2, 14);
  BlendshapeSolverSettings st;
  st.l2 = 0.01;
  st.l1 = 0.002;
  st.lower = -INFINITY;
  st.upper = INFINITY;
  BlendshapeSolver bs = precompute(rig, st);
  const Eigen::MatrixXd w = solve(bs, y);
  const double tau = tau_of(rig);
  Eigen::MatrixXd h = rig.D.transpose() * rig.D;
  h.diagonal().array() += st.l2 * tau;
  Eigen::MatrixXd rhs = rig.D.transpose() * (y.colwise() - rig.y0);
  rhs.array() -= 0.5 * st.l1 * tau;
  const Eigen::MatrixXd ref = h.ldlt().solve(rhs);
  EXPECT_LT((w - ref).cwiseAbs().maxCoeff(), 1e-10);
  // Default bounds [0, 1] inactive for these weights: the same solution.
  BlendshapeSolverSettings bounded = st;
  bounded.lower = 0;
  bounded.upper = 1;
  ASSERT_GT(ref.minCoeff(), 0);
  ASSERT_LT(ref.maxCoeff(), 1);
  EXPECT_LT((solve(precompute(rig, bounded), y) - ref).cwiseAbs().maxCoeff(), 1e-10);
}

TEST(BlendshapeSolve, SmoothedUnconstrainedClipEqualsADenseSolve) {
  // Independent implementation: the whole clip's (K T) x (K T) normal equations, dense LLT.
  const Rig rig = random_rig(8, 6, 15);
  const int k = 6, frames = 30;
  Eigen::MatrixXd y = motion(rig, smooth_weights(k, frames, 16, 0.3, 0.7, false));
  add_noise(y, 1.0, 17);
  drop_markers(y, 2, 4, 18);
  BlendshapeSolverSettings st;
  st.smoothing = 2.0;
  st.l2 = 0.05;
  st.lower = -INFINITY;
  st.upper = INFINITY;
  BlendshapeSolver bs = precompute(rig, st);
  const Eigen::MatrixXd w = solve(bs, y);
  const double tau = tau_of(rig), s = st.smoothing * tau;
  Eigen::MatrixXd big = Eigen::MatrixXd::Zero(k * frames, k * frames);
  Eigen::VectorXd rhs(k * frames);
  for (int t = 0; t < frames; ++t) {
    Eigen::MatrixXd dm = rig.D;
    Eigen::VectorXd r = y.col(t) - rig.y0;
    for (int m = 0; m < 8; ++m)
      if (std::isnan(y(3 * m, t))) dm.middleRows(3 * m, 3).setZero(), r.segment(3 * m, 3).setZero();
    big.block(k * t, k * t, k, k) = dm.transpose() * dm;
    big.block(k * t, k * t, k, k).diagonal().array() += st.l2 * tau;
    rhs.segment(k * t, k) = dm.transpose() * r;
    if (t > 0) {
      big.block(k * t, k * t, k, k).diagonal().array() += s;
      big.block(k * (t - 1), k * (t - 1), k, k).diagonal().array() += s;
      big.block(k * t, k * (t - 1), k, k).diagonal().array() -= s;
      big.block(k * (t - 1), k * t, k, k).diagonal().array() -= s;
    }
  }
  const Eigen::VectorXd ref = big.llt().solve(rhs);
  const Eigen::MatrixXd refw = Eigen::Map<const Eigen::MatrixXd>(ref.data(), k, frames);
  EXPECT_LT((w - refw).cwiseAbs().maxCoeff(), 1e-8);
}

TEST(BlendshapeSolve, KktConditionsHoldWithBounds) {
  for (unsigned seed = 20; seed < 26; ++seed) {
    const int markers = 6 + static_cast<int>(seed % 3), k = 8;
    const Rig rig = random_rig(markers, k, seed);
    Eigen::MatrixXd y = motion(rig, smooth_weights(k, 60, seed + 100, -0.7, 1.7, false));
    add_noise(y, 1.5, seed + 200);
    drop_markers(y, 1, 3, seed + 300);
    for (double s : {0.0, 0.3, 3.0}) {
      BlendshapeSolverSettings st;
      st.l2 = 0.02;
      st.l1 = 0.01;
      st.smoothing = s;
      BlendshapeSolver bs = precompute(rig, st);
      BlendshapeSolveReport rep;
      const Eigen::MatrixXd w = solve(bs, y, &rep);
      const double tau = tau_of(rig);
      const Eigen::MatrixXd g = objective_gradient(rig, y, w, st.l2 * tau, st.l1 * tau, s * tau);
      int at_bounds = 0;
      const double v = kkt_violation(g, w, 0, 1, tau, &at_bounds);
      EXPECT_LT(v, 1e-6) << "seed " << seed << " s " << s;
      EXPECT_GT(at_bounds, 20) << "seed " << seed;  // the bounds matter here
      EXPECT_TRUE(rep.converged);
      if (s == 0) continue;
      // The fallback (projected block Gauss-Seidel over frames) when the clip's active-set loop
      // is cut short reaches the same optimum.
      st.max_iterations = 1;
      BlendshapeSolveReport fb;
      const Eigen::MatrixXd wf = solve(precompute(rig, st), y, &fb);
      EXPECT_TRUE(fb.converged);
      EXPECT_LT(kkt_violation(objective_gradient(rig, y, wf, st.l2 * tau, st.l1 * tau, s * tau), wf,
                              0, 1, tau),
                1e-6)
          << "fallback, seed " << seed << " s " << s;
      EXPECT_LT((wf - w).cwiseAbs().maxCoeff(), 1e-6) << "fallback, seed " << seed;
    }
  }
}

TEST(BlendshapeSolve, KktHoldsOnTheFullSizeRig) {
  const Rig rig = random_rig(33, 52, 30);
  Eigen::MatrixXd y = motion(rig, smooth_weights(52, 400, 31, -0.4, 1.4, false));
  add_noise(y, 0.5, 32);
  drop_markers(y, 2, 5, 33);
  for (double s : {0.0, 0.1, 1.0}) {
    BlendshapeSolverSettings st;
    st.smoothing = s;
    BlendshapeSolver bs = precompute(rig, st);
    BlendshapeSolveReport rep;
    const Eigen::MatrixXd w = solve(bs, y, &rep);
    const double tau = tau_of(rig);
    int at_bounds = 0;
    const double v =
        kkt_violation(objective_gradient(rig, y, w, 0, 0, s * tau), w, 0, 1, tau, &at_bounds);
    std::cout << "s = " << s << ": KKT violation " << v << ", " << at_bounds
              << " at bounds, iterations " << rep.iterations << " (inner " << rep.inner_iterations
              << ")\n";
    EXPECT_LT(v, 1e-6);
    EXPECT_TRUE(rep.converged);
  }
}

// A rig like real facial ones: 175 targets at 33 markers, most of them near-linear combinations
// of a few (plus small noise), so D'D + l2 has a condition number of ~1e5 and, with [0, 1]
// bounds, thousands of weights at a bound. Regression for a 125 s smoothed solve (s = 0: 0.2 s).
Rig collinear_rig(int markers, int targets, int basis, unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> n(0, 1);
  std::uniform_int_distribution<int> pick(0, basis - 1);
  Rig r = random_rig(markers, basis, seed + 1);
  Eigen::MatrixXd d(3 * markers, targets);
  d.leftCols(basis) = r.D;
  for (int k = basis; k < targets; ++k) {
    d.col(k).setZero();
    for (int j = 0; j < 3; ++j) d.col(k) += (0.5 + 0.5 * std::abs(n(rng))) * r.D.col(pick(rng));
    for (Eigen::Index i = 0; i < d.rows(); ++i) d(i, k) += 0.03 * n(rng);
  }
  r.D = d;
  return r;
}

TEST(BlendshapeSolve, KktHoldsOnAnIllConditionedRigWithManyTargets) {
  const int targets = 175,
            frames = 600;  // 1500 in the original report; 600 keeps the sanitized suite short
  const Rig rig = collinear_rig(33, targets, 20, 40);
  // Sparse activations, as in facial motion: about three quarters of the weights at 0.
  const Eigen::MatrixXd truth = smooth_weights(targets, frames, 41, -3.0, 1.0);
  Eigen::MatrixXd y = motion(rig, truth);
  add_noise(y, 0.5, 42);
  drop_markers(y, 2, 7, 43);
  const double tau = tau_of(rig);
  double seconds[2] = {0, 0};
  for (double s : {0.0, 0.1}) {
    BlendshapeSolverSettings st;
    st.l2 = 1e-3;
    st.smoothing = s;
    BlendshapeSolver bs = precompute(rig, st);
    BlendshapeSolveReport rep;
    const Eigen::MatrixXd w = solve(bs, y, &rep);
    int at_bounds = 0;
    const double v = kkt_violation(objective_gradient(rig, y, w, st.l2 * tau, 0, s * tau), w, 0, 1,
                                   tau, &at_bounds);
    seconds[s > 0] = rep.solve_seconds;
    std::cout << "K = 175, s = " << s << ": KKT violation " << v << ", " << at_bounds
              << " at bounds, condition " << bs.lambda.maxCoeff() / bs.lambda.minCoeff()
              << ", iterations " << rep.iterations << " (inner " << rep.inner_iterations
              << "), solve " << rep.solve_seconds << " s\n";
    EXPECT_LT(v, 1e-6);
    EXPECT_TRUE(rep.converged);
    EXPECT_GT(at_bounds, frames);  // bounds are active
  }
  std::cout << "K = 175: smoothed / independent solve time " << seconds[1] / seconds[0] << "\n";
}

// On nearly collinear targets the clip Hessian is no M-matrix and the primal-dual active-set
// step can cycle (seen on the bundled Rocketbox character: one weight moving in and out of its
// bound until the iteration cap, then a slower fallback). The solver then continues with a
// monotone projected Newton method. Here that method runs alone (primal_dual_iterations = 0)
// and after the primal-dual one: both must end at the KKT point, and at the same weights. (Whether
// the primal-dual step stalls on a given rig depends on rounding; the output says.)
TEST(BlendshapeSolve, MonotoneMethodReachesTheSameKktPoint) {
  const int targets = 60, frames = 300;
  for (unsigned seed : {4u, 24u, 30u}) {
    const Rig rig = collinear_rig(33, targets, 20, seed);
    Eigen::MatrixXd y = motion(rig, smooth_weights(targets, frames, seed + 1, -3.0, 1.0));
    add_noise(y, 0.5, seed + 2);
    const double tau = tau_of(rig);
    Eigen::MatrixXd w[2];
    for (int pd : {50, 0}) {
      BlendshapeSolverSettings st;
      st.l2 = 1e-3;
      st.smoothing = 0.05;
      st.primal_dual_iterations = pd;
      BlendshapeSolver bs = precompute(rig, st);
      BlendshapeSolveReport rep;
      w[pd == 0] = solve(bs, y, &rep);
      int at_bounds = 0;
      const double v =
          kkt_violation(objective_gradient(rig, y, w[pd == 0], st.l2 * tau, 0, st.smoothing * tau),
                        w[pd == 0], 0, 1, tau, &at_bounds);
      std::cout << "seed " << seed << ", primal_dual_iterations " << pd << ": KKT violation " << v
                << ", " << at_bounds << " at bounds, iterations " << rep.iterations << " (monotone "
                << rep.monotone_iterations << ")\n";
      EXPECT_LT(v, 1e-6);
      EXPECT_TRUE(rep.converged);
      EXPECT_LT(rep.iterations, 30);
      if (pd == 0) {
        EXPECT_EQ(rep.monotone_iterations, rep.iterations);
      }
    }
    EXPECT_LT((w[0] - w[1]).cwiseAbs().maxCoeff(), 1e-8);
  }
}

// Long clips are solved in overlapping windows; the result must be the whole-clip solution, on a
// well-conditioned rig (eigenbasis CG) and on an ill-conditioned one (banded solves), with bounds
// active and markers missing.
TEST(BlendshapeSolve, WindowedLongClipEqualsTheWholeClipSolve) {
  struct Case {
    const char* name;
    Rig rig;
    double l2, s;
  };
  const Case cases[] = {{"well-conditioned", random_rig(33, 52, 60), 0.0, 0.5},
                        {"ill-conditioned", collinear_rig(33, 60, 20, 61), 1e-3, 0.1}};
  for (const Case& c : cases) {
    SCOPED_TRACE(c.name);
    const int frames = 2400, k = static_cast<int>(c.rig.D.cols());
    Eigen::MatrixXd y = motion(c.rig, smooth_weights(k, frames, 62, -1.0, 1.25));
    add_noise(y, 0.3, 63);
    drop_markers(y, 3, 5, 64);
    BlendshapeSolverSettings st;
    st.l2 = c.l2;
    st.smoothing = c.s;
    st.window = 1 << 30;  // one window: the whole clip
    BlendshapeSolveReport whole_rep, win_rep;
    const Eigen::MatrixXd whole = solve(precompute(c.rig, st), y, &whole_rep);
    st.window = 400;
    const BlendshapeSolver bs = precompute(c.rig, st);
    const Eigen::MatrixXd windowed = solve(bs, y, &win_rep);
    EXPECT_EQ(whole_rep.windows, 1);
    EXPECT_GT(win_rep.windows, 3);
    const double diff = (whole - windowed).cwiseAbs().maxCoeff();
    std::cout << c.name << ": overlap " << blendshape_window_overlap(bs) << " frames, "
              << win_rep.windows << " windows, largest difference " << diff << "\n";
    EXPECT_LT(diff, 1e-8);
    EXPECT_NEAR(win_rep.fit_rmse_mm, whole_rep.fit_rmse_mm, 1e-9);
    EXPECT_EQ(win_rep.missing_markers, whole_rep.missing_markers);
  }
}

TEST(BlendshapeSolve, SmoothingReducesJitterAndIsSymmetricInTime) {
  const Rig rig = random_rig(33, 52, 40);
  const Eigen::MatrixXd truth = smooth_weights(52, 500, 41);
  Eigen::MatrixXd y = motion(rig, truth);
  add_noise(y, 1.0, 42);  // 1 mm marker noise on ~5 mm deltas
  drop_markers(y, 2, 7, 43);
  BlendshapeSolverSettings st;
  BlendshapeSolveReport raw, smooth;
  const Eigen::MatrixXd w0 = solve(precompute(rig, st), y, &raw);
  st.smoothing = 1.0;
  BlendshapeSolver bs = precompute(rig, st);
  const Eigen::MatrixXd w1 = solve(bs, y, &smooth);
  const double e0 = std::sqrt((w0 - truth).squaredNorm() / w0.size());
  const double e1 = std::sqrt((w1 - truth).squaredNorm() / w1.size());
  std::cout << "jitter " << raw.jitter << " -> " << smooth.jitter << ", RMS weight error " << e0
            << " -> " << e1 << "\n";
  EXPECT_LT(smooth.jitter, raw.jitter / 3);
  EXPECT_LT(e1, e0);  // and closer to the truth: no lag, no bias from smoothing at this level

  // No lag: the time-reversed clip gives the time-reversed weights.
  const Eigen::MatrixXd yr = y.rowwise().reverse();
  const Eigen::MatrixXd w1r = solve(bs, yr);
  EXPECT_LT((w1r.rowwise().reverse() - w1).cwiseAbs().maxCoeff(), 1e-6);
}

TEST(BlendshapeSolve, SettingsCarryAcrossCharacterScale) {
  const Rig rig = random_rig(33, 52, 50);
  Eigen::MatrixXd y = motion(rig, smooth_weights(52, 80, 51, -0.3, 1.3, false));
  add_noise(y, 0.5, 52);
  BlendshapeSolverSettings st;
  st.l2 = 0.01;
  st.l1 = 0.01;
  st.smoothing = 0.5;
  const Eigen::MatrixXd w = solve(precompute(rig, st), y);
  Rig big{10 * rig.D, 10 * rig.y0};
  const Eigen::MatrixXd wb = solve(precompute(big, st), 10 * y);
  EXPECT_LT((w - wb).cwiseAbs().maxCoeff(), 1e-8);
}

TEST(BlendshapeSolve, ErrorsNameTheFieldAndTheExpectation) {
  const Rig rig = random_rig(33, 52, 60);
  auto message = [](const Status& s) { return s.ok() ? std::string("ok") : s.message(); };
  auto pre = [&](const Eigen::MatrixXd& d, const Eigen::VectorXd& y0,
                 const BlendshapeSolverSettings& st) {
    return message(blendshape_precomputation(d, y0, st).status());
  };
  EXPECT_NE(pre(rig.D.topRows(98), rig.y0, {}).find("D: expected 3N rows"), std::string::npos);
  EXPECT_EQ(pre(rig.D, rig.y0.head(96), {}), "y0: expected 3N = 99 rows as in D, found 96");
  Eigen::MatrixXd bad = rig.D;
  bad(4, 2) = NAN;
  EXPECT_EQ(pre(bad, rig.y0, {}), "D: entry (4, 2) is not finite");
  Eigen::MatrixXd dep = rig.D;
  dep.col(3) = 0.5 * dep.col(1) + dep.col(2);
  EXPECT_NE(pre(dep, rig.y0, {}).find("linearly dependent"), std::string::npos);
  BlendshapeSolverSettings reg;
  reg.l2 = 1e-3;
  EXPECT_EQ(pre(dep, rig.y0, reg), "ok");  // l2 > 0 makes it unique
  BlendshapeSolverSettings st;
  st.smoothing = -1;
  EXPECT_EQ(pre(rig.D, rig.y0, st), "smoothing: expected a finite value >= 0, found -1");
  st = {};
  st.lower = 2;
  EXPECT_EQ(pre(rig.D, rig.y0, st), "bounds: target 0: expected lower <= upper, found [2, 1]");
  st = {};
  st.upper_bounds = Eigen::VectorXd::Ones(51);
  EXPECT_EQ(pre(rig.D, rig.y0, st), "upper_bounds: expected K = 52 entries or none, found 51");
  st = {};
  st.targets = {1, 52};
  EXPECT_EQ(pre(rig.D, rig.y0, st), "targets: expected indices in [0, 52), found 52");

  BlendshapeSolver bs = precompute(rig, {});
  Eigen::MatrixXd w;
  Eigen::MatrixXd y = motion(rig, smooth_weights(52, 10, 61));
  EXPECT_EQ(message(blendshape_solve(bs, y.topRows(98), w, nullptr)),
            "targets: expected 3N rows = 99 (N = 33 markers, as in D), found 98");
  Eigen::MatrixXd yi = y;
  yi(7, 4) = INFINITY;
  EXPECT_EQ(message(blendshape_solve(bs, yi, w, nullptr)),
            "targets: frame 4, marker 2: coordinate 1 is infinite (expected finite mm, or NaN "
            "for missing)");
  Eigen::MatrixXd ym = y;
  ym.block(0, 6, 3 * 20, 1).setConstant(NAN);  // 13 markers left: 39 rows for 52 targets
  EXPECT_NE(message(blendshape_solve(bs, ym, w, nullptr)).find("targets: frame 6: with 20 of 33"),
            std::string::npos);
  BlendshapeSolverSettings smoothed;  // the clip solve checks each frame on its own path
  smoothed.smoothing = 0.5;
  EXPECT_NE(message(blendshape_solve(precompute(rig, smoothed), ym, w, nullptr))
                .find("targets: frame 6: with 20 of 33"),
            std::string::npos);
  BlendshapeSolverSettings ridge;
  ridge.l2 = 0.01;
  EXPECT_EQ(message(blendshape_solve(precompute(rig, ridge), ym, w, nullptr)), "ok");
  ridge.smoothing = 0.5;
  EXPECT_EQ(message(blendshape_solve(precompute(rig, ridge), ym, w, nullptr)), "ok");
}

}  // namespace
}  // namespace rigcast
