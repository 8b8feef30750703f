// The `rigcast pca ...` subcommands as library calls: each takes an options struct and does the
// whole job (read, compute, write atomically). Progress and summaries go to *log.
#pragma once

#include <string>
#include <vector>

#include "rigcast/core/status.h"
#include "rigcast/pca/basis.h"
#include "rigcast/pca/corpus.h"
#include "rigcast/take/take_read_options.h"

namespace rigcast {

struct PcaFitOptions {
  CorpusOptions corpus;
  std::string out;  // basis.json
};
Status pca_fit(const PcaFitOptions& options, std::vector<std::string>* log);

struct PcaProjectOptions {
  std::string basis, markers, out;  // out: P.f32 (+ P.f32.json)
  int k = 0;                        // 0 = all d dimensions
  // Mean to subtract: a basis speaker's; empty = the take's own mean (the paper's mu_t).
  std::string speaker;
  TakeReadOptions read;
};
// Frames with missing markers are projected by least squares on their valid coordinates.
Status pca_project(const PcaProjectOptions& options, std::vector<std::string>* log);

struct PcaReconstructOptions {
  std::string basis, params, out;  // out: .c3d, .trc or .csv
  std::string speaker;             // a basis speaker's mean, or
  std::string mean_from;           // the mean of this take (prepared like the corpus)
  int k = 0;                       // static dims; 0 = from the sidecar
  int columns = 0;                 // values per frame; 0 = from the sidecar, else k
  bool static_only = false;        // accept 2k / 3k columns and use the first k
  double rate_hz = 0;              // 0 = from the sidecar
  TakeReadOptions read;            // for mean_from
};
Status pca_reconstruct(const PcaReconstructOptions& options, std::vector<std::string>* log);

struct PcaEvaluateOptions {
  CorpusOptions corpus;
  int k_marker = 6;
  std::string out_dir;
  bool png = true;  // also PNG figures when rsvg-convert is installed
};
Status pca_evaluate(const PcaEvaluateOptions& options, std::vector<std::string>* log);

}  // namespace rigcast
