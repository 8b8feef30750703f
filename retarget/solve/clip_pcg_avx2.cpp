// clip_pcg's kernels built for AVX2 (see clip_pcg_kernel.inc); clip_pcg_kernels() picks them at
// run time.
#include "rigcast/retarget/solve/clip_pcg.h"

#if RIGCAST_CLIP_PCG_AVX2
#define RIGCAST_CLIP_PCG_TABLE clip_pcg_avx2_table
#include "clip_pcg_kernel.inc"
#endif
