#pragma once
// Large buffers (the engine's oversampled grid, the dipole maps' padded grids, the separable
// path's passes, recon's k-space samples) on 2 MiB transparent huge pages (the kernel's "madvise"
// mode, Debian's default): their first touch and TLB misses cost far less than on 4 KiB pages
// (≈ 2 s of page faults per GB otherwise; docs/performance.md).
//
// One policy for every block: a request of at least kHugeMin bytes is rounded up to whole huge
// pages, 2 MiB-aligned and advised MADV_HUGEPAGE (advice only: without THP it is plain memory); a
// smaller one is plain memory aligned to kSmallAlign bytes (a cache line; as FFTW's SIMD codelets
// need, so a plan made on either kind of block is the same plan), so that small vectors do not
// each take a huge page. huge_rounded(bytes) is the size the block really has: the caller may use
// all of it.
//
// Failure: allocate_huge and HugePageAllocator throw std::bad_alloc; try_allocate_huge returns
// null, for callers that report the failure in their own terms. Release every block with
// free_huge (std::free).
#include <cstddef>
#include <cstdlib>
#include <limits>
#include <new>

namespace pmc::core {

constexpr std::size_t kHugePage = std::size_t(2) << 20;
constexpr std::size_t kHugeMin = 4 * kHugePage;
constexpr std::size_t kSmallAlign = 64;
// Larger requests fail at once (their rounding would overflow; no machine holds them).
constexpr std::size_t kMaxHugeRequest = std::numeric_limits<std::size_t>::max() / 4;

// The size of the block a request of `bytes` (≤ kMaxHugeRequest) gets;
// huge_rounded(huge_rounded(b)) = huge_rounded(b).
constexpr std::size_t huge_rounded(std::size_t bytes) {
  if (bytes >= kHugeMin) return (bytes + kHugePage - 1) / kHugePage * kHugePage;
  return bytes == 0 ? kSmallAlign : (bytes + kSmallAlign - 1) / kSmallAlign * kSmallAlign;
}

// A block of huge_rounded(bytes) bytes, or null when the memory is not there.
void* try_allocate_huge(std::size_t bytes) noexcept;
// The same; throws std::bad_alloc instead of returning null.
void* allocate_huge(std::size_t bytes);
inline void free_huge(void* p) noexcept { std::free(p); }

// std::vector's allocator on these blocks (throws std::bad_alloc).
template <typename T>
struct HugePageAllocator {
  using value_type = T;
  HugePageAllocator() = default;
  template <typename U>
  HugePageAllocator(const HugePageAllocator<U>&) noexcept {}
  T* allocate(std::size_t n) {
    if (n > kMaxHugeRequest / sizeof(T)) throw std::bad_alloc();
    return static_cast<T*>(allocate_huge(n * sizeof(T)));
  }
  void deallocate(T* p, std::size_t) noexcept { free_huge(p); }
  template <typename U>
  bool operator==(const HugePageAllocator<U>&) const noexcept {
    return true;
  }
};

}  // namespace pmc::core
