#include "rigcast/perception/wilcoxon.h"

#include <algorithm>
#include <cmath>
#include <numeric>

namespace rigcast {
namespace {

// Average ranks (1-based) of v, ties sharing the mean of their positions (scipy rankdata).
// *tie_sizes gets the size of every group of equal values with more than one member.
std::vector<double> average_ranks(const std::vector<double>& v, std::vector<int>* group_sizes) {
  std::vector<size_t> order(v.size());
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(), [&](size_t a, size_t b) { return v[a] < v[b]; });
  std::vector<double> r(v.size());
  for (size_t i = 0; i < order.size();) {
    size_t j = i + 1;
    while (j < order.size() && v[order[j]] == v[order[i]]) ++j;
    const double rank = 0.5 * static_cast<double>(i + 1 + j);  // mean of i+1 .. j
    for (size_t t = i; t < j; ++t) r[order[t]] = rank;
    if (group_sizes) group_sizes->push_back(static_cast<int>(j - i));
    i = j;
  }
  return r;
}

// Phi(a) with the branches of cephes ndtr (scipy.special.ndtr), so tails agree with scipy.
double ndtr(double a) {
  const double x = a * M_SQRT1_2, z = std::fabs(x);
  if (z < M_SQRT1_2) return 0.5 + 0.5 * std::erf(x);
  const double y = 0.5 * std::erfc(z);
  return x > 0 ? 1.0 - y : y;
}

}  // namespace

Expected<ZeroMethod> parse_zero_method(const std::string& t) {
  if (t == "wilcox") return ZeroMethod::kWilcox;
  if (t == "pratt") return ZeroMethod::kPratt;
  if (t == "zsplit") return ZeroMethod::kZsplit;
  return InvalidInput("option 'zero_method': expected wilcox, pratt or zsplit, found '" + t + "'");
}

Expected<WilcoxonMode> parse_wilcoxon_mode(const std::string& t) {
  if (t == "auto") return WilcoxonMode::kAuto;
  if (t == "exact") return WilcoxonMode::kExact;
  if (t == "approx") return WilcoxonMode::kApprox;
  return InvalidInput("option 'mode': expected auto, exact or approx, found '" + t + "'");
}

const char* zero_method_name(ZeroMethod m) {
  switch (m) {
    case ZeroMethod::kWilcox:
      return "wilcox";
    case ZeroMethod::kPratt:
      return "pratt";
    case ZeroMethod::kZsplit:
      return "zsplit";
  }
  return "unknown";
}

const char* wilcoxon_mode_name(WilcoxonMode m) {
  switch (m) {
    case WilcoxonMode::kAuto:
      return "auto";
    case WilcoxonMode::kExact:
      return "exact";
    case WilcoxonMode::kApprox:
      return "approx";
  }
  return "unknown";
}

std::vector<double> wilcoxon_null_pmf(int n) {
  // Halving and adding keeps every entry an exact dyadic fraction for n <= 50.
  std::vector<double> c{1.0};
  for (int k = 1; k <= n; ++k) {
    std::vector<double> next(static_cast<size_t>(k) * (k + 1) / 2 + 1, 0.0);
    const size_t m = c.size();
    for (size_t i = 0; i < m; ++i) next[i] = c[i] * 0.5;
    for (size_t i = 0; i < m; ++i) next[next.size() - m + i] += c[i] * 0.5;
    c = std::move(next);
  }
  return c;
}

const std::vector<double>& WilcoxonPmfCache::pmf(int n) {
  auto it = by_n_.find(n);
  if (it == by_n_.end()) it = by_n_.emplace(n, wilcoxon_null_pmf(n)).first;
  return it->second;
}

Expected<WilcoxonResult> wilcoxon(const std::vector<double>& d_in, const WilcoxonOptions& o,
                                  WilcoxonPmfCache* cache) {
  for (size_t i = 0; i < d_in.size(); ++i)
    if (!std::isfinite(d_in[i]))
      return InvalidInput("wilcoxon: difference " + std::to_string(i + 1) +
                          ": expected a finite number");
  WilcoxonResult res;
  if (d_in.empty()) {
    res.statistic = res.p_value = std::nan("");
    return res;
  }
  bool exact =
      o.mode == WilcoxonMode::kExact || (o.mode == WilcoxonMode::kAuto && d_in.size() <= 50);
  const int n_zero = static_cast<int>(std::count(d_in.begin(), d_in.end(), 0.0));
  if (n_zero > 0) exact = false;
  if (exact && d_in.size() > static_cast<size_t>(kMaxExactWilcoxon))
    return InvalidInput("option 'mode' exact: n = " + std::to_string(d_in.size()) +
                        " differences, expected <= " + std::to_string(kMaxExactWilcoxon) +
                        " (the exact distribution needs O(n^3) time; use auto or approx)");
  std::vector<double> d = d_in;
  if (!exact) {
    if (o.zero_method != ZeroMethod::kZsplit && n_zero == static_cast<int>(d.size()))
      return InvalidInput(std::string("wilcoxon: every difference is zero: zero method ") +
                          zero_method_name(o.zero_method) + " needs at least one non-zero");
    if (o.zero_method == ZeroMethod::kWilcox)
      d.erase(std::remove(d.begin(), d.end(), 0.0), d.end());
  }
  const int count = static_cast<int>(d.size());
  std::vector<double> absd(d.size());
  for (size_t i = 0; i < d.size(); ++i) absd[i] = std::fabs(d[i]);
  const std::vector<double> r = average_ranks(absd, nullptr);
  double r_plus = 0, r_minus = 0, r_zero = 0;
  for (size_t i = 0; i < d.size(); ++i) {
    if (d[i] > 0) r_plus += r[i];
    if (d[i] < 0) r_minus += r[i];
    if (d[i] == 0) r_zero += r[i];
  }
  if (o.zero_method == ZeroMethod::kZsplit) {
    r_plus += r_zero / 2.0;
    r_minus += r_zero / 2.0;
  }
  const double t = std::min(r_plus, r_minus);
  res.statistic = t;
  res.n = count;
  res.exact = exact;
  if (!exact) {
    const double cn = count;
    double mn = cn * (cn + 1.0) * 0.25;
    double se = cn * (cn + 1.0) * (2.0 * cn + 1.0);
    std::vector<double> ranked;  // the ranks whose ties enter the variance
    if (o.zero_method == ZeroMethod::kPratt) {
      for (size_t i = 0; i < d.size(); ++i)
        if (d[i] != 0) ranked.push_back(r[i]);
      const double nz = n_zero;
      mn -= nz * (nz + 1.0) * 0.25;
      se -= nz * (nz + 1.0) * (2.0 * nz + 1.0);
    } else {
      ranked = r;
    }
    std::vector<int> groups;
    average_ranks(ranked, &groups);
    double ties = 0;
    for (int g : groups)
      if (g > 1) ties += static_cast<double>(g) * (static_cast<double>(g) * g - 1.0);
    se -= 0.5 * ties;
    se = std::sqrt(se / 24.0);
    double cc = 0;
    if (o.correction) cc = 0.5 * (t > mn ? 1.0 : (t < mn ? -1.0 : 0.0));
    const double z = (t - mn - cc) / se;
    res.z = z;
    res.p_value = 2.0 * ndtr(-std::fabs(z));
  } else {
    std::vector<double> own;
    if (!cache) own = wilcoxon_null_pmf(count);
    const std::vector<double>& pmf = cache ? cache->pmf(count) : own;
    const auto rp = static_cast<size_t>(r_plus);  // truncation, as scipy's int()
    double p;
    if (rp == (pmf.size() - 1) / 2) {
      p = 1.0;
    } else {
      double p_less = 0, p_greater = 0;
      for (size_t i = 0; i <= rp && i < pmf.size(); ++i) p_less += pmf[i];
      for (size_t i = rp; i < pmf.size(); ++i) p_greater += pmf[i];
      p = 2.0 * std::min(p_greater, p_less);
    }
    res.p_value = std::clamp(p, 0.0, 1.0);
  }
  return res;
}

Expected<WilcoxonResult> wilcoxon(const std::vector<double>& x, const std::vector<double>& y,
                                  const WilcoxonOptions& o, WilcoxonPmfCache* cache) {
  if (x.size() != y.size())
    return InvalidInput("wilcoxon: x has " + std::to_string(x.size()) + " values but y has " +
                        std::to_string(y.size()) + "; paired samples need the same length");
  std::vector<double> d(x.size());
  for (size_t i = 0; i < x.size(); ++i) d[i] = x[i] - y[i];
  return wilcoxon(d, o, cache);
}

}  // namespace rigcast
