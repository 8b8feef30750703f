// The PCA basis of Schabus, Pucher & Hofer (AVSP 2013), section 3: each speaker's sample mean is
// removed, all chosen speakers' frames are combined, and U holds the principal directions of
// the combined mean-removed data Mbar_AVG = U Sigma V^T. U is computed as the eigenvectors of
// the summed scatter sum_s Mbar_s Mbar_s^T = Mbar_AVG Mbar_AVG^T (the same U, eigenvalues
// Sigma^2), so only d x d matrices are decomposed.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <string>
#include <vector>

#include "rigcast/core/status.h"
#include "rigcast/pca/scatter.h"
#include "rigcast/take/stabilize.h"

namespace rigcast {

struct SpeakerMean {
  std::string speaker;
  int64_t frames = 0;    // frames used for the mean and the scatter
  Eigen::VectorXd mean;  // d, mm, head space (after stabilisation)
};

struct PcaBasis {
  std::vector<std::string> names;     // M markers; d = 3M coordinates, rows x1 y1 z1 x2 ...
  std::vector<std::string> speakers;  // speakers whose frames built U, in the order given
  std::vector<SpeakerMean> means;     // one per entry of `speakers`, same order
  // d x d, orthonormal (unitless); column j is the j-th principal direction. Columns are in
  // order of decreasing eigenvalue; each column's component of largest magnitude (the first
  // such on ties) is positive.
  Eigen::MatrixXd u;
  // d, mm^2, decreasing, >= 0: eigenvalues of the summed scatter (squared singular values of
  // Mbar_AVG; divide by the total frame count for variances).
  Eigen::VectorXd eigenvalues;
  StabilizeSettings stabilization;  // how the data were stabilised (recorded, not applied here)

  int dimension() const { return static_cast<int>(u.rows()); }
  // The mean of a speaker that built the basis; nullptr if it did not.
  const Eigen::VectorXd* mean_of(const std::string& speaker) const;
};

// Eigendecomposition of a symmetric d x d scatter matrix (mm^2) in the basis conventions
// above: `u` d x d, `eigenvalues` d (decreasing, negatives from rounding clamped to 0).
void principal_axes(const Eigen::MatrixXd& scatter, Eigen::MatrixXd& u,
                    Eigen::VectorXd& eigenvalues);

// The basis of the given speakers (all of them, in order). Their markers must agree.
// `stabilization` is stored as given. Errors: no speakers, markers differ, duplicate speaker.
Expected<PcaBasis> pca_basis(const std::vector<SpeakerScatter>& speakers,
                             const StabilizeSettings& stabilization = {});

// Principal-component coefficients of frames: U_k^T (x - mean) for every column x of
// `positions` (d x n, mm, head space). `mean` (d, mm) is the projected speaker's own mean (e.g.
// *basis.mean_of(name), or a held-out target's SpeakerScatter::mean). Result k x n, mm.
// A frame with a missing (NaN) coordinate gets NaN coefficients. Errors: shapes, k not in 1..d.
Expected<Eigen::MatrixXd> project(const PcaBasis& basis, const Eigen::MatrixXd& positions,
                                  const Eigen::VectorXd& mean, int k);

// Frames from coefficients: U_k c + mean for every column c of `coefficients` (k x n, mm, with
// k = coefficients.rows() in 1..d). Result d x n, mm. With the same mean,
// reconstruct(project(x, k)) = U_k U_k^T (x - mean) + mean, which is x itself for k = d.
Expected<Eigen::MatrixXd> reconstruct(const PcaBasis& basis, const Eigen::MatrixXd& coefficients,
                                      const Eigen::VectorXd& mean);

}  // namespace rigcast
