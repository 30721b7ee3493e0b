// N filter updates on a recorded-like sample stream, for instruction counting under callgrind:
//   valgrind --tool=callgrind --callgrind-out-file=/dev/null bench_firmware_callgrind N
// (instructions per update = (Ir(N2) − Ir(N1)) / (N2 − N1), which removes start-up and process
// costs).
#include <cstdio>
#include <cstdlib>

#include "pmc/firmware/filter.hpp"

int main(int argc, char** argv) {
  const long n = argc > 1 ? std::atol(argv[1]) : 1000;
  pmc::firmware::FilterSettings s = pmc::firmware::kDefaultFilterSettings;
  s.startup_enabled = false;  // every update is the complementary filter
  pmc::firmware::FilterState st{};
  pmc::firmware::filter_init(&st, s);
  pmc::firmware::RawSample raw{{1200, 7400, 300, 12, -7, 3, 900, -1500, 24000}};
  for (long i = 0; i < n; ++i) {
    raw.raw[3] = static_cast<int16_t>(i % 50 - 25);  // changing input: no constant folding
    raw.raw[1] = static_cast<int16_t>(7400 + i % 7);
    pmc::firmware::filter_update(&st, s, raw);
  }
  std::printf("%.6f\n", double(st.q_scanner_from_device.w));
  return 0;
}
