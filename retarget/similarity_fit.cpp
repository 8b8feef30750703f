#include "rigcast/retarget/similarity_fit.h"

#include <Eigen/LU>
#include <Eigen/SVD>
#include <cmath>

namespace rigcast {

Expected<SimilarityFit> similarity_fit(const Eigen::Matrix3Xd& src, const Eigen::Matrix3Xd& dst) {
  const Eigen::Index n = src.cols();
  if (n < 3 || dst.cols() != n)
    return InvalidInput("landmarks: expected at least 3 point pairs, found " + std::to_string(n));
  if (!src.allFinite() || !dst.allFinite()) return InvalidInput("landmarks: non-finite position");
  const Eigen::Vector3d ms = src.rowwise().mean(), md = dst.rowwise().mean();
  const Eigen::Matrix3Xd a = src.colwise() - ms, b = dst.colwise() - md;
  const double var = a.squaredNorm() / n;
  const Eigen::Matrix3d cov = b * a.transpose() / n;
  Eigen::JacobiSVD<Eigen::Matrix3d> svd(cov, Eigen::ComputeFullU | Eigen::ComputeFullV);
  const Eigen::Vector3d sv = svd.singularValues();
  if (!(var > 0) || sv(1) <= 1e-12 * sv(0))
    return InvalidInput("landmarks: expected points that are not all on one line");
  Eigen::Vector3d d(1, 1, 1);
  if ((svd.matrixU() * svd.matrixV().transpose()).determinant() < 0) d(2) = -1;
  SimilarityFit f;
  f.rotation = svd.matrixU() * d.asDiagonal() * svd.matrixV().transpose();
  f.scale = sv.dot(d) / var;
  f.translation = md - f.scale * f.rotation * ms;
  f.rms =
      std::sqrt(((f.scale * f.rotation * src).colwise() + f.translation - dst).squaredNorm() / n);
  return f;
}

}  // namespace rigcast
