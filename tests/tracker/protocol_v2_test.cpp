// Query protocol version 2: the request and reply codecs' golden bytes (docs/tracker-protocol.md),
// version 1 unchanged beside it, the running server answering both pipelined on one connection,
// the client's version-2 path, `pmcsim query --version 2` against a tracker fed pose packets, and
// `pmcsim device --packet pose` end to end into `pmcsim tracker --packet pose`.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <thread>

#include "child_process.hpp"
#include "pmc/tracker/client.hpp"
#include "pmc/tracker/protocol.hpp"
#include "raw_socket.hpp"
#include "running_service.hpp"

using namespace pmc::tracker;
using namespace pmc::tracker::test_support;
namespace pr = pmc::tracker::protocol;
namespace fw = pmc::firmware;

namespace {

// docs/tracker-protocol.md, "Version 2": orientation request id 0x12345678.
constexpr std::array<uint8_t, 16> kGoldenRequestV2 = {
    0x50, 0x4D, 0x43, 0x51, 0x02, 0x01, 0x00, 0x00, 0x78, 0x56, 0x34, 0x12, 0x00, 0x00, 0x00, 0x00};
// OK, flags 0x3D (device time, pose, translation, rate, scan epoch), id 0x12345678,
// q = (1, −0.5, 0.25, −2), age 1500 µs, device time 0x12345678, count 7, server time 2³² + 2·10⁶
// µs, t = (1.5, −2, 100) mm, rate = (0.5, −0.25, 2) rad/s, scan 0 at device time 5·10⁶ µs and at
// server time 2³² µs.
constexpr std::array<uint8_t, 88> kGoldenReplyV2 = {
    0x50, 0x4D, 0x43, 0x52, 0x02, 0x01, 0x01, 0x3D, 0x78, 0x56, 0x34, 0x12, 0x00, 0x00, 0x80,
    0x3F, 0x00, 0x00, 0x00, 0xBF, 0x00, 0x00, 0x80, 0x3E, 0x00, 0x00, 0x00, 0xC0, 0xDC, 0x05,
    0x00, 0x00, 0x78, 0x56, 0x34, 0x12, 0x07, 0x00, 0x00, 0x00, 0x80, 0x84, 0x1E, 0x00, 0x01,
    0x00, 0x00, 0x00, 0x00, 0x00, 0xC0, 0x3F, 0x00, 0x00, 0x00, 0xC0, 0x00, 0x00, 0xC8, 0x42,
    0x00, 0x00, 0x00, 0x3F, 0x00, 0x00, 0x80, 0xBE, 0x00, 0x00, 0x00, 0x40, 0x40, 0x4B, 0x4C,
    0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x01, 0x00, 0x00, 0x00};

pr::Response golden_response() {
  pr::Response r;
  r.version = pr::kVersion2;
  r.type = 1;
  r.status = pr::ResponseStatus::kOk;
  r.flags =
      pr::kFlagDeviceTime | pr::kFlagPose | pr::kFlagTranslation | pr::kFlagRate | pr::kFlagScan0;
  r.request_id = 0x12345678u;
  const float q[4] = {1.0f, -0.5f, 0.25f, -2.0f};
  const float t[3] = {1.5f, -2.0f, 100.0f};
  const float w[3] = {0.5f, -0.25f, 2.0f};
  std::memcpy(r.q_wxyz, q, sizeof q);
  std::memcpy(r.t_mm, t, sizeof t);
  std::memcpy(r.rate_rad_s, w, sizeof w);
  r.age_us = 1500;
  r.device_time_us = 0x12345678u;
  r.packet_count = 7;
  r.server_time_us = (uint64_t{1} << 32) + 2000000u;
  r.scan0_device_time_us = 5000000u;
  r.scan0_server_time_us = uint64_t{1} << 32;
  return r;
}

fw::PacketData pose_data(uint16_t seq, uint32_t device_time_us, uint8_t flags) {
  fw::PacketData d{};
  d.q_wxyz[0] = 0.6f;
  d.q_wxyz[3] = -0.8f;
  d.t_mm[0] = 1.25f;
  d.t_mm[1] = -3.5f;
  d.t_mm[2] = 0.125f;
  d.rate_rad_s[0] = 0.01f;
  d.rate_rad_s[1] = -0.02f;
  d.rate_rad_s[2] = 0.03f;
  d.pose_flags = flags;
  d.seq = seq;
  d.device_time_us = device_time_us;
  return d;
}

std::vector<uint8_t> pose_bytes(const fw::PacketData& d) {
  std::vector<uint8_t> b(fw::kPosePacketBytes);
  fw::encode_pose(d, b.data());
  return b;
}

std::vector<uint8_t> clock_bytes(uint16_t seq, uint32_t now_us, uint32_t scan0_us) {
  std::vector<uint8_t> b(fw::kClockPacketBytes);
  fw::encode_clock(fw::ClockData{seq, now_us, scan0_us, fw::kClockFlagScan0Valid}, b.data());
  return b;
}

std::string field(const std::string& text, const std::string& key) {
  std::istringstream in(text);
  for (std::string tok; in >> tok;) {
    if (tok.rfind(key + "=", 0) == 0) return tok.substr(key.size() + 1);
  }
  return "";
}

std::string temp_path(const std::string& name) {
  return (std::filesystem::temp_directory_path() / (name + "_" + std::to_string(::getpid())))
      .string();
}

// stdout and stderr of a shell command line, and its exit status.
int run_shell(const std::string& command, std::string* out) {
  return run_program({"/bin/sh", "-c", command + " 2>&1"}, out);
}

}  // namespace

TEST(ProtocolV2, RequestGoldenBytesAndDecode) {
  std::array<uint8_t, 16> out{};
  pr::encode_request(pr::Request{pr::kVersion2, pr::RequestType::kOrientation, 0x12345678u},
                     out.data());
  EXPECT_EQ(out, kGoldenRequestV2);
  pr::Request r;
  EXPECT_EQ(pr::decode_request(out.data(), &r), pr::DecodeResult::kOk);
  EXPECT_EQ(r.version, pr::kVersion2);
}

TEST(ProtocolV2, ReplyGoldenBytesAndDecode) {
  std::array<uint8_t, 88> out{};
  pr::encode_response_v2(golden_response(), out.data());
  EXPECT_EQ(out, kGoldenReplyV2);
  pr::Response r;
  ASSERT_TRUE(pr::decode_response(out.data(), &r));
  EXPECT_EQ(pr::response_bytes(r), pr::kResponseV2Bytes);
  ASSERT_TRUE(pr::decode_response_v2(out.data(), &r));
  std::array<uint8_t, 88> again{};
  pr::encode_response_v2(r, again.data());
  EXPECT_EQ(again, kGoldenReplyV2);
  EXPECT_TRUE(r.translation_valid() && r.rate_valid() && r.scan0_valid());
  EXPECT_EQ(r.scan0_server_time_us, uint64_t{1} << 32);
  EXPECT_EQ(r.scan0_device_time_us, 5000000u);
  // The first 48 bytes keep the version-1 offsets: the v1 encoder writes the same header.
  pr::Response v1 = golden_response();
  std::array<uint8_t, 48> head{};
  pr::encode_response(v1, head.data());
  EXPECT_EQ(std::memcmp(head.data(), kGoldenReplyV2.data(), 48), 0);
}

TEST(ProtocolV2, VersionOneRequestGetsTheVersionOneReplyOfAPoseEstimate) {
  EstimateStore store(1.0);
  const fw::PacketData d = pose_data(4, 123456u, fw::kPoseFlagTranslationValid);
  store.update(ParsedPacket{d, PacketFormat::kPose, 10.0});
  uint8_t req[16];
  pr::encode_request(pr::Request{pr::kVersion, pr::RequestType::kOrientation, 77}, req);
  uint8_t out[pr::kMaxResponseBytes];
  const pr::Answer a = pr::answer(req, store, 10.25, 5000000u, {}, out);
  EXPECT_EQ(a.bytes, pr::kResponseBytes);
  // Expected bytes from the version-1 layout, field by field.
  uint8_t want[48] = {0x50, 0x4D, 0x43, 0x52, 1, 1, 1, pr::kFlagDeviceTime, 77, 0, 0, 0};
  std::memcpy(want + 12, d.q_wxyz, 16);  // little-endian host: the float bits as stored
  const uint32_t age = 250000u, dev = 123456u, count = 1u;
  const uint64_t server = 5000000u;
  std::memcpy(want + 28, &age, 4);
  std::memcpy(want + 32, &dev, 4);
  std::memcpy(want + 36, &count, 4);
  std::memcpy(want + 40, &server, 8);
  EXPECT_EQ(std::memcmp(out, want, 48), 0);
}

TEST(ProtocolV2, VersionTwoReplyFromTheStore) {
  EstimateStore store(1.0);
  ParsedPacket c{fw::PacketData{}, PacketFormat::kClock, 9.0};
  c.clock = fw::ClockData{3, 3000000u, 1000000u, fw::kClockFlagScan0Valid};
  store.update(c);
  const fw::PacketData d = pose_data(4, 3500000u, 0);  // rotation-only: translation not valid
  store.update(ParsedPacket{d, PacketFormat::kPose, 9.5});
  uint8_t req[16];
  pr::encode_request(pr::Request{pr::kVersion2, pr::RequestType::kOrientation, 8}, req);
  uint8_t out[pr::kMaxResponseBytes];
  const double now_s = 9.75;
  const uint64_t server_us = 20000000u;
  const pr::Answer a = pr::answer(req, store, now_s, server_us, {}, out);
  ASSERT_EQ(a.bytes, pr::kResponseV2Bytes);
  pr::Response r;
  ASSERT_TRUE(pr::decode_response_v2(out, &r));
  EXPECT_EQ(r.version, pr::kVersion2);
  EXPECT_EQ(r.status, pr::ResponseStatus::kOk);
  EXPECT_EQ(r.flags, pr::kFlagDeviceTime | pr::kFlagPose | pr::kFlagRate | pr::kFlagScan0);
  EXPECT_FALSE(r.translation_valid());
  for (float t : r.t_mm) EXPECT_EQ(t, 0.0f);
  EXPECT_EQ(std::memcmp(r.rate_rad_s, d.rate_rad_s, sizeof r.rate_rad_s), 0);
  EXPECT_EQ(std::memcmp(r.q_wxyz, d.q_wxyz, sizeof r.q_wxyz), 0);
  EXPECT_EQ(r.scan0_device_time_us, 1000000u);
  // Scan 0 on the caller's clock, from the clock packet (an estimate packet does not time it):
  // 9.0 − 160/460800 − 2.0 s; on the server clock that is server_us + (that − now_s)·1e6.
  const double scan0_s = 9.0 - 160.0 / 460800.0 - 2.0;
  const double want_us = static_cast<double>(server_us) + (scan0_s - now_s) * 1e6;
  EXPECT_NEAR(static_cast<double>(r.scan0_server_time_us), want_us, 0.5);
  // With the translation flag set, the translation travels bit-identically.
  const fw::PacketData t = pose_data(5, 3600000u, fw::kPoseFlagTranslationValid);
  store.update(ParsedPacket{t, PacketFormat::kPose, 9.6});
  pr::answer(req, store, now_s, server_us, {}, out);
  ASSERT_TRUE(pr::decode_response_v2(out, &r));
  EXPECT_TRUE(r.translation_valid());
  EXPECT_EQ(std::memcmp(r.t_mm, t.t_mm, sizeof r.t_mm), 0);
}

TEST(ProtocolV2, NoDataAndStatsAndErrorsInVersionTwo) {
  EstimateStore store;
  uint8_t req[16];
  uint8_t out[pr::kMaxResponseBytes];
  pr::encode_request(pr::Request{pr::kVersion2, pr::RequestType::kOrientation, 1}, req);
  pr::Answer a = pr::answer(req, store, 0.0, 0, {}, out);
  EXPECT_EQ(a.bytes, pr::kResponseV2Bytes);
  pr::Response r;
  ASSERT_TRUE(pr::decode_response_v2(out, &r));
  EXPECT_EQ(r.status, pr::ResponseStatus::kNoData);
  EXPECT_EQ(r.flags, 0);
  // Stats: the version-1 layout (128 bytes, counters at 48), version byte 2.
  pr::StatsCounters s;
  s.packets_good = 11;
  s.connections_open = 3;
  pr::encode_request(pr::Request{pr::kVersion2, pr::RequestType::kStats, 2}, req);
  a = pr::answer(req, store, 0.0, 0, s, out);
  EXPECT_EQ(a.bytes, pr::kStatsResponseBytes);
  ASSERT_TRUE(pr::decode_response(out, &r));
  EXPECT_EQ(r.version, pr::kVersion2);
  EXPECT_EQ(pr::response_bytes(r), pr::kStatsResponseBytes);
  EXPECT_FALSE(pr::decode_response_v2(out, &r));  // not an orientation reply
  pr::StatsCounters back;
  pr::decode_stats(out + pr::kResponseBytes, &back);
  EXPECT_EQ(back.packets_good, 11u);
  EXPECT_EQ(back.connections_open, 3u);
  // BAD_REQUEST in version 2: a 48-byte reply, connection kept.
  pr::encode_request(pr::Request{pr::kVersion2, pr::RequestType::kOrientation, 4}, req);
  req[6] = 1;
  a = pr::answer(req, store, 0.0, 0, {}, out);
  EXPECT_EQ(a.status, pr::ResponseStatus::kBadRequest);
  EXPECT_EQ(a.bytes, pr::kResponseBytes);
  EXPECT_FALSE(a.close_after);
  ASSERT_TRUE(pr::decode_response(out, &r));
  EXPECT_EQ(pr::response_bytes(r), pr::kResponseBytes);
}

TEST(ProtocolV2, VersionThreeIsBadVersion) {
  EstimateStore store;
  uint8_t req[16];
  uint8_t out[pr::kMaxResponseBytes];
  pr::encode_request(pr::Request{3, pr::RequestType::kOrientation, 6}, req);
  pr::Request q;
  EXPECT_EQ(pr::decode_request(req, &q), pr::DecodeResult::kBadVersion);
  const pr::Answer a = pr::answer(req, store, 0.0, 0, {}, out);
  EXPECT_EQ(a.status, pr::ResponseStatus::kBadVersion);
  EXPECT_TRUE(a.close_after);
  EXPECT_EQ(a.bytes, pr::kResponseBytes);
  pr::Response r;
  ASSERT_TRUE(pr::decode_response(out, &r));
  EXPECT_EQ(r.version, pr::kVersion);
  EXPECT_EQ(r.request_id, 6u);
}

TEST(ProtocolV2, DecodersRejectWhatIsNotAVersionTwoOrientationReply) {
  std::array<uint8_t, 88> b = kGoldenReplyV2;
  pr::Response r;
  b[4] = 3;
  EXPECT_FALSE(pr::decode_response_v2(b.data(), &r));
  b[4] = 1;  // a version-1 reply is 48 bytes
  EXPECT_FALSE(pr::decode_response_v2(b.data(), &r));
  b = kGoldenReplyV2;
  b[0] = 0;
  EXPECT_FALSE(pr::decode_response_v2(b.data(), &r));
}

// Requests of both versions, back to back in one write; replies in order, each of its size.
TEST(ServiceV2, AnswersVersionOneAndTwoPipelinedOnOneConnection) {
  TrackerSettings s;
  s.stale_timeout_s = 100.0;
  RunningService rs(s);
  const auto clk = clock_bytes(1, 2000000u, 1000000u);
  const fw::PacketData d = pose_data(2, 2100000u, fw::kPoseFlagTranslationValid);
  auto bytes = clk;
  const auto pose = pose_bytes(d);
  bytes.insert(bytes.end(), pose.begin(), pose.end());
  rs.service().inject(bytes.data(), bytes.size());
  // Through a stats request: the service's counters belong to its I/O thread.
  QueryClient probe(rs.endpoint());
  ASSERT_TRUE(eventually([&] {
    const auto st = probe.stats(5.0);
    return st && st->packets_good == 1;
  }));
  std::vector<uint8_t> reqs;
  const uint8_t versions[] = {1, 2, 2, 1, 2};
  for (uint32_t i = 0; i < 5; ++i) {
    uint8_t req[16];
    pr::encode_request(pr::Request{versions[i], pr::RequestType::kOrientation, 100 + i}, req);
    reqs.insert(reqs.end(), req, req + 16);
  }
  const int fd = connect_loopback(rs.port());
  ASSERT_GE(fd, 0);
  ASSERT_TRUE(send_all(fd, reqs.data(), reqs.size()));
  const std::size_t total = 2 * 48 + 3 * 88;
  const auto reply = recv_upto(fd, total, 5000);
  ASSERT_EQ(reply.size(), total);
  std::size_t at = 0;
  for (uint32_t i = 0; i < 5; ++i) {
    pr::Response r;
    ASSERT_TRUE(pr::decode_response(reply.data() + at, &r));
    EXPECT_EQ(r.request_id, 100 + i);
    EXPECT_EQ(r.version, versions[i]);
    EXPECT_EQ(r.status, pr::ResponseStatus::kOk);
    EXPECT_EQ(std::memcmp(r.q_wxyz, d.q_wxyz, sizeof r.q_wxyz), 0);
    if (versions[i] == 2) {
      ASSERT_TRUE(pr::decode_response_v2(reply.data() + at, &r));
      EXPECT_TRUE(r.translation_valid() && r.rate_valid() && r.scan0_valid());
      EXPECT_EQ(std::memcmp(r.t_mm, d.t_mm, sizeof r.t_mm), 0);
      EXPECT_EQ(r.scan0_device_time_us, 1000000u);
      // Scan 0 was about 1.1 s before the newest packet arrived, on the server's clock.
      EXPECT_LT(r.scan0_server_time_us, r.server_time_us);
      EXPECT_NEAR(static_cast<double>(r.server_time_us - r.scan0_server_time_us), 1.1e6, 0.5e6);
    } else {
      EXPECT_EQ(r.flags, pr::kFlagDeviceTime);
    }
    at += pr::response_bytes(r);
  }
  ::close(fd);
}

TEST(ClientV2, QueryVersionTwoDecodesTheWholeReply) {
  TrackerSettings s;
  s.stale_timeout_s = 100.0;
  RunningService rs(s);
  QueryClient c(rs.endpoint());
  auto r = c.query(5.0, pr::kVersion2);
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, pr::ResponseStatus::kNoData);
  EXPECT_EQ(r->version, pr::kVersion2);
  const fw::PacketData d = pose_data(7, 900000u, 0);
  auto bytes = pose_bytes(d);
  const auto clk = clock_bytes(8, 950000u, 1000000u);  // pre-roll: scan 0 still ahead
  bytes.insert(bytes.end(), clk.begin(), clk.end());
  rs.service().inject(bytes.data(), bytes.size());
  ASSERT_TRUE(eventually([&] {
    r = c.query(5.0, pr::kVersion2);
    return r && r->packet_count == 1 && r->scan0_valid();
  }));
  EXPECT_TRUE(r->rate_valid());
  EXPECT_FALSE(r->translation_valid());
  EXPECT_EQ(std::memcmp(r->rate_rad_s, d.rate_rad_s, sizeof r->rate_rad_s), 0);
  EXPECT_GT(r->scan0_server_time_us, r->server_time_us - 1000000u);
  // Version 1 and 2 on the same client, and the split form with a v2 request.
  const auto v1 = c.query(5.0);
  ASSERT_TRUE(v1);
  EXPECT_EQ(v1->version, pr::kVersion);
  EXPECT_EQ(v1->scan0_server_time_us, 0u);
  const auto id = c.send_query(pr::kVersion2);
  ASSERT_TRUE(id);
  const auto split = c.receive(*id, 5.0);
  ASSERT_TRUE(split);
  EXPECT_EQ(split->scan0_server_time_us, r->scan0_server_time_us);
  const auto st = c.stats(5.0, pr::kVersion2);
  ASSERT_TRUE(st);
  EXPECT_EQ(st->packets_good, 1u);
  EXPECT_EQ(c.connects(), 1u);
}

TEST(QueryCliV2, VersionTwoPrintsThePoseFieldsOfAReplayedPoseStream) {
  const std::string file = temp_path("pmc_replay_pose.bin");
  const fw::PacketData d = pose_data(2, 3000000u, fw::kPoseFlagTranslationValid);
  {
    std::ofstream f(file, std::ios::binary);
    const auto clk = clock_bytes(1, 2900000u, 1000000u);
    const auto pose = pose_bytes(d);
    f.write(reinterpret_cast<const char*>(clk.data()), static_cast<std::streamsize>(clk.size()));
    f.write(reinterpret_cast<const char*>(pose.data()), static_cast<std::streamsize>(pose.size()));
  }
  ChildProcess tracker({PMCSIM_EXE, "tracker", "--replay", file, "--fast", "--packet", "pose",
                        "--stale-ms", "100000"});
  const auto line = tracker.read_line(30.0);
  ASSERT_TRUE(line && line->rfind("listening=", 0) == 0);
  const std::string ep = line->substr(10);
  std::string v1, v2;
  ASSERT_EQ(run_program({PMCSIM_EXE, "query", ep}, &v1), 0) << v1;
  ASSERT_EQ(run_program({PMCSIM_EXE, "query", ep, "--version", "2"}, &v2), 0) << v2;
  // Version 1: the one line as always; version 2: the same line, then the version-2 fields.
  EXPECT_EQ(std::count(v1.begin(), v1.end(), '\n'), 1) << v1;
  EXPECT_EQ(v2.substr(0, v2.find('\n') + 1).substr(0, v2.find(" age_us=")),
            v1.substr(0, v1.find(" age_us=")));
  EXPECT_EQ(std::count(v2.begin(), v2.end(), '\n'), 2) << v2;
  EXPECT_EQ(field(v1, "translation_mm"), "");
  float t[3];
  ASSERT_EQ(std::sscanf(field(v2, "translation_mm").c_str(), "%f,%f,%f", &t[0], &t[1], &t[2]), 3);
  EXPECT_EQ(std::memcmp(t, d.t_mm, sizeof t), 0);
  float w[3];
  ASSERT_EQ(std::sscanf(field(v2, "rate_rad_s").c_str(), "%f,%f,%f", &w[0], &w[1], &w[2]), 3);
  EXPECT_EQ(std::memcmp(w, d.rate_rad_s, sizeof w), 0);
  EXPECT_EQ(field(v2, "translation_valid"), "1");
  EXPECT_EQ(field(v2, "rate_valid"), "1");
  EXPECT_EQ(field(v2, "scan0_valid"), "1");
  EXPECT_EQ(field(v2, "scan0_device_time_us"), "1000000");
  EXPECT_NE(field(v2, "scan0_server_time_us"), "0");
  std::string st;
  ASSERT_EQ(run_program({PMCSIM_EXE, "query", ep, "--stats", "--version", "2"}, &st), 0);
  EXPECT_EQ(field(st, "packets_good"), "1") << st;  // the clock packet is not an estimate
  tracker.signal(SIGTERM);
  EXPECT_EQ(tracker.wait(), 0);
  std::filesystem::remove(file);
}

TEST(QueryCliV2, BadFlagValuesAreOneLineAndExitTwo) {
  struct Case {
    std::string command, flag, value;
  };
  const std::string exe = PMCSIM_EXE;
  const Case cases[] = {
      {exe + " query 127.0.0.1:1 --version 3", "--version", "3"},
      {exe + " query 127.0.0.1:1 --version two", "--version", "two"},
      {exe + " tracker --replay x --packet clock", "--packet", "clock"},
      {exe + " device --out x.bin --packet posed", "--packet", "posed"},
  };
  for (const Case& c : cases) {
    std::string out;
    EXPECT_EQ(run_shell(c.command, &out), 2) << c.command << ": " << out;
    EXPECT_EQ(std::count(out.begin(), out.end(), '\n'), 1) << c.command << ": " << out;
    EXPECT_NE(out.find(c.flag), std::string::npos) << out;
    EXPECT_NE(out.find(c.value), std::string::npos) << out;
    EXPECT_NE(out.find("expected"), std::string::npos) << out;
  }
}

// The real binaries: pose packets over a pty, then a v2 query; the scan-time epoch agrees with
// the device's epoch_unix_s mapped onto the monotonic clock.
TEST(EndToEndPose, DevicePosePacketsThroughPtyToTrackerAndVersionTwoQuery) {
  ChildProcess device({PMCSIM_EXE, "device", "--pty", "--duration-s", "2", "--pre-roll-s", "1",
                       "--packet", "pose", "--motion", "wobble"});
  const auto pty_line = device.read_line(30.0);
  ASSERT_TRUE(pty_line && pty_line->rfind("pty=", 0) == 0) << (pty_line ? *pty_line : "no output");
  ChildProcess tracker(
      {PMCSIM_EXE, "tracker", "--serial", pty_line->substr(4), "--packet", "pose"});
  const auto listening = tracker.read_line(30.0);
  ASSERT_TRUE(listening && listening->rfind("listening=", 0) == 0);
  const auto epoch_line = device.read_line(30.0);
  ASSERT_TRUE(epoch_line && epoch_line->rfind("epoch_unix_s=", 0) == 0);
  const double epoch_unix_s = std::stod(epoch_line->substr(13));
  // One reading of both clocks: wall-clock epoch → monotonic µs.
  const double unix_now =
      std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count();
  const double mono_now_us =
      std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now().time_since_epoch())
          .count();
  const double epoch_mono_us = mono_now_us + (epoch_unix_s - unix_now) * 1e6;
  std::this_thread::sleep_for(std::chrono::milliseconds(1800));  // into the scan, device running
  std::string out;
  ASSERT_EQ(run_program({PMCSIM_EXE, "query", listening->substr(10), "--version", "2"}, &out), 0)
      << out;
  EXPECT_EQ(field(out, "status"), "OK") << out;
  EXPECT_EQ(field(out, "rate_valid"), "1") << out;
  EXPECT_EQ(field(out, "translation_valid"), "0") << out;  // a rotation-only device
  EXPECT_EQ(field(out, "translation_mm"), "0,0,0") << out;
  ASSERT_EQ(field(out, "scan0_valid"), "1") << out;
  // The device clock runs within 1 % of true time: 1 s of pre-roll is 1e6 µs ± 1 %.
  const double scan0_dev = std::stod(field(out, "scan0_device_time_us"));
  EXPECT_NEAR(scan0_dev, 1e6, 1e4) << out;
  // Same instant on both ends within the link, scheduling and filter time (tens of ms at most).
  const double scan0_server = std::stod(field(out, "scan0_server_time_us"));
  EXPECT_NEAR(scan0_server, epoch_mono_us, 50e3) << out;
  while (auto line = device.read_line(60.0)) {
  }
  EXPECT_EQ(device.wait(), 0);
  ASSERT_EQ(run_program({PMCSIM_EXE, "query", listening->substr(10), "--stats"}, &out), 0);
  EXPECT_NE(field(out, "packets_good"), "0") << out;
  EXPECT_EQ(field(out, "packets_rejected"), "0") << out;
  EXPECT_EQ(field(out, "packets_lost"), "0") << out;
  tracker.signal(SIGTERM);
  EXPECT_EQ(tracker.wait(), 0);
}
