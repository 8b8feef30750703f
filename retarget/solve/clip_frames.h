// What every clip method of the blendshape solve shares: a clip window's frames with their
// missing markers (Frames), the independent per-frame solve (also the coupled methods' start)
// and projected block Gauss-Seidel over frames (their last resort). Internal to
// blendshape_solve.cpp and its clip methods (clip_solver.h, banded_clip.h).
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <cstdio>
#include <span>
#include <string>
#include <vector>

#include "rigcast/core/status.h"
#include "rigcast/retarget/solve/blendshape_solve.h"

namespace rigcast::blendshape_detail {

// Numbers in messages.
inline std::string num(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.6g", v);
  return buf;
}
inline std::string str(Eigen::Index v) { return std::to_string(v); }

// Active-set states, Kf x T: 0 free, -1 at the lower bound, +1 at the upper.
using State = Eigen::Matrix<int8_t, Eigen::Dynamic, Eigen::Dynamic>;

// The clip's markers with every missing sample replaced by the solver's offset, so that its
// residual (and hence its contribution to Df' r) is exactly zero; and the missing markers per
// frame.
struct Frames {
  Eigen::Index first = 0;  // clip frame of column 0 (for messages)
  // 3N x T: the clip's columns themselves, or (with markers missing) a copy in which the missing
  // samples are set to the offset, so that their residual is zero.
  Eigen::Map<const Eigen::MatrixXd> y{nullptr, 0, 0};
  Eigen::MatrixXd copy;
  std::vector<int> off;      // T + 1 offsets into `missing`
  std::vector<int> missing;  // marker indices
  std::span<const int> of(Eigen::Index t) const {
    return {missing.data() + off[t], static_cast<size_t>(off[t + 1] - off[t])};
  }
};

// Frames [first, first + frames) of targets (3N x T); fr.y may point into targets, which must
// outlive its use.
Status prepare_frames(const BlendshapeSolver& bs, const Eigen::MatrixXd& targets,
                      Eigen::Index first, Eigen::Index frames, Frames& fr);

// The error for frame t whose missing markers leave the solved targets undetermined.
Status singular_frame(const BlendshapeSolver& bs, Eigen::Index t, size_t missing);

// Independent frames (s = 0), or the warm start of the clip solve. W: Kf x T in/out.
Status solve_frames(const BlendshapeSolver& bs, const Frames& fr, Eigen::MatrixXd& w,
                    Eigen::Matrix<int8_t, Eigen::Dynamic, Eigen::Dynamic>& state, int& max_iters);

// Projected block Gauss-Seidel over frames (exact per-frame minimisation), in symmetric sweeps
// (forward, then backward): monotone and globally convergent, but slow for weakly determined
// modes. One sweep from the per-frame solutions is BandedClip's start; up to 2000 are the last
// resort should the clip active-set loop fail to settle (rep.converged set if they do).
void gauss_seidel(const BlendshapeSolver& bs, const Frames& fr, Eigen::MatrixXd& w,
                  Eigen::Matrix<int8_t, Eigen::Dynamic, Eigen::Dynamic>& state, int max_sweeps,
                  BlendshapeSolveReport& rep);

}  // namespace rigcast::blendshape_detail
