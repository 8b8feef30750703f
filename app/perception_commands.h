// The `rigcast perception ...` subcommands as library calls (the paper's section 4.2 test kit):
// each takes an options struct and does the whole job (read, compute, write atomically).
// Summaries go to *log.
#pragma once

#include <functional>
#include <string>
#include <vector>

#include "rigcast/core/status.h"
#include "rigcast/pca/corpus.h"
#include "rigcast/perception/perception_plan.h"
#include "rigcast/perception/vote_analysis.h"
#include "rigcast/perception/vote_simulation.h"
#include "rigcast/perception/wilcoxon.h"
#include "rigcast/take/take_read_options.h"

namespace rigcast {

struct PerceptionPlanOptions {
  std::string eval_dir;  // from `rigcast pca evaluate`
  std::string out_dir;
  PlanOptions plan;
};
Status perception_plan_dir(const PerceptionPlanOptions& options, std::vector<std::string>* log);

struct PerceptionRenderOptions {
  std::string plan_dir, out_dir;
  // basis.json files; each condition uses the one whose speakers ('+'-joined, in order) are
  // the condition's svd_speakers. A single basis is used for every condition it does not match
  // (with a warning).
  std::vector<std::string> bases;
  std::vector<SpeakerSpec> speakers;  // sentence s of a target = the s-th take of its speaker
  TakeReadOptions read;
  int width = 480, height = 480;  // one side, pixels (even)
  double cube_mm = 4.0;
  std::string up = "y", front = "z";  // scene axes: up on screen, toward the camera
  bool png = false;                   // PNG frames even when ffmpeg is installed
  std::vector<int> comparisons;       // ids to render; empty = all
  int max_frames = 0;                 // 0 = whole takes
  // Called after every frame: comparisons done, total, frame within the current one, frames.
  std::function<void(int, int, int, int)> progress;
};
Status perception_render(const PerceptionRenderOptions& options, std::vector<std::string>* log);

struct PerceptionSimulateOptions {
  std::string plan_dir, out;  // out: votes CSV
  SimulationOptions simulation;
};
Status perception_simulate(const PerceptionSimulateOptions& options, std::vector<std::string>* log);

struct PerceptionAnalyzeOptions {
  std::string votes, out_dir;
  std::string plan_dir;  // optional: bins' k ranges for the choice of k
  VoteAnalysisOptions analysis;
};
Status perception_analyze(const PerceptionAnalyzeOptions& options, std::vector<std::string>* log);

struct PerceptionWilcoxonOptions {
  std::string x, y;  // comma-separated numbers
  WilcoxonOptions test;
  bool json = false;
};
// The result as one line (JSON when options.json) in *out.
Status perception_wilcoxon(const PerceptionWilcoxonOptions& options, std::string* out);

}  // namespace rigcast
