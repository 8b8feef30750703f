// Speed of the bone solve: 10 driven 3-dof joints (a jaw with lip joints below it, brows,
// cheeks, eyelids under a head) and 33 markers skinned to one or two of them, a clip of smooth
// motion with 0.02 cm noise. Reference in the same run: posing the rig once per frame (forward
// kinematics + skinning of the 33 points), the work of one residual evaluation, which any
// iterative solve repeats several times. Single-threaded. Run: build/bench/bench_bone_solve
// [frames]
#include <Eigen/Geometry>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <random>
#include <vector>

#include "bench_util.h"
#include "rigcast/retarget/solve/bone_solve.h"

namespace {
using rigcast::bench::median;
using rigcast::bench::seconds_since;

int add_node(rigcast::Character& c, const std::string& name, int parent, const Eigen::Vector3d& t) {
  rigcast::CharacterNode n;
  n.name = name;
  n.parent = parent;
  n.translation = t;
  c.nodes.push_back(n);
  const int i = static_cast<int>(c.nodes.size()) - 1;
  if (parent >= 0) c.nodes[parent].children.push_back(i);
  return i;
}
}  // namespace

int main(int argc, char** argv) {
  const int frames = argc > 1 ? std::atoi(argv[1]) : 20000;
  const int markers = 33, reps = 5;
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> uni(-1, 1);
  rigcast::Character c;
  c.file = "bench";
  const int root = add_node(c, "root", -1, {0, 0, 0});
  c.nodes[root].scale = Eigen::Vector3d::Constant(0.01);
  const int head = add_node(c, "head", root, {0, 0, 150});
  std::vector<int> driven;
  driven.push_back(add_node(c, "jaw", head, {0, -2, 2}));
  driven.push_back(add_node(c, "lip_l", driven[0], {2, -4, 4}));
  driven.push_back(add_node(c, "lip_r", driven[0], {-2, -4, 4}));
  const char* names[] = {"brow_l", "brow_r", "cheek_l", "cheek_r", "lid_l", "lid_r", "nose"};
  for (int i = 0; i < 7; ++i)
    driven.push_back(add_node(c, names[i], head, {3 * uni(rng), 3 + 2 * uni(rng), 4}));
  const int mesh_node = add_node(c, "face", root, {0, 0, 0});
  c.nodes[mesh_node].mesh = 0;
  c.nodes[mesh_node].skin = 0;
  rigcast::CharacterSkin sk;
  sk.joints = {head};
  for (int j : driven) sk.joints.push_back(j);
  const Eigen::Matrix4d root_world = rigcast::node_world_transform(c, root).matrix();
  for (int j : sk.joints)
    sk.inverse_bind.push_back(rigcast::node_world_transform(c, j).matrix().inverse() * root_world);
  c.skins.push_back(sk);
  rigcast::CharacterMesh m;
  m.name = "face";
  m.nodes = {mesh_node};
  m.neutral.resize(3, markers);
  m.joints.setZero(4, markers);
  m.weights.setZero(4, markers);
  std::vector<std::vector<rigcast::SkinInfluence>> skin(markers);
  for (int i = 0; i < markers; ++i) {
    const int j = 1 + i % 10;  // each driven joint drives 3 or 4 markers
    const Eigen::Vector3d p = rigcast::node_world_transform(c, sk.joints[j]).translation() / 0.01 +
                              Eigen::Vector3d(2 * uni(rng), 2 * uni(rng), 1 + uni(rng));
    m.neutral.col(i) = Eigen::Vector3d(p.x(), p.y(), p.z());
    const double w = i % 3 == 0 ? 0.7 : 1.0;  // a third blended with the head
    skin[i] = {{j, w}};
    if (w < 1) skin[i].push_back({0, 1 - w});
  }
  m.primitive_offsets = {0};
  m.triangles.resize(3, 0);
  c.meshes.push_back(m);

  rigcast::BoneSolverSettings st;
  for (int j : driven) st.joints.push_back({j});
  std::vector<uint8_t> used(markers, 1);
  auto bs = rigcast::bone_precomputation(c, 0, m.neutral, skin, used, st);
  if (!bs.ok()) {
    std::fprintf(stderr, "%s\n", bs.status().message().c_str());
    return 1;
  }
  Eigen::MatrixXd truth(bs->dofs, frames);
  Eigen::VectorXd f1(bs->dofs), ph(bs->dofs);
  for (int d = 0; d < bs->dofs; ++d) f1[d] = 0.02 + 0.05 * std::abs(uni(rng)), ph[d] = 3 * uni(rng);
  for (int t = 0; t < frames; ++t)
    for (int d = 0; d < bs->dofs; ++d) truth(d, t) = 0.15 * std::sin(f1[d] * t + ph[d]);
  std::normal_distribution<double> noise(0, 0.02);
  Eigen::MatrixXd y(3 * markers, frames);
  std::vector<Eigen::Matrix4d> world(bs->nodes.size());
  Eigen::Matrix3Xd pts;
  std::vector<double> t_ref;
  for (int rep = 0; rep < reps; ++rep) {
    const auto t0 = std::chrono::steady_clock::now();
    for (int t = 0; t < frames; ++t) {
      rigcast::bone_pose(*bs, truth.col(t).data(), world.data(), nullptr, &pts);
      y.col(t) = Eigen::Map<const Eigen::VectorXd>(pts.data(), pts.size());
    }
    t_ref.push_back(seconds_since(t0));
  }
  for (Eigen::Index i = 0; i < y.size(); ++i) y.data()[i] += noise(rng);
  const double ref_fps = frames / median(t_ref);
  std::printf("bench_bone_solve: %d frames, %d markers, %zu driven joints (%d dofs), 1 thread\n",
              frames, markers, driven.size(), bs->dofs);
  std::printf("  reference (pose the rig once per frame):            %9.0f frames/s\n", ref_fps);
  for (double s : {0.0, 0.1}) {
    rigcast::BoneSolverSettings ss = st;
    ss.smoothing = s;
    auto solver = rigcast::bone_precomputation(c, 0, m.neutral, skin, used, ss);
    const int n_frames = s > 0 ? std::min(frames, 5000) : frames;  // P x P factor per frame
    const Eigen::MatrixXd yy = y.leftCols(n_frames);
    Eigen::MatrixXd dofs;
    rigcast::BoneSolveReport rep;
    std::vector<double> times;
    for (int r = 0; r < reps; ++r) {
      const auto t0 = std::chrono::steady_clock::now();
      if (!rigcast::bone_solve(*solver, yy, nullptr, dofs, false, &rep).ok()) return 1;
      times.push_back(seconds_since(t0));
    }
    const double fps = n_frames / median(times);
    const double err = (dofs - truth.leftCols(n_frames)).cwiseAbs().maxCoeff() * 180 / M_PI;
    std::printf(
        "  rigcast bone solve, s = %.1f (%5d frames):          %9.0f frames/s  (%.2fx the "
        "reference; goal >= 20000)\n"
        "      fit RMSE %.4f cm, largest angle error %.3f degrees, iterations %d (per frame: "
        "mean %.2f)%s\n",
        s, n_frames, fps, fps / ref_fps, rep.fit_rmse_mm, err, rep.iterations, rep.mean_iterations,
        rep.converged ? "" : " (NOT converged)");
  }
  return 0;
}
