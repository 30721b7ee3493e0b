// The Asio service in-process: store states through the real server, request abuse while a
// well-behaved client queries, device-TCP reconnects, serial through a pty, logs on shutdown.
#include <gtest/gtest.h>

#include <fcntl.h>
#include <stdlib.h>

#include <atomic>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <thread>

#include "pmc/tracker/client.hpp"
#include "pmc/tracker/service.hpp"
#include "raw_socket.hpp"
#include "running_service.hpp"
#include "stream_maker.hpp"

using namespace pmc::tracker;
using namespace pmc::tracker::test_support;
namespace pr = pmc::tracker::protocol;
namespace fw = pmc::firmware;

namespace {

fw::PacketData unit_q(float w, float x, uint16_t seq) {
  fw::PacketData d{};
  d.q_wxyz[0] = w;
  d.q_wxyz[1] = x;
  d.seq = seq;
  d.device_time_us = 1000u * seq;
  return d;
}

std::vector<uint8_t> extended_bytes(const fw::PacketData& d) {
  std::vector<uint8_t> b(45);
  fw::encode_extended(d, b.data());
  return b;
}

bool same_q(const pr::Response& r, const fw::PacketData& d) {
  return std::memcmp(r.q_wxyz, d.q_wxyz, sizeof r.q_wxyz) == 0;
}

}  // namespace

TEST(Service, NoDataOkStaleOkThroughTheServer) {
  TrackerSettings s;
  s.stale_timeout_s = 1.0;
  RunningService rs(s);
  QueryClient c(rs.endpoint());
  auto r = c.query(5.0);
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, pr::ResponseStatus::kNoData);
  const auto d = unit_q(0.6f, -0.8f, 1);
  const auto b = extended_bytes(d);
  rs.service().inject(b.data(), b.size());
  ASSERT_TRUE(eventually([&] {
    r = c.query(5.0);
    return r && r->packet_count == 1;
  }));
  EXPECT_EQ(r->status, pr::ResponseStatus::kOk);
  EXPECT_TRUE(same_q(*r, d));
  EXPECT_EQ(r->device_time_us, 1000u);
  std::this_thread::sleep_for(std::chrono::milliseconds(1200));
  r = c.query(5.0);
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, pr::ResponseStatus::kStale);
  EXPECT_GE(r->age_us, 1000000u);
  const auto d2 = unit_q(0.8f, 0.6f, 2);
  const auto b2 = extended_bytes(d2);
  rs.service().inject(b2.data(), b2.size());
  ASSERT_TRUE(eventually([&] {
    r = c.query(5.0);
    return r && r->packet_count == 2;
  }));
  EXPECT_EQ(r->status, pr::ResponseStatus::kOk);
  EXPECT_TRUE(same_q(*r, d2));
}

// Abusers run while a good client queries; every good reply must carry the injected q.
TEST(Service, RequestAbuseNeverDisturbsAGoodClient) {
  TrackerSettings s;
  s.stale_timeout_s = 100.0;
  s.idle_timeout_s = 0.3;
  RunningService rs(s);
  const auto d = unit_q(0.6f, 0.8f, 1);
  const auto b = extended_bytes(d);
  rs.service().inject(b.data(), b.size());
  std::atomic<bool> done{false};
  std::atomic<int> good_ok{0}, good_bad{0};
  std::thread good([&] {
    QueryClient c(rs.endpoint());
    while (!done) {
      const auto r = c.query(5.0);
      if (r && r->status == pr::ResponseStatus::kOk && same_q(*r, d)) {
        ++good_ok;
      } else if (!r || r->packet_count != 0) {
        ++good_bad;  // a reply before the packet was ingested (count 0) is not a failure
      }
    }
  });
  const uint16_t port = rs.port();
  // Wrong size: 10 bytes, then silence -> closed by the idle timeout.
  int wrong = connect_loopback(port);
  ASSERT_GE(wrong, 0);
  send_all(wrong, "0123456789", 10);
  // Bad version: error reply, then closed.
  uint8_t req[16];
  pr::encode_request(pr::Request{9, pr::RequestType::kOrientation, 42}, req);
  int badv = connect_loopback(port);
  send_all(badv, req, 16);
  bool eof = false;
  auto reply = recv_upto(badv, 48, 5000);
  pr::Response r;
  ASSERT_EQ(reply.size(), 48u);
  pr::decode_response(reply.data(), &r);
  EXPECT_EQ(r.status, pr::ResponseStatus::kBadVersion);
  EXPECT_EQ(r.request_id, 42u);
  recv_upto(badv, 1, 5000, &eof);
  EXPECT_TRUE(eof);
  // Junk: BAD_MAGIC then closed.
  int junk = connect_loopback(port);
  std::vector<uint8_t> noise(4096);
  for (std::size_t i = 0; i < noise.size(); ++i) noise[i] = static_cast<uint8_t>(i * 131 + 7);
  send_all(junk, noise.data(), noise.size());
  reply = recv_upto(junk, 48, 5000);
  ASSERT_EQ(reply.size(), 48u);
  pr::decode_response(reply.data(), &r);
  EXPECT_EQ(r.status, pr::ResponseStatus::kBadMagic);
  // Slow writer: one byte per 100 ms never completes a request within the 0.3 s idle timeout.
  int slow = connect_loopback(port);
  pr::encode_request(pr::Request{1, pr::RequestType::kOrientation, 7}, req);
  bool slow_closed = false;
  for (int i = 0; i < 16 && !slow_closed; ++i) {
    send_all(slow, req + i, 1);
    recv_upto(slow, 1, 100, &slow_closed);
  }
  EXPECT_TRUE(slow_closed);
  // 1000 connections opened and abandoned (half with a partial request).
  std::vector<int> abandoned;
  for (int i = 0; i < 1000; ++i) {
    const int fd = connect_loopback(port);
    if (fd < 0) continue;
    if (i % 2) send_all(fd, req, 5);
    abandoned.push_back(fd);
  }
  EXPECT_EQ(abandoned.size(), 1000u);
  EXPECT_TRUE(eventually([&] { return good_ok > 100; }));
  recv_upto(wrong, 1, 5000, &eof);
  EXPECT_TRUE(eof);
  done = true;
  good.join();
  EXPECT_EQ(good_bad.load(), 0);
  QueryClient watcher(rs.endpoint());
  EXPECT_TRUE(eventually([&] {
    const auto st = watcher.stats(5.0);
    return st &&
           st->connections_timed_out >= 1002u;  // the abandoned ones, the wrong-size and slow ones
  }));
  for (int fd : abandoned) ::close(fd);
  for (int fd : {wrong, badv, junk, slow}) ::close(fd);
  QueryClient after(rs.endpoint());
  const auto st = after.stats(5.0);
  ASSERT_TRUE(st);
  EXPECT_GE(st->connections_accepted, 1004u);
  EXPECT_GE(st->connections_timed_out, 2u);
  EXPECT_GE(st->requests_bad, 2u);
  const auto last = after.query(5.0);
  ASSERT_TRUE(last);
  EXPECT_TRUE(same_q(*last, d));
}

// A stand-in for `pmcsim device --tcp`: accepts the tracker, sends packets, drops it, accepts
// again.
TEST(Service, DeviceTcpSourceReconnects) {
  const int lfd = ::socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  ASSERT_EQ(::bind(lfd, reinterpret_cast<sockaddr*>(&a), sizeof a), 0);
  ASSERT_EQ(::listen(lfd, 4), 0);
  socklen_t len = sizeof a;
  ::getsockname(lfd, reinterpret_cast<sockaddr*>(&a), &len);
  TrackerSettings s;
  s.stale_timeout_s = 100.0;
  s.source.kind = SourceKind::kDeviceTcp;
  s.source.device = Endpoint{"127.0.0.1", ntohs(a.sin_port)};
  s.source.reconnect_interval_s = 0.05;
  RunningService rs(s);
  QueryClient c(rs.endpoint());
  for (uint16_t round = 1; round <= 2; ++round) {
    const int dev = ::accept(lfd, nullptr, nullptr);
    ASSERT_GE(dev, 0);
    const auto d = unit_q(round == 1 ? 0.6f : -0.8f, round == 1 ? 0.8f : 0.6f, round);
    const auto b = extended_bytes(d);
    send_all(dev, b.data(), 20);  // a fragment first: must not join the next connection's bytes
    send_all(dev, b.data() + 20, b.size() - 20);
    send_all(dev, b.data(), 30);  // cut mid-packet, then the device goes away
    std::optional<pr::Response> r;
    EXPECT_TRUE(eventually([&] {
      r = c.query(5.0);
      return r && r->packet_count == round;
    }));
    EXPECT_TRUE(same_q(*r, d));
    ::close(dev);
  }
  const auto st = c.stats(5.0);
  ASSERT_TRUE(st);
  EXPECT_EQ(st->packets_good, 2u);
  EXPECT_TRUE(eventually([&] {
    const auto s2 = c.stats(5.0);
    return s2 && s2->resync_bytes == 60u;  // both 30-byte tails discarded on reconnect
  }));
  ::close(lfd);
}

TEST(Service, SerialThroughAPtyAndLogsOnShutdown) {
  const int master = ::posix_openpt(O_RDWR | O_NOCTTY);
  ASSERT_GE(master, 0);
  ASSERT_EQ(::grantpt(master), 0);
  ASSERT_EQ(::unlockpt(master), 0);
  const std::string slave = ::ptsname(master);
  const auto dir =
      std::filesystem::temp_directory_path() / ("pmc_tracker_logs_" + std::to_string(::getpid()));
  std::filesystem::remove_all(dir);
  TrackerSettings s;
  s.stale_timeout_s = 100.0;
  s.source.kind = SourceKind::kSerial;
  s.source.path = slave;
  s.log_dir = dir.string();
  std::vector<fw::PacketData> sent;
  {
    RunningService rs(s);
    QueryClient c(rs.endpoint());
    for (uint16_t i = 1; i <= 50; ++i) {
      sent.push_back(unit_q(i % 2 ? 0.6f : 0.8f, i % 2 ? 0.8f : -0.6f, i));
      uint8_t b[36];
      fw::encode_paper(sent.back(), b);
      ASSERT_EQ(::write(master, b, 36), 36);
    }
    std::optional<pr::Response> r;
    EXPECT_TRUE(eventually([&] {
      r = c.query(5.0);
      return r && r->packet_count == 50;
    }));
    EXPECT_TRUE(same_q(*r, sent.back()));
    EXPECT_EQ(r->flags & pr::kFlagDeviceTime, 0);
  }
  ::close(master);
  std::ifstream packets(dir / "packets.csv");
  ASSERT_TRUE(packets.good());
  int lines = 0;
  for (std::string line; std::getline(packets, line);) ++lines;
  EXPECT_EQ(lines, 51);  // header + one line per packet
  EXPECT_TRUE(std::filesystem::exists(dir / "queries.csv"));
  EXPECT_FALSE(std::filesystem::exists(dir / "packets.csv.partial"));
  std::filesystem::remove_all(dir);
}
