#include "rigcast/rig/keyframe_reduction.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <utility>

namespace rigcast {
namespace {

constexpr double kDegrees = 180.0 / 3.14159265358979323846;

// The playback at frame t between keys a < b, and its distance from the value at t.
struct WeightError {
  const Eigen::MatrixXd& v;
  double operator()(int a, int b, int t) const {
    const double u = static_cast<double>(t - a) / (b - a);
    return ((1 - u) * v.col(a) + u * v.col(b) - v.col(t)).cwiseAbs().maxCoeff();
  }
};

struct RotationError {
  const Eigen::Matrix4Xd& v;
  double operator()(int a, int b, int t) const {
    const double u = static_cast<double>(t - a) / (b - a);
    const Eigen::Quaterniond qa(v(3, a), v(0, a), v(1, a), v(2, a));
    const Eigen::Quaterniond qb(v(3, b), v(0, b), v(1, b), v(2, b));
    const Eigen::Quaterniond qt(v(3, t), v(0, t), v(1, t), v(2, t));
    return qa.slerp(u, qb).angularDistance(qt) * kDegrees;  // shortest path, as players slerp
  }
};

struct TranslationError {
  const Eigen::Matrix3Xd& v;
  double mm_per_unit;
  double operator()(int a, int b, int t) const {
    const double u = static_cast<double>(t - a) / (b - a);
    return ((1 - u) * v.col(a) + u * v.col(b) - v.col(t)).norm() * mm_per_unit;
  }
};

// Ramer-Douglas-Peucker over frames 0..n-1: split each span at its worst frame until every
// frame is within `tol` of the playback between the span's ends. Iterative (no recursion depth
// to overflow on long clips); spans are taken left to right, so the result is deterministic.
template <typename Error>
std::vector<int> rdp_keys(int n, double tol, const Error& error) {
  std::vector<int> keys;
  if (n <= 0) return keys;
  if (n == 1 || !(tol > 0)) {
    for (int t = 0; t < n; ++t) keys.push_back(t);
    return keys;
  }
  std::vector<uint8_t> keep(static_cast<size_t>(n), 0);
  keep[0] = keep[n - 1] = 1;
  std::vector<std::pair<int, int>> spans = {{0, n - 1}};
  while (!spans.empty()) {
    const auto [a, b] = spans.back();
    spans.pop_back();
    double worst = -1;
    int at = -1;
    for (int t = a + 1; t < b; ++t)
      if (const double e = error(a, b, t); e > worst) worst = e, at = t;
    if (at < 0 || worst <= tol) continue;
    keep[at] = 1;
    spans.emplace_back(at, b);
    spans.emplace_back(a, at);
  }
  for (int t = 0; t < n; ++t)
    if (keep[t]) keys.push_back(t);
  return keys;
}

// The largest deviation over frames of playback between consecutive keys (all frames: 0).
template <typename Error>
double deviation(const std::vector<int>& keys, const Error& error) {
  double worst = 0;
  for (size_t i = 1; i < keys.size(); ++i)
    for (int t = keys[i - 1] + 1; t < keys[i]; ++t)
      worst = std::max(worst, error(keys[i - 1], keys[i], t));
  return worst;
}

int64_t count(const std::vector<int>& keys, int frames) {
  return keys.empty() ? frames : static_cast<int64_t>(keys.size());
}

}  // namespace

KeyReport reduce_keys(AnimationClip& clip, const KeyTolerance& tol) {
  KeyReport r;
  const int n = clip.frames;
  for (auto& w : clip.weights) {
    r.keys_before += n;
    w.keys = rdp_keys(n, tol.weight, WeightError{w.values});
  }
  for (auto& q : clip.rotations) {
    r.keys_before += n;
    q.keys = rdp_keys(n, tol.degrees, RotationError{q.values});
  }
  for (auto& tr : clip.translations) {
    r.keys_before += n;
    tr.keys = rdp_keys(n, tol.mm, TranslationError{tr.values, tol.mm_per_unit});
  }
  const KeyReport d = key_deviation(clip, tol);
  r.keys_after = d.keys_after;
  r.weight_error = d.weight_error;
  r.degrees_error = d.degrees_error;
  r.mm_error = d.mm_error;
  return r;
}

KeyReport key_deviation(const AnimationClip& clip, const KeyTolerance& tol) {
  KeyReport r;
  const int n = clip.frames;
  for (const auto& w : clip.weights) {
    r.keys_before += n;
    r.keys_after += count(w.keys, n);
    r.weight_error = std::max(r.weight_error, deviation(w.keys, WeightError{w.values}));
  }
  for (const auto& q : clip.rotations) {
    r.keys_before += n;
    r.keys_after += count(q.keys, n);
    r.degrees_error = std::max(r.degrees_error, deviation(q.keys, RotationError{q.values}));
  }
  for (const auto& tr : clip.translations) {
    r.keys_before += n;
    r.keys_after += count(tr.keys, n);
    r.mm_error =
        std::max(r.mm_error, deviation(tr.keys, TranslationError{tr.values, tol.mm_per_unit}));
  }
  return r;
}

}  // namespace rigcast
