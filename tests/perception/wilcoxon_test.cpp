// The Wilcoxon signed-rank test against scipy 1.10 (run at test time through /usr/bin/python3)
// and against tabulated critical values.
#include "rigcast/perception/wilcoxon.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <fstream>
#include <nlohmann/json.hpp>
#include <random>

#include "test_util.h"

namespace rigcast {
namespace {

struct Case {
  std::vector<double> x, y;
  WilcoxonOptions o;
};

// Random paired samples of every flavour: small and large n, continuous, integer votes (ties
// and zeros), many zeros, all zeros.
std::vector<Case> random_cases() {
  std::mt19937_64 rng(20130831);
  std::vector<Case> cases;
  const ZeroMethod zms[] = {ZeroMethod::kWilcox, ZeroMethod::kPratt, ZeroMethod::kZsplit};
  const WilcoxonMode modes[] = {WilcoxonMode::kAuto, WilcoxonMode::kExact, WilcoxonMode::kApprox};
  for (int kind = 0; kind < 6; ++kind)
    for (ZeroMethod zm : zms)
      for (bool corr : {false, true})
        for (WilcoxonMode mode : modes)
          for (int rep = 0; rep < 3; ++rep) {
            Case c;
            c.o = {zm, corr, mode};
            std::uniform_int_distribution<int> small_n(1, 25), large_n(51, 90);
            const int n = kind == 3 ? large_n(rng) : small_n(rng);
            std::normal_distribution<double> normal(0.0, 1.0);
            std::uniform_int_distribution<int> votes(0, 2), few(0, 4);
            for (int i = 0; i < n; ++i) {
              double a, b;
              switch (kind) {
                case 0:
                  a = normal(rng);
                  b = normal(rng) + 0.4;
                  break;  // continuous
                case 1:
                  a = votes(rng);
                  b = votes(rng);
                  break;  // paper's votes
                case 2:
                  a = few(rng);
                  b = std::round(normal(rng)) + 1;
                  break;  // ties
                case 3:
                  a = votes(rng);
                  b = few(rng) * 0.5;
                  break;  // large n, ties, zeros
                case 4:
                  a = normal(rng);
                  b = a + (i % 3 == 0 ? 0.0 : normal(rng));
                  break;
                default:
                  a = std::round(normal(rng) * 3);
                  b = std::round(normal(rng) * 3);
                  break;
              }
              c.x.push_back(a);
              c.y.push_back(b);
            }
            cases.push_back(std::move(c));
          }
  // Exact ties of |d| without zeros (exact mode truncates r_plus), and all-zero samples.
  for (WilcoxonMode mode : modes)
    for (ZeroMethod zm : zms) {
      cases.push_back({{1, 2, 3, 4, 5, 6, 7}, {2, 1, 1, 6, 7, 8, 4}, {zm, false, mode}});
      cases.push_back({{1, 1, 1}, {1, 1, 1}, {zm, true, mode}});
      cases.push_back({{3, 1, 4, 1, 5, 9, 2, 6}, {3, 2, 4, 1, 8, 9, 1, 6}, {zm, true, mode}});
    }
  return cases;
}

bool scipy_available() {
  return std::system("/usr/bin/python3 -c 'import scipy.stats' >/dev/null 2>&1") == 0;
}

TEST(Wilcoxon, MatchesScipy) {
  if (!scipy_available()) {
    const char* ci = std::getenv("CI");
    if (ci && std::string(ci) == "true") FAIL() << "CI=true but /usr/bin/python3 lacks scipy";
    GTEST_SKIP() << "skipped: /usr/bin/python3 has no scipy (apt-get install python3-scipy)";
  }
  test::TempDir dir;
  const auto cases = random_cases();
  nlohmann::json in = nlohmann::json::array();
  for (const Case& c : cases)
    in.push_back({{"x", c.x},
                  {"y", c.y},
                  {"zero_method", zero_method_name(c.o.zero_method)},
                  {"correction", c.o.correction},
                  {"mode", wilcoxon_mode_name(c.o.mode)}});
  std::ofstream(dir.file("in.json")) << in.dump();
  std::ofstream(dir.file("ref.py")) << R"PY(
import json, sys, warnings
import scipy, scipy.stats
warnings.simplefilter("ignore")
out = []
for c in json.load(open(sys.argv[1])):
    try:
        r = scipy.stats.wilcoxon(c["x"], c["y"], zero_method=c["zero_method"],
                                 correction=c["correction"], method=c["mode"])
        out.append({"statistic": float(r.statistic), "p": float(r.pvalue)})
    except ValueError as e:
        out.append({"error": str(e)})
json.dump({"version": scipy.__version__, "results": out}, open(sys.argv[2], "w"))
)PY";
  ASSERT_EQ(std::system(("/usr/bin/python3 '" + dir.file("ref.py") + "' '" + dir.file("in.json") +
                         "' '" + dir.file("out.json") + "'")
                            .c_str()),
            0);
  const auto ref = nlohmann::json::parse(test::slurp(dir.file("out.json")));
  EXPECT_EQ(ref["version"].get<std::string>().substr(0, 4), "1.10");
  ASSERT_EQ(ref["results"].size(), cases.size());
  int compared = 0, errors = 0;
  double worst = 0;
  for (size_t i = 0; i < cases.size(); ++i) {
    const auto& r = ref["results"][i];
    auto mine = wilcoxon(cases[i].x, cases[i].y, cases[i].o);
    if (r.contains("error")) {
      EXPECT_FALSE(mine.ok()) << "case " << i << ": scipy: " << r["error"];
      ++errors;
      continue;
    }
    ASSERT_TRUE(mine.ok()) << "case " << i << ": " << mine.status().message();
    EXPECT_EQ(mine->statistic, r["statistic"].get<double>()) << "case " << i;
    const double p = r["p"].get<double>();
    const double rel = std::fabs(mine->p_value - p) / std::max(p, 1e-300);
    worst = std::max(worst, rel);
    EXPECT_LE(rel, 1e-10) << "case " << i << ": p " << mine->p_value << " vs scipy " << p;
    ++compared;
  }
  EXPECT_GE(compared, 200);
  std::printf(
      "wilcoxon vs scipy %s: %d cases compared, %d errors on both sides, worst relative "
      "p difference %.3g\n",
      ref["version"].get<std::string>().c_str(), compared, errors, worst);
}

// Two-sided alpha = 0.05 critical values of T (reject when T <= value), n = 6..20, from the
// standard table (e.g. Siegel & Castellan, Nonparametric Statistics, Table H).
TEST(Wilcoxon, ExactMatchesTabulatedCriticalValues) {
  const int crit[] = {0, 2, 3, 5, 8, 10, 13, 17, 21, 25, 29, 34, 40, 46, 52};
  for (int n = 6; n <= 20; ++n) {
    const int c = crit[n - 6];
    for (int t : {c, c + 1}) {
      // Differences 1..n with ranks 1..t... made negative so that r_minus = t exactly: pick the
      // largest ranks first (greedy), any set of ranks summing to t works.
      std::vector<double> d;
      int left = t;
      for (int r = n; r >= 1; --r) {
        if (r <= left) {
          d.push_back(-r);
          left -= r;
        } else {
          d.push_back(r);
        }
      }
      ASSERT_EQ(left, 0);
      auto res = wilcoxon(d, {ZeroMethod::kWilcox, false, WilcoxonMode::kExact});
      ASSERT_TRUE(res.ok());
      EXPECT_EQ(res->statistic, t);
      if (t == c)
        EXPECT_LE(res->p_value, 0.05) << "n " << n;
      else
        EXPECT_GT(res->p_value, 0.05) << "n " << n;
    }
  }
}

TEST(Wilcoxon, ExactHasNoCriticalValueBelowSix) {
  // n = 5: even T = 0 has p = 2 / 32 = 0.0625 > 0.05, as the tables leave it blank.
  auto r = wilcoxon(std::vector<double>{1, 2, 3, 4, 5},
                    {ZeroMethod::kWilcox, false, WilcoxonMode::kExact});
  ASSERT_TRUE(r.ok());
  EXPECT_EQ(r->statistic, 0);
  EXPECT_EQ(r->p_value, 0.0625);
}

TEST(Wilcoxon, ErrorsAndEdges) {
  EXPECT_FALSE(wilcoxon(std::vector<double>{1, 2}, std::vector<double>{1}, {}).ok());
  EXPECT_FALSE(wilcoxon(std::vector<double>{0, 0}, {}).ok());  // all zero, wilcox
  auto z = wilcoxon(std::vector<double>{0, 0}, {ZeroMethod::kZsplit, false, WilcoxonMode::kAuto});
  ASSERT_TRUE(z.ok());
  EXPECT_EQ(z->p_value, 1.0);
  EXPECT_FALSE(wilcoxon(std::vector<double>{1, NAN}, {}).ok());
  auto e = wilcoxon(std::vector<double>{}, {});
  ASSERT_TRUE(e.ok());
  EXPECT_TRUE(std::isnan(e->p_value));
  EXPECT_FALSE(parse_zero_method("x").ok());
  EXPECT_FALSE(parse_wilcoxon_mode("exactly").ok());
}

// Mode exact builds an O(n^2) table in O(n^3) time: refused above kMaxExactWilcoxon differences
// (naming --mode exact and n); auto is exact only up to n = 50, so large samples still work.
TEST(Wilcoxon, ExactRefusesLargeSamples) {
  std::vector<double> d(kMaxExactWilcoxon + 1);
  for (size_t i = 0; i < d.size(); ++i) d[i] = (i % 3 == 0 ? -1.0 : 1.0) * (1.0 + i);
  auto r = wilcoxon(d, {ZeroMethod::kWilcox, false, WilcoxonMode::kExact});
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.status().code(), StatusCode::kInvalidInput);
  EXPECT_NE(r.status().message().find("option 'mode' exact: n = 2001"), std::string::npos)
      << r.status().message();
  for (WilcoxonMode mode : {WilcoxonMode::kAuto, WilcoxonMode::kApprox}) {
    auto a = wilcoxon(d, {ZeroMethod::kWilcox, false, mode});
    ASSERT_TRUE(a.ok()) << a.status().message();
    EXPECT_FALSE(a->exact);
  }
  d.pop_back();
  d.resize(300);
  auto small = wilcoxon(d, {ZeroMethod::kWilcox, false, WilcoxonMode::kExact});
  ASSERT_TRUE(small.ok()) << small.status().message();
  EXPECT_TRUE(small->exact);
}

// The per-n cache of exact null distributions gives the same results as building them anew.
TEST(Wilcoxon, PmfCacheGivesTheSameResults) {
  WilcoxonPmfCache cache;
  const WilcoxonOptions exact{ZeroMethod::kWilcox, false, WilcoxonMode::kExact};
  for (int rep = 0; rep < 3; ++rep)
    for (int n = 1; n <= 40; n += 3) {
      std::vector<double> d(n);
      for (int i = 0; i < n; ++i) d[i] = ((i * 7 + rep) % 5 < 2 ? -1.0 : 1.0) * (i + 1 + rep);
      auto a = wilcoxon(d, exact), b = wilcoxon(d, exact, &cache);
      ASSERT_TRUE(a.ok() && b.ok());
      EXPECT_EQ(a->p_value, b->p_value) << "n " << n;
      EXPECT_EQ(a->statistic, b->statistic);
    }
  EXPECT_EQ(cache.pmf(40), wilcoxon_null_pmf(40));
}

}  // namespace
}  // namespace rigcast
