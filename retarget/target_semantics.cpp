#include "rigcast/retarget/target_semantics.h"

#include <Eigen/QR>
#include <algorithm>
#include <cstdint>
#include <set>

#include "rigcast/rig/arkit_names.h"

namespace rigcast {

Eigen::VectorXd nnls(const Eigen::MatrixXd& a, const Eigen::VectorXd& b) {
  const Eigen::Index n = a.cols();
  Eigen::VectorXd x = Eigen::VectorXd::Zero(n);
  std::vector<uint8_t> passive(n, 0);
  const double tol = 1e-10 * std::max(1.0, a.cwiseAbs().maxCoeff() * b.cwiseAbs().maxCoeff());
  // Lawson & Hanson (1974): grow the passive set by the most negative gradient, solve on it,
  // step back to feasibility when a passive coefficient would go negative.
  for (int outer = 0; outer < 3 * n + 3; ++outer) {
    const Eigen::VectorXd w = a.transpose() * (b - a * x);
    Eigen::Index j = -1;
    for (Eigen::Index i = 0; i < n; ++i)
      if (!passive[i] && w[i] > tol && (j < 0 || w[i] > w[j])) j = i;
    if (j < 0) break;
    passive[j] = 1;
    for (int inner = 0; inner < 3 * n + 3; ++inner) {
      std::vector<Eigen::Index> p;
      for (Eigen::Index i = 0; i < n; ++i)
        if (passive[i]) p.push_back(i);
      Eigen::MatrixXd ap(a.rows(), p.size());
      for (size_t k = 0; k < p.size(); ++k) ap.col(k) = a.col(p[k]);
      const Eigen::VectorXd zp = ap.colPivHouseholderQr().solve(b);
      bool feasible = true;
      for (Eigen::Index k = 0; k < zp.size(); ++k) feasible = feasible && zp[k] > 0;
      if (feasible) {
        x.setZero();
        for (size_t k = 0; k < p.size(); ++k) x[p[k]] = zp[k];
        break;
      }
      double alpha = 1;
      for (size_t k = 0; k < p.size(); ++k)
        if (zp[k] <= 0 && x[p[k]] - zp[k] > 0) alpha = std::min(alpha, x[p[k]] / (x[p[k]] - zp[k]));
      for (size_t k = 0; k < p.size(); ++k) {
        x[p[k]] += alpha * (zp[k] - x[p[k]]);
        if (x[p[k]] <= 1e-14) x[p[k]] = 0, passive[p[k]] = 0;
      }
    }
  }
  return x;
}

TargetSemantics target_semantics(const CharacterMesh& mesh, const Eigen::MatrixXd& D,
                                 const std::vector<int>& solved, bool hold_compounds,
                                 double opposed) {
  TargetSemantics s;
  const int k = static_cast<int>(mesh.targets.size());
  s.arkit.assign(k, -1);
  for (int i = 0; i < k; ++i) s.arkit[i] = arkit_match(mesh.targets[i].name).index;
  std::set<int> seen;
  for (int i : solved)
    if (s.arkit[i] >= 0) seen.insert(s.arkit[i]);
  s.arkit_base = 2 * static_cast<int>(seen.size()) >= kArkitShapes;
  // Face markers cannot see the eyeballs or the tongue: what eyeLook* and tongueOut would
  // take is lid and lip motion other shapes mean.
  auto unseen = [&](int i) {
    const std::string n = s.arkit[i] >= 0 ? arkit_name(s.arkit[i]) : "";
    return n.rfind("eyeLook", 0) == 0 || n == "tongueOut";
  };
  if (s.arkit_base && hold_compounds)
    for (int i : solved)
      if (s.arkit[i] < 0 || unseen(i)) s.compounds.push_back(i);
  if (!s.arkit_base && hold_compounds) {
    // No vocabulary to go by: a target that a non-negative combination of the others matches
    // at the markers (within 15% of its delta) is a compound; the largest deltas are tried
    // first, so of two copies the bigger goes and a viseme goes before the shapes it is made of.
    std::vector<int> order = solved, base = solved;
    std::stable_sort(order.begin(), order.end(),
                     [&](int a, int b) { return D.col(a).norm() > D.col(b).norm(); });
    for (int i : order) {
      std::vector<int> others;
      for (int j : base)
        if (j != i) others.push_back(j);
      if (others.empty()) break;
      Eigen::MatrixXd a(D.rows(), others.size());
      for (size_t k = 0; k < others.size(); ++k) a.col(k) = D.col(others[k]);
      const Eigen::VectorXd x = nnls(a, D.col(i));
      if ((D.col(i) - a * x).norm() < 0.15 * D.col(i).norm()) {
        s.compounds.push_back(i);
        base.erase(std::find(base.begin(), base.end(), i));
      }
    }
    std::sort(s.compounds.begin(), s.compounds.end());
  }
  std::vector<int> free;
  for (int i : solved)
    if (!std::binary_search(s.compounds.begin(), s.compounds.end(), i)) free.push_back(i);
  auto add = [&](int a, int b, bool named) {
    const double aa = D.col(a).squaredNorm(), bb = D.col(b).squaredNorm();
    const double ab = D.col(a).dot(D.col(b));
    Antagonist p;
    p.a = a, p.b = b, p.named = named;
    p.b_in_a = aa > 0 ? std::max(0.0, -ab / aa) : 0;
    p.a_in_b = bb > 0 ? std::max(0.0, -ab / bb) : 0;
    s.antagonists.push_back(p);
  };
  const int jaw_open = arkit_match("jawOpen").index, mouth_close = arkit_match("mouthClose").index;
  for (size_t x = 0; x < free.size(); ++x)
    for (size_t y = x + 1; y < free.size(); ++y) {
      const int a = free[x], b = free[y];
      bool named = false;
      for (const auto& [p, q] : arkit_antagonists())
        named =
            named || (s.arkit[a] == p && s.arkit[b] == q) || (s.arkit[a] == q && s.arkit[b] == p);
      const double na = D.col(a).norm(), nb = D.col(b).norm();
      // ARKit's mouthClose is defined on an open jaw (the lips meet while it is open): the two
      // oppose at the lips by design and work together.
      const bool together = (s.arkit[a] == jaw_open && s.arkit[b] == mouth_close) ||
                            (s.arkit[a] == mouth_close && s.arkit[b] == jaw_open);
      const bool apart =
          !together && na > 0 && nb > 0 && D.col(a).dot(D.col(b)) < opposed * na * nb;
      if (named || apart) add(a, b, named);
    }
  return s;
}

void resolve_antagonists(const std::vector<Antagonist>& pairs, Eigen::MatrixXd& w) {
  for (const Antagonist& p : pairs)
    for (Eigen::Index f = 0; f < w.cols(); ++f) {
      double& a = w(p.a, f);
      double& b = w(p.b, f);
      if (a <= 0 || b <= 0) continue;
      if (a >= b) {
        a = std::max(0.0, a - p.b_in_a * b);
        b = 0;
      } else {
        b = std::max(0.0, b - p.a_in_b * a);
        a = 0;
      }
    }
}

}  // namespace rigcast
