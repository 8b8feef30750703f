#include "rigcast/pca/basis.h"

#include <Eigen/Eigenvalues>
#include <set>

namespace rigcast {

const Eigen::VectorXd* PcaBasis::mean_of(const std::string& speaker) const {
  for (const SpeakerMean& m : means)
    if (m.speaker == speaker) return &m.mean;
  return nullptr;
}

void principal_axes(const Eigen::MatrixXd& scatter, Eigen::MatrixXd& u,
                    Eigen::VectorXd& eigenvalues) {
  const Eigen::Index d = scatter.rows();
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(scatter);  // ascending eigenvalues
  u.resize(d, d);
  eigenvalues.resize(d);
  for (Eigen::Index j = 0; j < d; ++j) {
    eigenvalues(j) = std::max(0.0, eig.eigenvalues()(d - 1 - j));
    u.col(j) = eig.eigenvectors().col(d - 1 - j);
    Eigen::Index largest = 0;
    for (Eigen::Index i = 1; i < d; ++i)
      if (std::abs(u(i, j)) > std::abs(u(largest, j))) largest = i;
    if (u(largest, j) < 0) u.col(j) = -u.col(j);
  }
}

Expected<PcaBasis> pca_basis(const std::vector<SpeakerScatter>& speakers,
                             const StabilizeSettings& stabilization) {
  if (speakers.empty()) return InvalidInput("basis: no speakers");
  PcaBasis basis;
  basis.names = speakers.front().names;
  const Eigen::Index d = speakers.front().mean.size();
  Eigen::MatrixXd sum = Eigen::MatrixXd::Zero(d, d);
  std::set<std::string> seen;
  for (const SpeakerScatter& s : speakers) {
    if (!seen.insert(s.speaker).second)
      return InvalidInput("basis: speaker '" + s.speaker + "' given twice");
    if (s.names != basis.names || s.mean.size() != d || s.scatter.rows() != d ||
        s.scatter.cols() != d)
      return InvalidInput("basis: speaker '" + s.speaker + "' has other markers than '" +
                          speakers.front().speaker + "'");
    sum += s.scatter;
    basis.speakers.push_back(s.speaker);
    basis.means.push_back({s.speaker, s.frames_used, s.mean});
  }
  if (d == 0) return InvalidInput("basis: no markers");
  principal_axes(sum, basis.u, basis.eigenvalues);
  basis.stabilization = stabilization;
  return basis;
}

namespace {

Status check_k(const PcaBasis& basis, Eigen::Index k, const Eigen::VectorXd& mean) {
  const Eigen::Index d = basis.dimension();
  if (k < 1 || k > d)
    return InvalidInput("k = " + std::to_string(k) + " is not in 1.." + std::to_string(d));
  if (mean.size() != d)
    return InvalidInput("mean has " + std::to_string(mean.size()) + " entries, the basis " +
                        std::to_string(d) + " dimensions");
  return Status::Ok();
}

}  // namespace

Expected<Eigen::MatrixXd> project(const PcaBasis& basis, const Eigen::MatrixXd& positions,
                                  const Eigen::VectorXd& mean, int k) {
  RIGCAST_RETURN_IF_ERROR(check_k(basis, k, mean));
  if (positions.rows() != basis.dimension())
    return InvalidInput("project: frames have " + std::to_string(positions.rows()) +
                        " rows, the basis " + std::to_string(basis.dimension()) + " dimensions");
  Eigen::MatrixXd coefficients = basis.u.leftCols(k).transpose() * (positions.colwise() - mean);
  return coefficients;
}

Expected<Eigen::MatrixXd> reconstruct(const PcaBasis& basis, const Eigen::MatrixXd& coefficients,
                                      const Eigen::VectorXd& mean) {
  RIGCAST_RETURN_IF_ERROR(check_k(basis, coefficients.rows(), mean));
  Eigen::MatrixXd frames = (basis.u.leftCols(coefficients.rows()) * coefficients).colwise() + mean;
  return frames;
}

}  // namespace rigcast
