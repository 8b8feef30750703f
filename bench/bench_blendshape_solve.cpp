// Speed of the blendshape solve on a paper-sized rig: 33 markers, 52 targets (ARKit-sized),
// a clip of smooth motion with about a quarter of the weights at a bound, 0.3 mm marker noise.
// Reference in the same run: the plain unconstrained normal-equation solve (LLT of D'D once,
// then per frame g = D'(y - y0) and one triangular solve pair), the floor for any bounded solver.
// Single-threaded: nothing here is parallelised.
// Run: build/bench/bench_blendshape_solve [frames] [rocketbox frames]
#include <Eigen/Cholesky>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <random>
#include <vector>

#include "bench_util.h"
#include "rigcast/retarget/pipeline.h"
#include "rigcast/retarget/solve/blendshape_solve.h"
#include "rigcast/retarget/surface_points.h"
#include "rigcast/rig/character_io.h"
#include "rigcast/take/take_io.h"

namespace {
using rigcast::bench::median;
using rigcast::bench::seconds_since;

}  // namespace

// The headline case: the bundled Rocketbox male (52 ARKit shapes and 15 visemes) with its map
// and the solver's defaults, smoothing 0.1, on the bundled cheeks take's warped markers played
// forwards and backwards to `frames`. The reference is the unconstrained normal-equation solve
// of the same targets, in the same run. Timed: the rig solver's whole solve (semantics and
// channels included), as retarget's solve_seconds reports it.
int rocketbox_case(int frames) {
  const std::string s = RIGCAST_SOURCE_DIR "/samples/";
  auto map = rigcast::load_correspondence_map(s + "characters/rocketbox_male_08.map.json");
  auto character = rigcast::load_character(s + "characters/rocketbox_male_08.glb");
  if (!map.ok() || !character.ok()) return 1;
  map->solver.set_number("smoothing", 0.1);
  auto rig = rigcast::retarget_rig(
      std::make_shared<const rigcast::Character>(std::move(*character)), *map, "");
  auto take = rigcast::read_take(s + "animface_cheeks.c3d");
  if (!rig.ok() || !take.ok()) {
    std::fprintf(stderr, "%s\n",
                 rig.ok() ? take.status().message().c_str() : rig.status().message().c_str());
    return 1;
  }
  rigcast::AnimationClip clip;
  rigcast::ClipReport report;
  Eigen::MatrixXd warped;
  if (!rigcast::retarget_clip(*rig, *take, "cheeks", clip, report, &warped).ok()) return 1;
  Eigen::MatrixXd y(warped.rows(), frames);
  for (int t = 0; t < frames; ++t) {
    const int lap = t / warped.cols(), at = t % warped.cols();
    y.col(t) = warped.col(lap % 2 ? warped.cols() - 1 - at : at);
  }
  // Reference: the unconstrained solve of every target that moves a point, ridge as the map's.
  const rigcast::CharacterMesh& mesh = rig->character->meshes[rig->binding.mesh];
  const Eigen::MatrixXd d = rigcast::surface_deltas(mesh, *rig->map);
  const Eigen::Map<const Eigen::VectorXd> y0(rig->binding.points.data(),
                                             rig->binding.points.size());
  const double tau = d.squaredNorm() / d.cols();
  Eigen::LLT<Eigen::MatrixXd> llt(d.transpose() * d +
                                  1e-3 * tau * Eigen::MatrixXd::Identity(d.cols(), d.cols()));
  const Eigen::MatrixXd dt = d.transpose();
  std::vector<double> t_ref;
  Eigen::VectorXd g(d.cols());
  for (int rep = 0; rep < 3; ++rep) {
    const auto t0 = std::chrono::steady_clock::now();
    for (int t = 0; t < frames; ++t) {
      g.noalias() = dt * (y.col(t) - y0);
      llt.solveInPlace(g);
    }
    t_ref.push_back(seconds_since(t0));
  }
  std::vector<double> t_solve;
  for (int rep = 0; rep < 3; ++rep) {
    rigcast::AnimationClip c;
    rigcast::ClipReport r;
    if (!rig->solver->solve(y, c, r).ok()) return 1;
    t_solve.push_back(r.solve_seconds);
    report = r;
  }
  const double ref = frames / median(t_ref), fps = frames / median(t_solve);
  std::printf(
      "bench_blendshape_solve: Rocketbox male, bundled map, defaults, s = 0.1, %d frames "
      "(the cheeks take's markers, back and forth), 1 thread\n",
      frames);
  std::printf("  reference (unconstrained, %d targets, LLT): %9.0f frames/s\n",
              static_cast<int>(d.cols()), ref);
  std::printf(
      "  rigcast blendshape solve:                 %9.0f frames/s  (%.3fx the reference; "
      "goal >= 100000)\n      fit RMSE %.3f mm\n",
      fps, fps / ref, report.fit_rmse_mm);
  return 0;
}

int main(int argc, char** argv) {
  Eigen::setNbThreads(1);
  const int frames = argc > 1 ? std::atoi(argv[1]) : 20000;
  if (int rc = rocketbox_case(argc > 2 ? std::atoi(argv[2]) : 60000); rc) return rc;
  const int markers = 33, targets = 52, reps = 5;
  std::mt19937 rng(1);
  std::normal_distribution<double> normal(0, 1);
  std::uniform_real_distribution<double> uni(0, 1);
  Eigen::MatrixXd d(3 * markers, targets);
  for (Eigen::Index i = 0; i < d.size(); ++i) d.data()[i] = 3.0 * normal(rng);
  Eigen::VectorXd y0(3 * markers);
  for (Eigen::Index i = 0; i < y0.size(); ++i) y0(i) = 50.0 * normal(rng);
  Eigen::MatrixXd w_true(targets, frames);
  for (int k = 0; k < targets; ++k) {
    const double f1 = 0.02 + 0.1 * uni(rng), f2 = 0.05 + 0.2 * uni(rng), p = 6.3 * uni(rng);
    for (int t = 0; t < frames; ++t)
      w_true(k, t) = std::clamp(
          -0.25 + 1.5 * (0.5 + 0.35 * std::sin(f1 * t + p) + 0.15 * std::sin(f2 * t)), 0.0, 1.0);
  }
  Eigen::MatrixXd y = (d * w_true).colwise() + y0;
  for (Eigen::Index i = 0; i < y.size(); ++i) y.data()[i] += 0.3 * normal(rng);
  Eigen::MatrixXd y_missing = y;
  int missing = 0;
  for (int t = 0; t < frames; ++t)
    for (int m = 0; m < markers; ++m)
      if (uni(rng) < 0.05) y_missing.block(3 * m, t, 3, 1).setConstant(NAN), ++missing;

  // Reference: unconstrained normal equations, one frame at a time.
  Eigen::LLT<Eigen::MatrixXd> llt(d.transpose() * d);
  const Eigen::MatrixXd dt = d.transpose();
  Eigen::MatrixXd w_ref(targets, frames);
  Eigen::VectorXd r(3 * markers), g(targets);
  std::vector<double> t_ref;
  for (int rep = 0; rep < reps; ++rep) {
    const auto t0 = std::chrono::steady_clock::now();
    for (int t = 0; t < frames; ++t) {
      r = y.col(t) - y0;
      g.noalias() = dt * r;
      llt.matrixL().solveInPlace(g);
      llt.matrixU().solveInPlace(g);
      w_ref.col(t) = g;
    }
    t_ref.push_back(seconds_since(t0));
  }
  const double ref_fps = frames / median(t_ref);

  std::printf("bench_blendshape_solve: %d frames, %d markers, %d targets, 1 thread\n", frames,
              markers, targets);
  std::printf("  reference (unconstrained normal equations, LLT): %9.0f frames/s\n", ref_fps);

  struct Case {
    const char* name;
    double s;
    const Eigen::MatrixXd* y;
  };
  const Case cases[] = {{"s = 0, no missing markers      ", 0.0, &y},
                        {"s = 0, 5% missing markers      ", 0.0, &y_missing},
                        {"s = 0.5, no missing markers    ", 0.5, &y},
                        {"s = 0.5, 5% missing markers    ", 0.5, &y_missing},
                        {"s = 5, 5% missing markers      ", 5.0, &y_missing}};
  for (const Case& c : cases) {
    rigcast::BlendshapeSolverSettings st;
    st.smoothing = c.s;
    auto bs = rigcast::blendshape_precomputation(d, y0, st);
    if (!bs.ok()) {
      std::fprintf(stderr, "%s\n", bs.status().message().c_str());
      return 1;
    }
    Eigen::MatrixXd w;
    std::vector<double> times;
    for (int rep = 0; rep < reps; ++rep) {
      const auto t0 = std::chrono::steady_clock::now();
      if (!rigcast::blendshape_solve(*bs, *c.y, w, nullptr).ok()) return 1;
      times.push_back(seconds_since(t0));
    }
    rigcast::BlendshapeSolveReport rep;
    if (!rigcast::blendshape_solve(*bs, *c.y, w, &rep).ok()) return 1;
    const double fps = frames / median(times);
    std::printf(
        "  rigcast %s %9.0f frames/s  (%.2fx the reference; goal >= 200000)\n"
        "      %d%% weights at a bound, fit RMSE %.3f mm, jitter %.2e, iterations %d, CG %d%s\n",
        c.name, fps, fps / ref_fps, static_cast<int>(100.0 * rep.active_bounds / w.size()),
        rep.fit_rmse_mm, rep.jitter, rep.iterations, rep.inner_iterations,
        rep.converged ? "" : " (NOT converged)");
  }
  std::printf("  (%d of %d marker samples missing in the masked clip)\n", missing,
              markers * frames);

  // An ill-conditioned facial rig: 175 targets at 33 markers, most near-linear combinations of 20
  // (plus small noise), l2 = 1e-3, [0, 1] bounds, sparse activations, a 1500-frame noisy clip.
  {
    const int kt = 175, basis = 20, kframes = 1500;
    Eigen::MatrixXd db(3 * markers, kt);
    for (Eigen::Index i = 0; i < 3 * markers * basis; ++i) db.data()[i] = 3.0 * normal(rng);
    std::uniform_int_distribution<int> pick(0, basis - 1);
    for (int k = basis; k < kt; ++k) {
      db.col(k).setZero();
      for (int j = 0; j < 3; ++j)
        db.col(k) += (0.5 + 0.5 * std::abs(normal(rng))) * db.col(pick(rng));
      for (Eigen::Index i = 0; i < db.rows(); ++i) db(i, k) += 0.03 * normal(rng);
    }
    Eigen::MatrixXd wt(kt, kframes);
    for (int k = 0; k < kt; ++k) {
      const double f1 = 0.02 + 0.1 * uni(rng), f2 = 0.05 + 0.2 * uni(rng), p = 6.3 * uni(rng);
      for (int t = 0; t < kframes; ++t)
        wt(k, t) = std::clamp(
            -3.0 + 4.0 * (0.5 + 0.35 * std::sin(f1 * t + p) + 0.15 * std::sin(f2 * t)), 0.0, 1.0);
    }
    Eigen::MatrixXd yb = (db * wt).colwise() + y0;
    for (Eigen::Index i = 0; i < yb.size(); ++i) yb.data()[i] += 0.5 * normal(rng);
    double fps[2] = {0, 0};
    for (double s : {0.0, 0.1}) {
      rigcast::BlendshapeSolverSettings st;
      st.l2 = 1e-3;
      st.smoothing = s;
      auto bs = rigcast::blendshape_precomputation(db, y0, st);
      if (!bs.ok()) return 1;
      Eigen::MatrixXd w;
      rigcast::BlendshapeSolveReport rep;
      std::vector<double> times;
      for (int rep_i = 0; rep_i < (s > 0 ? 1 : reps); ++rep_i) {
        if (!rigcast::blendshape_solve(*bs, yb, w, &rep).ok()) return 1;
        times.push_back(rep.solve_seconds);
      }
      fps[s > 0] = kframes / median(times);
      std::printf(
          "  rigcast 175 ill-conditioned targets, l2 = 1e-3, s = %.1f: %9.0f frames/s"
          "  (%d%% at a bound, iterations %d%s)\n",
          s, fps[s > 0], static_cast<int>(100.0 * rep.active_bounds / w.size()), rep.iterations,
          rep.converged ? "" : ", NOT converged");
    }
    std::printf("      smoothed / independent solve time: %.1fx\n", fps[0] / fps[1]);
  }
  return 0;
}
