#include "rigcast/retarget/clip_pcg.h"

#include <vector>

#define RIGCAST_CLIP_PCG_TABLE clip_pcg_portable_table
#include "clip_pcg_kernel.inc"

namespace rigcast {

#if RIGCAST_CLIP_PCG_AVX2
extern const ClipPcgKernels clip_pcg_avx2_table;
extern const ClipPcgKernels clip_pcg_avx512_table;
#endif

bool clip_pcg_avx2_available() {
#if RIGCAST_CLIP_PCG_AVX2
  static const bool avx2 = __builtin_cpu_supports("avx2");
  return avx2;
#else
  return false;
#endif
}

bool clip_pcg_avx512_available() {
#if RIGCAST_CLIP_PCG_AVX2
  static const bool avx512 = __builtin_cpu_supports("avx512f");
  return avx512;
#else
  return false;
#endif
}

const ClipPcgKernels& clip_pcg_portable_kernels() { return clip_pcg_portable_table; }

const ClipPcgKernels& clip_pcg_avx512_kernels() {
#if RIGCAST_CLIP_PCG_AVX2
  if (clip_pcg_avx512_available()) return clip_pcg_avx512_table;
#endif
  return clip_pcg_portable_table;
}

const ClipPcgKernels& clip_pcg_avx2_kernels() {
#if RIGCAST_CLIP_PCG_AVX2
  if (clip_pcg_avx2_available()) return clip_pcg_avx2_table;
#endif
  return clip_pcg_portable_table;
}

ClipPcgPivots clip_pcg_pivots(const double* lambda, int k, double s, int64_t frames) {
  ClipPcgPivots pv;
  const int kp = pv.kp = clip_pcg_padded(k);
  pv.frames = frames;
  // Padding: a mode with lambda = 1 (its rows stay zero; its pivots converge like the others').
  pv.diag_end.resize(kp);
  pv.diag_in.resize(kp);
  for (int i = 0; i < kp; ++i) {
    const double l = i < k ? lambda[i] : 1.0;
    pv.diag_end[i] = l + s, pv.diag_in[i] = l + 2 * s;
  }
  // m_0 = 1 / (lambda + s), m_t = 1 / (lambda + 2 s - s^2 m_{t-1}) inside, the last with lambda +
  // s. The recurrence reaches its fixed point within tens of frames; from there one column serves
  // every inner frame.
  std::vector<double> m(kp), next(kp);
  for (int i = 0; i < kp; ++i) m[i] = 1 / pv.diag_end[i];
  pv.head = 0;
  for (int64_t t = 1;; ++t) {
    pv.m_head.insert(pv.m_head.end(), m.begin(), m.end());
    ++pv.head;
    if (t == frames - 1) break;
    for (int i = 0; i < kp; ++i) next[i] = 1 / (pv.diag_in[i] - s * s * m[i]);
    if (next == m) break;
    m.swap(next);
  }
  pv.m_steady = m;
  pv.m_last.resize(kp);
  for (int i = 0; i < kp; ++i) pv.m_last[i] = 1 / (pv.diag_end[i] - s * s * m[i]);
  return pv;
}

void ClipPcgPivots::attach(ClipPcgProblem& pb) const {
  pb.kp = kp;
  pb.frames = frames;
  pb.m_head = m_head.data();
  pb.head = head;
  pb.m_steady = m_steady.data();
  pb.m_last = m_last.data();
  pb.diag_end = diag_end.data();
  pb.diag_in = diag_in.data();
}

const ClipPcgKernels& clip_pcg_kernels() {
  static const ClipPcgKernels& k =
      clip_pcg_avx512_available() ? clip_pcg_avx512_kernels() : clip_pcg_avx2_kernels();
  return k;
}

}  // namespace rigcast
