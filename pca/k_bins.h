// Partition of the candidate dimensions k = 1..d into bins of about equal reconstruction error,
// as in Schabus, Pucher & Hofer (AVSP 2013), section 4.2 and Table 1: small bins at low k, where
// one more dimension matters much, wide bins at high k.
//
// Exact rule. Let e_k = RMSE(k) for k = 1..d, T = e_1 + ... + e_d, and B = min(bins, d).
//   * Bins 1..B are contiguous, non-empty and together cover k = 1..d exactly once (Table 1's
//     bin 19 ends at 99). Among all such partitions the one chosen minimises
//     sum_b (W_b - T/B)^2, where W_b is the sum of e_k over bin b (dynamic programming,
//     O(B d^2)); exact ties go to the earliest start of each bin, so the
//     result is deterministic.
//   * Bin B + 1 = {d} (Table 1's bin 20 = {99}); it repeats k = d, where the error is 0.
//   * Each bin's representative is its middle value floor((first + last) / 2).
//   * error_share = W_b / T (0 when T = 0; the extra bin reports e_d / T).
#pragma once

#include <vector>

#include "rigcast/core/status.h"

namespace rigcast {

struct KBin {
  int first = 0;   // smallest k in the bin
  int last = 0;    // largest k in the bin
  int middle = 0;  // representative: floor((first + last) / 2)
  double error_share = 0.0;
};

// `rmse_by_k[k - 1]` = RMSE at k (finite, >= 0), k = 1..d. Returns B + 1 bins (B = min(bins,
// d)), the last being {d}. Errors: empty input, bins < 1, a negative or non-finite error.
Expected<std::vector<KBin>> k_bins(const std::vector<double>& rmse_by_k, int bins = 19);

}  // namespace rigcast
