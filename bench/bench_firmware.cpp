// Firmware and device emulator benchmarks (see bench/firmware.cmake).
#include <benchmark/benchmark.h>
#include <fcntl.h>
#include <poll.h>
#include <termios.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <string>

#include "pmc/board/emulator.hpp"
#include "pmc/firmware/filter.hpp"
#include "pmc/firmware/packet.hpp"

namespace {

void BM_FilterUpdate(benchmark::State& state) {
  pmc::firmware::FilterSettings s = pmc::firmware::kDefaultFilterSettings;
  s.startup_enabled = false;
  pmc::firmware::FilterState st{};
  pmc::firmware::filter_init(&st, s);
  pmc::firmware::RawSample raw{{1200, 7400, 300, 12, -7, 3, 900, -1500, 24000}};
  int i = 0;
  for (auto _ : state) {
    raw.raw[3] = static_cast<int16_t>(++i % 50 - 25);
    pmc::firmware::filter_update(&st, s, raw);
    benchmark::DoNotOptimize(st.q_scanner_from_device);
  }
}
BENCHMARK(BM_FilterUpdate);

void BM_EncodeExtended(benchmark::State& state) {
  pmc::firmware::PacketData d{{1, 0, 0, 0}, {1, 2, 3, 4, 5, 6, 7, 8, 9}, 7, 123456};
  uint8_t out[pmc::firmware::kExtendedPacketBytes];
  for (auto _ : state) {
    ++d.seq;
    pmc::firmware::encode_extended(d, out);
    benchmark::DoNotOptimize(out);
  }
}
BENCHMARK(BM_EncodeExtended);

// 60 s of fig9-moderate (plus the 5 s pre-roll) on the default board, packets encoded, no I/O.
void BM_Emulator60s(benchmark::State& state) {
  const auto traj = pmc::phantoms::make_scenario("fig9-moderate", 60.0, 1);
  double wall = 0;
  for (auto _ : state) {
    const auto t0 = std::chrono::steady_clock::now();
    pmc::board::DeviceConfig cfg =
        pmc::board::DeviceConfig::defaults(pmc::board::Imperfections::kAll, 1);
    cfg.scan = {0.0075, 0.0, 60.0};
    pmc::board::DeviceEmulator dev(
        cfg, traj,
        pmc::board::scanner_for_board(pmc::phantoms::ScannerGeometry::defaults(), cfg.board.mech));
    std::size_t bytes = 0;
    while (dev.next_sample_time_s() < 60.0) bytes += dev.next().size;
    benchmark::DoNotOptimize(bytes);
    wall += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  }
  state.counters["x_realtime"] = 65.0 * double(state.iterations()) / wall;
}
BENCHMARK(BM_Emulator60s)->Unit(benchmark::kMillisecond)->Iterations(3);

// `pmcsim device --pty` for 10 s read by termios at 460800 baud: packets per second of scan time.
void BM_PtyPacketRate(benchmark::State& state) {
  for (auto _ : state) {
    const std::string cmd =
        std::string(PMCSIM_EXE) +
        " device --pty --pre-roll-s 0.5 --duration-s 10 --packet extended --imperfections all";
    std::FILE* dev = popen(cmd.c_str(), "r");
    char line[256];
    if (!std::fgets(line, sizeof line, dev)) {
      state.SkipWithError("no pty line");
      return;
    }
    std::string pty(line + 4);
    pty.pop_back();
    const int fd = open(pty.c_str(), O_RDONLY | O_NOCTTY);
    termios t{};
    tcgetattr(fd, &t);
    cfmakeraw(&t);
    cfsetispeed(&t, B460800);
    tcsetattr(fd, TCSANOW, &t);
    std::string buf;
    char chunk[4096];
    double first = -1, last = 0;
    long packets = 0;
    for (;;) {
      pollfd p{fd, POLLIN, 0};
      if (poll(&p, 1, 1500) <= 0) break;
      const ssize_t n = read(fd, chunk, sizeof chunk);
      if (n <= 0) break;
      buf.append(chunk, std::size_t(n));
      const double now =
          std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch())
              .count();
      for (std::size_t i = 0; i + 45 <= buf.size();) {
        pmc::firmware::PacketData d{};
        if (pmc::firmware::decode_extended(reinterpret_cast<const uint8_t*>(buf.data() + i), &d)) {
          if (first < 0) first = now;
          last = now;
          ++packets;
          i += 45;
          buf.erase(0, i);
          i = 0;
        } else {
          ++i;
        }
      }
    }
    close(fd);
    pclose(dev);
    state.counters["packets_per_s"] = double(packets - 1) / (last - first);
    state.counters["packets"] = double(packets);
  }
}
BENCHMARK(BM_PtyPacketRate)->Unit(benchmark::kSecond)->Iterations(1);

}  // namespace

BENCHMARK_MAIN();
