// No heap: start-up, update and encode run with operator new and malloc replaced by counters.
#include <gtest/gtest.h>

#include <atomic>
#include <cstdlib>
#include <new>

#include "pmc/firmware/filter.hpp"
#include "pmc/firmware/packet.hpp"

// Sanitizers own malloc and call it before their shadow memory exists: replacing it there crashes
// at start-up, so under a sanitizer the counters are absent and the tests skip (the ci stage runs
// them).
#if defined(__SANITIZE_ADDRESS__) || defined(__SANITIZE_THREAD__)
#define PMC_NO_HEAP_COUNTERS 0
#else
#define PMC_NO_HEAP_COUNTERS 1
#endif

#if PMC_NO_HEAP_COUNTERS
extern "C" void* __libc_malloc(std::size_t);  // glibc's real allocator
extern "C" void* __libc_calloc(std::size_t, std::size_t);
extern "C" void* __libc_realloc(void*, std::size_t);

namespace {
std::atomic<bool> g_counting{false};
std::atomic<long> g_allocations{0};
void count() {
  if (g_counting.load()) g_allocations.fetch_add(1);
}
}  // namespace

extern "C" void* malloc(std::size_t n) {
  count();
  return __libc_malloc(n);
}
extern "C" void* calloc(std::size_t a, std::size_t b) {
  count();
  return __libc_calloc(a, b);
}
extern "C" void* realloc(void* p, std::size_t n) {
  count();
  return __libc_realloc(p, n);
}
void* operator new(std::size_t n) {
  count();
  void* p = __libc_malloc(n ? n : 1);
  if (!p) throw std::bad_alloc();
  return p;
}
void* operator new[](std::size_t n) { return operator new(n); }
void operator delete(void* p) noexcept { std::free(p); }
void operator delete[](void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t) noexcept { std::free(p); }
#else
namespace {
std::atomic<bool> g_counting{false};
std::atomic<long> g_allocations{0};
}  // namespace
#endif

namespace pmc::firmware {
namespace {

TEST(NoHeap, CountersSeeAllocations) {
  if (!PMC_NO_HEAP_COUNTERS) GTEST_SKIP() << "allocation counters are off under sanitizers";
  g_counting = true;
  g_allocations = 0;
  void* volatile p = std::malloc(16);
  int* volatile q = new int(3);
  g_counting = false;
  std::free(p);
  delete q;
  EXPECT_EQ(g_allocations.load(), 2);
}

TEST(NoHeap, StartupUpdateEncodeDoNotAllocate) {
  if (!PMC_NO_HEAP_COUNTERS) GTEST_SKIP() << "allocation counters are off under sanitizers";
  FilterState st{};
  uint8_t paper[kPaperPacketBytes], ext[kExtendedPacketBytes];
  RawSample s{{1200, -300, 8000, 12, -7, 3, 900, -1500, 24000}};
  g_counting = true;
  g_allocations = 0;
  filter_init(&st, kDefaultFilterSettings);
  for (int i = 0; i < 300 * 6; ++i) {  // through the start-up window into the running filter
    s.raw[3] = int16_t(i % 50 - 25);
    filter_update(&st, kDefaultFilterSettings, s);
    PacketData d{{st.q_scanner_from_device.w, st.q_scanner_from_device.x,
                  st.q_scanner_from_device.y, st.q_scanner_from_device.z},
                 {},
                 uint16_t(i),
                 uint32_t(i * 3333)};
    for (int k = 0; k < 9; ++k) d.raw[k] = s.raw[k];
    encode_paper(d, paper);
    encode_extended(d, ext);
  }
  g_counting = false;
  EXPECT_EQ(st.phase, FilterPhase::kRunning);
  EXPECT_EQ(g_allocations.load(), 0);
}

}  // namespace
}  // namespace pmc::firmware
