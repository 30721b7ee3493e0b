#include "pmc/core/huge_pages.hpp"

#include <sys/mman.h>

namespace pmc::core {

void* try_allocate_huge(std::size_t bytes) noexcept {
  if (bytes > kMaxHugeRequest) return nullptr;
  const std::size_t rounded = huge_rounded(bytes);
  if (rounded < kHugeMin) return std::aligned_alloc(kSmallAlign, rounded);
  void* p = std::aligned_alloc(kHugePage, rounded);
  if (p) madvise(p, rounded, MADV_HUGEPAGE);  // advice only: its failure changes nothing
  return p;
}

void* allocate_huge(std::size_t bytes) {
  void* p = try_allocate_huge(bytes);
  if (!p) throw std::bad_alloc();
  return p;
}

}  // namespace pmc::core
