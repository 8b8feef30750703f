#include "rigcast/app/pca_commands.h"

#include <Eigen/QR>
#include <cmath>
#include <cstdio>
#include <filesystem>

#include "rigcast/app/evaluation_report.h"
#include "rigcast/core/atomic_file.h"
#include "rigcast/pca/basis.h"
#include "rigcast/pca/basis_json.h"
#include "rigcast/pca/evaluation.h"
#include "rigcast/pca/param_file.h"
#include "rigcast/pca/param_take.h"
#include "rigcast/take/take_io.h"

namespace rigcast {
namespace {

std::string fmt(const char* f, double v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, f, v);
  return buf;
}

void log_corpus(const CorpusScatter& c, std::vector<std::string>* log) {
  if (!log) return;
  for (const auto& w : c.warnings) log->push_back("warning: " + w);
  for (const TakeNote& t : c.takes) {
    std::string line = t.speaker + ": " + t.file + ": " + std::to_string(t.frames) + " frames";
    if (!c.stabilization.stable_markers.empty())
      line += ", stabilised (residual RMS " + fmt("%.3f", t.residual_rms_mm) + " mm, max " +
              fmt("%.3f", t.residual_max_mm) + " mm, " + std::to_string(t.stabilisation_excluded) +
              " frames excluded)";
    log->push_back(line);
  }
  for (const SpeakerScatter& s : c.speakers)
    log->push_back(s.speaker + ": " + std::to_string(s.frames_used) + " frames used, " +
                   std::to_string(s.frames_excluded) +
                   " excluded (missing markers), d = " + std::to_string(s.dimension()));
}

Status check_outputs(const std::vector<std::string>& inputs, const std::string& out) {
  for (const auto& in : inputs) RIGCAST_RETURN_IF_ERROR(check_not_same_file(in, out));
  return Status::Ok();
}

Expected<Eigen::VectorXd> speaker_mean(const PcaBasis& basis, const std::string& basis_file,
                                       const std::string& speaker) {
  const Eigen::VectorXd* m = basis.mean_of(speaker);
  if (!m)
    return InvalidInput(basis_file + ": option 'speaker' '" + speaker +
                        "': not a speaker of the basis");
  return *m;
}

// The paper's mu_t: the mean over the frames where every marker is present.
Expected<Eigen::VectorXd> own_mean(const MarkerTake& take, const std::string& file) {
  auto sc = frame_scatter(take.positions, take.valid);
  if (!sc.ok()) return InvalidInput(file + ": " + sc.status().message());
  if (sc->frames_used == 0)
    return InvalidInput(file + ": expected at least one frame with every marker present");
  return sc->mean;
}

std::vector<std::string> corpus_files(const CorpusOptions& c) {
  std::vector<std::string> files;
  for (const auto& s : c.speakers) files.insert(files.end(), s.files.begin(), s.files.end());
  return files;
}

}  // namespace

Status pca_fit(const PcaFitOptions& o, std::vector<std::string>* log) {
  if (o.out.empty()) return InvalidInput("option 'out': expected a basis.json path");
  RIGCAST_RETURN_IF_ERROR(check_outputs(corpus_files(o.corpus), o.out));
  auto corpus = corpus_scatter(o.corpus);
  if (!corpus.ok()) return corpus.status();
  log_corpus(*corpus, log);
  auto basis = pca_basis(corpus->speakers, corpus->stabilization);
  if (!basis.ok()) return basis.status();
  RIGCAST_RETURN_IF_ERROR(save_basis(*basis, o.out));
  if (log) {
    const double total = basis->eigenvalues.sum();
    double acc = 0;
    int k90 = 0;
    for (Eigen::Index j = 0; j < basis->eigenvalues.size(); ++j) {
      acc += basis->eigenvalues(j);
      if (k90 == 0 && acc >= 0.9 * total) k90 = static_cast<int>(j) + 1;
    }
    log->push_back(o.out + ": basis of d = " + std::to_string(basis->dimension()) + " from " +
                   std::to_string(basis->speakers.size()) + " speakers; 90% of the variance in " +
                   std::to_string(k90) + " components");
  }
  return Status::Ok();
}

Status pca_project(const PcaProjectOptions& o, std::vector<std::string>* log) {
  RIGCAST_RETURN_IF_ERROR(check_outputs({o.basis, o.markers}, o.out));
  RIGCAST_RETURN_IF_ERROR(check_outputs({o.basis, o.markers}, o.out + ".json"));
  auto basis = load_basis(o.basis);
  if (!basis.ok()) return basis.status();
  const int d = basis->dimension();
  const int k = o.k == 0 ? d : o.k;
  if (k < 1 || k > d)
    return InvalidInput("option 'k': expected 1.." + std::to_string(d) + ", found " +
                        std::to_string(o.k));
  std::vector<std::string> warnings;
  auto take = prepared_take(o.markers, basis->stabilization, basis->names, o.read, &warnings);
  if (!take.ok()) return take.status();
  auto mean_or =
      o.speaker.empty() ? own_mean(*take, o.markers) : speaker_mean(*basis, o.basis, o.speaker);
  if (!mean_or.ok()) return mean_or.status();
  const Eigen::VectorXd mean = *mean_or;
  const Eigen::MatrixXd uk = basis->u.leftCols(k);
  const Eigen::Index n = take->positions.cols();
  Eigen::MatrixXd params(k, n);
  int partial = 0;
  for (Eigen::Index t = 0; t < n; ++t) {
    if ((take->valid.col(t) != 0).all()) {
      params.col(t).noalias() = uk.transpose() * (take->positions.col(t) - mean);
      continue;
    }
    // Least squares on the valid rows: the coefficients that best explain what was measured.
    std::vector<Eigen::Index> rows;
    for (Eigen::Index m = 0; m < take->valid.rows(); ++m)
      if (take->valid(m, t))
        for (int c = 0; c < 3; ++c) rows.push_back(3 * m + c);
    if (static_cast<int>(rows.size()) < k)
      return InvalidInput(o.markers + ": frame " + std::to_string(t) + ": expected at least " +
                          std::to_string(k) + " valid coordinates to project onto k = " +
                          std::to_string(k) + ", found " + std::to_string(rows.size()));
    Eigen::MatrixXd a(rows.size(), k);
    Eigen::VectorXd b(rows.size());
    for (size_t i = 0; i < rows.size(); ++i) {
      a.row(i) = uk.row(rows[i]);
      b(i) = take->positions(rows[i], t) - mean(rows[i]);
    }
    params.col(t) = a.colPivHouseholderQr().solve(b);
    ++partial;
  }
  auto hash = basis_hash(o.basis);
  if (!hash.ok()) return hash.status();
  ParamFileInfo info;
  info.k = k;
  info.columns = k;
  info.rate_hz = take->rate_hz;
  info.frames = n;
  info.first_frame = take->first_frame;
  info.speaker = o.speaker;
  info.basis_hash = *hash;
  info.source = o.markers;
  RIGCAST_RETURN_IF_ERROR(write_param_file(o.out, params, info));
  if (log) {
    for (const auto& w : warnings) log->push_back("warning: " + w);
    log->push_back(o.out + ": " + std::to_string(n) + " frames x k = " + std::to_string(k) +
                   (partial ? " (" + std::to_string(partial) +
                                  " frames with missing markers projected from their valid "
                                  "coordinates)"
                            : std::string()));
  }
  return Status::Ok();
}

Status pca_reconstruct(const PcaReconstructOptions& o, std::vector<std::string>* log) {
  std::vector<std::string> inputs{o.basis, o.params};
  if (!o.mean_from.empty()) inputs.push_back(o.mean_from);
  RIGCAST_RETURN_IF_ERROR(check_outputs(inputs, o.out));
  if (format_for_extension(o.out) == TakeFormat::kUnknown)
    return InvalidInput(o.out + ": extension: expected .c3d, .trc or .csv");
  if (o.speaker.empty() == o.mean_from.empty())
    return InvalidInput(
        "expected exactly one of option 'speaker' NAME and option 'mean_from' FILE");
  auto basis = load_basis(o.basis);
  if (!basis.ok()) return basis.status();

  Expected<Eigen::VectorXd> mean = Eigen::VectorXd();
  if (!o.speaker.empty()) {
    mean = speaker_mean(*basis, o.basis, o.speaker);
  } else {
    auto take = prepared_take(o.mean_from, basis->stabilization, basis->names, o.read, nullptr);
    if (!take.ok()) return take.status();
    mean = own_mean(*take, o.mean_from);
  }
  if (!mean.ok()) return mean.status();
  auto take =
      params_take(*basis, o.basis, o.params, *mean, {o.k, o.columns, o.static_only, o.rate_hz});
  if (!take.ok()) return take.status();
  if (!(take->rate_hz > 0) && format_for_extension(o.out) == TakeFormat::kC3d)
    return InvalidInput(o.params + ": frame rate unknown (no sidecar rate): pass option 'rate'");
  RIGCAST_RETURN_IF_ERROR(write_take(*take, o.out));
  if (log)
    log->push_back(o.out + ": " + std::to_string(take->frame_count()) + " frames of " +
                   std::to_string(take->marker_count()) +
                   " markers from k = " + take->metadata["pca_k"]);
  return Status::Ok();
}

Status pca_evaluate(const PcaEvaluateOptions& o, std::vector<std::string>* log) {
  if (o.out_dir.empty()) return InvalidInput("option 'out': expected a directory");
  for (const char* name : {"rmse.csv", "per_marker.csv", "bins.csv", "fig3_rmse.svg",
                           "fig4_per_marker.svg", "report.html"})
    RIGCAST_RETURN_IF_ERROR(
        check_outputs(corpus_files(o.corpus), (std::filesystem::path(o.out_dir) / name).string()));
  auto corpus = corpus_scatter(o.corpus);
  if (!corpus.ok()) return corpus.status();
  log_corpus(*corpus, log);
  EvaluationOptions eo;
  eo.per_marker_k = o.k_marker;
  auto ev = pca_evaluation(corpus->speakers, eo);
  if (!ev.ok()) return ev.status();
  EvaluationReportOptions ro;
  ro.make_png = o.png;
  for (const TakeNote& t : corpus->takes) {
    std::string line = t.speaker + ": " + t.file + ", " + std::to_string(t.frames) + " frames";
    if (!corpus->stabilization.stable_markers.empty())
      line += "; stabilisation residual RMS " + fmt("%.3f", t.residual_rms_mm) + " mm, max " +
              fmt("%.3f", t.residual_max_mm) + " mm, " + std::to_string(t.stabilisation_excluded) +
              " frames excluded";
    ro.notes.push_back(line);
  }
  std::vector<std::string> report_warnings;
  RIGCAST_RETURN_IF_ERROR(write_evaluation_report(*ev, ro, o.out_dir, &report_warnings));
  if (log)
    for (const auto& w : report_warnings) log->push_back("warning: " + w);
  if (log) {
    for (const RmseRow& r : ev->rmse)
      if (r.k == o.k_marker)
        log->push_back(r.label + ": RMSE at k = " + std::to_string(r.k) + ": " +
                       fmt("%.4f", r.rmse_mm) + " mm");
    log->push_back(o.out_dir + ": rmse.csv, per_marker.csv, bins.csv, figures, report.html");
  }
  return Status::Ok();
}

}  // namespace rigcast
