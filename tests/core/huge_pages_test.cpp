// The huge-page allocator (pmc/core/huge_pages.hpp): sizes, alignment, the MADV_HUGEPAGE advice,
// and its two failure behaviours.
#include <gtest/gtest.h>

#include <complex>
#include <cstdint>
#include <cstring>
#include <fstream>
#include <new>
#include <sstream>
#include <string>
#include <vector>

#include "pmc/core/huge_pages.hpp"
#include "pmc/recon/kspace.hpp"

namespace {

using pmc::core::huge_rounded;
using pmc::core::kHugeMin;
using pmc::core::kHugePage;
using pmc::core::kSmallAlign;

std::uintptr_t address(const void* p) { return reinterpret_cast<std::uintptr_t>(p); }

TEST(HugePages, RoundedSizes) {
  EXPECT_EQ(huge_rounded(0), kSmallAlign);
  EXPECT_EQ(huge_rounded(1), kSmallAlign);
  EXPECT_EQ(huge_rounded(65), 2 * kSmallAlign);
  EXPECT_EQ(huge_rounded(kHugeMin - 1), kHugeMin);
  EXPECT_EQ(huge_rounded(kHugeMin), kHugeMin);
  EXPECT_EQ(huge_rounded(kHugeMin + 1), kHugeMin + kHugePage);
  for (std::size_t b : {std::size_t(0), std::size_t(100), kHugeMin - 3, kHugeMin + 7, 3 * kHugeMin})
    EXPECT_EQ(huge_rounded(huge_rounded(b)), huge_rounded(b)) << b;
}

TEST(HugePages, SmallBlocksAreCacheLineAligned) {
  for (std::size_t bytes : {std::size_t(1), std::size_t(100), std::size_t(4096), kHugeMin - 1}) {
    void* p = pmc::core::allocate_huge(bytes);
    ASSERT_NE(p, nullptr);
    EXPECT_EQ(address(p) % kSmallAlign, 0u) << bytes;
    std::memset(p, 0x5a, huge_rounded(bytes));  // the whole rounded size is usable
    pmc::core::free_huge(p);
  }
}

// The VMA holding p, from /proc/self/smaps: its VmFlags line ("hg": MADV_HUGEPAGE advised).
std::string vm_flags_of(const void* p) {
  std::ifstream smaps("/proc/self/smaps");
  std::string line, flags;
  bool inside = false;
  while (std::getline(smaps, line)) {
    unsigned long lo = 0, hi = 0;
    char dash = 0;
    std::istringstream head(line);
    if (head >> std::hex >> lo >> dash >> hi && dash == '-' && line.find(':') > line.find(' ')) {
      inside = address(p) >= lo && address(p) < hi;
      continue;
    }
    if (inside && line.rfind("VmFlags:", 0) == 0) return line;
  }
  return flags;
}

TEST(HugePages, LargeBlocksAreHugePageAlignedAndAdvised) {
  const std::size_t bytes = 3 * kHugeMin + 12345;
  void* p = pmc::core::allocate_huge(bytes);
  ASSERT_NE(p, nullptr);
  EXPECT_EQ(address(p) % kHugePage, 0u);
  std::memset(p, 1, huge_rounded(bytes));
  const std::string flags = vm_flags_of(p);
  ASSERT_FALSE(flags.empty()) << "no mapping of the block in /proc/self/smaps";
  EXPECT_NE((flags + " ").find(" hg "), std::string::npos) << flags;
  pmc::core::free_huge(p);
}

TEST(HugePages, FailureThrowsOrReturnsNull) {
  const std::size_t absurd = pmc::core::kMaxHugeRequest + 1;
  EXPECT_EQ(pmc::core::try_allocate_huge(absurd), nullptr);
  EXPECT_THROW((void)pmc::core::allocate_huge(absurd), std::bad_alloc);
  pmc::core::HugePageAllocator<std::complex<float>> alloc;
  EXPECT_THROW((void)alloc.allocate(std::size_t(-1) / 4), std::bad_alloc);
}

TEST(HugePages, VectorsOfSamples) {
  pmc::recon::SampleVector v(3 * kHugeMin / sizeof(std::complex<float>), {1.0f, -1.0f});
  EXPECT_EQ(address(v.data()) % kHugePage, 0u);
  EXPECT_EQ(v.back(), std::complex<float>(1.0f, -1.0f));
  pmc::recon::SampleVector small(10);
  EXPECT_EQ(address(small.data()) % kSmallAlign, 0u);
  v.resize(v.size() * 2);  // regrowth: a new block, the old one freed
  EXPECT_EQ(v.front(), std::complex<float>(1.0f, -1.0f));
}

}  // namespace
