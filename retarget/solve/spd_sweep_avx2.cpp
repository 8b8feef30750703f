// spd_sweep's kernel built for AVX2 (see spd_sweep_kernel.inc); spd_sweep picks it at run time.
#include "rigcast/retarget/solve/spd_sweep.h"

#if RIGCAST_SPD_SWEEP_AVX2
#define RIGCAST_SPD_SWEEP_KERNEL spd_sweep_avx2
#include "spd_sweep_kernel.inc"
#endif
