#include "rigcast/take/neutral_frame.h"

#include <algorithm>
#include <cmath>
#include <vector>

#include "rigcast/take/rigid_fit.h"

namespace rigcast {

Expected<NeutralFrame> neutral_frame(const MarkerTake& take, const std::string& file, int asked) {
  const int markers = take.marker_count();
  const auto frames = static_cast<int>(take.frame_count());
  if (markers < 3)
    return InvalidInput(file + ": markers: expected at least 3 to find a neutral frame, found " +
                        std::to_string(markers));
  // The markers seen in at least half the frames (a marker lost for good must not rule out
  // every frame), and the frames that have all of them.
  std::vector<int> used;
  for (int m = 0; m < markers; ++m)
    if (2 * take.valid.row(m).count() >= frames) used.push_back(m);
  std::vector<int> complete;
  for (int f = 0; f < frames; ++f)
    if (std::all_of(used.begin(), used.end(), [&](int m) { return take.valid(m, f); }))
      complete.push_back(f);
  if (used.size() < 3 || complete.empty())
    return InvalidInput(file +
                        ": no frame has the markers seen in most frames, so none can be judged "
                        "neutral: pass option 'frame'");
  auto pose = [&](int f) {
    Eigen::Matrix3Xd p(3, used.size());
    for (size_t i = 0; i < used.size(); ++i) p.col(i) = take.positions.block<3, 1>(3 * used[i], f);
    return p;
  };
  const auto n = static_cast<double>(used.size());
  // The median pose from at most kSample frames spread over the take (memory stays bounded on
  // long takes); then every frame is judged against it, one at a time.
  constexpr size_t kSample = 4096;
  std::vector<int> sample;
  for (size_t i = 0; i < complete.size() && sample.size() < kSample; ++i)
    sample.push_back(complete[complete.size() <= kSample ? i : i * complete.size() / kSample]);
  Eigen::Matrix3Xd reference = pose(sample[0]);
  std::vector<Eigen::Matrix3Xd> aligned(sample.size());
  std::vector<double> column(sample.size());
  for (int round = 0; round < 3; ++round) {
    for (size_t i = 0; i < sample.size(); ++i) {
      const Eigen::Matrix3Xd p = pose(sample[i]);
      auto fit = rigid_fit(p, reference);
      aligned[i] = fit.ok() ? fit->apply(p) : p;
    }
    for (Eigen::Index m = 0; m < reference.cols(); ++m)
      for (int c = 0; c < 3; ++c) {
        for (size_t i = 0; i < sample.size(); ++i) column[i] = aligned[i](c, m);
        auto mid = column.begin() + static_cast<long>(column.size() / 2);
        std::nth_element(column.begin(), mid, column.end());
        reference(c, m) = *mid;
      }
  }
  NeutralFrame out;
  double best = INFINITY;
  for (const int f : complete) {
    const Eigen::Matrix3Xd p0 = pose(f);
    auto fit = rigid_fit(p0, reference);
    const Eigen::Matrix3Xd p = fit.ok() ? fit->apply(p0) : p0;
    const double d = std::sqrt((p - reference).squaredNorm() / n);
    if (f == asked) out.asked_distance_mm = d;
    if (d < best) best = d, out.frame = f, out.distance_mm = d;
  }
  return out;
}

}  // namespace rigcast
