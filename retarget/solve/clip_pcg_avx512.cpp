// clip_pcg's kernels built for AVX-512 with 8-wide vectors (see clip_pcg_kernel.inc);
// clip_pcg_kernels() picks them at run time.
#include "rigcast/retarget/solve/clip_pcg.h"

#if RIGCAST_CLIP_PCG_AVX2
#define RIGCAST_CLIP_PCG_TABLE clip_pcg_avx512_table
#define RIGCAST_CLIP_PCG_WIDTH 8
#include "clip_pcg_kernel.inc"
#endif
