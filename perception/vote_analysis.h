// Analysis of the perceptual test's votes (Schabus, Pucher & Hofer, AVSP 2013, section 4.2,
// Fig. 5 and Table 2) and the paper's choice of k.
//
// Votes CSV: header `subject,sentence,target,method,bin,k,original_side,answer` (any column
// order, extra columns ignored), answer same|different, original_side left|right; an optional
// `source` column says `simulated` for votes `perception simulate` made (else: viewers).
//
// Bin pairs: for bins a < b, the paired Wilcoxon signed-rank test (wilcoxon.h) between the
// numbers of "different" votes of a and of b in each (target, method, sentence) cell that has
// votes in both bins (the paper pairs by method and utterance, ignoring the subject). A pair
// whose differences are all zero (or that has no common cell) has p = 1: no evidence of a
// difference. Significant: p < alpha; after Bonferroni: p < alpha / (number of pairs).
//
// Choice of k (the paper's rule): the smallest bin b such that no two of the bins b..B differ
// significantly (uncorrected); k = 1 + the largest k that any condition has in bin b - 1
// (k_last of bin b - 1 from the plan when given, else the largest k shown in bin b - 1).
// b = 1 (no bin differs from any other) gives k = 1.
#pragma once

#include <string>
#include <string_view>
#include <vector>

#include "rigcast/core/status.h"
#include "rigcast/perception/perception_plan.h"
#include "rigcast/perception/wilcoxon.h"

namespace rigcast {

// Bins a votes CSV may name (B bins give B (B - 1) / 2 tests).
inline constexpr int kMaxVoteBins = 100;

struct Vote {
  std::string subject;
  int sentence = 0;
  std::string target, method;
  int bin = 0, k = 0;
  bool original_left = true;
  bool different = false;
  bool simulated = false;  // made by perception simulate, not given by a viewer
};

// Parses a votes CSV; errors name source, line and field. At least one vote.
Expected<std::vector<Vote>> parse_votes(std::string_view text, const std::string& source);
Expected<std::vector<Vote>> read_votes(const std::string& path);
// The CSV text of votes (the header above, in that order; with a `source` column when any vote
// is simulated).
std::string votes_csv(const std::vector<Vote>& votes);

struct BinVotes {
  int bin = 0;
  std::string method;  // empty in per_bin
  int votes = 0, different = 0;
  double percent_different = 0;  // 0 when there are no votes
};

struct BinPair {
  int bin_a = 0, bin_b = 0;
  int n = 0;  // paired (target, method, sentence) cells
  double statistic = 0, p_value = 1;
  bool significant = false, significant_bonferroni = false;
};

struct KChoice {
  int bin = 1;  // b
  int k = 1;
  std::string k_source;  // "plan" (k_last of bin b-1) or "votes" (largest k shown)
  std::string reason;
};

struct VoteAnalysis {
  int bins = 0;  // B = the largest bin voted on
  int votes = 0;
  int simulated_votes = 0;  // of them, made by perception simulate
  double alpha = 0.05, alpha_bonferroni = 0.05;
  WilcoxonOptions test;
  std::vector<BinVotes> per_bin;         // bins 1..B
  std::vector<BinVotes> per_bin_method;  // by bin, then method in first-seen order
  std::vector<BinPair> pairs;            // (1,2), (1,3), ..., (B-1,B)
  KChoice choice;
};

struct VoteAnalysisOptions {
  WilcoxonOptions test;
  double alpha = 0.05;
};

// `plan` (optional) gives the bins' k ranges for the choice of k.
Expected<VoteAnalysis> vote_analysis(const std::vector<Vote>& votes,
                                     const VoteAnalysisOptions& options,
                                     const PerceptionPlan* plan = nullptr);

// per_bin.csv, per_bin_method.csv, bin_pairs.csv, table2.txt, fig5_votes.svg, chosen_k.json
// and (last) report.html, each atomically, into `dir` (created if missing).
Status write_vote_report(const VoteAnalysis& analysis, const std::string& dir,
                         const std::string& votes_source);

// The paper's Table 2 as text: row/column per bin, ■ significant after Bonferroni, □ only
// without, '·' on the diagonal, blank otherwise.
std::string table2_text(const VoteAnalysis& analysis);

}  // namespace rigcast
