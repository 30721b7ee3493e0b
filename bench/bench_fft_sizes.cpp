// FFTW's speed per point for every 2,3,5-smooth length, with the plans the engine's pruned passes
// make (FFTW_ESTIMATE, contiguous columns: one transform for the x pass, 32 for the y and z passes;
// seqsim/src/pruned_fft.cpp), written as the table `pmcsim scan --fft-table` reads
// (pmc/seqsim/fft_table.hpp: CSV length,ns_per_point, the mean of the two plans' rates). Prints
// "n ns_single ns_batch32" per length on stdout. Run on the machine that will run the scans, idle:
//   bench_fft_sizes [MAX_N (default 2048) [TABLE.csv (default fft_table.csv)]]
#include <fftw3.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <exception>
#include <fstream>
#include <string>
#include <vector>

#include "pmc/core/fftw.hpp"
#include "pmc/seqsim/fft_table.hpp"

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

std::string cpu_model() {
  std::ifstream in("/proc/cpuinfo");
  for (std::string line; std::getline(in, line);)
    if (line.rfind("model name", 0) == 0) return line.substr(line.find(':') + 2);
  return "unknown";
}

std::string today() {
  char buf[16];
  const std::time_t t = std::time(nullptr);
  std::strftime(buf, sizeof buf, "%Y-%m-%d", std::gmtime(&t));
  return buf;
}

}  // namespace

int main(int argc, char** argv) {
  const char* max_text = argc > 1 ? argv[1] : "2048";
  const std::string path = argc > 2 ? argv[2] : "fft_table.csv";
  char* end = nullptr;
  const long max_n = std::strtol(max_text, &end, 10);
  if (argc > 3 || *end != '\0' || max_n < 16 || max_n > pmc::seqsim::FftTable::kMaxLength) {
    std::fprintf(stderr,
                 "bench_fft_sizes: MAX_N='%s' must be an integer in 16..%d (usage: "
                 "bench_fft_sizes [MAX_N [TABLE.csv]])\n",
                 max_text, pmc::seqsim::FftTable::kMaxLength);
    return 2;
  }
  std::vector<pmc::seqsim::FftRate> rates;
  for (int n = 16; n <= max_n; ++n) {
    if (!smooth(n)) continue;
    const double single = ns_per_point(n, 1), batch = ns_per_point(n, 32);
    std::printf("%d %.3f %.3f\n", n, single, batch);
    rates.push_back({n, 0.5 * (single + batch)});
  }
  try {
    pmc::seqsim::FftTable(rates).write(
        path, {"FFTW " + std::string(fftwf_version) + ", FFTW_ESTIMATE plans of 1 and 32 columns",
               "cpu: " + cpu_model() + "; " + today() + "; bench_fft_sizes " + max_text,
               "ns_per_point: the mean of the two plans' time per point, each the minimum of 7"});
  } catch (const std::exception& e) {
    std::fprintf(stderr, "bench_fft_sizes: %s\n", e.what());
    return 1;
  }
  std::fprintf(stderr, "bench_fft_sizes: %zu lengths written to %s\n", rates.size(), path.c_str());
}
