#include "rigcast/retarget/solve/spd_sweep.h"

#define RIGCAST_SPD_SWEEP_KERNEL spd_sweep_portable
#include "spd_sweep_kernel.inc"

namespace rigcast {

bool spd_sweep_avx2_available() {
#if RIGCAST_SPD_SWEEP_AVX2
  static const bool avx2 = __builtin_cpu_supports("avx2");
  return avx2;
#else
  return false;
#endif
}

#if !RIGCAST_SPD_SWEEP_AVX2
bool spd_sweep_avx2(double* a, int n, double* scratch) { return spd_sweep_portable(a, n, scratch); }
#endif

bool spd_sweep(double* a, int n, double* scratch) {
  // The two builds do the same operations in the same order (no FMA: -mavx2 alone), so results
  // are bitwise the same on every machine; AVX2 only runs the loops 4 wide instead of 2.
  static const bool avx2 = spd_sweep_avx2_available();
  return avx2 ? spd_sweep_avx2(a, n, scratch) : spd_sweep_portable(a, n, scratch);
}

}  // namespace rigcast
