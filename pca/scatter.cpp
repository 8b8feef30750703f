#include "rigcast/pca/scatter.h"

#include <oneapi/tbb/parallel_for.h>

#include <algorithm>
#include <utility>

namespace rigcast {
namespace {

constexpr Eigen::Index kBlockFrames = 2048;

struct FrameRef {
  const Eigen::MatrixXd* positions;
  Eigen::Index column;
};

Expected<SpeakerScatter> scatter_of(
    const std::vector<std::pair<const Eigen::MatrixXd*, const ValidityMask*>>& parts) {
  const Eigen::Index d = parts.front().first->rows();
  SpeakerScatter out;
  std::vector<FrameRef> frames;
  for (const auto& [pos, valid] : parts) {
    if (pos->rows() != d || valid->rows() * 3 != d || valid->cols() != pos->cols())
      return InvalidInput("scatter: positions are " + std::to_string(pos->rows()) + " x " +
                          std::to_string(pos->cols()) + " but validity is " +
                          std::to_string(valid->rows()) + " x " + std::to_string(valid->cols()) +
                          " (expected 3M x n and M x n with the same M for every take)");
    for (Eigen::Index f = 0; f < pos->cols(); ++f) {
      if ((valid->col(f) != 0).all())
        frames.push_back({pos, f});
      else
        ++out.frames_excluded;
    }
  }
  if (d == 0) return InvalidInput("scatter: no markers");
  if (frames.empty())
    return InvalidInput("scatter: no frame has all " + std::to_string(d / 3) + " markers valid (" +
                        std::to_string(out.frames_excluded) + " incomplete frames)");
  const Eigen::Index n = static_cast<Eigen::Index>(frames.size());
  const Eigen::Index blocks = (n + kBlockFrames - 1) / kBlockFrames;

  // Pass 1: mean, summed per block, blocks added in order.
  std::vector<Eigen::VectorXd> sums(blocks);
  tbb::parallel_for(Eigen::Index(0), blocks, [&](Eigen::Index b) {
    Eigen::VectorXd s = Eigen::VectorXd::Zero(d);
    const Eigen::Index end = std::min(n, (b + 1) * kBlockFrames);
    for (Eigen::Index i = b * kBlockFrames; i < end; ++i)
      s += frames[i].positions->col(frames[i].column);
    sums[b] = std::move(s);
  });
  out.mean = Eigen::VectorXd::Zero(d);
  for (const auto& s : sums) out.mean += s;
  out.mean /= static_cast<double>(n);

  // Pass 2: scatter of the mean-removed frames, one symmetric rank update per block.
  std::vector<Eigen::MatrixXd> partial(blocks);
  tbb::parallel_for(Eigen::Index(0), blocks, [&](Eigen::Index b) {
    const Eigen::Index begin = b * kBlockFrames;
    const Eigen::Index end = std::min(n, begin + kBlockFrames);
    Eigen::MatrixXd centred(d, end - begin);
    for (Eigen::Index i = begin; i < end; ++i)
      centred.col(i - begin) = frames[i].positions->col(frames[i].column) - out.mean;
    Eigen::MatrixXd s = Eigen::MatrixXd::Zero(d, d);
    s.selfadjointView<Eigen::Lower>().rankUpdate(centred);
    partial[b] = std::move(s);
  });
  out.scatter = Eigen::MatrixXd::Zero(d, d);
  for (const auto& s : partial) out.scatter += s;
  Eigen::MatrixXd full = out.scatter.selfadjointView<Eigen::Lower>();
  out.scatter = std::move(full);
  out.frames_used = n;
  return out;
}

}  // namespace

Expected<SpeakerScatter> frame_scatter(const Eigen::MatrixXd& positions,
                                       const ValidityMask& valid) {
  return scatter_of({{&positions, &valid}});
}

Expected<SpeakerScatter> speaker_scatter(const Speaker& speaker) {
  if (speaker.takes.empty()) return InvalidInput("speaker '" + speaker.name + "': no takes");
  std::vector<std::pair<const Eigen::MatrixXd*, const ValidityMask*>> parts;
  for (const MarkerTake& take : speaker.takes) {
    if (take.names != speaker.takes.front().names)
      return InvalidInput("speaker '" + speaker.name + "': takes have different markers");
    parts.emplace_back(&take.positions, &take.valid);
  }
  auto out = scatter_of(parts);
  if (!out.ok())
    return Status(out.status().code(), "speaker '" + speaker.name + "': " + out.status().message());
  out->speaker = speaker.name;
  out->names = speaker.takes.front().names;
  return out;
}

}  // namespace rigcast
