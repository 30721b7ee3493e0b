// FFTW's speed per point for every 2,3,5-smooth length, with the plans the engine's pruned passes
// make (FFTW_ESTIMATE, contiguous columns: one transform for the x pass, 32 for the y and z passes;
// seqsim/src/pruned_fft.cpp). The estimated plans' speed varies 5× between neighbouring lengths
// (n = 640: 0.6 ns a point, 675: 2.4), which is what Nufft3::oversampled_size's table of costs
// (seqsim/src/fft_cost.cpp) encodes. Prints "n ns_single ns_batch32" per length, then the table in
// the form that file holds. Run on an idle machine: bench_fft_sizes [max_n, default 2048].
#include <fftw3.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include "pmc/core/fftw.hpp"

namespace {

double ns_per_point(int n, int howmany) {
  auto* in = static_cast<fftwf_complex*>(
      fftwf_malloc(sizeof(fftwf_complex) * size_t(n) * size_t(howmany)));
  auto* out = static_cast<fftwf_complex*>(
      fftwf_malloc(sizeof(fftwf_complex) * size_t(n) * size_t(howmany)));
  const fftwf_iodim dim{n, 1, 1}, vec{howmany, n, n};
  const pmc::core::fftw::Plan p = pmc::core::fftw::make_plan(1, [&] {
    return fftwf_plan_guru_dft(1, &dim, 1, &vec, in, out, FFTW_FORWARD, FFTW_ESTIMATE);
  });
  for (int i = 0; i < n * howmany; ++i) {
    in[i][0] = float(i % 7);
    in[i][1] = float(i % 3);
  }
  const int reps = 2000000 / (n * howmany) + 1;
  double best = 1e30;
  for (int k = 0; k < 7; ++k) {
    const auto t0 = std::chrono::steady_clock::now();
    for (int r = 0; r < reps; ++r) p.execute();
    const double s =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count() / reps;
    best = std::min(best, s);
  }
  fftwf_free(in);
  fftwf_free(out);
  return best * 1e9 / (double(n) * howmany);
}

bool smooth(int n) {
  for (int f : {2, 3, 5})
    while (n % f == 0) n /= f;
  return n == 1;
}

}  // namespace

int main(int argc, char** argv) {
  const int max_n = argc > 1 ? std::atoi(argv[1]) : 2048;
  std::vector<std::pair<int, double>> table;
  for (int n = 16; n <= max_n; ++n) {
    if (!smooth(n)) continue;
    const double single = ns_per_point(n, 1), batch = ns_per_point(n, 32);
    std::printf("%d %.3f %.3f\n", n, single, batch);
    table.emplace_back(n, 0.5 * (single + batch));
  }
  std::string line = "   ";
  std::printf("\n// {n, ns per point (mean of the single and the 32-column plan)}\n");
  for (const auto& [n, c] : table) {
    char item[32];
    std::snprintf(item, sizeof item, " {%d, %.2f},", n, c);
    if (line.size() + std::string(item).size() > 100) {
      std::printf("%s\n", line.c_str());
      line = "   ";
    }
    line += item;
  }
  std::printf("%s\n", line.c_str());
}
