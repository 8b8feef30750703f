#include "rigcast/retarget/solve/bone_solve.h"

#include <Eigen/Cholesky>
#include <Eigen/LU>
#include <algorithm>
#include <cmath>
#include <string>

namespace rigcast {
namespace {

using Mat4 = Eigen::Matrix4d;
using Mat3 = Eigen::Matrix3d;
using Vec3 = Eigen::Vector3d;

Mat3 skew(const Vec3& v) {
  Mat3 m;
  m << 0, -v.z(), v.y(), v.z(), 0, -v.x(), -v.y(), v.x(), 0;
  return m;
}

Eigen::Quaterniond rotvec_quat(const Vec3& t) {
  const double a = t.norm();
  if (a < 1e-300) return Eigen::Quaterniond::Identity();
  return Eigen::Quaterniond(Eigen::AngleAxisd(a, t / a));
}

// Right Jacobian of SO(3): d exp(t) = exp(t) [Jr(t) dt]x.
Mat3 right_jacobian(const Vec3& t) {
  const double a = t.norm();
  const Mat3 k = skew(t);
  if (a < 1e-6) return Mat3::Identity() - 0.5 * k + (1.0 / 6.0) * k * k;
  return Mat3::Identity() - (1 - std::cos(a)) / (a * a) * k +
         (a - std::sin(a)) / (a * a * a) * k * k;
}

Mat4 compose(const Vec3& t, const Eigen::Quaterniond& r, const Vec3& s) {
  Mat4 m = Mat4::Identity();
  m.topLeftCorner<3, 3>() = r.toRotationMatrix() * s.asDiagonal();
  m.topRightCorner<3, 1>() = t;
  return m;
}

Mat4 affine_inverse(const Mat4& m) {
  Mat4 inv = Mat4::Identity();
  const Mat3 li = m.topLeftCorner<3, 3>().inverse();
  inv.topLeftCorner<3, 3>() = li;
  inv.topRightCorner<3, 1>() = -li * m.topRightCorner<3, 1>();
  return inv;
}

int rotation_dofs(const BoneJoint& j) { return j.hinge ? 1 : 3; }

// Per frame scratch: world transforms, per-driven-joint frames, skinning matrices.
struct Scratch {
  std::vector<Mat4> world;       // per slot
  std::vector<Mat4> skin;        // per entry: B^-1 world IBM
  std::vector<Mat4> frame_inv;   // per driven joint: (B^-1 M_j)^-1
  std::vector<Mat3> rot_jac;     // per driven joint: d p / d (rotation dofs) = A (-[U]x) Jr
  std::vector<Mat3> frame_lin;   // A_j = (B^-1 M_j).linear
  std::vector<Mat3> parent_lin;  // (B^-1 parent world).linear
  std::vector<Mat3> jr;          // per driven joint, right Jacobian (3-dof joints)
  Eigen::MatrixXd H;             // P x P
  Eigen::VectorXd g;             // P
  Eigen::Matrix3Xd jrow;         // 3 x P, one point's Jacobian
  std::vector<int> cols;
  explicit Scratch(const BoneSolver& bs) {
    const size_t ns = bs.nodes.size(), nd = bs.settings.joints.size();
    world.resize(ns);
    skin.resize(bs.entry_slot.size());
    frame_inv.resize(nd);
    rot_jac.resize(nd);
    frame_lin.resize(nd);
    parent_lin.resize(nd);
    jr.resize(nd);
    H.resize(bs.dofs, bs.dofs);
    g.resize(bs.dofs);
    jrow.resize(3, bs.dofs);
  }
};

// World transforms of every slot for `dofs`.
void forward(const BoneSolver& bs, const double* dofs, Mat4* world) {
  for (size_t i = 0; i < bs.nodes.size(); ++i) {
    if (!bs.driven_above[i]) {
      world[i] = bs.fixed_above[i];  // holds the rest world transform of constant slots
      continue;
    }
    const int j = bs.driven_of_slot[i];
    Vec3 t = bs.t0[i];
    Eigen::Quaterniond r = bs.r0[i];
    if (j >= 0) {
      const BoneJoint& jt = bs.settings.joints[j];
      const double* d = dofs + bs.dof_offset[j];
      r = r * (jt.hinge ? Eigen::Quaterniond(Eigen::AngleAxisd(d[0], jt.axis))
                        : rotvec_quat(Vec3(d[0], d[1], d[2])));
      if (jt.translate)
        t += Vec3(d[rotation_dofs(jt)], d[rotation_dofs(jt) + 1], d[rotation_dofs(jt) + 2]);
    }
    const Mat4 local = compose(t, r, bs.s0[i]);
    world[i] = bs.parent_slot[i] >= 0 ? Mat4(world[bs.parent_slot[i]] * local) : local;
  }
}

// Cost of `dofs` on one frame: sum of squared residuals of the used valid points (+ l2); with
// `jac`, also H = J'J + l2 I and g = J'r - l2 dofs in the scratch.
double evaluate(const BoneSolver& bs, const double* dofs, const double* y, const double* off,
                Scratch& sc, bool jac, int* valid_points) {
  const int p = bs.dofs, nd = static_cast<int>(bs.settings.joints.size());
  forward(bs, dofs, sc.world.data());
  for (size_t e = 0; e < bs.entry_slot.size(); ++e)
    sc.skin[e].noalias() = bs.bind_inverse * (sc.world[bs.entry_slot[e]] * bs.entry_ibm[e]);
  if (jac) {
    sc.H.setZero();
    sc.g.setZero();
    for (int j = 0; j < nd; ++j) {
      const int s = bs.slot_of_driven[j];
      const BoneJoint& jt = bs.settings.joints[j];
      // M_j: the frame after the joint's rotation, before its scale.
      const Mat4 parent = bs.parent_slot[s] >= 0 ? sc.world[bs.parent_slot[s]] : Mat4::Identity();
      Vec3 t = bs.t0[s];
      const double* d = dofs + bs.dof_offset[j];
      Eigen::Quaterniond r =
          bs.r0[s] * (jt.hinge ? Eigen::Quaterniond(Eigen::AngleAxisd(d[0], jt.axis))
                               : rotvec_quat(Vec3(d[0], d[1], d[2])));
      if (jt.translate)
        t += Vec3(d[rotation_dofs(jt)], d[rotation_dofs(jt) + 1], d[rotation_dofs(jt) + 2]);
      const Mat4 m = bs.bind_inverse * parent * compose(t, r, Vec3::Ones());
      sc.frame_inv[j] = affine_inverse(m);
      sc.frame_lin[j] = m.topLeftCorner<3, 3>();
      sc.parent_lin[j] = (bs.bind_inverse * parent).topLeftCorner<3, 3>();
      if (!jt.hinge) sc.jr[j] = right_jacobian(Vec3(d[0], d[1], d[2]));
    }
  }
  double cost = 0;
  int valid = 0;
  for (int i = 0; i < bs.points; ++i) {
    if (!bs.used[i]) continue;
    const Eigen::Map<const Vec3> yi(y + 3 * i);
    if (std::isnan(yi.x()) || std::isnan(yi.y()) || std::isnan(yi.z())) continue;
    ++valid;
    Vec3 v = bs.rest.col(i);
    if (off) v += Eigen::Map<const Vec3>(off + 3 * i);
    Vec3 pi = bs.rest_error.col(i);
    for (int e = bs.infl_offset[i]; e < bs.infl_offset[i + 1]; ++e) {
      const Mat4& k = sc.skin[bs.infl_entry[e]];
      pi += bs.infl_weight[e] * (k.topLeftCorner<3, 3>() * v + k.topRightCorner<3, 1>());
    }
    const Vec3 r = yi - pi;
    cost += r.squaredNorm();
    if (!jac) continue;
    sc.cols.clear();
    for (int j = 0; j < nd; ++j) {
      Vec3 z = Vec3::Zero();
      double w = 0;
      const uint64_t bit = uint64_t{1} << j;
      for (int e = bs.infl_offset[i]; e < bs.infl_offset[i + 1]; ++e) {
        if (!(bs.driven_above[bs.entry_slot[bs.infl_entry[e]]] & bit)) continue;
        const Mat4& k = sc.skin[bs.infl_entry[e]];
        z += bs.infl_weight[e] * (k.topLeftCorner<3, 3>() * v + k.topRightCorner<3, 1>());
        w += bs.infl_weight[e];
      }
      if (w == 0) continue;
      const Mat4& mi = sc.frame_inv[j];
      const Vec3 u = mi.topLeftCorner<3, 3>() * z + w * mi.topRightCorner<3, 1>();
      const BoneJoint& jt = bs.settings.joints[j];
      const int o = bs.dof_offset[j];
      if (jt.hinge) {
        sc.jrow.col(o) = sc.frame_lin[j] * jt.axis.cross(u);
        sc.cols.push_back(o);
      } else {
        sc.jrow.middleCols<3>(o) = -sc.frame_lin[j] * skew(u) * sc.jr[j];
        for (int c = 0; c < 3; ++c) sc.cols.push_back(o + c);
      }
      if (jt.translate) {
        const int ot = o + rotation_dofs(jt);
        sc.jrow.middleCols<3>(ot) = w * sc.parent_lin[j];
        for (int c = 0; c < 3; ++c) sc.cols.push_back(ot + c);
      }
    }
    for (size_t a = 0; a < sc.cols.size(); ++a) {
      const auto ca = sc.jrow.col(sc.cols[a]);
      sc.g[sc.cols[a]] += ca.dot(r);
      for (size_t b = 0; b <= a; ++b)
        sc.H(sc.cols[a], sc.cols[b]) += ca.dot(sc.jrow.col(sc.cols[b]));
    }
  }
  const Eigen::Map<const Eigen::VectorXd> x(dofs, p);
  cost += bs.l2 * x.squaredNorm();
  if (jac) {
    sc.H.diagonal().array() += bs.l2;
    sc.g -= bs.l2 * x;
    sc.H.triangularView<Eigen::StrictlyUpper>() = sc.H.transpose();
  }
  if (valid_points) *valid_points = valid;
  return cost;
}

// Hinge dofs: index, lower and upper limit.
struct Limit {
  int dof;
  double lo, hi;
};

std::vector<Limit> limits_of(const BoneSolver& bs) {
  std::vector<Limit> out;
  for (size_t j = 0; j < bs.settings.joints.size(); ++j) {
    const BoneJoint& jt = bs.settings.joints[j];
    if (jt.hinge) out.push_back({bs.dof_offset[j], jt.min_rad, jt.max_rad});
  }
  return out;
}

// Fixes, in H and g, the limited dofs at a bound that the gradient pushes outwards. Returns a
// bit mask (per dof) of the fixed ones.
void fix_active(const std::vector<Limit>& limits, const double* x, Eigen::MatrixXd& h,
                Eigen::VectorXd& g, std::vector<uint8_t>& fixed) {
  for (const Limit& l : limits) {
    const double v = x[l.dof];
    const bool at_lo = v <= l.lo + 1e-12, at_hi = v >= l.hi - 1e-12;
    if ((at_lo && g[l.dof] < 0) || (at_hi && g[l.dof] > 0)) {
      h.row(l.dof).setZero();
      h.col(l.dof).setZero();
      h(l.dof, l.dof) = 1;
      g[l.dof] = 0;
      fixed[l.dof] = 1;
    }
  }
}

void clamp(const std::vector<Limit>& limits, double* x) {
  for (const Limit& l : limits) x[l.dof] = std::clamp(x[l.dof], l.lo, l.hi);
}

// The slots: every node an influence depends on, with all its ancestors, parents first, into
// bs.nodes; returns each node's slot (-1: none).
Expected<std::vector<int>> bone_slots(const Character& c, const CharacterSkin& sk,
                                      const std::vector<std::vector<SkinInfluence>>& skin,
                                      BoneSolver& bs) {
  std::vector<int> slot_of(c.nodes.size(), -1);
  std::vector<int> depth(c.nodes.size(), 0);
  std::vector<uint8_t> need(c.nodes.size(), 0);
  for (const auto& infl : skin)
    for (const SkinInfluence& s : infl) {
      if (s.joint < 0 || s.joint >= static_cast<int>(sk.joints.size()))
        return InvalidInput("bone solver: skin joint index out of range");
      for (int a = sk.joints[s.joint]; a >= 0; a = c.nodes[a].parent) need[a] = 1;
    }
  for (size_t i = 0; i < c.nodes.size(); ++i)
    for (int a = c.nodes[i].parent; a >= 0; a = c.nodes[a].parent) ++depth[i];
  for (size_t i = 0; i < c.nodes.size(); ++i)
    if (need[i]) bs.nodes.push_back(static_cast<int>(i));
  std::stable_sort(bs.nodes.begin(), bs.nodes.end(),
                   [&](int a, int b) { return depth[a] < depth[b]; });
  for (size_t i = 0; i < bs.nodes.size(); ++i) slot_of[bs.nodes[i]] = static_cast<int>(i);
  return slot_of;
}

std::string str(long v) { return std::to_string(v); }

}  // namespace

Expected<BoneSolver> bone_precomputation(const Character& c, int mesh_index,
                                         const Eigen::Matrix3Xd& rest,
                                         const std::vector<std::vector<SkinInfluence>>& skin,
                                         const std::vector<uint8_t>& used,
                                         const BoneSolverSettings& st) {
  if (mesh_index < 0 || mesh_index >= static_cast<int>(c.meshes.size()))
    return InvalidInput("bone solver: mesh index out of range");
  const CharacterMesh& mesh = c.meshes[mesh_index];
  int skin_index = -1;
  for (int n : mesh.nodes)
    if (c.nodes[n].skin >= 0) {
      skin_index = c.nodes[n].skin;
      break;
    }
  if (skin_index < 0 || mesh.joints.cols() == 0)
    return InvalidInput(c.file + ": mesh '" + mesh.name +
                        "': expected a skinned mesh for the bone solver, found no skin");
  const CharacterSkin& sk = c.skins[skin_index];
  const int n = static_cast<int>(rest.cols());
  if (static_cast<int>(skin.size()) != n || static_cast<int>(used.size()) != n)
    return InvalidInput("bone solver: expected skin and used for every point");
  if (st.joints.empty()) return InvalidInput("solver.joints: expected at least one driven joint");
  if (st.joints.size() > 64) return InvalidInput("solver.joints: expected at most 64 joints");
  if (!(st.l2 >= 0) || !(st.smoothing >= 0) || !std::isfinite(st.l2) ||
      !std::isfinite(st.smoothing))
    return InvalidInput("solver: l2 and smoothing: expected finite numbers >= 0");

  BoneSolver bs;
  bs.settings = st;
  bs.points = n;
  bs.rest = rest;
  bs.used = used;
  auto slots = bone_slots(c, sk, skin, bs);
  if (!slots.ok()) return slots.status();
  const std::vector<int>& slot_of = *slots;
  const size_t ns = bs.nodes.size();
  bs.parent_slot.resize(ns);
  bs.t0.resize(ns);
  bs.s0.resize(ns);
  bs.r0.resize(ns);
  bs.driven_of_slot.assign(ns, -1);
  bs.driven_above.assign(ns, 0);
  for (size_t i = 0; i < ns; ++i) {
    const CharacterNode& nd = c.nodes[bs.nodes[i]];
    bs.parent_slot[i] = nd.parent >= 0 ? slot_of[nd.parent] : -1;
    bs.t0[i] = nd.translation;
    bs.r0[i] = nd.rotation.normalized();
    bs.s0[i] = nd.scale;
  }
  int dofs = 0;
  for (size_t j = 0; j < st.joints.size(); ++j) {
    const BoneJoint& jt = st.joints[j];
    const std::string what = "solver.joints[" + str(static_cast<long>(j)) + "]";
    if (jt.node < 0 || jt.node >= static_cast<int>(c.nodes.size()) || slot_of[jt.node] < 0)
      return InvalidInput(what + ": joint '" +
                          (jt.node >= 0 && jt.node < static_cast<int>(c.nodes.size())
                               ? c.nodes[jt.node].name
                               : std::string("?")) +
                          "': expected a joint that moves the correspondence points (a skin joint "
                          "of mesh '" +
                          mesh.name + "' or above one), found none of them below it");
    if (jt.hinge && !(jt.min_rad <= jt.max_rad))
      return InvalidInput(what + ".hinge: expected min <= max");
    if (bs.driven_of_slot[slot_of[jt.node]] >= 0)
      return InvalidInput(what + ": joint driven twice");
    bs.driven_of_slot[slot_of[jt.node]] = static_cast<int>(j);
    bs.slot_of_driven.push_back(slot_of[jt.node]);
    bs.dof_offset.push_back(dofs);
    dofs += rotation_dofs(jt) + (jt.translate ? 3 : 0);
  }
  bs.dofs = dofs;
  for (size_t i = 0; i < ns; ++i) {
    uint64_t bits = bs.parent_slot[i] >= 0 ? bs.driven_above[bs.parent_slot[i]] : 0;
    if (bs.driven_of_slot[i] >= 0) bits |= uint64_t{1} << bs.driven_of_slot[i];
    bs.driven_above[i] = bits;
  }
  // Rest world transforms (held for the slots nothing driven moves).
  bs.fixed_above.resize(ns);
  for (size_t i = 0; i < ns; ++i) {
    const Mat4 local = compose(bs.t0[i], bs.r0[i], bs.s0[i]);
    bs.fixed_above[i] =
        bs.parent_slot[i] >= 0 ? Mat4(bs.fixed_above[bs.parent_slot[i]] * local) : local;
  }
  // Influences; B from the joint with the most weight on the used points.
  bs.infl_offset.assign(n + 1, 0);
  std::vector<double> total(sk.joints.size(), 0.0);
  std::vector<int> entry_of(sk.joints.size(), -1);
  for (int i = 0; i < n; ++i) {
    for (const SkinInfluence& s : skin[i]) {
      if (!(s.weight > 0)) continue;
      if (entry_of[s.joint] < 0) {
        entry_of[s.joint] = static_cast<int>(bs.entry_slot.size());
        bs.entry_slot.push_back(slot_of[sk.joints[s.joint]]);
        bs.entry_ibm.push_back(s.joint < static_cast<int>(sk.inverse_bind.size())
                                   ? sk.inverse_bind[s.joint]
                                   : Mat4::Identity());
      }
      bs.infl_entry.push_back(entry_of[s.joint]);
      bs.infl_weight.push_back(s.weight);
      if (used[i]) total[s.joint] += s.weight;
    }
    bs.infl_offset[i + 1] = static_cast<int>(bs.infl_entry.size());
  }
  const int main_joint =
      static_cast<int>(std::max_element(total.begin(), total.end()) - total.begin());
  if (total[main_joint] <= 0)
    return InvalidInput("bone solver: expected at least one used, skinned correspondence point");
  const Mat4 b =
      bs.fixed_above[slot_of[sk.joints[main_joint]]] *
      (main_joint < static_cast<int>(sk.inverse_bind.size()) ? sk.inverse_bind[main_joint]
                                                             : Mat4::Identity());
  if (!(std::abs(b.topLeftCorner<3, 3>().determinant()) > 1e-300))
    return InvalidInput("bone solver: the bind transform of the main joint is singular");
  bs.bind_inverse = affine_inverse(b);
  // Rest residual and the scale tau_b from the rest Jacobian.
  bs.rest_error.setZero(3, n);
  Eigen::Matrix3Xd p0(3, n);
  const Eigen::VectorXd zero = Eigen::VectorXd::Zero(dofs);
  bone_pose(bs, zero.data(), std::vector<Mat4>(ns).data(), nullptr, &p0);
  bs.rest_error = rest - p0;
  Scratch sc(bs);
  Eigen::MatrixXd y0(3, n);
  y0 = rest;
  evaluate(bs, zero.data(), y0.data(), nullptr, sc, true, nullptr);
  for (int d = 0; d < dofs; ++d)
    if (!(sc.H(d, d) > 0)) {
      int j = 0;
      while (j + 1 < static_cast<int>(bs.dof_offset.size()) && bs.dof_offset[j + 1] <= d) ++j;
      return InvalidInput("solver.joints[" + str(j) + "]: joint '" +
                          c.nodes[st.joints[j].node].name +
                          "': none of its driving markers moves with it (expected markers "
                          "skinned to it or below it, or name them in \"markers\")");
    }
  bs.tau = sc.H.trace() / dofs;
  bs.l2 = st.l2 * bs.tau;
  bs.s = st.smoothing * bs.tau;
  return bs;
}

void bone_pose(const BoneSolver& bs, const double* dofs, Eigen::Matrix4d* world,
               const double* offsets, Eigen::Matrix3Xd* points) {
  forward(bs, dofs, world);
  if (!points) return;
  points->resize(3, bs.points);
  for (int i = 0; i < bs.points; ++i) {
    Vec3 v = bs.rest.col(i);
    if (offsets) v += Eigen::Map<const Vec3>(offsets + 3 * i);
    Vec3 p = bs.rest_error.col(i);
    for (int e = bs.infl_offset[i]; e < bs.infl_offset[i + 1]; ++e) {
      const int en = bs.infl_entry[e];
      const Mat4 k = bs.bind_inverse * world[bs.entry_slot[en]] * bs.entry_ibm[en];
      p += bs.infl_weight[e] * (k.topLeftCorner<3, 3>() * v + k.topRightCorner<3, 1>());
    }
    points->col(i) = p;
  }
}

void bone_point_linear(const BoneSolver& bs, const Eigen::Matrix4d* world, double* out) {
  for (int i = 0; i < bs.points; ++i) {
    Mat3 l = Mat3::Zero();
    for (int e = bs.infl_offset[i]; e < bs.infl_offset[i + 1]; ++e)
      l += bs.infl_weight[e] * (bs.bind_inverse * world[bs.entry_slot[bs.infl_entry[e]]] *
                                bs.entry_ibm[bs.infl_entry[e]])
                                   .topLeftCorner<3, 3>();
    Eigen::Map<Mat3>(out + 9 * i) = l;
  }
}

Eigen::Quaterniond bone_local_rotation(const BoneSolver& bs, int j, const double* dofs) {
  const BoneJoint& jt = bs.settings.joints[j];
  const double* d = dofs + bs.dof_offset[j];
  return (bs.r0[bs.slot_of_driven[j]] * (jt.hinge
                                             ? Eigen::Quaterniond(Eigen::AngleAxisd(d[0], jt.axis))
                                             : rotvec_quat(Vec3(d[0], d[1], d[2]))))
      .normalized();
}

Eigen::Vector3d bone_local_translation(const BoneSolver& bs, int j, const double* dofs) {
  const BoneJoint& jt = bs.settings.joints[j];
  Vec3 t = bs.t0[bs.slot_of_driven[j]];
  if (jt.translate) {
    const double* d = dofs + bs.dof_offset[j] + rotation_dofs(jt);
    t += Vec3(d[0], d[1], d[2]);
  }
  return t;
}

namespace {

// Per frame Gauss-Newton with backtracking, warm-started from the previous frame (or, with
// `warm`, from x itself). x: P x T in/out.
Status bone_frames(const BoneSolver& bs, const Eigen::MatrixXd& targets, const Eigen::MatrixXd* off,
                   const std::vector<Limit>& limits, bool warm, Scratch& sc, Eigen::MatrixXd& x,
                   BoneSolveReport& rep) {
  const int p = bs.dofs;
  const Eigen::Index frames = targets.cols();
  const double tol = bs.settings.tolerance;
  std::vector<uint8_t> fixed(p);
  Eigen::VectorXd step(p), trial(p);
  Eigen::LLT<Eigen::MatrixXd> llt(p);
  for (Eigen::Index t = 0; t < frames; ++t) {
    if (t > 0 && !warm) x.col(t) = x.col(t - 1);
    double* xt = x.col(t).data();
    clamp(limits, xt);
    const double* y = targets.col(t).data();
    const double* o = off ? off->col(t).data() : nullptr;
    int valid = 0;
    double cost = evaluate(bs, xt, y, o, sc, true, &valid);
    if (valid == 0 && bs.l2 == 0)
      return InvalidInput("targets: frame " + str(t) +
                          ": every marker that drives the joints is "
                          "missing (expected at least one, or l2 > 0)");
    int it = 0;
    for (; it < bs.settings.max_iterations; ++it) {
      std::fill(fixed.begin(), fixed.end(), 0);
      fix_active(limits, xt, sc.H, sc.g, fixed);
      llt.compute(sc.H);
      const Eigen::VectorXd dd = llt.matrixLLT().diagonal().cwiseAbs2();
      step = llt.solve(sc.g);
      if (llt.info() != Eigen::Success ||
          !(dd.minCoeff() > 1e-12 * std::max(dd.maxCoeff(), bs.tau)) || !step.allFinite())
        return InvalidInput("targets: frame " + str(t) +
                            ": the driving markers do not determine "
                            "the joints (expected more markers, or l2 > 0)");
      // The full step almost always descends; its evaluation carries the next Jacobian.
      double scale = 1, new_cost = cost;
      bool accepted = false;
      for (int bt = 0; bt < 20; ++bt, scale *= 0.5) {
        trial = Eigen::Map<Eigen::VectorXd>(xt, p) + scale * step;
        clamp(limits, trial.data());
        new_cost = evaluate(bs, trial.data(), y, o, sc, bt == 0, nullptr);
        if (new_cost <= cost * (1 + 1e-12) + 1e-300) {
          accepted = true;
          break;
        }
      }
      const double moved = (trial - Eigen::Map<Eigen::VectorXd>(xt, p)).cwiseAbs().maxCoeff();
      if (!accepted) {  // no descent left: at the minimum to rounding
        evaluate(bs, xt, y, o, sc, true, nullptr);
        break;
      }
      Eigen::Map<Eigen::VectorXd>(xt, p) = trial;
      if (scale < 1) new_cost = evaluate(bs, xt, y, o, sc, true, nullptr);
      cost = new_cost;
      if (moved < tol) {
        ++it;
        break;
      }
    }
    if (it >= bs.settings.max_iterations) rep.converged = false;
    rep.iterations = std::max(rep.iterations, it);
    rep.mean_iterations += it;
  }
  return Status::Ok();
}

// s > 0: Gauss-Newton over the clip from x, block tridiagonal in time (block Thomas). x: P x T
// in/out.
Status bone_clip(const BoneSolver& bs, const Eigen::MatrixXd& targets, const Eigen::MatrixXd* off,
                 const std::vector<Limit>& limits, Scratch& sc, Eigen::MatrixXd& x,
                 BoneSolveReport& rep) {
  const int p = bs.dofs;
  const Eigen::Index frames = targets.cols();
  const double tol = bs.settings.tolerance;
  std::vector<Eigen::MatrixXd> hinv(frames);  // (H_t - E Hinv_{t-1} E)^-1, P x P
  Eigen::MatrixXd dhat(p, frames), g(p, frames), delta(p, frames);
  std::vector<uint8_t> fixed_all(p * frames);
  auto clip_cost = [&](const Eigen::MatrixXd& xx) {
    double cst = 0;
    for (Eigen::Index t = 0; t < frames; ++t) {
      cst += evaluate(bs, xx.col(t).data(), targets.col(t).data(),
                      off ? off->col(t).data() : nullptr, sc, false, nullptr);
      if (t > 0) cst += bs.s * (xx.col(t) - xx.col(t - 1)).squaredNorm();
    }
    return cst;
  };
  double cost = clip_cost(x);
  int it = 0;
  bool done = false;
  for (; it < bs.settings.max_iterations && !done; ++it) {
    // Forward sweep: build each frame's block and eliminate the previous one.
    for (Eigen::Index t = 0; t < frames; ++t) {
      evaluate(bs, x.col(t).data(), targets.col(t).data(), off ? off->col(t).data() : nullptr, sc,
               true, nullptr);
      const double ct = (t == 0 || t == frames - 1) ? 1.0 : 2.0;
      sc.H.diagonal().array() += bs.s * ct;
      Eigen::VectorXd gt = sc.g - bs.s * ct * x.col(t);
      if (t > 0) gt += bs.s * x.col(t - 1);
      if (t + 1 < frames) gt += bs.s * x.col(t + 1);
      uint8_t* fx = &fixed_all[p * t];
      std::fill(fx, fx + p, 0);
      std::vector<uint8_t> fv(p, 0);
      fix_active(limits, x.col(t).data(), sc.H, gt, fv);
      std::copy(fv.begin(), fv.end(), fx);
      if (t > 0) {
        // E = -s diag(free in both frames).
        const uint8_t* fp = &fixed_all[p * (t - 1)];
        Eigen::VectorXd e(p);
        for (int d = 0; d < p; ++d) e[d] = (fx[d] || fp[d]) ? 0.0 : -bs.s;
        sc.H -= e.asDiagonal() * hinv[t - 1] * e.asDiagonal();
        gt -= e.asDiagonal() * (hinv[t - 1] * dhat.col(t - 1));
      }
      hinv[t] = sc.H.ldlt().solve(Eigen::MatrixXd::Identity(p, p));
      dhat.col(t) = gt;
    }
    // Back substitution.
    for (Eigen::Index t = frames - 1; t >= 0; --t) {
      Eigen::VectorXd rhs = dhat.col(t);
      if (t + 1 < frames) {
        const uint8_t* fx = &fixed_all[p * t];
        const uint8_t* fn = &fixed_all[p * (t + 1)];
        for (int d = 0; d < p; ++d)
          if (!fx[d] && !fn[d]) rhs[d] += bs.s * delta(d, t + 1);
      }
      delta.col(t) = hinv[t] * rhs;
    }
    if (!delta.allFinite())
      return InvalidInput(
          "targets: the driving markers do not determine the joints over the "
          "clip (expected more markers, or l2 > 0)");
    double scale = 1;
    bool accepted = false;
    Eigen::MatrixXd trial_x;
    for (int bt = 0; bt < 20; ++bt, scale *= 0.5) {
      trial_x = x + scale * delta;
      for (Eigen::Index t = 0; t < frames; ++t) clamp(limits, trial_x.col(t).data());
      const double c2 = clip_cost(trial_x);
      if (c2 <= cost * (1 + 1e-12) + 1e-300) {
        cost = c2;
        accepted = true;
        break;
      }
    }
    if (!accepted) break;
    const double moved = (trial_x - x).cwiseAbs().maxCoeff();
    x = std::move(trial_x);
    if (moved < tol) done = true;
  }
  if (!done && it >= bs.settings.max_iterations) rep.converged = false;
  rep.iterations += it;
  return Status::Ok();
}

// The report's fit over the used points, jitter of the dofs and limits hit.
void bone_fit_report(const BoneSolver& bs, const Eigen::MatrixXd& targets,
                     const Eigen::MatrixXd* off, const std::vector<Limit>& limits,
                     const Eigen::MatrixXd& x, BoneSolveReport& rep) {
  const int n = bs.points, p = bs.dofs;
  const Eigen::Index frames = targets.cols();
  double sum = 0, mx = 0;
  long count = 0;
  std::vector<Mat4> world(bs.nodes.size());
  Eigen::Matrix3Xd pts;
  for (Eigen::Index t = 0; t < frames; ++t) {
    bone_pose(bs, x.col(t).data(), world.data(), off ? off->col(t).data() : nullptr, &pts);
    for (int i = 0; i < n; ++i) {
      if (!bs.used[i]) continue;
      const Vec3 yi = targets.block<3, 1>(3 * i, t);
      if (yi.hasNaN()) {
        ++rep.missing_markers;
        continue;
      }
      const double d = (yi - pts.col(i)).norm();
      sum += d * d, mx = std::max(mx, d), ++count;
    }
    for (const Limit& l : limits)
      if (x(l.dof, t) <= l.lo + 1e-12 || x(l.dof, t) >= l.hi - 1e-12) ++rep.active_limits;
  }
  rep.fit_rmse_mm = count ? std::sqrt(sum / count) : 0;
  rep.max_error_mm = mx;
  if (frames > 2 && p > 0) {
    double j = 0;
    for (Eigen::Index t = 1; t + 1 < frames; ++t)
      j += (x.col(t + 1) - 2 * x.col(t) + x.col(t - 1)).cwiseAbs().sum();
    rep.jitter = j / (double(p) * double(frames - 2));
  }
}

}  // namespace

Status bone_solve(const BoneSolver& bs, const Eigen::MatrixXd& targets, const Eigen::MatrixXd* off,
                  Eigen::MatrixXd& x, bool warm, BoneSolveReport* report) {
  const int n = bs.points, p = bs.dofs;
  if (targets.rows() != 3 * n)
    return InvalidInput("targets: expected 3N = " + str(3 * n) + " rows, found " +
                        str(targets.rows()));
  const Eigen::Index frames = targets.cols();
  if (off && (off->rows() != 3 * n || off->cols() != frames))
    return InvalidInput("rest offsets: expected 3N x T");
  if (!warm || x.rows() != p || x.cols() != frames) x.setZero(p, frames);
  for (Eigen::Index i = 0; i < targets.size(); ++i)
    if (std::isinf(targets.data()[i]))
      return InvalidInput("targets: frame " + str(i / (3 * n)) +
                          ": an infinite coordinate "
                          "(expected finite mm, or NaN for missing)");
  BoneSolveReport rep;
  const std::vector<Limit> limits = limits_of(bs);
  Scratch sc(bs);
  RIGCAST_RETURN_IF_ERROR(bone_frames(bs, targets, off, limits, warm, sc, x, rep));
  if (bs.s > 0 && frames > 1)
    RIGCAST_RETURN_IF_ERROR(bone_clip(bs, targets, off, limits, sc, x, rep));
  rep.mean_iterations /= std::max<Eigen::Index>(frames, 1);
  if (report) {
    bone_fit_report(bs, targets, off, limits, x, rep);
    *report = rep;
  }
  return Status::Ok();
}

}  // namespace rigcast
