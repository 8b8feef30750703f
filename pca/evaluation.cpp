#include "rigcast/pca/evaluation.h"

#include <oneapi/tbb/parallel_for.h>

#include <cmath>
#include <set>

#include "rigcast/pca/basis.h"

namespace rigcast {
namespace {

struct Condition {
  int target = 0;
  int method = 0;
  std::vector<int> svd;  // speakers building U, input order
  std::string svd_label;
  std::string label;
  Eigen::MatrixXd u;            // d x d
  std::vector<double> rmse;     // k = 1..d
  Eigen::VectorXd marker_rmse;  // M, at per_marker_k
};

}  // namespace

Expected<PcaEvaluation> pca_evaluation(const std::vector<SpeakerScatter>& speakers,
                                       const EvaluationOptions& options) {
  if (speakers.empty()) return InvalidInput("evaluation: no speakers");
  const int n_spk = static_cast<int>(speakers.size());
  PcaEvaluation out;
  out.names = speakers.front().names;
  const Eigen::Index d = speakers.front().mean.size();
  out.dimension = static_cast<int>(d);
  if (d == 0 || d != static_cast<Eigen::Index>(3 * out.names.size()))
    return InvalidInput("evaluation: speaker '" + speakers.front().speaker +
                        "' has no markers or a mean of the wrong size");
  std::set<std::string> seen;
  for (const SpeakerScatter& s : speakers) {
    if (s.speaker.empty() || s.speaker.find_first_of(".+") != std::string::npos)
      return InvalidInput("evaluation: speaker name '" + s.speaker +
                          "' is empty or contains '.' or '+'");
    if (!seen.insert(s.speaker).second)
      return InvalidInput("evaluation: speaker '" + s.speaker + "' given twice");
    if (s.names != out.names || s.mean.size() != d || s.scatter.rows() != d ||
        s.scatter.cols() != d)
      return InvalidInput("evaluation: speaker '" + s.speaker + "' has other markers than '" +
                          speakers.front().speaker + "'");
    if (s.frames_used < 1)
      return InvalidInput("evaluation: speaker '" + s.speaker + "' has no complete frame");
    out.speakers.push_back({s.speaker, s.frames_used, s.frames_excluded});
  }
  if (options.per_marker_k < 1 || options.per_marker_k > d)
    return InvalidInput("evaluation: per-marker k = " + std::to_string(options.per_marker_k) +
                        " is not in 1.." + std::to_string(d));
  if (options.bins < 1) return InvalidInput("evaluation: bins must be >= 1");

  std::vector<Condition> conds;
  for (int t = 0; t < n_spk; ++t) {
    for (int method = 1; method <= (n_spk > 1 ? 3 : 1); ++method) {
      Condition c;
      c.target = t;
      c.method = method;
      for (int s = 0; s < n_spk; ++s)
        if ((method == 1 && s == t) || method == 2 || (method == 3 && s != t)) c.svd.push_back(s);
      for (int s : c.svd) {
        if (!c.svd_label.empty()) c.svd_label += '+';
        c.svd_label += speakers[s].speaker;
      }
      c.label = speakers[t].speaker + "." + c.svd_label;
      conds.push_back(std::move(c));
    }
  }

  const int k_marker = options.per_marker_k;
  const Eigen::Index m_count = static_cast<Eigen::Index>(out.names.size());
  tbb::parallel_for(size_t(0), conds.size(), [&](size_t i) {
    Condition& c = conds[i];
    Eigen::MatrixXd sum = Eigen::MatrixXd::Zero(d, d);
    for (int s : c.svd) sum += speakers[s].scatter;
    Eigen::VectorXd eigenvalues;
    principal_axes(sum, c.u, eigenvalues);
    const SpeakerScatter& target = speakers[c.target];
    // C = U^T S_t U; ||E_k||^2 = sum_{j > k} C_jj (each term >= 0, no cancellation).
    const Eigen::MatrixXd cmat = c.u.transpose() * target.scatter * c.u;
    const double denom = static_cast<double>(d) * static_cast<double>(target.frames_used);
    c.rmse.assign(d, 0.0);
    double tail = 0.0;
    for (Eigen::Index k = d; k >= 1; --k) {
      c.rmse[k - 1] = std::sqrt(tail / denom);
      tail += std::max(0.0, cmat(k - 1, k - 1));
    }
    // Row errors at k: diag(W C_rr W^T), W = U columns k+1..d, C_rr the matching block of C.
    const Eigen::Index rest = d - k_marker;
    Eigen::VectorXd row_err = Eigen::VectorXd::Zero(d);
    if (rest > 0) {
      const auto w = c.u.rightCols(rest);
      const Eigen::MatrixXd wc = w * cmat.bottomRightCorner(rest, rest);
      row_err = wc.cwiseProduct(w).rowwise().sum().cwiseMax(0.0);
    }
    c.marker_rmse.resize(m_count);
    for (Eigen::Index m = 0; m < m_count; ++m)
      c.marker_rmse(m) = std::sqrt(row_err.segment<3>(3 * m).sum() /
                                   (3.0 * static_cast<double>(target.frames_used)));
  });

  for (const Condition& c : conds) {
    for (Eigen::Index k = 1; k <= d; ++k)
      out.rmse.push_back({speakers[c.target].speaker, c.method, c.svd_label, c.label,
                          static_cast<int>(k), c.rmse[k - 1]});
    auto bins = k_bins(c.rmse, options.bins);
    if (!bins.ok()) return Internal("evaluation: " + bins.status().message());
    for (size_t b = 0; b < bins->size(); ++b)
      out.bins.push_back(
          {speakers[c.target].speaker, c.method, c.label, static_cast<int>(b + 1), (*bins)[b]});
  }
  for (int method = 1; method <= (n_spk > 1 ? 3 : 1); ++method) {
    Eigen::VectorXd acc = Eigen::VectorXd::Zero(m_count);
    int targets = 0;
    for (const Condition& c : conds) {
      if (c.method != method) continue;
      acc += c.marker_rmse;
      ++targets;
    }
    for (Eigen::Index m = 0; m < m_count; ++m)
      out.per_marker.push_back({method, out.names[m], k_marker, targets, acc(m) / targets});
  }
  return out;
}

Expected<PcaEvaluation> pca_evaluation(const std::vector<Speaker>& speakers,
                                       const EvaluationOptions& options) {
  RIGCAST_RETURN_IF_ERROR(check_speakers(speakers));
  std::vector<SpeakerScatter> scatters;
  for (const Speaker& speaker : speakers) {
    auto s = speaker_scatter(speaker);
    if (!s.ok()) return s.status();
    scatters.push_back(std::move(*s));
  }
  return pca_evaluation(scatters, options);
}

}  // namespace rigcast
