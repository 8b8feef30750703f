// PCA parameters (a synthesizer's output, or `pca project`'s) turned back into a marker take
// with a basis and a speaker's mean: the path by which generated speech motion reaches a rig.
#pragma once

#include <Eigen/Core>
#include <string>
#include <vector>

#include "rigcast/core/status.h"
#include "rigcast/pca/basis.h"
#include "rigcast/take/marker_take.h"

namespace rigcast {

struct ParamTakeOptions {
  int k = 0;                 // static dims; 0 = from the sidecar
  int columns = 0;           // values per frame; 0 = from the sidecar, else k
  bool static_only = false;  // accept 2k / 3k columns and use the first k
  double rate_hz = 0;        // 0 = from the sidecar
};

// A parameter file back in marker space: x = U_k c + mean for every frame, in the basis's head
// space, every sample valid. The sidecar (P.f32.json) gives k, columns and rate unless `options`
// does; it must agree with what `options` gives. A sidecar naming another basis than
// `basis_file` (its hash) is an error: the coefficients mean nothing on this one.
Expected<MarkerTake> params_take(const PcaBasis& basis, const std::string& basis_file,
                                 const std::string& params, const Eigen::VectorXd& mean,
                                 const ParamTakeOptions& options);

}  // namespace rigcast
