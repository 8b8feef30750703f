#include "rigcast/pca/rigid_fit.h"

#include <Eigen/Eigenvalues>
#include <Eigen/SVD>
#include <cmath>
#include <string>

namespace rigcast {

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
  Eigen::VectorXd w = weights.size() ? weights : Eigen::VectorXd::Ones(p);
  if (!w.allFinite() || (w.array() < 0).any())
    return InvalidInput("rigid fit: weights must be finite and >= 0");
  const Eigen::Index used = (w.array() > 0).count();
  if (used < 3)
    return InvalidInput("rigid fit: needs at least 3 points of positive weight, found " +
                        std::to_string(used));

  const double wsum = w.sum();
  const Eigen::Vector3d s_mean = source * w / wsum;
  const Eigen::Vector3d d_mean = target * w / wsum;
  const Eigen::Matrix3Xd s_c = source.colwise() - s_mean;
  const Eigen::Matrix3Xd d_c = target.colwise() - d_mean;
  // Cross-covariance H = sum_i w_i s_i d_i^T (centred); R = V diag(1, 1, sign) U^T.
  const Eigen::Matrix3d h = s_c * w.asDiagonal() * d_c.transpose();

  // Degeneracy is judged on the source alone: its second principal spread (squared) must be
  // more than 1e-12 of the first.
  const Eigen::Matrix3d s_cov = s_c * w.asDiagonal() * s_c.transpose();
  // The iterative solver: the closed form (computeDirect) loses about half the digits of
  // repeated eigenvalues, exactly the collinear case.
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> s_eig(s_cov, Eigen::EigenvaluesOnly);
  const Eigen::Vector3d s_ev = s_eig.eigenvalues();  // ascending
  if (!(s_ev(2) > 0) || !(s_ev(1) > 1e-12 * s_ev(2)))
    return InvalidInput("rigid fit: the points of positive weight are collinear or coincident");

  Eigen::JacobiSVD<Eigen::Matrix3d> svd(h, Eigen::ComputeFullU | Eigen::ComputeFullV);
  const Eigen::Matrix3d& u = svd.matrixU();
  const Eigen::Matrix3d& v = svd.matrixV();
  Eigen::Vector3d sign(1.0, 1.0, (v * u.transpose()).determinant() < 0 ? -1.0 : 1.0);

  RigidFit fit;
  fit.rotation = v * sign.asDiagonal() * u.transpose();
  fit.translation = d_mean - fit.rotation * s_mean;
  const Eigen::Matrix3Xd residual = fit.apply(source) - target;
  fit.rms_mm = std::sqrt(residual.colwise().squaredNorm().dot(w) / wsum);
  return fit;
}

}  // namespace rigcast
