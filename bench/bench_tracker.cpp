// Tracker benchmarks (docs/tracker-protocol.md, Performance). Prints one table; all figures
// measured in the same run on loopback. Usage: bench_tracker [--quick] [google-benchmark flags]
#include <benchmark/benchmark.h>
#include <fcntl.h>
#include <pthread.h>
#include <stdlib.h>
#include <sys/resource.h>
#include <time.h>
#include <unistd.h>

#include <atomic>
#include <cstdio>
#include <cstring>
#include <random>
#include <string>
#include <thread>

#include "bench_tracker_net.hpp"
#include "pmc/tracker/client.hpp"
#include "pmc/tracker/protocol.hpp"
#include "pmc/tracker/service.hpp"

using namespace pmc::tracker;
namespace pr = pmc::tracker::protocol;
namespace fw = pmc::firmware;

namespace {

bool echo_ok(const uint8_t*) { return true; }
bool tracker_ok(const uint8_t* reply) {
  pr::Response r;
  return pr::decode_response(reply, &r) && r.status == pr::ResponseStatus::kOk &&
         r.q_wxyz[0] == 0.6f;
}

bool tracker_v2_ok(const uint8_t* reply) {
  pr::Response r;
  return pr::decode_response(reply, &r) && r.version == pr::kVersion2 &&
         pr::response_bytes(r) == pr::kResponseV2Bytes && pr::decode_response_v2(reply, &r) &&
         r.status == pr::ResponseStatus::kOk && r.q_wxyz[0] == 0.6f && r.translation_valid() &&
         r.t_mm[2] == 100.0f;
}

void print_row(const char* name, const pmc::bench::LoadResult& r, double server_cpu_s = -1.0) {
  const LatencySummary s = summarize_latencies(r.rtt_us);
  std::printf("%-34s n=%-7zu p50=%7.1f p99=%7.1f p99.9=%7.1f max=%8.1f us  %8.0f q/s  errors=%ld",
              name, r.rtt_us.size(), s.p50_us, s.p99_us, s.p999_us, s.max_us,
              static_cast<double>(r.rtt_us.size()) / r.elapsed_s, r.errors);
  if (server_cpu_s >= 0.0 && !r.rtt_us.empty()) {
    std::printf("  server %.2f us CPU/query",
                1e6 * server_cpu_s / static_cast<double>(r.rtt_us.size()));
  }
  std::printf("\n");
}

class BenchTracker {
 public:
  explicit BenchTracker(TrackerSettings s) : service_(s) {
    fw::PacketData d{};
    d.q_wxyz[0] = 0.6f;
    d.q_wxyz[1] = 0.8f;
    uint8_t b[45];
    fw::encode_extended(d, b);
    service_.inject(b, sizeof b);
    // A pose packet with a translation after it: the newest packet, so version-2 replies carry
    // the translation too (and version-1 replies the same q).
    d.seq = 1;
    d.t_mm[2] = 100.0f;
    d.pose_flags = fw::kPoseFlagTranslationValid;
    uint8_t p[fw::kPosePacketBytes];
    fw::encode_pose(d, p);
    service_.inject(p, sizeof p);
    thread_ = std::thread([this] { service_.run(); });
  }
  ~BenchTracker() {
    service_.stop();
    thread_.join();
  }
  uint16_t port() const { return service_.listen_endpoint().port; }
  // CPU seconds consumed so far by the server's I/O thread (independent of how loaded the machine
  // is).
  double server_cpu_s() {
    clockid_t id{};
    timespec ts{};
    if (pthread_getcpuclockid(thread_.native_handle(), &id) != 0 || clock_gettime(id, &ts) != 0)
      return 0.0;
    return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
  }

 private:
  TrackerService service_;
  std::thread thread_;
};

TrackerSettings bench_settings() {
  TrackerSettings s;
  s.handle_signals = false;
  s.stale_timeout_s = 1e6;
  s.idle_timeout_s = 0.5;
  return s;
}

void latency_suite(int n) {
  uint8_t req[16];
  pr::encode_request(pr::Request{1, pr::RequestType::kOrientation, 1}, req);
  uint8_t req2[16];
  pr::encode_request(pr::Request{pr::kVersion2, pr::RequestType::kOrientation, 1}, req2);
  constexpr std::size_t kV2 = pr::kResponseV2Bytes;
  pmc::bench::EchoServer echo;
  pmc::bench::EchoServer echo88(kV2);
  BenchTracker tracker(bench_settings());
  std::printf(
      "query round trip on loopback, 16-byte request / 48-byte reply (v1) and 88-byte reply (v2), "
      "blocking clients\n");
  for (int round = 0; round < 2; ++round) {  // interleaved so all see the same machine load
    print_row("echo floor, 1 client", pmc::bench::run_load(echo.port(), 1, n, req, echo_ok));
    double c0 = tracker.server_cpu_s();
    auto r1 = pmc::bench::run_load(tracker.port(), 1, n, req, tracker_ok);
    print_row("tracker, 1 client", r1, tracker.server_cpu_s() - c0);
    print_row("echo floor 88 B, 1 client",
              pmc::bench::run_load(echo88.port(), 1, n, req2, echo_ok, kV2));
    c0 = tracker.server_cpu_s();
    auto v1 = pmc::bench::run_load(tracker.port(), 1, n, req2, tracker_v2_ok, kV2);
    print_row("tracker v2, 1 client", v1, tracker.server_cpu_s() - c0);
    print_row("echo floor, 8 clients", pmc::bench::run_load(echo.port(), 8, n / 4, req, echo_ok));
    c0 = tracker.server_cpu_s();
    auto r8 = pmc::bench::run_load(tracker.port(), 8, n / 4, req, tracker_ok);
    print_row("tracker, 8 clients", r8, tracker.server_cpu_s() - c0);
    print_row("echo floor 88 B, 8 clients",
              pmc::bench::run_load(echo88.port(), 8, n / 4, req2, echo_ok, kV2));
    c0 = tracker.server_cpu_s();
    auto v8 = pmc::bench::run_load(tracker.port(), 8, n / 4, req2, tracker_v2_ok, kV2);
    print_row("tracker v2, 8 clients", v8, tracker.server_cpu_s() - c0);
  }
  {
    pmc::bench::Abuser abuse(tracker.port(), 1000);
    std::this_thread::sleep_for(std::chrono::milliseconds(300));
    print_row("tracker, 1 client, under abuse",
              pmc::bench::run_load(tracker.port(), 1, n, req, tracker_ok));
    print_row("tracker, 8 clients, under abuse",
              pmc::bench::run_load(tracker.port(), 8, n / 4, req, tracker_ok));
    std::printf("abuse actions during the runs: %ld\n", abuse.actions());
  }
  QueryClient client(Endpoint{"127.0.0.1", tracker.port()});
  std::vector<double> rtt;
  for (int i = 0; i < n; ++i) {
    const double a = host_now_s();
    const auto r = client.query(1.0);
    if (r) rtt.push_back((host_now_s() - a) * 1e6);
  }
  const LatencySummary s = summarize_latencies(rtt);
  std::printf("%-34s n=%-7zu p50=%7.1f p99=%7.1f p99.9=%7.1f max=%8.1f us\n",
              "QueryClient (poll-based), 1 client", rtt.size(), s.p50_us, s.p99_us, s.p999_us,
              s.max_us);
}

double cpu_s() {
  rusage u{};
  ::getrusage(RUSAGE_SELF, &u);
  return static_cast<double>(u.ru_utime.tv_sec + u.ru_stime.tv_sec) +
         1e-6 * static_cast<double>(u.ru_utime.tv_usec + u.ru_stime.tv_usec);
}

void report_ingest(const char* what, BenchTracker& t, double seconds) {
  std::this_thread::sleep_for(std::chrono::milliseconds(200));
  const double c0 = cpu_s(), w0 = host_now_s(), t0 = t.server_cpu_s();
  std::this_thread::sleep_for(std::chrono::duration<double>(seconds));
  const double c1 = cpu_s(), w1 = host_now_s(), t1 = t.server_cpu_s();
  std::printf(
      "ingest at 300 packets/s, %s: server thread %.3f %% of a core (whole process %.3f %%) over "
      "%.1f s\n",
      what, 100.0 * (t1 - t0) / (w1 - w0), 100.0 * (c1 - c0) / (w1 - w0), w1 - w0);
}

std::vector<uint8_t> extended_stream(int packets) {
  std::vector<uint8_t> s;
  for (int i = 0; i < packets; ++i) {
    fw::PacketData d{};
    d.q_wxyz[0] = 1.0f;
    d.seq = static_cast<uint16_t>(i);
    uint8_t b[45];
    s.insert(s.end(), b, b + fw::encode_extended(d, b));
  }
  return s;
}

// The real serial path: 45-byte packets written to a pty at 300/s by another thread, read by the
// server's termios source; and the replay source for comparison.
void ingest_cpu(double seconds) {
  const auto stream = extended_stream(static_cast<int>(seconds * 300) + 600);
  const int master = ::posix_openpt(O_RDWR | O_NOCTTY);
  ::grantpt(master);
  ::unlockpt(master);
  TrackerSettings s = bench_settings();
  s.source.kind = SourceKind::kSerial;
  s.source.path = ::ptsname(master);
  {
    BenchTracker t(s);
    std::atomic<bool> stop{false};
    std::thread writer([&] {
      const auto start = std::chrono::steady_clock::now();
      for (std::size_t k = 0; !stop && (k + 1) * 45 <= stream.size(); ++k) {
        std::this_thread::sleep_until(start + std::chrono::microseconds(k * 1000000 / 300));
        if (::write(master, stream.data() + k * 45, 45) != 45) break;
      }
    });
    report_ingest("pty + termios source (writer thread included in process)", t, seconds);
    stop = true;
    writer.join();
  }
  ::close(master);
  const std::string file = "/tmp/bench_tracker_ingest_" + std::to_string(::getpid()) + ".bin";
  std::FILE* f = std::fopen(file.c_str(), "wb");
  std::fwrite(stream.data(), 1, stream.size(), f);
  std::fclose(f);
  s.source.kind = SourceKind::kReplay;
  s.source.path = file;
  {
    BenchTracker t(s);
    report_ingest("replay source", t, seconds);
  }
  std::remove(file.c_str());
}

void BM_ParseAndStore(benchmark::State& state) {
  std::vector<uint8_t> stream;
  for (int i = 0; i < 300; ++i) {
    fw::PacketData d{};
    d.q_wxyz[0] = 1.0f;
    d.seq = static_cast<uint16_t>(i);
    uint8_t b[45];
    const std::size_t n = state.range(0) ? fw::encode_extended(d, b) : fw::encode_paper(d, b);
    stream.insert(stream.end(), b, b + n);
  }
  EstimateStore store;
  for (auto _ : state) {
    StreamParser parser;
    parser.feed(stream.data(), stream.size(), 0.0, [&](const ParsedPacket& p) { store.update(p); });
    benchmark::DoNotOptimize(store.packet_count());
  }
  state.SetItemsProcessed(state.iterations() * 300);
}
BENCHMARK(BM_ParseAndStore)->Arg(0)->Arg(1);

void BM_AnswerRequest(benchmark::State& state) {
  EstimateStore store;
  store.update(
      ParsedPacket{fw::PacketData{{1.0f, 0, 0, 0}, {}, 0, 0}, PacketFormat::kExtended, 0.0});
  uint8_t req[16];
  pr::encode_request(pr::Request{}, req);
  uint8_t out[pr::kMaxResponseBytes];
  for (auto _ : state) {
    benchmark::DoNotOptimize(pr::answer(req, store, 0.001, 1, {}, out));
  }
}
BENCHMARK(BM_AnswerRequest);

}  // namespace

int main(int argc, char** argv) {
  bool quick = false;
  std::vector<char*> rest{argv[0]};
  for (int i = 1; i < argc; ++i) {
    if (std::strcmp(argv[i], "--quick") == 0) {
      quick = true;
    } else {
      rest.push_back(argv[i]);
    }
  }
  latency_suite(quick ? 5000 : 50000);
  ingest_cpu(quick ? 2.0 : 10.0);
  int rargc = static_cast<int>(rest.size());
  benchmark::Initialize(&rargc, rest.data());
  benchmark::RunSpecifiedBenchmarks();
  return 0;
}
