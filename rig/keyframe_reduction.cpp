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
// *worst: the largest deviation over the spans kept, which is the playback's over all frames.
template <typename Error>
std::vector<int> rdp_keys(int n, double tol, const Error& error, double* worst) {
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
    double span_worst = -1;
    int at = -1;
    for (int t = a + 1; t < b; ++t)
      if (const double e = error(a, b, t); e > span_worst) span_worst = e, at = t;
    if (at < 0 || span_worst <= tol) {
      *worst = std::max(*worst, span_worst);
      continue;
    }
    keep[at] = 1;
    spans.emplace_back(at, b);
    spans.emplace_back(a, at);
  }
  for (int t = 0; t < n; ++t)
    if (keep[t]) keys.push_back(t);
  return keys;
}

}  // namespace

KeyReport reduce_keys(AnimationClip& clip, const KeyTolerance& tol) {
  KeyReport r;
  const int n = clip.frames;
  for (auto& w : clip.weights) {
    w.keys = rdp_keys(n, tol.weight, WeightError{w.values}, &r.weight_error);
    r.keys_after += static_cast<int64_t>(w.keys.size());
  }
  for (auto& q : clip.rotations) {
    q.keys = rdp_keys(n, tol.degrees, RotationError{q.values}, &r.degrees_error);
    r.keys_after += static_cast<int64_t>(q.keys.size());
  }
  for (auto& tr : clip.translations) {
    tr.keys = rdp_keys(n, tol.mm, TranslationError{tr.values, tol.mm_per_unit}, &r.mm_error);
    r.keys_after += static_cast<int64_t>(tr.keys.size());
  }
  r.keys_before =
      static_cast<int64_t>(n) *
      static_cast<int64_t>(clip.weights.size() + clip.rotations.size() + clip.translations.size());
  return r;
}

}  // namespace rigcast
