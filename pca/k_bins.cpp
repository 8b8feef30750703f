#include "rigcast/pca/k_bins.h"

#include <cmath>
#include <limits>
#include <string>

namespace rigcast {

Expected<std::vector<KBin>> k_bins(const std::vector<double>& rmse_by_k, int bins) {
  const int d = static_cast<int>(rmse_by_k.size());
  if (d == 0) return InvalidInput("k bins: no errors given");
  if (bins < 1) return InvalidInput("k bins: need at least 1 bin, got " + std::to_string(bins));
  for (int k = 0; k < d; ++k)
    if (!std::isfinite(rmse_by_k[k]) || rmse_by_k[k] < 0)
      return InvalidInput("k bins: RMSE at k = " + std::to_string(k + 1) +
                          " is negative or not finite");
  const int b_count = std::min(bins, d);
  std::vector<double> prefix(d + 1, 0.0);  // prefix[j] = e_1 + ... + e_j
  for (int k = 0; k < d; ++k) prefix[k + 1] = prefix[k] + rmse_by_k[k];
  const double total = prefix[d];
  const double target = total / b_count;

  // cost[b][j]: best cost of splitting k = 1..j into b bins; from[b][j]: end of bin b - 1.
  const double inf = std::numeric_limits<double>::infinity();
  std::vector<std::vector<double>> cost(b_count + 1, std::vector<double>(d + 1, inf));
  std::vector<std::vector<int>> from(b_count + 1, std::vector<int>(d + 1, 0));
  cost[0][0] = 0.0;
  for (int b = 1; b <= b_count; ++b) {
    // Bin b ends at j; bins b + 1..B still need at least one value each.
    for (int j = b; j <= d - (b_count - b); ++j) {
      for (int i = b - 1; i < j; ++i) {
        if (cost[b - 1][i] == inf) continue;
        const double w = prefix[j] - prefix[i] - target;
        const double c = cost[b - 1][i] + w * w;
        if (c < cost[b][j]) {
          cost[b][j] = c;
          from[b][j] = i;
        }
      }
    }
  }
  std::vector<KBin> out(b_count + 1);
  int end = d;
  for (int b = b_count; b >= 1; --b) {
    const int begin = from[b][end];  // bin b holds k = begin + 1..end
    KBin& bin = out[b - 1];
    bin.first = begin + 1;
    bin.last = end;
    bin.middle = (bin.first + bin.last) / 2;
    bin.error_share = total > 0 ? (prefix[end] - prefix[begin]) / total : 0.0;
    end = begin;
  }
  KBin& last = out[b_count];
  last.first = last.last = last.middle = d;
  last.error_share = total > 0 ? rmse_by_k[d - 1] / total : 0.0;
  return out;
}

}  // namespace rigcast
