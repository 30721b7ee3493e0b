// Tracker faults through the real `pmcsim tracker` process: a damaged packet stream, 500 abusive
// clients beside a good one, and a kill + restart under a querying client. Behaviour is asserted;
// rates (misses, outage length) are printed and recorded as test properties, never asserted.
#include <gtest/gtest.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <poll.h>
#include <sys/socket.h>

#include <arpa/inet.h>
#include <atomic>
#include <cerrno>
#include <chrono>
#include <cstdlib>
#include <thread>

#include "tracker_util.hpp"

namespace pmc::e2e {
namespace {

using tracker::QueryClient;
namespace pr = tracker::protocol;

double env_seconds(const char* name, double fallback) {
  const char* v = std::getenv(name);
  return v && *v ? std::atof(v) : fallback;
}

void sleep_s(double s) { std::this_thread::sleep_for(std::chrono::duration<double>(s)); }

// Byte errors at 1e-3 on an extended stream replayed at 300 packets/s for a full minute
// (PMC_E2E_BYTE_ERROR_S overrides the 60 s). Every estimate served while it plays must
// come from an intact packet, newest first; the counters must match the damage exactly.
TEST(TrackerFaults, ByteErrorsNeverServeACorruptEstimateAndCountersAreExact) {
  const int n = static_cast<int>(300 * env_seconds("PMC_E2E_BYTE_ERROR_S", 60));
  const DamagedStream s = damaged_extended_stream(n, 1e-3, 2017);
  TempDir dir("byte_errors");
  write_bytes(dir / "stream.bin", s.bytes);
  RunningTracker t({"--replay", dir / "stream.bin", "--packet", "extended"});
  ASSERT_FALSE(t.endpoint.empty());
  QueryClient client(t.ep());
  int last = -1, replies = 0, from_damaged = 0, backwards = 0, unknown = 0;
  const auto deadline =
      std::chrono::steady_clock::now() + std::chrono::duration<double>(n / 300.0 + 30);
  for (;;) {
    const auto r = client.query(1.0);
    if (r && served(r->status)) {
      ++replies;
      const auto it = s.index.find(q_bits(r->q_wxyz));
      if (it == s.index.end()) {
        ++unknown;
      } else {
        from_damaged += s.clean[std::size_t(it->second)] ? 0 : 1;
        backwards += it->second < last ? 1 : 0;
        last = std::max(last, it->second);
      }
    }
    if (last == n - 1 || std::chrono::steady_clock::now() > deadline) break;
    sleep_s(0.002);
  }
  const auto stats = client.stats(5.0);
  ASSERT_TRUE(stats.has_value());
  int good = 0, lost = 0, first = -1, final_clean = -1;
  for (int i = 0; i < n; ++i)
    if (s.clean[std::size_t(i)]) first = first < 0 ? i : first, final_clean = i, ++good;
  for (int i = first; i <= final_clean; ++i) lost += s.clean[std::size_t(i)] ? 0 : 1;
  std::printf("byte errors: %d packets, %d bytes corrupted (%d packets), %d replies checked\n", n,
              s.corrupted_bytes, n - good, replies);
  RecordProperty("corrupted_bytes", s.corrupted_bytes);
  RecordProperty("replies_checked", replies);
  EXPECT_EQ(last, n - 1) << "the newest packet was never served";
  EXPECT_GT(replies, n / 10);
  EXPECT_EQ(unknown, 0) << "estimates served that were never sent";
  EXPECT_EQ(from_damaged, 0) << "estimates served from damaged packets";
  EXPECT_EQ(backwards, 0);
  EXPECT_GT(s.corrupted_bytes, n * 45 / 2000);  // the damage really happened
  EXPECT_EQ(stats->bytes_in, s.bytes.size());
  EXPECT_EQ(stats->packets_good, uint64_t(good));
  EXPECT_EQ(stats->packets_lost, uint64_t(lost));
  EXPECT_EQ(stats->resync_bytes, s.bytes.size() - 45 * uint64_t(good));
  EXPECT_GE(stats->packets_rejected, 1u);
  t.proc.signal(SIGTERM);
  EXPECT_EQ(t.proc.wait(), 0);
}

// One abusive connection's behaviour, by index: idle, garbage, slow drip, flood without reading,
// half a request then an abortive close.
struct Abuser {
  int fd = -1;
  int kind = 0;
  std::size_t sent = 0;
};

int open_socket(const tracker::Endpoint& ep) {
  const int fd = ::socket(AF_INET, SOCK_STREAM | SOCK_NONBLOCK | SOCK_CLOEXEC, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_port = htons(ep.port);
  ::inet_pton(AF_INET, ep.host.c_str(), &a.sin_addr);
  ::connect(fd, reinterpret_cast<sockaddr*>(&a), sizeof a);  // completes in the background
  return fd;
}

// True while the peer has not closed the connection (a connect still in progress counts as open).
bool still_open(int fd, bool drain) {
  char sink[4096];
  for (;;) {
    const ssize_t r =
        ::recv(fd, sink, drain ? sizeof sink : 1, drain ? MSG_DONTWAIT : MSG_DONTWAIT | MSG_PEEK);
    if (r == 0) return false;
    if (r < 0)
      return errno == EAGAIN || errno == EWOULDBLOCK || errno == ENOTCONN || errno == EINTR;
    if (!drain) return true;
  }
}

void abuse_step(Abuser& a, const tracker::Endpoint& ep, std::mt19937& rng) {
  uint8_t req[pr::kRequestBytes];
  pr::encode_request(pr::Request{}, req);
  bool reconnect = false;
  auto send = [&](const void* p, std::size_t n) {
    const ssize_t rc = ::send(a.fd, p, n, MSG_NOSIGNAL | MSG_DONTWAIT);
    if (rc > 0) a.sent += std::size_t(rc);
    if (rc < 0 && errno != EAGAIN && errno != EWOULDBLOCK && errno != ENOTCONN) reconnect = true;
  };
  switch (a.kind) {
    case 0:
      break;  // idle: the server's idle timeout must close it
    case 1: {
      uint8_t junk[64];
      for (auto& b : junk) b = static_cast<uint8_t>(rng());
      send(junk, sizeof junk);
      break;
    }
    case 2:
      send(req + a.sent % pr::kRequestBytes, 1);
      break;  // one byte per step
    case 3:
      for (int i = 0; i < 8; ++i) send(req, sizeof req);  // never reads a reply
      break;
    default: {
      send(req, 7);
      linger l{1, 0};  // abortive close (RST) mid-request, then again
      ::setsockopt(a.fd, SOL_SOCKET, SO_LINGER, &l, sizeof l);
      reconnect = true;
    }
  }
  if (reconnect || !still_open(a.fd, a.kind != 3)) {
    ::close(a.fd);
    a.fd = open_socket(ep);
    a.sent = 0;
  }
}

// Queries on a TR grid for `seconds`; a miss is no OK reply within one TR (as the paper counts).
struct GridResult {
  int queries = 0, misses = 0, wrong = 0;
};
GridResult query_on_grid(QueryClient& good, const DamagedStream& s, double seconds) {
  GridResult g;
  const double tr_s = 7.5e-3;
  const auto t0 = std::chrono::steady_clock::now();
  while (std::chrono::steady_clock::now() - t0 < std::chrono::duration<double>(seconds)) {
    const auto start = std::chrono::steady_clock::now();
    const auto r = good.query(tr_s);
    ++g.queries;
    if (!r || r->status != pr::ResponseStatus::kOk) ++g.misses;
    if (r && served(r->status) && !s.index.count(q_bits(r->q_wxyz))) ++g.wrong;
    std::this_thread::sleep_until(start + std::chrono::duration<double>(tr_s));
  }
  return g;
}

// 500 abusive connections while a good client queries on a 7.5 ms TR grid. The good client must
// only ever get correct answers and the server must survive; misses (no reply within one TR) are
// reported per 1000 queries.
TEST(TrackerFaults, FiveHundredAbusiveClientsBesideAGoodOne) {
  const double seconds = env_seconds("PMC_E2E_ABUSE_S", 10);
  const DamagedStream s = damaged_extended_stream(static_cast<int>(300 * (seconds + 20)), 0.0, 5);
  TempDir dir("abuse");
  write_bytes(dir / "stream.bin", s.bytes);
  RunningTracker t(
      {"--replay", dir / "stream.bin", "--packet", "extended", "--idle-timeout-s", "1"});
  ASSERT_FALSE(t.endpoint.empty());
  QueryClient good(t.ep());
  ASSERT_TRUE(good.connect(5.0));
  const GridResult quiet = query_on_grid(good, s, seconds / 2);  // the machine's own miss rate
  std::atomic<bool> stop{false};
  std::thread abuse([&] {
    std::mt19937 rng(1);
    std::vector<Abuser> a(500);
    for (std::size_t i = 0; i < a.size(); ++i) a[i] = {open_socket(t.ep()), int(i % 5), 0};
    while (!stop) {
      for (auto& x : a) abuse_step(x, t.ep(), rng);
      sleep_s(0.05);
    }
    for (auto& x : a) ::close(x.fd);
  });
  const GridResult abused = query_on_grid(good, s, seconds);
  stop = true;
  abuse.join();
  const auto stats = good.stats(5.0);
  const auto final_reply = good.query(5.0);
  std::printf(
      "abuse: quiet %d queries, %d misses (%.1f per 1000); beside 500 abusive clients %d queries, "
      "%d misses (%.1f per 1000)\n",
      quiet.queries, quiet.misses, 1000.0 * quiet.misses / std::max(quiet.queries, 1),
      abused.queries, abused.misses, 1000.0 * abused.misses / std::max(abused.queries, 1));
  RecordProperty("quiet_queries", quiet.queries);
  RecordProperty("quiet_misses", quiet.misses);
  RecordProperty("abused_queries", abused.queries);
  RecordProperty("abused_misses", abused.misses);
  EXPECT_EQ(quiet.wrong + abused.wrong, 0)
      << "the good client was served estimates that were never sent";
  ASSERT_TRUE(stats.has_value()) << "the tracker stopped answering";
  EXPECT_GE(stats->connections_accepted, 500u);
  EXPECT_GT(stats->requests_bad, 0u);
  EXPECT_GT(stats->connections_timed_out, 0u);
  ASSERT_TRUE(final_reply.has_value());
  EXPECT_EQ(final_reply->status, pr::ResponseStatus::kOk);
  t.proc.signal(SIGTERM);
  EXPECT_EQ(t.proc.wait(), 0);
}

// The tracker is SIGKILLed under a querying client and restarted on the same port: the client
// gets no answer while it is down (never a stale or invented one), reconnects by itself, and is
// served correct estimates again.
TEST(TrackerFaults, KilledAndRestartedTrackerIsRejoinedByTheClient) {
  const DamagedStream s = damaged_extended_stream(300 * 60, 0.0, 9);
  TempDir dir("restart");
  write_bytes(dir / "stream.bin", s.bytes);
  auto first =
      std::make_unique<RunningTracker>(std::vector<std::string>{"--replay", dir / "stream.bin"});
  ASSERT_FALSE(first->endpoint.empty());
  const std::string port = first->port();
  QueryClient client(first->ep());
  int ok_before = 0;
  for (int i = 0; i < 200 && ok_before < 50; ++i, sleep_s(0.005)) {
    const auto r = client.query(1.0);
    ok_before += (r && r->status == pr::ResponseStatus::kOk) ? 1 : 0;
  }
  ASSERT_GE(ok_before, 50);
  first->proc.signal(SIGKILL);
  EXPECT_EQ(first->proc.wait(), 128 + SIGKILL);
  first.reset();
  int answered_while_down = 0;
  for (int i = 0; i < 20; ++i) answered_while_down += client.query(0.05) ? 1 : 0;
  EXPECT_EQ(answered_while_down, 0);
  RunningTracker second({"--replay", dir / "stream.bin"}, "127.0.0.1:" + port);
  ASSERT_FALSE(second.endpoint.empty()) << "restart on port " << port << " failed";
  int failed_after = 0;
  std::optional<pr::Response> r;
  for (int i = 0; i < 2000; ++i, sleep_s(0.005)) {
    r = client.query(0.5);
    if (r && r->status == pr::ResponseStatus::kOk) break;
    ++failed_after;
  }
  std::printf("restart: %d queries unanswered after the restart before the first OK\n",
              failed_after);
  ASSERT_TRUE(r.has_value());
  EXPECT_EQ(r->status, pr::ResponseStatus::kOk);
  EXPECT_TRUE(s.index.count(q_bits(r->q_wxyz)));
  EXPECT_GE(client.connects(), 2u);
  second.proc.signal(SIGTERM);
  EXPECT_EQ(second.proc.wait(), 0);
}

}  // namespace
}  // namespace pmc::e2e
