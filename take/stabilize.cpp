#include "rigcast/take/stabilize.h"

#include <oneapi/tbb/blocked_range.h>
#include <oneapi/tbb/parallel_for.h>

#include <algorithm>
#include <cmath>
#include <set>

#include "rigcast/take/rigid_fit.h"

namespace rigcast {
namespace {

constexpr int kReferenceRefinements = 2;
constexpr size_t kBlockFrames = 1024;

Expected<std::vector<int>> stable_indices(const MarkerTake& take,
                                          const std::vector<std::string>& stable_markers) {
  if (stable_markers.size() < 3)
    return InvalidInput("stable markers: need at least 3, found " +
                        std::to_string(stable_markers.size()));
  std::set<std::string> seen;
  std::vector<int> idx;
  for (const std::string& name : stable_markers) {
    if (!seen.insert(name).second)
      return InvalidInput("stable markers: '" + name + "' is listed twice");
    auto it = std::find(take.names.begin(), take.names.end(), name);
    if (it == take.names.end())
      return InvalidInput("stable markers: no marker named '" + name + "' in the take");
    idx.push_back(static_cast<int>(it - take.names.begin()));
  }
  return idx;
}

Eigen::Matrix3Xd stable_shape(const MarkerTake& take, const std::vector<int>& idx, int frame) {
  Eigen::Matrix3Xd shape(3, idx.size());
  for (size_t j = 0; j < idx.size(); ++j)
    shape.col(j) = take.positions.block<3, 1>(3 * idx[j], frame);
  return shape;
}

}  // namespace

Expected<Eigen::Matrix3Xd> stable_reference(const MarkerTake& take,
                                            const std::vector<std::string>& stable_markers) {
  auto idx = stable_indices(take, stable_markers);
  if (!idx.ok()) return idx.status();
  std::vector<int> frames;
  for (int f = 0; f < take.frame_count(); ++f) {
    bool all = true;
    for (int m : *idx) all = all && take.valid(m, f) != 0;
    if (all) frames.push_back(f);
  }
  if (frames.empty())
    return InvalidInput("stable reference: no frame has all " +
                        std::to_string(stable_markers.size()) + " stable markers valid");
  const Eigen::Index s = static_cast<Eigen::Index>(idx->size());
  // Sums over fixed blocks of frames, added in order: parallel, yet independent of threads.
  const size_t blocks = (frames.size() + kBlockFrames - 1) / kBlockFrames;
  auto mean_shape = [&](const Eigen::Matrix3Xd* onto) -> Expected<Eigen::Matrix3Xd> {
    std::vector<Eigen::Matrix3Xd> sums(blocks, Eigen::Matrix3Xd::Zero(3, s));
    std::vector<uint8_t> failed(blocks, 0);
    tbb::parallel_for(size_t(0), blocks, [&](size_t b) {
      const size_t end = std::min(frames.size(), (b + 1) * kBlockFrames);
      for (size_t i = b * kBlockFrames; i < end; ++i) {
        const Eigen::Matrix3Xd shape = stable_shape(take, *idx, frames[i]);
        if (!onto) {
          sums[b] += shape;
          continue;
        }
        auto fit = rigid_fit(shape, *onto);
        if (!fit.ok()) {
          failed[b] = 1;
          return;
        }
        sums[b] += fit->apply(shape);
      }
    });
    Eigen::Matrix3Xd total = Eigen::Matrix3Xd::Zero(3, s);
    for (size_t b = 0; b < blocks; ++b) {
      if (failed[b])
        return InvalidInput("stable reference: the stable markers are collinear in a frame");
      total += sums[b];
    }
    return Eigen::Matrix3Xd(total / static_cast<double>(frames.size()));
  };
  auto mean = mean_shape(nullptr);
  for (int iter = 0; mean.ok() && iter < kReferenceRefinements; ++iter) {
    const Eigen::Matrix3Xd current = *mean;
    mean = mean_shape(&current);
  }
  if (!mean.ok()) return mean.status();
  const Eigen::Matrix3Xd centred = mean->colwise() - mean->rowwise().mean();
  if (!rigid_fit(centred, centred).ok())
    return InvalidInput("stable reference: the mean stable shape is collinear");
  return *mean;
}

Expected<StabilizeReport> stabilize(MarkerTake& take,
                                    const std::vector<std::string>& stable_markers,
                                    const Eigen::Matrix3Xd& reference) {
  auto idx_or = stable_indices(take, stable_markers);
  if (!idx_or.ok()) return idx_or.status();
  const std::vector<int>& idx = *idx_or;
  if (reference.cols() != static_cast<Eigen::Index>(idx.size()))
    return InvalidInput("stabilise: the reference has " + std::to_string(reference.cols()) +
                        " points for " + std::to_string(idx.size()) + " stable markers");
  if (!reference.allFinite()) return InvalidInput("stabilise: the reference is not finite");

  const int n = take.frame_count();
  const int m_count = take.marker_count();
  std::vector<uint8_t> excluded(n, 0);
  std::vector<double> sq_sum(n, 0.0), sq_max(n, 0.0);
  std::vector<int> samples(n, 0);
  std::vector<Eigen::Quaterniond> head(n, Eigen::Quaterniond::Identity());
  tbb::parallel_for(tbb::blocked_range<int>(0, n, 256), [&](const tbb::blocked_range<int>& r) {
    Eigen::Matrix3Xd src, dst;
    for (int f = r.begin(); f != r.end(); ++f) {
      int valid = 0;
      for (int m : idx) valid += take.valid(m, f) != 0;
      bool ok = valid >= 3;
      RigidFit fit;
      if (ok) {
        src.resize(3, valid);
        dst.resize(3, valid);
        for (size_t j = 0, c = 0; j < idx.size(); ++j) {
          if (!take.valid(idx[j], f)) continue;
          src.col(c) = take.positions.block<3, 1>(3 * idx[j], f);
          dst.col(c) = reference.col(j);
          ++c;
        }
        auto fitted = rigid_fit(src, dst);
        ok = fitted.ok();
        if (ok) fit = *fitted;
      }
      if (!ok) {
        excluded[f] = 1;
        for (int m = 0; m < m_count; ++m) set_missing(take, m, f);
        continue;
      }
      head[f] = Eigen::Quaterniond(fit.rotation.transpose()).normalized();
      for (int m = 0; m < m_count; ++m) {
        if (!take.valid(m, f)) continue;
        auto p = take.positions.block<3, 1>(3 * m, f);
        p = fit.rotation * p + fit.translation;
      }
      for (size_t j = 0; j < idx.size(); ++j) {
        if (!take.valid(idx[j], f)) continue;
        const double d2 =
            (take.positions.block<3, 1>(3 * idx[j], f) - reference.col(j)).squaredNorm();
        sq_sum[f] += d2;
        sq_max[f] = std::max(sq_max[f], d2);
        ++samples[f];
      }
    }
  });

  StabilizeReport report;
  report.frames = n;
  double total = 0.0, worst = 0.0;
  int64_t count = 0;
  for (int f = 0; f < n; ++f) {
    if (excluded[f]) report.excluded_frames.push_back(f);
    total += sq_sum[f];
    worst = std::max(worst, sq_max[f]);
    count += samples[f];
  }
  report.residual_rms_mm = count ? std::sqrt(total / static_cast<double>(count)) : 0.0;
  report.residual_max_mm = std::sqrt(worst);
  report.head = std::move(head);
  return report;
}

}  // namespace rigcast
