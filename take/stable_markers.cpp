#include "rigcast/take/stable_markers.h"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <limits>

namespace rigcast {

Expected<StableMarkerChoice> stable_markers(const MarkerTake& take,
                                            const std::vector<std::string>& candidates,
                                            double tolerance_mm, int most) {
  const int c = static_cast<int>(candidates.size());
  if (c < 3)
    return InvalidInput("stable markers: expected at least 3 candidates, found " +
                        std::to_string(c));
  std::vector<int> index(c);
  for (int i = 0; i < c; ++i) {
    const auto it = std::find(take.names.begin(), take.names.end(), candidates[i]);
    if (it == take.names.end())
      return InvalidInput("stable markers: marker '" + candidates[i] +
                          "': expected in the take, not found");
    index[i] = static_cast<int>(it - take.names.begin());
  }
  // RMS change of every pair's distance about its mean (mm); +inf for a pair never seen.
  const double inf = std::numeric_limits<double>::infinity();
  std::vector<double> change(static_cast<size_t>(c) * c, 0.0);
  for (int a = 0; a < c; ++a)
    for (int b = a + 1; b < c; ++b) {
      // Two passes (mean, then spread): distances of ~100 mm changing by microns.
      auto distance = [&](int f) {
        return (take.positions.block<3, 1>(3 * index[a], f) -
                take.positions.block<3, 1>(3 * index[b], f))
            .norm();
      };
      auto seen = [&](int f) { return take.valid(index[a], f) && take.valid(index[b], f); };
      double sum = 0;
      int n = 0;
      for (int f = 0; f < take.frame_count(); ++f)
        if (seen(f)) sum += distance(f), ++n;
      const double mean = n ? sum / n : 0;
      double sq = 0;
      for (int f = 0; f < take.frame_count(); ++f)
        if (seen(f)) sq += (distance(f) - mean) * (distance(f) - mean);
      // A pair seen in few frames would look rigid for want of evidence.
      const double v = n > 1 && 2 * n >= take.frame_count() ? std::sqrt(sq / n) : inf;
      change[a * c + b] = change[b * c + a] = v;
    }
  // The most rigid triple: the smallest sum of its three pairs.
  double best = inf;
  int ta = -1, tb = -1, tc = -1;
  for (int a = 0; a < c; ++a)
    for (int b = a + 1; b < c; ++b)
      for (int d = b + 1; d < c; ++d) {
        const double s = change[a * c + b] + change[a * c + d] + change[b * c + d];
        if (s < best) best = s, ta = a, tb = b, tc = d;
      }
  if (!(best < inf))
    return InvalidInput("stable markers: no three candidates are seen together in the take");
  std::vector<int> chosen = {ta, tb, tc};
  // Then the candidate with the smallest worst change to the chosen, while within tolerance.
  while (static_cast<int>(chosen.size()) < most) {
    int pick = -1;
    double pick_worst = inf;
    for (int k = 0; k < c; ++k) {
      if (std::find(chosen.begin(), chosen.end(), k) != chosen.end()) continue;
      double worst = 0;
      for (int j : chosen) worst = std::max(worst, change[k * c + j]);
      if (worst < pick_worst) pick_worst = worst, pick = k;
    }
    if (pick < 0 || !(pick_worst <= tolerance_mm)) break;
    chosen.push_back(pick);
  }
  // A thin set (its second extent under half its first: a row across the forehead) leaves the
  // head's nod poorly fixed, and at the mouth 100 mm below that error is what the solve sees.
  // So while it is thin, the candidate that widens it most joins, if its distance changes stay
  // within a looser bound (4x the tolerance, or twice the set's own worst): on the AnimFace
  // speech take the nose bridge halves the fit error of every solve.
  std::vector<Eigen::Vector3d> mean(c, Eigen::Vector3d::Zero());
  for (int k = 0; k < c; ++k) {
    int n = 0;
    for (int f = 0; f < take.frame_count(); ++f)
      if (take.valid(index[k], f)) mean[k] += take.positions.block<3, 1>(3 * index[k], f), ++n;
    mean[k] /= std::max(1, n);
  }
  auto extents = [&](const std::vector<int>& set) {
    Eigen::Vector3d centre = Eigen::Vector3d::Zero();
    for (int k : set) centre += mean[k];
    centre /= static_cast<double>(set.size());
    Eigen::Matrix3d scatter = Eigen::Matrix3d::Zero();
    for (int k : set) scatter += (mean[k] - centre) * (mean[k] - centre).transpose();
    Eigen::Vector3d ev = Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(scatter).eigenvalues();
    return Eigen::Vector2d(std::sqrt(std::max(0.0, ev[2])), std::sqrt(std::max(0.0, ev[1])));
  };
  double own_worst = 0;
  for (int a : chosen)
    for (int b : chosen)
      if (a != b) own_worst = std::max(own_worst, change[a * c + b]);
  const double loose = std::max(4 * tolerance_mm, 2 * own_worst);
  while (static_cast<int>(chosen.size()) < most) {
    const Eigen::Vector2d e = extents(chosen);
    if (e[1] >= 0.5 * e[0]) break;
    int pick = -1;
    double pick_width = e[1];
    for (int k = 0; k < c; ++k) {
      if (std::find(chosen.begin(), chosen.end(), k) != chosen.end()) continue;
      double worst = 0;
      for (int j : chosen) worst = std::max(worst, change[k * c + j]);
      if (!(worst <= loose)) continue;
      std::vector<int> with = chosen;
      with.push_back(k);
      const double width = extents(with)[1];
      if (width > pick_width) pick_width = width, pick = k;
    }
    if (pick < 0) break;
    chosen.push_back(pick);
  }
  std::sort(chosen.begin(), chosen.end());
  StableMarkerChoice out;
  for (int k : chosen) {
    double sq = 0;
    for (int j : chosen)
      if (j != k) sq += change[k * c + j] * change[k * c + j];
    out.markers.push_back(candidates[k]);
    out.distance_change_mm.push_back(std::sqrt(sq / (chosen.size() - 1)));
  }
  return out;
}

}  // namespace rigcast
