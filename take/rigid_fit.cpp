#include "rigcast/take/rigid_fit.h"

#include <Eigen/LU>
#include <Eigen/SVD>
#include <cmath>
#include <string>

namespace rigcast {

// Called once per frame by stabilisation: fixed-size arithmetic only, no heap allocation.
Expected<RigidFit> rigid_fit(const Eigen::Matrix3Xd& source, const Eigen::Matrix3Xd& target,
                             const Eigen::VectorXd& weights) {
  const Eigen::Index p = source.cols();
  if (target.cols() != p)
    return InvalidInput("rigid fit: source has " + std::to_string(p) + " points, target has " +
                        std::to_string(target.cols()));
  if (weights.size() != 0 && weights.size() != p)
    return InvalidInput("rigid fit: " + std::to_string(weights.size()) + " weights for " +
                        std::to_string(p) + " points");
  if (!source.allFinite() || !target.allFinite())
    return InvalidInput("rigid fit: a point coordinate is not finite");
  auto weight = [&](Eigen::Index i) { return weights.size() ? weights(i) : 1.0; };

  double wsum = 0.0;
  Eigen::Index used = 0;
  Eigen::Vector3d s_mean = Eigen::Vector3d::Zero(), d_mean = Eigen::Vector3d::Zero();
  for (Eigen::Index i = 0; i < p; ++i) {
    const double w = weight(i);
    if (!std::isfinite(w) || w < 0)
      return InvalidInput("rigid fit: weights must be finite and >= 0");
    if (w == 0) continue;
    ++used;
    wsum += w;
    s_mean += w * source.col(i);
    d_mean += w * target.col(i);
  }
  if (used < 3)
    return InvalidInput("rigid fit: needs at least 3 points of positive weight, found " +
                        std::to_string(used));
  s_mean /= wsum;
  d_mean /= wsum;

  // Cross-covariance H = sum_i w_i s_i d_i^T (centred); R = V diag(1, 1, sign) U^T.
  Eigen::Matrix3d h = Eigen::Matrix3d::Zero(), s_cov = Eigen::Matrix3d::Zero();
  for (Eigen::Index i = 0; i < p; ++i) {
    const double w = weight(i);
    if (w == 0) continue;
    const Eigen::Vector3d a = source.col(i) - s_mean;
    const Eigen::Vector3d b = target.col(i) - d_mean;
    h.noalias() += (w * a) * b.transpose();
    s_cov.noalias() += (w * a) * a.transpose();
  }
  // Degenerate when the source's second principal spread vanishes: with s_cov's eigenvalues
  // l1 >= l2 >= l3, the sum of its principal 2 x 2 minors lies in [l1 l2, 3 l1 l2] and its
  // trace in [l1, 3 l1], so minors / trace^2 ~ l2 / l1 (within a factor 9). Exactly collinear
  // points leave only rounding (~1e-16) there.
  const double trace = s_cov.trace();
  const double minors = s_cov(0, 0) * s_cov(1, 1) - s_cov(0, 1) * s_cov(1, 0) +
                        s_cov(0, 0) * s_cov(2, 2) - s_cov(0, 2) * s_cov(2, 0) +
                        s_cov(1, 1) * s_cov(2, 2) - s_cov(1, 2) * s_cov(2, 1);
  if (!(trace > 0) || !(minors > 1e-12 * trace * trace))
    return InvalidInput("rigid fit: the points of positive weight are collinear or coincident");

  Eigen::JacobiSVD<Eigen::Matrix3d> svd(h, Eigen::ComputeFullU | Eigen::ComputeFullV);
  const Eigen::Matrix3d& u = svd.matrixU();
  const Eigen::Matrix3d& v = svd.matrixV();
  const Eigen::Vector3d sign(1.0, 1.0, (v * u.transpose()).determinant() < 0 ? -1.0 : 1.0);

  RigidFit fit;
  fit.rotation = v * sign.asDiagonal() * u.transpose();
  fit.translation = d_mean - fit.rotation * s_mean;
  double sq = 0.0;
  for (Eigen::Index i = 0; i < p; ++i) {
    const double w = weight(i);
    if (w == 0) continue;
    sq += w * (fit.rotation * source.col(i) + fit.translation - target.col(i)).squaredNorm();
  }
  fit.rms_mm = std::sqrt(sq / wsum);
  return fit;
}

}  // namespace rigcast
