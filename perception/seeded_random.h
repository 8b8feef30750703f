// Seeded randomness that is the same on every platform: std::mt19937_64's output sequence is
// fixed by the standard, but std::uniform_int_distribution and std::shuffle are not, so the
// perceptual kit draws through these instead (plans and simulated votes are byte-reproducible).
#pragma once

#include <cstdint>
#include <random>
#include <utility>
#include <vector>

namespace rigcast {

class SeededRandom {
 public:
  explicit SeededRandom(uint64_t seed) : g_(seed) {}
  // Uniform in [0, n), n >= 1 (rejection sampling, no modulo bias).
  uint64_t below(uint64_t n) {
    const uint64_t limit = UINT64_MAX - UINT64_MAX % n;
    uint64_t v;
    do v = g_();
    while (v >= limit);
    return v % n;
  }
  // Uniform in [0, 1) with 53 random bits.
  double uniform() { return static_cast<double>(g_() >> 11) * 0x1.0p-53; }
  // Fisher-Yates.
  template <typename T>
  void shuffle(std::vector<T>& v) {
    for (size_t i = v.size(); i > 1; --i) std::swap(v[i - 1], v[below(i)]);
  }
  std::vector<int> permutation(int n) {
    std::vector<int> p(n);
    for (int i = 0; i < n; ++i) p[i] = i;
    shuffle(p);
    return p;
  }

 private:
  std::mt19937_64 g_;
};

}  // namespace rigcast
