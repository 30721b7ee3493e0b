#pragma once
// Large engine buffers (the oversampled grid, the dipole maps' padded grids, the separable path's
// passes) on 2 MiB transparent huge pages ("madvise" mode on Debian): their first touch and TLB
// misses cost far less than on 4 KiB pages (≈ 2 s of page faults per GB otherwise;
// docs/performance.md).
#include <sys/mman.h>

#include <cstddef>
#include <cstdlib>

namespace pmc::core {

constexpr std::size_t kHugePage = std::size_t(2) << 20;

// bytes rounded up to whole huge pages (2 MiB-aligned: aligned for FFTW and AVX too).
inline std::size_t huge_rounded(std::size_t bytes) {
  return (bytes + kHugePage - 1) / kHugePage * kHugePage;
}

// A block of `rounded` bytes (a multiple of kHugePage), or null; release with std::free.
inline void* allocate_huge(std::size_t rounded) {
  void* p = std::aligned_alloc(kHugePage, rounded);
  if (p) madvise(p, rounded, MADV_HUGEPAGE);  // advice only: its failure changes nothing
  return p;
}

}  // namespace pmc::core
