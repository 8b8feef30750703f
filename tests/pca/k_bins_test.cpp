#include "rigcast/pca/k_bins.h"

#include <gtest/gtest.h>

#include <cmath>
#include <functional>

namespace rigcast {
namespace {

// A PCA-like error curve: fast decay at low k, a long flat tail, 0 at k = d.
std::vector<double> curve(int d) {
  std::vector<double> e(d);
  for (int k = 1; k <= d; ++k) e[k - 1] = 3.0 * std::exp(-0.35 * k) + 0.4 * (d - k) / d;
  e[d - 1] = 0;
  return e;
}

void expect_structure(const std::vector<KBin>& bins, int d, int b) {
  ASSERT_EQ(static_cast<int>(bins.size()), b + 1);
  EXPECT_EQ(bins.front().first, 1);
  for (int i = 0; i < b; ++i) {
    EXPECT_LE(bins[i].first, bins[i].last);
    if (i) {
      EXPECT_EQ(bins[i].first, bins[i - 1].last + 1);  // contiguous
    }
    EXPECT_EQ(bins[i].middle, (bins[i].first + bins[i].last) / 2);
  }
  EXPECT_EQ(bins[b - 1].last, d);  // bins 1..B cover 1..d
  EXPECT_EQ(bins[b].first, d);     // the extra bin is {d}
  EXPECT_EQ(bins[b].last, d);
  EXPECT_EQ(bins[b].middle, d);
}

TEST(KBins, TableOneShape) {
  const int d = 99;
  auto bins = k_bins(curve(d));
  ASSERT_TRUE(bins.ok());
  expect_structure(*bins, d, 19);
  // Small bins at low k, wide at high k.
  EXPECT_EQ((*bins)[0].first, 1);
  EXPECT_EQ((*bins)[0].last, 1);
  const int first_width = (*bins)[1].last - (*bins)[1].first + 1;
  const int last_width = (*bins)[18].last - (*bins)[18].first + 1;
  EXPECT_LE(first_width, 2);
  EXPECT_GE(last_width, 10);
  for (int i = 1; i < 19; ++i)
    EXPECT_GE((*bins)[i].last - (*bins)[i].first + 1, (*bins)[i - 1].last - (*bins)[i - 1].first)
        << "bin " << i + 1;  // widths never shrink by more than 1
  // About equal shares, and they add up to 1.
  double total = 0;
  for (int i = 0; i < 19; ++i) {
    total += (*bins)[i].error_share;
    if (i > 0) {
      EXPECT_NEAR((*bins)[i].error_share, 1.0 / 19, 0.03) << "bin " << i + 1;
    }
  }
  EXPECT_NEAR(total, 1.0, 1e-12);
  EXPECT_EQ((*bins)[19].error_share, 0.0);
  for (const KBin& bin : *bins) std::cout << bin.first << "-" << bin.last << " ";
  std::cout << "\n";
}

TEST(KBins, DynamicProgrammeIsOptimal) {
  // Brute force over all partitions of 1..9 into 4 bins.
  const std::vector<double> e = {5, 3, 2.5, 1, 0.9, 0.8, 0.3, 0.1, 0};
  auto bins = k_bins(e, 4);
  ASSERT_TRUE(bins.ok());
  expect_structure(*bins, 9, 4);
  const double total = 13.6, target = total / 4;
  auto cost_of = [&](const std::vector<int>& ends) {
    double c = 0, prev = 0;
    int begin = 0;
    for (int end : ends) {
      double w = 0;
      for (int k = begin; k < end; ++k) w += e[k];
      c += (w - target) * (w - target);
      begin = end;
      prev = w;
    }
    (void)prev;
    return c;
  };
  double best = 1e300;
  for (int a = 1; a < 9; ++a)
    for (int b = a + 1; b < 9; ++b)
      for (int c = b + 1; c < 9; ++c) best = std::min(best, cost_of({a, b, c, 9}));
  std::vector<int> ends;
  for (int i = 0; i < 4; ++i) ends.push_back((*bins)[i].last);
  EXPECT_DOUBLE_EQ(cost_of(ends), best);
}

TEST(KBins, FewerDimensionsThanBins) {
  std::vector<double> e = {4, 2, 1, 0.5, 0};
  auto bins = k_bins(e, 19);
  ASSERT_TRUE(bins.ok());
  expect_structure(*bins, 5, 5);
  for (int i = 0; i < 5; ++i) EXPECT_EQ((*bins)[i].first, i + 1);
}

TEST(KBins, ZeroErrorsAndErrors) {
  auto zeros = k_bins(std::vector<double>(30, 0.0));
  ASSERT_TRUE(zeros.ok());
  expect_structure(*zeros, 30, 19);
  EXPECT_FALSE(k_bins({}).ok());
  EXPECT_FALSE(k_bins({1, -1, 0}).ok());
  EXPECT_FALSE(k_bins({1, NAN, 0}).ok());
  EXPECT_FALSE(k_bins({1, 0}, 0).ok());
}

}  // namespace
}  // namespace rigcast
