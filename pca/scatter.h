// Per-speaker second-order statistics: the sample mean and the scatter matrix
// S = Mbar Mbar^T of the mean-removed data. Everything the PCA basis and its evaluation need
// is a function of these (d x d, independent of the number of frames).
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <string>
#include <vector>

#include "rigcast/core/status.h"
#include "rigcast/pca/speaker.h"
#include "rigcast/take/marker_take.h"

namespace rigcast {

struct SpeakerScatter {
  std::string speaker;
  std::vector<std::string> names;  // M markers; d = 3M coordinates, rows x1 y1 z1 x2 ...
  Eigen::VectorXd mean;            // d, mm: mean frame over the frames used
  Eigen::MatrixXd scatter;         // d x d, mm^2: sum over frames used of (x - mean)(x - mean)^T
  int64_t frames_used = 0;
  // Frames left out because at least one marker is missing there: a PCA frame needs all d
  // coordinates, and a missing sample is never treated as 0.
  int64_t frames_excluded = 0;

  int dimension() const { return static_cast<int>(mean.size()); }
};

// Mean and scatter of the frames (columns) of `positions` (3M x n, mm) whose markers are all
// valid in `valid` (M x n). Two passes (mean, then scatter of the mean-removed frames) in
// fixed blocks of frames, in parallel; the result does not depend on the number of threads.
// Errors: shapes disagree, or no frame is complete.
Expected<SpeakerScatter> frame_scatter(const Eigen::MatrixXd& positions, const ValidityMask& valid);

// The same over all takes of a speaker, stacked (their markers must agree, see check_speakers).
Expected<SpeakerScatter> speaker_scatter(const Speaker& speaker);

}  // namespace rigcast
