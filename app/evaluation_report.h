// The paper's objective evaluation as files (Schabus, Pucher & Hofer, AVSP 2013, section 4.1,
// Fig. 3, Fig. 4, Table 1): CSV tables with every number at full precision, SVG figures (PNG
// too when rsvg-convert is installed) and one self-contained HTML page that puts them together.
//
// Files written into the report directory, each atomically (temp file + rename):
//   rmse.csv         target,method,svd_speakers,k,rmse_mm          one row per condition and k
//   per_marker.csv   method,marker,rmse_mm                         at PcaEvaluation's per-marker k
//   bins.csv         target,method,bin,k_first,k_last,k_representative
//   fig3_rmse.svg    RMSE vs k, one line per condition ("nke.dsc+mpu")
//   fig4_per_marker.svg  bars per marker, one per method
//   fig3_rmse.png, fig4_per_marker.png   only when asked for and rsvg-convert is on PATH
//   report.html      everything above on one page, SVGs inlined, no external references
// Methods are named self (1), all (2), heldout (3) in the CSVs. Numbers in CSVs are the
// shortest decimal text that reads back to the same double (std::to_chars). The same
// evaluation and options always give the same bytes.
#pragma once

#include <string>
#include <vector>

#include "rigcast/core/status.h"
#include "rigcast/pca/evaluation.h"
#include "rigcast/pca/speaker.h"
#include "rigcast/take/stabilize.h"

namespace rigcast {

struct EvaluationReportOptions {
  std::string title = "PCA feature evaluation";
  // Free text shown under "Inputs" in report.html, one line each: stabilisation residuals,
  // excluded frames, command line, ... (see stabilization_notes).
  std::vector<std::string> notes;
  // Also convert both figures to PNG with rsvg-convert when it is on PATH (skipped silently
  // when it is not; a failed conversion is a warning).
  bool make_png = true;
};

// CSV name of an evaluation method: 1 "self", 2 "all", 3 "heldout"; "unknown" otherwise.
const char* evaluation_method_name(int method);

// Writes the report into `dir` (created, with parents, if missing). Errors (IoError) name the
// file or directory that could not be written; InvalidInput when `ev` is not a complete
// evaluation (rows of a condition not covering k = 1..d, ...). Warnings (a failed PNG
// conversion) are appended to *warnings when given.
Status write_evaluation_report(const PcaEvaluation& ev, const EvaluationReportOptions& opt,
                               const std::string& dir,
                               std::vector<std::string>* warnings = nullptr);

// Lines for EvaluationReportOptions::notes describing a stabilisation: the stable markers, and
// per speaker the frame-weighted RMS and the maximum of the fit residuals and the frames
// excluded. `reports` is what stabilize_speakers returned for `speakers` (one per take,
// speakers and takes in order); no stable markers gives one line saying so.
std::vector<std::string> stabilization_notes(const std::vector<Speaker>& speakers,
                                             const StabilizeSettings& settings,
                                             const std::vector<StabilizeReport>& reports);

}  // namespace rigcast
