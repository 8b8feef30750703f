#include "rigcast/retarget/solve/clip_pcg.h"

#include <type_traits>
#include <vector>

#define RIGCAST_CLIP_PCG_TABLE clip_pcg_portable_table
#include "clip_pcg_kernel.inc"

namespace rigcast {

#if RIGCAST_CLIP_PCG_AVX2
extern const ClipPcgBuild clip_pcg_avx2_table;
extern const ClipPcgBuild clip_pcg_avx512_table;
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

namespace {

template <class Real>
const ClipPcgKernelsT<Real>& pick(const ClipPcgBuild& b) {
  if constexpr (std::is_same_v<Real, double>) {
    return b.d;
  } else {
    return b.f;
  }
}

const ClipPcgBuild& avx512_build() {
#if RIGCAST_CLIP_PCG_AVX2
  if (clip_pcg_avx512_available()) return clip_pcg_avx512_table;
#endif
  return clip_pcg_portable_table;
}

const ClipPcgBuild& avx2_build() {
#if RIGCAST_CLIP_PCG_AVX2
  if (clip_pcg_avx2_available()) return clip_pcg_avx2_table;
#endif
  return clip_pcg_portable_table;
}

}  // namespace

template <class Real>
const ClipPcgKernelsT<Real>& clip_pcg_portable_kernels() {
  return pick<Real>(clip_pcg_portable_table);
}

template <class Real>
const ClipPcgKernelsT<Real>& clip_pcg_avx512_kernels() {
  return pick<Real>(avx512_build());
}

template <class Real>
const ClipPcgKernelsT<Real>& clip_pcg_avx2_kernels() {
  return pick<Real>(avx2_build());
}

template <class Real>
const ClipPcgKernelsT<Real>& clip_pcg_kernels() {
  static const ClipPcgBuild& b = clip_pcg_avx512_available() ? avx512_build() : avx2_build();
  return pick<Real>(b);
}

template <class Real>
ClipPcgPivotsT<Real> clip_pcg_pivots(const double* lambda, int k, double s, int64_t frames) {
  ClipPcgPivotsT<Real> pv;
  const int kp = pv.kp = clip_pcg_padded<Real>(k);
  pv.frames = frames;
  // Padding: a mode with lambda = 1 (its rows stay zero; its pivots converge like the others').
  std::vector<double> diag_end(kp), diag_in(kp), m_head;
  for (int i = 0; i < kp; ++i) {
    const double l = i < k ? lambda[i] : 1.0;
    diag_end[i] = l + s, diag_in[i] = l + 2 * s;
  }
  // m_0 = 1 / (lambda + s), m_t = 1 / (lambda + 2 s - s^2 m_{t-1}) inside, the last with lambda +
  // s. The recurrence reaches its fixed point within tens of frames; from there one column serves
  // every inner frame.
  std::vector<double> m(kp), next(kp), last(kp);
  for (int i = 0; i < kp; ++i) m[i] = 1 / diag_end[i];
  pv.head = 0;
  for (int64_t t = 1;; ++t) {
    m_head.insert(m_head.end(), m.begin(), m.end());
    ++pv.head;
    if (t == frames - 1) break;
    for (int i = 0; i < kp; ++i) next[i] = 1 / (diag_in[i] - s * s * m[i]);
    if (next == m) break;
    m.swap(next);
  }
  for (int i = 0; i < kp; ++i) last[i] = 1 / (diag_end[i] - s * s * m[i]);
  const auto to = [](const std::vector<double>& v) {
    return std::vector<Real>(v.begin(), v.end());
  };
  pv.diag_end = to(diag_end);
  pv.diag_in = to(diag_in);
  pv.m_head = to(m_head);
  pv.m_steady = to(m);
  pv.m_last = to(last);
  return pv;
}

template <class Real>
void ClipPcgPivotsT<Real>::attach(ClipPcgProblemT<Real>& pb) const {
  pb.kp = kp;
  pb.frames = frames;
  pb.m_head = m_head.data();
  pb.head = head;
  pb.m_steady = m_steady.data();
  pb.m_last = m_last.data();
  pb.diag_end = diag_end.data();
  pb.diag_in = diag_in.data();
}

#define RIGCAST_CLIP_PCG_INSTANTIATE(Real)                                                  \
  template const ClipPcgKernelsT<Real>& clip_pcg_kernels<Real>();                           \
  template const ClipPcgKernelsT<Real>& clip_pcg_portable_kernels<Real>();                  \
  template const ClipPcgKernelsT<Real>& clip_pcg_avx2_kernels<Real>();                      \
  template const ClipPcgKernelsT<Real>& clip_pcg_avx512_kernels<Real>();                    \
  template ClipPcgPivotsT<Real> clip_pcg_pivots<Real>(const double*, int, double, int64_t); \
  template struct ClipPcgPivotsT<Real>;
RIGCAST_CLIP_PCG_INSTANTIATE(double)
RIGCAST_CLIP_PCG_INSTANTIATE(float)
#undef RIGCAST_CLIP_PCG_INSTANTIATE

}  // namespace rigcast
