// Objective evaluation of the PCA projection (Schabus, Pucher & Hofer, AVSP 2013, section 4.1):
// for each target speaker t and each way of choosing the speakers whose data build U
//   method 1 = self     (t only),
//   method 2 = all      (every speaker, t included),
//   method 3 = held-out (every speaker but t),
// the target's frames M_t are reconstructed as U_k U_k^T (M_t - mu_t) + mu_t with the target's
// own mean mu_t, and the error E = M_t - M_t,rec is summarised for every k = 1..d.
//
// Nothing of size d x n is formed per k: with the target's scatter S_t = Mbar_t Mbar_t^T and
// C = U^T S_t U, ||E_k||_F^2 = sum_{j > k} C_jj, and the row errors of E_k are
// diag((I - U_k U_k^T) S_t (I - U_k U_k^T)). Everything after the scatter is O(d^3).
//
// Frames: a frame in which any selected marker is missing is left out of a speaker's mean,
// scatter and errors entirely (n counts the complete frames); the counts are reported.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "rigcast/core/status.h"
#include "rigcast/pca/k_bins.h"
#include "rigcast/pca/scatter.h"
#include "rigcast/pca/speaker.h"

namespace rigcast {

struct EvaluationOptions {
  int per_marker_k = 6;  // k of the per-marker table (the paper's Fig. 4 uses 6); 1..d
  int bins = 19;         // equal-error bins over k = 1..d, before the extra bin {d}
};

// One condition at one k. With N speakers there are 3N conditions (N = 1: method 1 only).
struct RmseRow {
  std::string target;
  int method = 0;            // 1 self, 2 all, 3 held-out
  std::string svd_speakers;  // speakers that built U, '+'-joined in input order: "dsc+mpu"
  std::string label;         // the paper's Fig. 3 label target.svd_speakers: "nke.dsc+mpu"
  int k = 0;                 // 1..d
  double rmse_mm = 0.0;      // sqrt(||E_k||_F^2 / (d n_t))
};

// Per-marker error at options.per_marker_k for one method: for each target, the RMS over the
// marker's 3 coordinate rows of E (sqrt(sum of the 3 row sums of squares / (3 n_t))); then the
// arithmetic mean over the targets the method applies to (the paper's Fig. 4).
struct MarkerRmseRow {
  int method = 0;
  std::string marker;
  int k = 0;
  int targets = 0;  // targets averaged
  double rmse_mm = 0.0;
};

// One bin of one condition (the paper's Table 1 gives those of target nke), see k_bins.h.
struct KBinRow {
  std::string target;
  int method = 0;
  std::string label;
  int bin = 0;  // 1..B + 1; the last is {d}
  KBin range;
};

struct SpeakerFrames {
  std::string speaker;
  int64_t frames_used = 0;
  int64_t frames_excluded = 0;  // frames with a missing marker
};

struct PcaEvaluation {
  std::vector<std::string> names;  // M markers
  int dimension = 0;               // d = 3M
  std::vector<SpeakerFrames> speakers;
  std::vector<RmseRow> rmse;              // by target (input order), method, k
  std::vector<MarkerRmseRow> per_marker;  // by method, marker
  std::vector<KBinRow> bins;              // by target, method, bin
};

// The evaluation from per-speaker statistics (markers must agree, speaker names unique and
// free of '.' and '+'). Errors: no speakers, mismatched markers, per_marker_k not in 1..d.
Expected<PcaEvaluation> pca_evaluation(const std::vector<SpeakerScatter>& speakers,
                                       const EvaluationOptions& options = {});

// The same from the speakers' (already stabilised and selected) takes: check_speakers, then
// speaker_scatter for each.
Expected<PcaEvaluation> pca_evaluation(const std::vector<Speaker>& speakers,
                                       const EvaluationOptions& options = {});

}  // namespace rigcast
