#pragma once
// Static partition of [0, n) over `threads` std::threads: each index is handled by exactly one
// thread with no shared state, so results never depend on scheduling.
#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <exception>
#include <thread>
#include <vector>

namespace pmc::seqsim::detail {

// body(thread, begin, end): thread in [0, threads) also names per-thread scratch.
template <typename F>
void parallel_slices(int n, int threads, F&& body) {
  threads = std::max(1, std::min(threads, n));
  if (threads <= 1) {
    if (n > 0) body(0, 0, n);
    return;
  }
  std::vector<std::thread> pool;
  pool.reserve(static_cast<size_t>(threads));
  std::vector<std::exception_ptr> errors(static_cast<size_t>(threads));
  for (int t = 0; t < threads; ++t)
    pool.emplace_back([&, t] {
      try {
        body(t, int(int64_t(n) * t / threads), int(int64_t(n) * (t + 1) / threads));
      } catch (...) {
        errors[size_t(t)] = std::current_exception();
      }
    });
  for (auto& th : pool) th.join();
  for (auto& e : errors)
    if (e) std::rethrow_exception(e);
}

template <typename F>
void parallel_ranges(int n, int threads, F&& body) {  // body(begin, end)
  parallel_slices(n, threads, [&](int, int b, int e) { body(b, e); });
}

}  // namespace pmc::seqsim::detail
