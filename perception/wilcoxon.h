// The paired Wilcoxon signed-rank test, two-sided, exactly as scipy 1.10's
// scipy.stats.wilcoxon(x, y, zero_method, correction, alternative="two-sided", method=mode)
// computes it (the paper's Table 2 test; scipy is the reference the tests compare against).
//
// scipy 1.10 semantics, reproduced on purpose (they differ from some textbooks):
//   * d = x - y. mode auto means exact when n = len(d) <= 50, approx otherwise. Exact is used
//     even with ties (the rank sum r_plus is then truncated to an integer, as scipy does);
//     any zero difference switches exact to approx.
//   * approx: wilcox drops zero differences before ranking; pratt ranks them and then drops
//     them (Cureton's adjustment of mean and variance); zsplit splits their ranks evenly
//     between r_plus and r_minus. The variance gets the tie correction
//     -1/2 sum t (t^2 - 1) over groups of tied ranks; correction subtracts
//     0.5 sign(T - mean) (continuity). p = 2 Phi(-|z|).
//   * statistic T = min(r_plus, r_minus).
#pragma once

#include <map>
#include <string>
#include <vector>

#include "rigcast/core/status.h"

namespace rigcast {

enum class ZeroMethod { kWilcox, kPratt, kZsplit };
enum class WilcoxonMode { kAuto, kExact, kApprox };

struct WilcoxonOptions {
  ZeroMethod zero_method = ZeroMethod::kWilcox;
  bool correction = false;  // continuity correction (approx only)
  WilcoxonMode mode = WilcoxonMode::kAuto;
};

struct WilcoxonResult {
  double statistic = 0.0;  // min(r_plus, r_minus)
  double p_value = 1.0;    // two-sided, in [0, 1]
  int n = 0;               // differences ranked (zeros dropped by wilcox in approx mode)
  bool exact = false;      // exact null distribution used (else the normal approximation)
  double z = 0.0;          // normal-approximation z (0 when exact)
};

// "wilcox" | "pratt" | "zsplit" and "auto" | "exact" | "approx"; errors name the value.
Expected<ZeroMethod> parse_zero_method(const std::string& text);
Expected<WilcoxonMode> parse_wilcoxon_mode(const std::string& text);
const char* zero_method_name(ZeroMethod m);
const char* wilcoxon_mode_name(WilcoxonMode m);

// Exact null distributions by n, reused across calls (wilcoxon_null_pmf costs O(n^3)).
class WilcoxonPmfCache {
 public:
  const std::vector<double>& pmf(int n);

 private:
  std::map<int, std::vector<double>> by_n_;
};

// mode exact refuses more differences than this (the exact table is O(n^2) memory, O(n^3)
// time); auto only goes exact for n <= 50.
inline constexpr int kMaxExactWilcoxon = 2000;

// Test on the differences d = x - y. Errors: a non-finite difference; every difference zero in
// approx mode with wilcox or pratt (scipy raises there too); mode exact with more than
// kMaxExactWilcoxon differences. No differences at all gives
// statistic and p NaN, n = 0 (as scipy).
// `cache` (optional) keeps exact null distributions for later calls.
Expected<WilcoxonResult> wilcoxon(const std::vector<double>& d, const WilcoxonOptions& options,
                                  WilcoxonPmfCache* cache = nullptr);
// Paired samples: x and y must have the same length.
Expected<WilcoxonResult> wilcoxon(const std::vector<double>& x, const std::vector<double>& y,
                                  const WilcoxonOptions& options,
                                  WilcoxonPmfCache* cache = nullptr);

// P(R_plus = r) for r = 0..n(n+1)/2 under the null (no ties), scipy's recursion.
std::vector<double> wilcoxon_null_pmf(int n);

}  // namespace rigcast
