// RSS soak of the real tracker process: `pmcsim tracker --replay` fed at 300 packets/s with
// logging on (bounded by --log-max-mb), warmed with 10,000 queries, then 1,000,000 more on one
// connection and 20,000 connect/query/close cycles. Reports the tracker's VmRSS after each phase
// (target: the soak leaves it within 10 % of the warm value) and the log files' sizes (target:
// within the bound). Not a test: figures depend on the machine; docs/RELIABILITY.md quotes them.
#include <benchmark/benchmark.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <random>
#include <string>

#include "pmc/firmware/packet.hpp"
#include "pmc/tracker/client.hpp"

namespace {

namespace fs = std::filesystem;
using pmc::tracker::QueryClient;

constexpr double kLogMaxMb = 1.0;

void write_replay(const std::string& path, int packets) {
  std::mt19937 rng(7);
  std::normal_distribution<float> n(0.0f, 1.0f);
  std::ofstream f(path, std::ios::binary);
  for (int i = 0; i < packets; ++i) {
    pmc::firmware::PacketData d{};
    float norm = 0;
    for (auto& c : d.q_wxyz) {
      c = n(rng);
      norm += c * c;
    }
    for (auto& c : d.q_wxyz) c /= std::sqrt(norm);
    d.seq = static_cast<uint16_t>(i);
    d.device_time_us = static_cast<uint32_t>(i * 3333);
    uint8_t b[pmc::firmware::kMaxPacketBytes];
    const std::size_t len = pmc::firmware::encode_extended(d, b);
    f.write(reinterpret_cast<const char*>(b), static_cast<std::streamsize>(len));
  }
}

long rss_kb(pid_t pid) {
  std::ifstream f("/proc/" + std::to_string(pid) + "/status");
  for (std::string line; std::getline(f, line);)
    if (line.rfind("VmRSS:", 0) == 0) return std::stol(line.substr(6));
  return -1;
}

// Starts the tracker with stdout on a pipe and returns its pid; *endpoint from "listening=".
pid_t start_tracker(const std::string& replay, const std::string& log_dir, std::string* endpoint) {
  int fds[2];
  if (::pipe(fds) != 0) return -1;
  const pid_t pid = ::fork();
  if (pid == 0) {
    ::dup2(fds[1], 1);
    ::close(fds[0]);
    const std::string mb = std::to_string(kLogMaxMb);
    ::execl(PMCSIM_EXE, PMCSIM_EXE, "tracker", "--replay", replay.c_str(), "--listen",
            "127.0.0.1:0", "--log-dir", log_dir.c_str(), "--log-max-mb", mb.c_str(),
            "--idle-timeout-s", "30", nullptr);
    ::_exit(127);
  }
  ::close(fds[1]);
  std::string line;
  char c;
  while (::read(fds[0], &c, 1) == 1 && c != '\n') line += c;
  ::close(fds[0]);
  if (line.rfind("listening=", 0) == 0) *endpoint = line.substr(10);
  return pid;
}

long queries(QueryClient& client, long n) {
  long errors = 0;
  for (long i = 0; i < n; ++i) {
    const auto r = client.query(1.0);
    if (!r || pmc::tracker::protocol::is_error(r->status)) ++errors;
  }
  return errors;
}

double dir_mb(const std::string& dir) {
  double bytes = 0;
  for (const auto& e : fs::directory_iterator(dir))
    bytes += static_cast<double>(fs::file_size(e.path()));
  return bytes / 1048576.0;
}

void BM_TrackerRssSoak(benchmark::State& state) {
  const std::string dir =
      (fs::temp_directory_path() / ("pmc_soak_" + std::to_string(::getpid()))).string();
  fs::create_directories(dir + "/logs");
  write_replay(dir + "/replay.bin", 300 * 200);  // 200 s of packets: longer than the soak
  for (auto _ : state) {
    std::string ep;
    const pid_t pid = start_tracker(dir + "/replay.bin", dir + "/logs", &ep);
    if (pid <= 0 || ep.empty()) {
      state.SkipWithError("tracker did not start");
      break;
    }
    QueryClient client(pmc::tracker::parse_endpoint(ep, "soak"));
    long errors = queries(client, 10'000);
    const long warm = rss_kb(pid);
    errors += queries(client, 1'000'000);
    const long soaked = rss_kb(pid);
    for (int i = 0; i < 20'000; ++i) {
      QueryClient c(pmc::tracker::parse_endpoint(ep, "soak"));
      if (!c.query(1.0)) ++errors;
    }
    const long churned = rss_kb(pid);
    ::kill(pid, SIGTERM);
    ::waitpid(pid, nullptr, 0);
    state.counters["rss_warm_kB"] = static_cast<double>(warm);
    state.counters["rss_after_1M_kB"] = static_cast<double>(soaked);
    state.counters["rss_after_churn_kB"] = static_cast<double>(churned);
    state.counters["growth_1M_pct"] =
        100.0 * static_cast<double>(soaked - warm) / static_cast<double>(warm);
    state.counters["growth_churn_pct"] =
        100.0 * static_cast<double>(churned - warm) / static_cast<double>(warm);
    state.counters["query_errors"] = static_cast<double>(errors);
    state.counters["logs_MB"] = dir_mb(dir + "/logs");
    state.counters["log_bound_MB_each"] = kLogMaxMb;
    std::printf(
        "tracker RSS: warm %ld kB, after 1M queries %ld kB (%+.2f %%), after 20k connections %ld "
        "kB "
        "(%+.2f %%); errors %ld; logs %.2f MB in %s (bound %.1f MB per file)\n",
        warm, soaked, state.counters["growth_1M_pct"].value, churned,
        state.counters["growth_churn_pct"].value, errors, dir_mb(dir + "/logs"), dir.c_str(),
        kLogMaxMb);
    for (const auto& e : fs::directory_iterator(dir + "/logs"))
      std::printf("  %s %.3f MB\n", e.path().filename().c_str(),
                  static_cast<double>(fs::file_size(e.path())) / 1048576.0);
  }
  fs::remove_all(dir);
}
BENCHMARK(BM_TrackerRssSoak)->Iterations(1)->Unit(benchmark::kSecond)->UseRealTime();

}  // namespace

BENCHMARK_MAIN();
