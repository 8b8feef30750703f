// The similarity transform (rotation, translation, uniform scale) that best maps one point set
// onto another: how a take's markers are first placed on a character from a few landmarks.
#pragma once

#include <Eigen/Core>

#include "rigcast/core/status.h"

namespace rigcast {

struct SimilarityFit {
  double scale = 1;
  Eigen::Matrix3d rotation = Eigen::Matrix3d::Identity();
  Eigen::Vector3d translation = Eigen::Vector3d::Zero();
  double rms = 0;  // of the fitted landmarks, target units
};

// Least-squares s R x + t mapping source (3 x P) onto target (3 x P), P >= 3 non-collinear,
// reflection-safe (Umeyama 1991).
Expected<SimilarityFit> similarity_fit(const Eigen::Matrix3Xd& source,
                                       const Eigen::Matrix3Xd& target);

}  // namespace rigcast
