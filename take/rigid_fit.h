// Least-squares rigid fit (rotation + translation, no scale) of one 3D point set onto another:
// Kabsch / Umeyama with the reflection correction, so the rotation is always proper.
#pragma once

#include <Eigen/Core>

#include "rigcast/core/status.h"

namespace rigcast {

struct RigidFit {
  Eigen::Matrix3d rotation = Eigen::Matrix3d::Identity();  // proper rotation, det = +1
  Eigen::Vector3d translation = Eigen::Vector3d::Zero();   // mm
  double rms_mm = 0.0;  // weighted RMS of |R s_i + t - d_i| over the points, mm

  // R x + t for every column of a 3 x P point set (mm).
  Eigen::Matrix3Xd apply(const Eigen::Matrix3Xd& points) const {
    return (rotation * points).colwise() + translation;
  }
};

// The rotation R and translation t minimising sum_i w_i |R s_i + t - d_i|^2, where s_i and d_i
// are the columns of `source` and `target` (3 x P, mm, same space) and w_i >= 0 the `weights`
// (length P; empty = all 1). Reflection-safe: when the best orthogonal map is a reflection, the
// best proper rotation is returned instead (Umeyama 1991), so det(R) = +1 always.
// Errors: shapes differ; a non-finite coordinate or weight; a negative weight; fewer than 3
// points of positive weight; a degenerate configuration (all points of positive weight on one
// line, where the rotation about that line is undetermined; judged by the ratio of the
// second to the first principal spread of the source, below about 1e-12).
Expected<RigidFit> rigid_fit(const Eigen::Matrix3Xd& source, const Eigen::Matrix3Xd& target,
                             const Eigen::VectorXd& weights = Eigen::VectorXd());

}  // namespace rigcast
