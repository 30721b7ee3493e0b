#include "fft_sizes.hpp"

#include <algorithm>
#include <cstdlib>
#include <iterator>

namespace pmc::seqsim::detail {
namespace {

struct Rate {
  int n;
  float ns;
};

// {length, ns a point}: the mean of the single-transform and the 32-column plan, FFTW 3.3.10
// (Debian 12) on the 2-core AMD EPYC (Zen 4) these runs use, build/release/bench/bench_fft_sizes
// 1100, 2026-12-21 (the machine was busy with the test suite: the minimum of 7 runs per length).
// Another CPU ranks the lengths differently in places; the choice stays valid, only less tuned.
constexpr Rate kRates[] = {
    {16, 0.73f},  {18, 1.51f},  {20, 0.84f},   {24, 1.18f},   {25, 1.07f},   {27, 5.27f},
    {30, 1.23f},  {32, 0.81f},  {36, 0.99f},   {40, 0.88f},   {45, 1.60f},   {48, 0.51f},
    {50, 1.16f},  {54, 3.59f},  {60, 0.85f},   {64, 0.48f},   {72, 1.19f},   {75, 1.51f},
    {80, 0.55f},  {81, 3.75f},  {90, 4.12f},   {96, 0.52f},   {100, 0.94f},  {108, 0.87f},
    {120, 0.70f}, {125, 2.90f}, {128, 0.55f},  {135, 1.63f},  {144, 0.50f},  {150, 1.84f},
    {160, 0.54f}, {162, 4.28f}, {180, 1.27f},  {192, 0.52f},  {200, 0.79f},  {216, 1.57f},
    {225, 2.00f}, {240, 0.55f}, {243, 3.84f},  {250, 1.75f},  {256, 0.55f},  {270, 4.62f},
    {288, 1.34f}, {300, 1.18f}, {320, 0.58f},  {324, 1.43f},  {360, 1.42f},  {375, 4.17f},
    {384, 0.55f}, {400, 0.60f}, {405, 3.78f},  {432, 1.27f},  {450, 5.72f},  {480, 1.53f},
    {486, 4.75f}, {500, 1.21f}, {512, 0.58f},  {540, 1.14f},  {576, 1.32f},  {600, 1.19f},
    {625, 2.60f}, {640, 0.63f}, {648, 1.50f},  {675, 4.40f},  {720, 1.36f},  {729, 4.69f},
    {750, 4.51f}, {768, 1.00f}, {800, 1.09f},  {810, 5.60f},  {864, 1.15f},  {900, 1.56f},
    {960, 1.03f}, {972, 1.25f}, {1000, 1.43f}, {1024, 0.64f}, {1080, 1.20f},
};

int smallest_fft_size(int n) {
  for (int m = std::max(n, 1);; ++m) {
    int r = m;
    for (int f : {2, 3, 5})
      while (r % f == 0) r /= f;
    if (r == 1) return m;
  }
}

double fft_ns_per_point(int n) {
  const Rate* end = std::end(kRates);
  const Rate* it =
      std::lower_bound(std::begin(kRates), end, n, [](const Rate& r, int v) { return r.n < v; });
  return it != end && it->n == n ? double(it->ns) : 1.5;  // lengths outside the table
}

}  // namespace

int fast_fft_size(int n) {
  const int first = smallest_fft_size(n);
  const double first_cost = first * fft_ns_per_point(first);
  int best = first;
  double best_cost = first_cost;
  for (int m = smallest_fft_size(first + 1); m <= n + n / 5; m = smallest_fft_size(m + 1)) {
    const double cost = m * fft_ns_per_point(m);
    if (cost < best_cost) {
      best = m;
      best_cost = cost;
    }
  }
  return best_cost <= 0.75 * first_cost ? best : first;
}

// Rows are padded in memory so that consecutive rows start 15 cache lines apart modulo 4 KiB (or
// −15), the offset that was fastest when measured: bench_seqsim BM_GatherInOrder, 8 bases, Mx =
// 640, every pitch 640–671 twice — 655 and 657 gave 3.1–3.2 M samples/s, as did Mx = 625 unpadded
// (rows −15 lines apart), most others 2.2–2.7, and 640 itself (rows a whole 4 KiB apart) 2.2. A
// model of the L1's sets (rows 7 lines apart, 647) was no better than the rest, so the rule is the
// measured one: the pitch in [mx, mx + min(32, mx/10)] whose row offset is nearest to ±15 lines
// (ties: the shortest). Memory only: the FFT length and the arithmetic do not change.
int row_pitch(int mx, int bases) {
  const long point = 8L * bases, page = 4096, target = 15 * 64;
  int best = mx;
  long best_miss = page;
  for (int px = mx; px <= mx + std::min(32, mx / 10); ++px) {
    const long offset = px * point % page;
    const long miss = std::min(std::labs(offset - target), std::labs(offset - (page - target)));
    if (miss < best_miss) {
      best_miss = miss;
      best = px;
    }
  }
  return best;
}

}  // namespace pmc::seqsim::detail
