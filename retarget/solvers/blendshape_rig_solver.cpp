// The "blendshape" RigSolver: the bounded, smoothed least-squares solve of blendshape_solve over
// the map's mesh's morph targets; every other mesh with targets of the same names (teeth,
// eyes, ...) gets the same weight curves.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <limits>
#include <unordered_map>

#include "rigcast/retarget/rig_solver.h"
#include "rigcast/retarget/solve/blendshape_solve.h"
#include "rigcast/retarget/solvers/rig_bindings.h"
#include "rigcast/retarget/surface_points.h"

namespace rigcast {
namespace {

class BlendshapeRigSolver final : public RigSolver {
 public:
  const char* type() const override { return "blendshape"; }

  static Expected<std::unique_ptr<RigSolver>> make(const RigBinding& b) {
    TargetSemantics semantics;
    auto solver = blendshape_binding(b, nullptr, &semantics);
    if (!solver.ok()) return solver.status();
    auto out = std::unique_ptr<BlendshapeRigSolver>(
        new BlendshapeRigSolver(b, std::move(*solver), std::move(semantics)));
    return std::unique_ptr<RigSolver>(std::move(out));
  }

  Status solve(const Eigen::MatrixXd& targets, AnimationClip& clip,
               ClipReport& report) const override {
    Eigen::MatrixXd w;
    BlendshapeSolveReport r;
    const auto t0 = std::chrono::steady_clock::now();
    RIGCAST_RETURN_IF_ERROR(blendshape_solve(solver_, targets, w, &r));
    report.solve_seconds =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    set_fit(report, binding_.map->mesh_unit_mm, r.fit_rmse_mm, r.max_error_mm, r.jitter, w.cols());
    finish_blendshape_weights(binding_, solver_, semantics_, targets, w, report);
    weight_channels(binding_, std::move(w), clip);
    return Status::Ok();
  }

 private:
  BlendshapeRigSolver(const RigBinding& b, BlendshapeSolver s, TargetSemantics m)
      : binding_(b), solver_(std::move(s)), semantics_(std::move(m)) {}
  RigBinding binding_;
  BlendshapeSolver solver_;
  TargetSemantics semantics_;
};

// Range alignment (after Ribera et al. 2017): per solved target, how far the actor goes along
// it, so that weight 1 is the actor's extreme on every rig. The range frames are solved with
// the bounds opened to 3 (no smoothing); a target's scale is the level its weight holds over
// the top 0.2% of those frames. Not further: overlapping targets then cancel each other at large
// weights (upper 100 gave mouthClose a scale that held it at 1 at the widest opening of the
// bundled take), and a shape needing more than 3x its delta is not that shape any more. `both_ways`
// (a range-of-motion take, every expression at its extreme): that scale, at least 0.05. Otherwise
// (the actor's ordinary takes, which rarely reach an extreme): at least 1, so only a rig whose
// shape is too small for the actor (weights beyond 1) is rescaled, and a quiet take is never made
// loud. Returns K scales (1 for unsolved targets).
Expected<Eigen::VectorXd> range_alignment(const Eigen::MatrixXd& d, const Eigen::VectorXd& y0,
                                          const BlendshapeSolverSettings& settings,
                                          const Eigen::MatrixXd& range, bool both_ways) {
  BlendshapeSolverSettings open = settings;
  open.smoothing = 0;
  open.upper = 3;
  open.upper_bounds = Eigen::VectorXd();
  open.lower_bounds = Eigen::VectorXd();
  auto raw = blendshape_precomputation(d, y0, open);
  if (!raw.ok()) return raw.status();
  Eigen::MatrixXd w;
  RIGCAST_RETURN_IF_ERROR(blendshape_solve(*raw, range, w));
  Eigen::VectorXd scale = Eigen::VectorXd::Ones(d.cols());
  std::vector<double> v;
  for (int k : raw->solved) {
    v.clear();
    for (Eigen::Index t = 0; t < w.cols(); ++t)
      if (std::isfinite(w(k, t))) v.push_back(w(k, t));
    if (v.empty()) continue;
    // The level held by the top 0.2% of the frames (at least 3): a range-of-motion take holds
    // each expression for a moment only, and one stray frame is not the actor's extreme.
    const size_t top = std::max<size_t>(3, v.size() / 500);
    const size_t at = v.size() > top ? v.size() - top : 0;
    std::nth_element(v.begin(), v.begin() + at, v.end());
    scale[k] = std::max(v[at], both_ways ? 0.05 : 1.0);
  }
  return scale;
}

}  // namespace

Expected<BlendshapeSolver> blendshape_binding(const RigBinding& b, const std::vector<uint8_t>* held,
                                              TargetSemantics* semantics) {
  const Character& c = *b.character;
  const CorrespondenceMap& map = *b.map;
  const CharacterMesh& mesh = c.meshes[b.mesh];
  const int k = static_cast<int>(mesh.targets.size());
  if (k == 0)
    return InvalidInput(
        c.file + ": mesh '" + mesh.name +
        "': expected morph targets for the blendshape solver, found none (a skinned face "
        "with a jaw bone: option 'solver' bone; else a character with blendshapes)");
  std::unordered_map<std::string, int> index;
  for (int i = 0; i < k; ++i) index.emplace(mesh.targets[i].name, i);
  auto find = [&](const std::string& name, const std::string& field) -> Expected<int> {
    auto it = index.find(map.mesh_target(name));
    if (it == index.end())
      return InvalidInput(map.file + ": " + field + ": expected a morph target of mesh '" +
                          mesh.name + "', found '" + name + "'");
    return it->second;
  };
  BlendshapeSolverSettings s;
  const SolverSettings& set = map.solver;
  s.l2 = set.number("l2"), s.l1 = set.number("l1"), s.smoothing = set.number("smoothing");
  for (const auto& t : set.names("targets")) {
    auto i = find(t, "solver.targets");
    if (!i.ok()) return i.status();
    s.targets.push_back(*i);
  }
  if (!set.ranges("bounds").empty()) {
    s.lower_bounds = Eigen::VectorXd::Constant(k, s.lower);
    s.upper_bounds = Eigen::VectorXd::Constant(k, s.upper);
    for (const auto& [name, lh] : set.ranges("bounds")) {
      auto i = find(name, "solver.bounds." + name);
      if (!i.ok()) return i.status();
      s.lower_bounds[*i] = lh.first, s.upper_bounds[*i] = lh.second;
    }
  }
  if (!set.values("fixed").empty()) {
    s.fixed = Eigen::VectorXd::Constant(k, std::numeric_limits<double>::quiet_NaN());
    for (const auto& [name, v] : set.values("fixed")) {
      auto i = find(name, "solver.fixed." + name);
      if (!i.ok()) return i.status();
      s.fixed[*i] = v;
    }
  }
  const Eigen::MatrixXd d = surface_deltas(mesh, map);
  if (s.targets.empty()) {
    // Targets that move no correspondence point cannot be seen in the markers: hold them at 0
    // instead of leaving the solve singular (eye looks, tongue, ...).
    const Eigen::VectorXd norms = d.colwise().norm();
    const double big = norms.maxCoeff();
    for (int i = 0; i < k; ++i)
      if (norms[i] > 1e-6 * big && !(held && (*held)[i])) s.targets.push_back(i);
    if (s.targets.empty())
      return InvalidInput(map.file + ": solver: every target of mesh '" + mesh.name +
                          "' is held (none moves a correspondence point apart from the bones)");
    // A rig with the ARKit base solves its ARKit shapes: visemes, FACS units and vendor sets
    // are combinations of them that would take weight from the shapes that mean the expression.
    TargetSemantics sem = target_semantics(mesh, d, s.targets, set.number("hold_compounds") != 0);
    std::vector<int> base;
    for (int i : s.targets)
      if (!std::binary_search(sem.compounds.begin(), sem.compounds.end(), i)) base.push_back(i);
    s.targets = std::move(base);
    if (semantics) *semantics = std::move(sem);
  } else if (semantics) {
    *semantics = target_semantics(mesh, d, s.targets, false);
  }
  if (semantics) semantics->resolve_antagonists = set.number("antagonists") != 0;
  const Eigen::VectorXd y0 = Eigen::Map<const Eigen::VectorXd>(b.points.data(), b.points.size());
  Eigen::MatrixXd dd = d;
  const int mode = static_cast<int>(set.number("range_mode"));
  if (semantics) semantics->range_scale = Eigen::VectorXd::Ones(k);
  if (mode > 0 && b.range.cols() > 0 && semantics && !held) {
    auto scale = range_alignment(d, y0, s, b.range, mode == 2);
    if (!scale.ok())
      return InvalidInput(map.file + ": solver.range_mode: " + scale.status().message());
    semantics->range_scale = *scale;
    dd = d * scale->asDiagonal();
  }
  auto solver = blendshape_precomputation(dd, y0, s);
  if (!solver.ok()) return InvalidInput(map.file + ": solver: " + solver.status().message());
  return std::move(*solver);
}

void finish_blendshape_weights(const RigBinding& b, const BlendshapeSolver& solver,
                               const TargetSemantics& semantics, const Eigen::MatrixXd& targets,
                               Eigen::MatrixXd& w, ClipReport& report) {
  const bool aligned =
      semantics.range_scale.size() > 0 && (semantics.range_scale.array() != 1.0).any();
  const bool resolve = semantics.resolve_antagonists && !semantics.antagonists.empty();
  if (resolve) resolve_antagonists(semantics.antagonists, w);
  weight_statistics(semantics, w, report);
  if (!resolve && !aligned) return;
  // The fit of what is written, as the character shows it (its own deltas, not the aligned
  // ones: y0 + D w) against the markers present.
  Eigen::MatrixXd shown = solver.D;
  if (aligned) shown = solver.D * semantics.range_scale.cwiseInverse().asDiagonal();
  shape_fit(solver.y0, shown, w, targets, b.map->mesh_unit_mm, report);
}

void shape_fit(const Eigen::VectorXd& y0, const Eigen::MatrixXd& d, const Eigen::MatrixXd& w,
               const Eigen::MatrixXd& targets, double mm, ClipReport& report) {
  double sum = 0, mx = 0;
  long count = 0;
  Eigen::VectorXd p(y0.size());
  for (Eigen::Index t = 0; t < w.cols(); ++t) {
    p.noalias() = d * w.col(t);
    p += y0;
    for (Eigen::Index i = 0; i + 2 < targets.rows(); i += 3) {
      const Eigen::Vector3d y = targets.block<3, 1>(i, t);
      if (y.hasNaN()) continue;
      const double e = (y - p.segment<3>(i)).norm();
      sum += e * e, mx = std::max(mx, e), ++count;
    }
  }
  report.fit_rmse_mm = (count ? std::sqrt(sum / count) : 0) * mm;
  report.max_error_mm = mx * mm;
}

void weight_statistics(const TargetSemantics& sem, const Eigen::MatrixXd& w, ClipReport& r) {
  const Eigen::Index t = w.cols();
  if (t == 0) return;
  double active = 0, bound = 0, total = 0, compound = 0, both = 0;
  int most = 0;
  for (Eigen::Index f = 0; f < t; ++f) {
    int at = 0;
    for (Eigen::Index k = 0; k < w.rows(); ++k) {
      const double v = w(k, f);
      active += v > 0.05;
      at += v >= 0.99;
      total += std::abs(v);
      if (sem.arkit_base && static_cast<size_t>(k) < sem.arkit.size() && sem.arkit[k] < 0)
        compound += std::abs(v);
    }
    bound += at;
    most = std::max(most, at);
    for (const Antagonist& p : sem.antagonists)
      both = std::max(both, std::min(w(p.a, f), w(p.b, f)));
  }
  r.active_per_frame = active / t;
  r.at_bound_per_frame = bound / t;
  r.at_bound_max = most;
  r.antagonists = both;
  r.compound_share = sem.arkit_base ? (total > 0 ? compound / total : 0.0) : NAN;
}

void weight_channels(const RigBinding& b, Eigen::MatrixXd&& w, AnimationClip& clip) {
  const Character& c = *b.character;
  const CharacterMesh& mesh = c.meshes[b.mesh];
  std::unordered_map<std::string, int> row;
  for (size_t i = 0; i < mesh.targets.size(); ++i)
    row.emplace(mesh.targets[i].name, static_cast<int>(i));
  // The other meshes' rows first, then w itself moves into the bound mesh's channel; channels
  // stay in mesh order.
  std::vector<Eigen::MatrixXd> values(c.meshes.size());
  std::vector<uint8_t> driven(c.meshes.size(), 0);
  for (size_t mi = 0; mi < c.meshes.size(); ++mi) {
    if (static_cast<int>(mi) == b.mesh) continue;
    const CharacterMesh& other = c.meshes[mi];
    for (size_t j = 0; j < other.targets.size(); ++j)
      if (auto it = row.find(other.targets[j].name); it != row.end()) {
        if (!driven[mi]) values[mi] = Eigen::MatrixXd::Zero(other.targets.size(), w.cols());
        values[mi].row(j) = w.row(it->second);
        driven[mi] = 1;
      }
  }
  values[b.mesh] = std::move(w);
  driven[b.mesh] = 1;
  for (size_t mi = 0; mi < c.meshes.size(); ++mi) {
    if (!driven[mi]) continue;
    const std::vector<int>& nodes = c.meshes[mi].nodes;
    for (size_t k = 0; k < nodes.size(); ++k)
      clip.weights.push_back(
          {nodes[k], k + 1 == nodes.size() ? std::move(values[mi]) : values[mi]});
  }
}

std::vector<SettingSpec> blendshape_solver_settings() {
  using T = SettingType;
  const double inf = std::numeric_limits<double>::infinity();
  return {
      {"targets", T::kNames,
       "the targets to solve, by map name; empty: every target that moves a correspondence point"},
      {"l2", T::kNumber, "ridge weight on |w|^2 (times trace(D'D)/K, so it carries across rigs)", 0,
       0, inf},
      {"l1", T::kNumber, "sparsity weight on the sum of the weights (times trace(D'D)/K)", 0, 0,
       inf},
      {"smoothing", T::kNumber,
       "s: weight on |w_t - w_{t-1}|^2; > 0 solves the whole clip as one problem (no lag)", 0, 0,
       inf},
      {"bounds", T::kRanges, "[lower, upper] per target, by map name (default [0, 1])"},
      {"fixed", T::kValues, "targets held at a value, by map name"},
      {"hold_compounds", T::kNumber,
       "1: on a rig with the ARKit base (26 or more of the 52 seen at the markers), solve the "
       "ARKit shapes only and hold the others (visemes, FACS, vendor sets) and eyeLook*/"
       "tongueOut at 0; 0: solve all",
       1, 0, 1},
      {"antagonists", T::kNumber,
       "1: never both of a pair that pulls apart (jawLeft/jawRight, mouthLeft/mouthRight, or "
       "deltas at the markers with cosine < -0.9); the smaller goes to 0; 0: leave them",
       1, 0, 1},
      {"range_mode", T::kNumber,
       "weight 1 = the actor's extreme, measured once on range_takes: 0 off; 1 (default) the "
       "actor's takes: rescale targets the actor goes beyond; 2 a range-of-motion take: align "
       "every target both ways",
       1, 0, 2},
      {"range_takes", T::kNames,
       "takes of the actor's range of motion (paths relative to the map); empty: the neutral "
       "take"},
  };
}

Expected<std::unique_ptr<RigSolver>> make_blendshape_rig_solver(const RigBinding& binding) {
  return BlendshapeRigSolver::make(binding);
}

}  // namespace rigcast
