// The "bone" RigSolver: joint rotations (hinges with limits, optional translations) through
// linear-blend skinning, solved by bone_solve; written as node rotation/translation channels in
// each joint's local space. Skin, inverse bind matrices and every other node stay as they are.
#include <chrono>
#include <cmath>

#include "rigcast/retarget/rig_solver.h"
#include "rigcast/retarget/solve/bone_solve.h"
#include "rigcast/retarget/solvers/rig_bindings.h"

namespace rigcast {
namespace {

// The skin influences of every correspondence point (a vertex, or a triangle's three blended).
std::vector<std::vector<SkinInfluence>> point_skin(const CharacterMesh& mesh,
                                                   const CorrespondenceMap& map) {
  std::vector<std::vector<SkinInfluence>> out(map.markers.size());
  auto add = [](std::vector<SkinInfluence>& v, int joint, double w) {
    if (!(w > 0)) return;
    for (SkinInfluence& s : v)
      if (s.joint == joint) {
        s.weight += w;
        return;
      }
    v.push_back({joint, w});
  };
  for (size_t i = 0; i < map.markers.size(); ++i) {
    const MarkerCorrespondence& m = map.markers[i];
    auto vertex = [&](int v, double f) {
      for (int k = 0; k < 4; ++k) add(out[i], mesh.joints(k, v), f * mesh.weights(k, v));
    };
    if (m.vertex >= 0) {
      vertex(m.vertex, 1.0);
    } else {
      for (int k = 0; k < 3; ++k) vertex(mesh.triangles(k, m.triangle), m.barycentric[k]);
    }
    double sum = 0;
    for (const SkinInfluence& s : out[i]) sum += s.weight;
    if (sum > 0)
      for (SkinInfluence& s : out[i]) s.weight /= sum;
  }
  return out;
}

bool at_or_below(const Character& c, int node, int ancestor) {
  for (int a = node; a >= 0; a = c.nodes[a].parent)
    if (a == ancestor) return true;
  return false;
}

class BoneRigSolver final : public RigSolver {
 public:
  const char* type() const override { return "bone"; }

  static Expected<std::unique_ptr<RigSolver>> make(const RigBinding& b) {
    auto s = bone_binding(b, false);
    if (!s.ok()) return s.status();
    return std::unique_ptr<RigSolver>(new BoneRigSolver(b, std::move(*s)));
  }

  Status solve(const Eigen::MatrixXd& targets, AnimationClip& clip,
               ClipReport& report) const override {
    Eigen::MatrixXd dofs;
    BoneSolveReport r;
    const auto t0 = std::chrono::steady_clock::now();
    RIGCAST_RETURN_IF_ERROR(bone_solve(solver_, targets, nullptr, dofs, false, &r));
    report.solve_seconds =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    set_fit(report, binding_.map->mesh_unit_mm, r.fit_rmse_mm, r.max_error_mm, r.jitter,
            dofs.cols());
    bone_channels(solver_, dofs, clip);
    return Status::Ok();
  }

 private:
  BoneRigSolver(const RigBinding& b, BoneSolver s) : binding_(b), solver_(std::move(s)) {}
  RigBinding binding_;
  BoneSolver solver_;
};

}  // namespace

Expected<BoneSolver> bone_binding(const RigBinding& b, bool used_all) {
  const Character& c = *b.character;
  const CorrespondenceMap& map = *b.map;
  const CharacterMesh& mesh = c.meshes[b.mesh];
  const std::vector<JointCorrespondence>& joints = map.solver.joints("joints");
  if (joints.empty())
    return InvalidInput(map.file +
                        ": solver.joints: expected the driven joints (e.g. [{\"name\": "
                        "\"jaw\", \"hinge\": {\"axis\": [1, 0, 0], \"min\": 0, \"max\": 30}}]) "
                        "for the " +
                        map.solver_type + " solver, found none");
  if (mesh.joints.cols() == 0)
    return InvalidInput(c.file + ": mesh '" + mesh.name +
                        "': expected a skinned mesh for the bone solver, found no skin");
  int skin_index = -1;
  for (int n : mesh.nodes)
    if (c.nodes[n].skin >= 0) skin_index = c.nodes[n].skin;
  if (skin_index < 0)
    return InvalidInput(c.file + ": mesh '" + mesh.name + "': expected a node with a skin");
  const CharacterSkin& skin = c.skins[skin_index];
  const auto infl = point_skin(mesh, map);
  BoneSolverSettings st;
  st.l2 = map.solver.number("l2");
  st.smoothing = map.solver.number("smoothing");
  std::vector<uint8_t> used(map.markers.size(), used_all ? 1 : 0);
  for (size_t j = 0; j < joints.size(); ++j) {
    const JointCorrespondence& jc = joints[j];
    const std::string f = map.file + ": solver.joints[" + std::to_string(j) + "]";
    BoneJoint bj;
    bj.node = c.find_node(jc.name);
    if (bj.node < 0)
      return InvalidInput(f + ".name: expected a node of " + c.file + ", found '" + jc.name + "'");
    bj.hinge = jc.hinge;
    bj.axis = jc.axis;
    bj.min_rad = jc.min_deg * M_PI / 180;
    bj.max_rad = jc.max_deg * M_PI / 180;
    bj.translate = jc.translate;
    st.joints.push_back(bj);
    int driving = 0;
    if (!jc.markers.empty()) {
      for (const std::string& name : jc.markers)
        for (size_t i = 0; i < map.markers.size(); ++i)
          if (map.markers[i].name == name) used[i] = 1, ++driving;
    } else {
      for (size_t i = 0; i < map.markers.size(); ++i) {
        double w = 0;
        for (const SkinInfluence& s : infl[i])
          if (at_or_below(c, skin.joints[s.joint], bj.node)) w += s.weight;
        if (w >= 0.5) {
          ++driving;
          if (!used_all) used[i] = 1;
        }
      }
    }
    if (driving == 0)
      return InvalidInput(f + ": joint '" + jc.name +
                          "': no marker's point is mostly (>= 0.5) skinned to it or below it "
                          "(expected such markers, or name them in \"markers\")");
  }
  auto s = bone_precomputation(c, b.mesh, b.points, infl, used, st);
  if (!s.ok()) return InvalidInput(map.file + ": " + s.status().message());
  return std::move(*s);
}

void bone_channels(const BoneSolver& s, const Eigen::MatrixXd& dofs, AnimationClip& clip) {
  const Eigen::Index frames = dofs.cols();
  for (size_t j = 0; j < s.settings.joints.size(); ++j) {
    RotationChannel rc;
    rc.node = s.settings.joints[j].node;
    rc.values.resize(4, frames);
    Eigen::Vector4d prev = Eigen::Vector4d::Zero();
    for (Eigen::Index t = 0; t < frames; ++t) {
      const Eigen::Quaterniond q = bone_local_rotation(s, static_cast<int>(j), dofs.col(t).data());
      Eigen::Vector4d v(q.x(), q.y(), q.z(), q.w());
      if (t > 0 && v.dot(prev) < 0) v = -v;  // the short way between samples
      rc.values.col(t) = prev = v;
    }
    clip.rotations.push_back(std::move(rc));
    if (s.settings.joints[j].translate) {
      TranslationChannel tc;
      tc.node = s.settings.joints[j].node;
      tc.values.resize(3, frames);
      for (Eigen::Index t = 0; t < frames; ++t)
        tc.values.col(t) = bone_local_translation(s, static_cast<int>(j), dofs.col(t).data());
      clip.translations.push_back(std::move(tc));
    }
  }
}

std::vector<SettingSpec> bone_solver_settings() {
  using T = SettingType;
  const double inf = std::numeric_limits<double>::infinity();
  return {
      {"joints", T::kJoints,
       "the driven joints: name, optional hinge {axis, min, max} (degrees, rest frame), "
       "translate, markers (default: those skinned to the joint or below it)"},
      {"l2", T::kNumber, "ridge weight on the joint parameters' change from the rest pose", 0, 0,
       inf},
      {"smoothing", T::kNumber,
       "s: weight on the joint parameters' change between frames; > 0 solves the whole clip", 0, 0,
       inf},
  };
}

Expected<std::unique_ptr<RigSolver>> make_bone_rig_solver(const RigBinding& binding) {
  return BoneRigSolver::make(binding);
}

}  // namespace rigcast
