// The "hybrid" RigSolver: bones first (e.g. the jaw, from the markers that drive it), then
// blendshapes on what the bones leave, with the target deltas taken through the solved
// skinning, alternated until neither moves, so that the jaw and a jawOpen shape do not both
// open the mouth. The data of frame t at point i for the blendshape step is
//   L_i(t)^-1 (y_i - x_i(theta_t)) + v_i,
// with x_i the skinned neutral point and L_i the linear part of its blended skinning matrix:
// exact when the shapes explain the residual, and the least-squares weighting of a rigid
// skinning. The bone step skins the neutral points plus the current blendshape offsets.
// Shapes that mostly repeat the joints' motion are held at 0 (see make), the alternation runs
// unsmoothed to a fixed point, then one smoothed pass of each (bones, then shapes) finishes.
#include <Eigen/LU>
#include <Eigen/QR>
#include <chrono>
#include <cmath>

#include "rigcast/retarget/rig_solver.h"
#include "rigcast/retarget/solvers/rig_bindings.h"
#include "rigcast/retarget/surface_points.h"

namespace rigcast {
namespace {

class HybridRigSolver final : public RigSolver {
 public:
  const char* type() const override { return "hybrid"; }

  static Expected<std::unique_ptr<RigSolver>> make(const RigBinding& b) {
    auto bone = bone_binding(b, false);
    if (!bone.ok()) return bone.status();
    // Shapes that mostly do what the driven joints do (jawOpen for a jaw bone) would share the
    // motion with them and leave the split undetermined: they are held at 0 unless the map
    // lists solver.targets. "Mostly": over half of the shape's squared delta at the points lies
    // in the span of the joints' rest Jacobian.
    const CharacterMesh& mesh = b.character->meshes[b.mesh];
    const int n = bone->points, p = bone->dofs, k = static_cast<int>(mesh.targets.size());
    Eigen::MatrixXd jac(3 * n, p);
    std::vector<Eigen::Matrix4d> world(bone->nodes.size());
    Eigen::Matrix3Xd plus, minus;
    for (int d = 0; d < p; ++d) {
      Eigen::VectorXd x = Eigen::VectorXd::Zero(p);
      const double h = 1e-6;
      x[d] = h;
      bone_pose(*bone, x.data(), world.data(), nullptr, &plus);
      x[d] = -h;
      bone_pose(*bone, x.data(), world.data(), nullptr, &minus);
      jac.col(d) = Eigen::Map<const Eigen::VectorXd>(
          Eigen::Matrix3Xd((plus - minus) / (2 * h)).data(), 3 * n);
    }
    const Eigen::MatrixXd d = surface_deltas(mesh, *b.map);
    const Eigen::HouseholderQR<Eigen::MatrixXd> qr(jac);
    const Eigen::MatrixXd q = qr.householderQ() * Eigen::MatrixXd::Identity(3 * n, p);
    std::vector<uint8_t> held(k, 0);
    for (int i = 0; i < k; ++i) {
      const double all = d.col(i).squaredNorm();
      held[i] = all > 0 && (q.transpose() * d.col(i)).squaredNorm() > 0.5 * all;
    }
    TargetSemantics semantics;
    auto blend = blendshape_binding(b, &held, &semantics);
    if (!blend.ok()) return blend.status();
    // The alternation runs without smoothing (per-frame solves, cheap); one smoothed pass of
    // each follows from its result.
    BoneSolver bone0 = *bone;
    bone0.s = 0;
    BlendshapeSolver blend0 = *blend;
    if (blend->s > 0) {
      BlendshapeSolverSettings st = blend->settings;
      st.smoothing = 0;
      Eigen::MatrixXd dd = blend->D;
      auto b0 = blendshape_precomputation(dd, blend->y0, st);
      if (!b0.ok()) return InvalidInput(b.map->file + ": solver: " + b0.status().message());
      blend0 = std::move(*b0);
    }
    return std::unique_ptr<RigSolver>(new HybridRigSolver(b, std::move(*bone), std::move(*blend),
                                                          std::move(bone0), std::move(blend0),
                                                          std::move(semantics)));
  }

  Status solve(const Eigen::MatrixXd& targets, AnimationClip& clip,
               ClipReport& report) const override {
    const auto t0 = std::chrono::steady_clock::now();
    const int n = bone_.points;
    const Eigen::Index frames = targets.cols();
    if (targets.rows() != 3 * n)
      return InvalidInput("targets: expected 3N = " + std::to_string(3 * n) + " rows");
    Eigen::MatrixXd dofs, w, prev_w;
    Eigen::MatrixXd offsets = Eigen::MatrixXd::Zero(3 * n, frames);
    Eigen::MatrixXd residual(3 * n, frames);
    std::vector<Eigen::Matrix4d> world(bone_.nodes.size());
    std::vector<double> lin(9 * n);
    Eigen::Matrix3Xd pts;
    BoneSolveReport br;
    BlendshapeSolveReport wr;
    // The blendshape step's data: the residual after the bones, taken back through the skinning.
    auto shape_data = [&]() {
      for (Eigen::Index t = 0; t < frames; ++t) {
        bone_pose(bone_, dofs.col(t).data(), world.data(), nullptr, &pts);
        bone_point_linear(bone_, world.data(), lin.data());
        for (int i = 0; i < n; ++i) {
          const Eigen::Vector3d y = targets.block<3, 1>(3 * i, t);
          const Eigen::Map<const Eigen::Matrix3d> l(lin.data() + 9 * i);
          residual.block<3, 1>(3 * i, t) =
              y.hasNaN() ? y : Eigen::Vector3d(l.inverse() * (y - pts.col(i)) + bone_.rest.col(i));
        }
      }
    };
    const bool smoothed = bone_.s > 0 || blend_.s > 0;
    int outer = 0;
    for (; outer < kMaxOuter; ++outer) {
      const Eigen::MatrixXd prev_dofs = dofs;
      RIGCAST_RETURN_IF_ERROR(bone_solve(bone0_, targets, &offsets, dofs, outer > 0, &br));
      shape_data();
      RIGCAST_RETURN_IF_ERROR(blendshape_solve(blend0_, residual, w, &wr));
      offsets.noalias() = blend_.D * w;
      const bool settled = outer > 0 && (dofs - prev_dofs).cwiseAbs().maxCoeff() < kDofTolerance &&
                           (w - prev_w).cwiseAbs().maxCoeff() < kWeightTolerance;
      prev_w = w;
      if (settled) break;
    }
    if (smoothed) {
      RIGCAST_RETURN_IF_ERROR(bone_solve(bone_, targets, &offsets, dofs, true, &br));
      shape_data();
      RIGCAST_RETURN_IF_ERROR(blendshape_solve(blend_, residual, w, &wr));
      offsets.noalias() = blend_.D * w;
    }
    if (semantics_.resolve_antagonists && !semantics_.antagonists.empty()) {
      resolve_antagonists(semantics_.antagonists, w);
      offsets.noalias() = blend_.D * w;
    }
    weight_statistics(semantics_, w, report);
    report.solve_seconds =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    // Fit over every marker: skinned neutral + shapes against the targets.
    double sum = 0, mx = 0;
    long count = 0;
    for (Eigen::Index t = 0; t < frames; ++t) {
      bone_pose(bone_, dofs.col(t).data(), world.data(), offsets.col(t).data(), &pts);
      for (int i = 0; i < n; ++i) {
        const Eigen::Vector3d y = targets.block<3, 1>(3 * i, t);
        if (y.hasNaN()) continue;
        const double d = (y - pts.col(i)).norm();
        sum += d * d, mx = std::max(mx, d), ++count;
      }
    }
    set_fit(report, binding_.map->mesh_unit_mm, count ? std::sqrt(sum / count) : 0, mx, wr.jitter,
            frames);
    bone_channels(bone_, dofs, clip);
    weight_channels(binding_, std::move(w), clip);
    return Status::Ok();
  }

 private:
  // The alternation converges linearly (fast when the shapes barely move the jaw markers);
  // these bounds are far below what a viewer or the identity goals (0.1 degrees, 1e-3) notice.
  static constexpr int kMaxOuter = 30;
  static constexpr double kDofTolerance = 1e-6;  // rad (or parent units)
  static constexpr double kWeightTolerance = 1e-5;
  HybridRigSolver(const RigBinding& b, BoneSolver bone, BlendshapeSolver blend, BoneSolver bone0,
                  BlendshapeSolver blend0, TargetSemantics semantics)
      : binding_(b),
        bone_(std::move(bone)),
        blend_(std::move(blend)),
        bone0_(std::move(bone0)),
        blend0_(std::move(blend0)),
        semantics_(std::move(semantics)) {}
  RigBinding binding_;
  BoneSolver bone_;
  BlendshapeSolver blend_;
  BoneSolver bone0_;  // the same without smoothing, for the alternation
  BlendshapeSolver blend0_;
  TargetSemantics semantics_;
};

}  // namespace

std::vector<SettingSpec> blendshape_solver_settings();
std::vector<SettingSpec> bone_solver_settings();

// The blendshape solver's settings and the bone solver's joints: the hybrid reads both.
std::vector<SettingSpec> hybrid_solver_settings() {
  std::vector<SettingSpec> s;
  // Not range alignment yet: the alternation's offsets would need the rig's own deltas.
  for (SettingSpec& b : blendshape_solver_settings())
    if (b.name.rfind("range_", 0) != 0) s.push_back(std::move(b));
  for (const SettingSpec& b : bone_solver_settings())
    if (b.name == "joints") s.push_back(b);
  return s;
}

Expected<std::unique_ptr<RigSolver>> make_hybrid_rig_solver(const RigBinding& binding) {
  return HybridRigSolver::make(binding);
}

}  // namespace rigcast
