// The design of the paper's perceptual test (Schabus, Pucher & Hofer, AVSP 2013, section 4.2):
// for every condition (target x method) of a `pca evaluate` directory, every one of its k-bins
// and each of the first N sentences (utterances) there is one comparison: the original take
// beside its reconstruction with the bin's representative k. Each subject sees one comparison
// per (condition, sentence) cell, so C x N trials (45 in the paper).
//
// Assignment (cyclic, then randomised): with random permutations sigma of the P subjects, tau
// of the C x N cells and pi of the B bins, subject p sees in cell j the bin
//   pi[(sigma[p] + tau[j]) mod B].
// In a cell the P subjects then cover every bin floor(P/B) or ceil(P/B) times, so with P = 2B
// (the paper: 40 subjects, 20 bins) every comparison is seen by exactly two subjects (900
// comparisons, 1800 votes); each subject sees every bin at least once when C x N >= B, the
// remaining trials spread at random. The original is on the left or right at random, once per
// comparison (both viewers of a comparison see the same video), and each playlist is shuffled.
// Randomness is mt19937_64 with rigcast's own bounded draws, so a seed gives the same plan,
// byte for byte, on every platform.
//
// Files of a plan directory (written atomically; the same inputs give the same bytes):
//   plan.json         format, seed, sentences, subjects, bins, dimension, conditions with their
//                     bins (k_first, k_last, k) and RMSE per k
//   key.csv           comparison,video,target,method,svd_speakers,sentence,bin,k,rmse_mm,
//                     original_side,views        the answer key, one row per comparison shown
//   subject_NN.csv    trial,comparison,video     one playlist per subject (01..P), what is shown
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "rigcast/core/status.h"
#include "rigcast/pca/k_bins.h"

namespace rigcast {

struct PlanCondition {
  std::string target;
  std::string method;           // self, all, heldout (as in the evaluation CSVs)
  std::string svd_speakers;     // '+'-joined speakers whose data built U
  std::vector<KBin> bins;       // 1..B; bins[b - 1].middle is the k shown (error_share unused)
  std::vector<double> rmse_mm;  // rmse_mm[k - 1], k = 1..d
  std::string label() const { return target + "." + svd_speakers; }
};

struct PlanComparison {
  int id = 0;         // 1-based, order of (condition, sentence, bin)
  int condition = 0;  // index into PerceptionPlan::conditions
  int sentence = 0;   // 1..N: the target speaker's N-th take
  int bin = 0;        // 1..B
  int k = 0;          // the bin's representative
  double rmse_mm = 0;
  bool original_left = true;
  int views = 0;      // subjects who see it
  std::string video;  // file stem: target_method_sNN_bNN
};

struct PerceptionPlan {
  uint64_t seed = 1;
  int sentences = 0, subjects = 0, bins = 0, dimension = 0;
  std::vector<PlanCondition> conditions;
  std::vector<PlanComparison> comparisons;  // by id (id = index + 1)
  std::vector<std::vector<int>> playlists;  // per subject: comparison ids in trial order
};

struct PlanOptions {
  int sentences = 5;
  int subjects = 40;
  uint64_t seed = 1;
};

// The conditions of a `pca evaluate` output directory (bins.csv and rmse.csv). Errors name the
// file, line and field; every condition must have the same number of bins and all k = 1..d.
Expected<std::vector<PlanCondition>> read_evaluation_conditions(const std::string& eval_dir);

// Bounds on a plan's size: 1 <= sentences, subjects <= kMaxPlanSentences, kMaxPlanSubjects and
// subjects x conditions x sentences (the trials) <= kMaxPlanTrials. Errors name the option.
inline constexpr int kMaxPlanSentences = 100000, kMaxPlanSubjects = 100000;
inline constexpr int64_t kMaxPlanTrials = 100000000;
Status check_plan_sizes(const PlanOptions& options, int64_t condition_count);

// The plan (sizes checked as check_plan_sizes); *warnings (optional) says when P does not allow
// equal views; *notes (optional) when a subject's trials are fewer than the bins (by design:
// every subject rates each condition and sentence once, so a small plan shows each subject only
// some bins, and the subjects together cover them all).
Expected<PerceptionPlan> perception_plan(const std::vector<PlanCondition>& conditions,
                                         const PlanOptions& options,
                                         std::vector<std::string>* warnings = nullptr,
                                         std::vector<std::string>* notes = nullptr);

// Writes plan.json, key.csv and subject_NN.csv into `dir` (created if missing).
Status write_perception_plan(const PerceptionPlan& plan, const std::string& dir);
// Reads a plan directory back (every file checked against plan.json).
Expected<PerceptionPlan> read_perception_plan(const std::string& dir);

// The playlist file name of subject s (1-based): "subject_07.csv" (width >= 2 digits).
std::string subject_file_name(int subject, int subjects);

}  // namespace rigcast
