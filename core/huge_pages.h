// Large buffers (a take's positions: tens to hundreds of MB) are filled once, front to back.
// With 4 KiB pages every first touch is a page fault, and on virtual machines such faults are
// slow enough to dominate reading (README, Benchmarks: bench_read_c3d). Asking for transparent
// huge pages fixes that.
#pragma once

#include <Eigen/Core>
#include <cstddef>

namespace rigcast {

// Advises the kernel to back the 2 MiB-aligned interior of [data, data + bytes) with
// transparent huge pages. Call before the memory is first written. A no-op for small buffers
// or where the kernel does not support it.
void advise_huge_pages(void* data, size_t bytes);

template <typename Derived>
void advise_huge_pages(Eigen::PlainObjectBase<Derived>& m) {
  advise_huge_pages(m.data(), static_cast<size_t>(m.size()) * sizeof(typename Derived::Scalar));
}

}  // namespace rigcast
