// The kernel of spd_sweep, included by spd_sweep.cpp (the portable build) and spd_sweep_avx2.cpp
// (the same source built with -mavx2, chosen at run time): RIGCAST_SPD_SWEEP_KERNEL names the
// entry point. Plain loops only, no inline functions with external linkage (Eigen, the standard
// library), so the two builds cannot be mixed up by the linker.
#include <cstddef>

namespace rigcast {
namespace {

// One step of the sweep on the pivots K = k .. k+B-1 (B = 1 or 2) of a (n x n, column-major,
// lower triangle): with c = a(:, K), P = a(K, K): a(i, j) -= c_i P^-1 c_j' off K,
// a(i, K) = c_i P^-1, a(K, K) = -P^-1. Two pivots per pass halve the passes over the matrix.
// c: B n doubles of scratch. False if P is not positive definite.
template <int B>
bool sweep_pivots(double* __restrict a, int n, int k, double* __restrict c) {
  const auto at = [a, n](int i, int j) -> double& { return a[i + static_cast<size_t>(j) * n]; };
  double* __restrict c0 = c;
  double* __restrict c1 = c + n;  // B == 2 only
  for (int q = 0; q < B; ++q) {
    double* cq = c + static_cast<size_t>(q) * n;
    for (int i = 0; i < k + q; ++i) cq[i] = at(k + q, i);
    for (int i = k + q; i < n; ++i) cq[i] = at(i, k + q);
  }
  double q00, q01 = 0, q11 = 0;
  if constexpr (B == 1) {
    if (!(c0[k] > 0)) return false;
    q00 = 1 / c0[k];
    c0[k] = 0;
  } else {
    const double p00 = c0[k], p01 = c0[k + 1], p11 = c1[k + 1];
    const double det = p00 * p11 - p01 * p01;
    if (!(p00 > 0) || !(det > 0)) return false;
    q00 = p11 / det, q01 = -p01 / det, q11 = p00 / det;
    c0[k] = c0[k + 1] = c1[k] = c1[k + 1] = 0;  // rows K are rewritten below
  }
  for (int j = 0; j < n; ++j) {
    if (j >= k && j < k + B) continue;
    double* __restrict aj = &at(0, j);
    if constexpr (B == 1) {
      const double g = c0[j] * q00;
      for (int i = j; i < n; ++i) aj[i] -= g * c0[i];
    } else {
      const double g0 = c0[j] * q00 + c1[j] * q01, g1 = c0[j] * q01 + c1[j] * q11;
      for (int i = j; i < n; ++i) aj[i] -= g0 * c0[i] + g1 * c1[i];
    }
  }
  for (int i = 0; i < n; ++i) {
    if (i >= k && i < k + B) continue;
    const double g0 = B == 1 ? c0[i] * q00 : c0[i] * q00 + c1[i] * q01;
    (i < k ? at(k, i) : at(i, k)) = g0;
    if constexpr (B == 2) (i < k ? at(k + 1, i) : at(i, k + 1)) = c0[i] * q01 + c1[i] * q11;
  }
  at(k, k) = -q00;
  if constexpr (B == 2) at(k + 1, k) = -q01, at(k + 1, k + 1) = -q11;
  return true;
}

}  // namespace

bool RIGCAST_SPD_SWEEP_KERNEL(double* a, int n, double* scratch) {
  int k = 0;
  for (; k + 2 <= n; k += 2)
    if (!sweep_pivots<2>(a, n, k, scratch)) return false;
  if (k < n && !sweep_pivots<1>(a, n, k, scratch)) return false;
  return true;
}

}  // namespace rigcast
