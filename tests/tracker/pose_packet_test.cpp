// The pose and clock packets: golden bytes (docs/packets.md), the CRC against every single-bit
// error, the parser on streams mixing all four formats under any chunking, its counters, the
// store's pose fields and clock information, and the clock estimate of scan time 0.
#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <cstring>
#include <random>
#include <vector>

#include "pmc/core/error.hpp"
#include "pmc/firmware/packet.hpp"
#include "pmc/tracker/parser.hpp"
#include "pmc/tracker/store.hpp"
#include "stream_maker.hpp"

using namespace pmc::tracker;
using namespace pmc::tracker::test_support;
namespace fw = pmc::firmware;

namespace {

// docs/packets.md, "Worked example": q = (1, −0.5, 0.25, −2), t = (1.5, −2, 100) mm,
// rate = (0.5, −0.25, 2) rad/s, flags = 0x01, seq = 0x0102, device time = 0x12345678 µs.
constexpr std::array<uint8_t, 52> kGoldenPose = {
    0xA5, 0x5A, 0x02, 0x02, 0x01, 0x78, 0x56, 0x34, 0x12,              // sync, version, seq, time
    0x00, 0x00, 0x80, 0x3F, 0x00, 0x00, 0x00, 0xBF, 0x00, 0x00, 0x80,  // q
    0x3E, 0x00, 0x00, 0x00, 0xC0,                                      //
    0x00, 0x00, 0xC0, 0x3F, 0x00, 0x00, 0x00, 0xC0, 0x00, 0x00, 0xC8, 0x42,  // t_mm
    0x00, 0x00, 0x00, 0x3F, 0x00, 0x00, 0x80, 0xBE, 0x00, 0x00, 0x00, 0x40,  // rate
    0x01, 0xB8, 0xFA};                                                       // flags, CRC
// seq = 0x0103, device time now = 0x12345678 µs, scan time 0 at device time 5000000 µs, valid.
constexpr std::array<uint8_t, 16> kGoldenClock = {0xA5, 0x5A, 0x03, 0x03, 0x01, 0x78, 0x56, 0x34,
                                                  0x12, 0x40, 0x4B, 0x4C, 0x00, 0x01, 0xDB, 0x4F};

fw::PacketData golden_pose_data() {
  fw::PacketData d{};
  const float q[4] = {1.0f, -0.5f, 0.25f, -2.0f};
  const float t[3] = {1.5f, -2.0f, 100.0f};
  const float w[3] = {0.5f, -0.25f, 2.0f};
  std::memcpy(d.q_wxyz, q, sizeof q);
  std::memcpy(d.t_mm, t, sizeof t);
  std::memcpy(d.rate_rad_s, w, sizeof w);
  d.pose_flags = fw::kPoseFlagTranslationValid;
  d.seq = 0x0102;
  d.device_time_us = 0x12345678u;
  return d;
}

}  // namespace

TEST(PosePacket, GoldenBytesBothEncoders) {
  const fw::PacketData d = golden_pose_data();
  std::array<uint8_t, 52> out{};
  EXPECT_EQ(fw::encode_pose(d, out.data()), 52u);
  EXPECT_EQ(out, kGoldenPose);
  out.fill(0);
  fw::encode_pose(d.seq, d.device_time_us, d.q_wxyz, d.t_mm, d.rate_rad_s, d.pose_flags,
                  out.data());
  EXPECT_EQ(out, kGoldenPose);
}

TEST(PosePacket, DecodesGoldenBitExactly) {
  fw::PacketData back{};
  back.raw[0] = 7;  // raw is not carried: zero after decoding
  ASSERT_TRUE(fw::decode_pose(kGoldenPose.data(), &back));
  EXPECT_TRUE(same_pose(back, golden_pose_data()));
  EXPECT_EQ(back.raw[0], 0);
  fw::PacketData ext{};
  EXPECT_FALSE(fw::decode_extended(kGoldenPose.data(), &ext));  // another version byte
}

TEST(PosePacket, EverySingleBitErrorIsDetected) {
  for (std::size_t byte = 0; byte < kGoldenPose.size(); ++byte) {
    for (int bit = 0; bit < 8; ++bit) {
      auto bytes = kGoldenPose;
      bytes[byte] = static_cast<uint8_t>(bytes[byte] ^ (1u << bit));
      fw::PacketData back{};
      EXPECT_FALSE(fw::decode_pose(bytes.data(), &back)) << "byte " << byte << " bit " << bit;
    }
  }
}

TEST(PosePacket, RandomBitPatternsRoundTrip) {
  std::mt19937 rng(11);
  for (int i = 0; i < 1000; ++i) {
    fw::PacketData d{};
    auto fill = [&](float* v, int n) {
      for (int k = 0; k < n; ++k) {
        const uint32_t bits = rng();  // NaN and −0 included: the codec is transparent
        std::memcpy(&v[k], &bits, sizeof bits);
      }
    };
    fill(d.q_wxyz, 4);
    fill(d.t_mm, 3);
    fill(d.rate_rad_s, 3);
    d.pose_flags = static_cast<uint8_t>(rng());
    d.seq = static_cast<uint16_t>(rng());
    d.device_time_us = rng();
    uint8_t b[fw::kPosePacketBytes];
    fw::encode_pose(d, b);
    fw::PacketData back{};
    ASSERT_TRUE(fw::decode_pose(b, &back));
    EXPECT_TRUE(same_pose(back, d));
  }
}

TEST(ClockPacket, GoldenBytesAndDecode) {
  const fw::ClockData c{0x0103, 0x12345678u, 5000000u, fw::kClockFlagScan0Valid};
  std::array<uint8_t, 16> out{};
  EXPECT_EQ(fw::encode_clock(c, out.data()), 16u);
  EXPECT_EQ(out, kGoldenClock);
  fw::ClockData back{};
  ASSERT_TRUE(fw::decode_clock(kGoldenClock.data(), &back));
  EXPECT_EQ(back.seq, c.seq);
  EXPECT_EQ(back.device_time_us, c.device_time_us);
  EXPECT_EQ(back.scan0_device_time_us, c.scan0_device_time_us);
  EXPECT_EQ(back.flags, c.flags);
}

TEST(ClockPacket, EverySingleBitErrorIsDetected) {
  for (std::size_t byte = 0; byte < kGoldenClock.size(); ++byte) {
    for (int bit = 0; bit < 8; ++bit) {
      auto bytes = kGoldenClock;
      bytes[byte] = static_cast<uint8_t>(bytes[byte] ^ (1u << bit));
      fw::ClockData back{};
      EXPECT_FALSE(fw::decode_clock(bytes.data(), &back)) << "byte " << byte << " bit " << bit;
    }
  }
}

TEST(ParserPose, PacketFormatNames) {
  EXPECT_EQ(parse_packet_format("pose"), PacketFormat::kPose);
  EXPECT_STREQ(packet_format_name(PacketFormat::kPose), "pose");
  EXPECT_STREQ(packet_format_name(PacketFormat::kClock), "clock");
  try {
    parse_packet_format("clock");  // a clock packet is not a selection
    FAIL();
  } catch (const pmc::Error& e) {
    EXPECT_NE(std::string(e.what()).find("'clock'"), std::string::npos);
    EXPECT_NE(std::string(e.what()).find("pose"), std::string::npos);
  }
}

// All four formats in one stream, one sequence counter over the sequenced ones, garbage between
// some packets; under every chunking the parser finds each packet and loses none.
TEST(ParserPose, MixedStreamOfAllFormatsUnderAnyChunking) {
  std::mt19937 rng(2024);
  std::vector<uint8_t> stream;
  std::vector<fw::PacketData> estimates;
  std::vector<PacketFormat> formats;
  std::vector<fw::ClockData> clocks;
  std::size_t n_paper = 0, n_ext = 0, n_pose = 0, garbage = 0;
  uint16_t seq = 0;
  for (int i = 0; i < 400; ++i) {
    const int kind = static_cast<int>(rng() % 4);
    if (i % 37 == 5) {
      const auto g = clean_garbage(rng, 1 + rng() % 30);
      stream.insert(stream.end(), g.begin(), g.end());
      garbage += g.size();
    }
    if (kind == 3) {
      const MadeClock c = make_clock_packet(rng, seq++);
      stream.insert(stream.end(), c.bytes.begin(), c.bytes.end());
      clocks.push_back(c.data);
      formats.push_back(PacketFormat::kClock);
      continue;
    }
    const MadePacket m = kind == 2   ? make_pose_packet(rng, seq++)
                         : kind == 1 ? make_packet(rng, true, seq++)
                                     : make_packet(rng, false, 0);
    (kind == 2 ? n_pose : kind == 1 ? n_ext : n_paper)++;
    stream.insert(stream.end(), m.bytes.begin(), m.bytes.end());
    estimates.push_back(m.data);
    formats.push_back(kind == 2   ? PacketFormat::kPose
                      : kind == 1 ? PacketFormat::kExtended
                                  : PacketFormat::kPaper);
  }
  for (std::size_t chunk : {std::size_t{1}, std::size_t{3}, std::size_t{16}, std::size_t{51},
                            std::size_t{52}, std::size_t{53}, std::size_t{1000}, stream.size()}) {
    StreamParser p(PacketFormat::kAuto);
    std::vector<ParsedPacket> out;
    for (std::size_t at = 0; at < stream.size(); at += chunk)
      p.feed(stream.data() + at, std::min(chunk, stream.size() - at), 1.0, &out);
    const ParserCounters& c = p.counters();
    ASSERT_EQ(out.size(), formats.size()) << "chunk " << chunk;
    EXPECT_EQ(c.good_paper, n_paper);
    EXPECT_EQ(c.good_extended, n_ext);
    EXPECT_EQ(c.good_pose, n_pose);
    EXPECT_EQ(c.good_clock, clocks.size());
    EXPECT_EQ(c.good, n_paper + n_ext + n_pose);  // clock packets are not estimates
    EXPECT_EQ(c.lost, 0u);
    EXPECT_EQ(c.rejected, 0u);
    EXPECT_EQ(c.resync_bytes, garbage);
    EXPECT_EQ(c.bytes, 36 * c.good_paper + 45 * c.good_extended + 52 * c.good_pose +
                           16 * c.good_clock + c.resync_bytes + p.pending());
    std::size_t e = 0, k = 0;
    for (std::size_t i = 0; i < out.size(); ++i) {
      ASSERT_EQ(out[i].format, formats[i]) << "packet " << i << " chunk " << chunk;
      if (out[i].format == PacketFormat::kClock) {
        const fw::ClockData& want = clocks[k++];
        EXPECT_EQ(out[i].clock.seq, want.seq);
        EXPECT_EQ(out[i].clock.device_time_us, want.device_time_us);
        EXPECT_EQ(out[i].clock.scan0_device_time_us, want.scan0_device_time_us);
        EXPECT_EQ(out[i].clock.flags, want.flags);
        EXPECT_EQ(out[i].data.seq, want.seq);
        continue;
      }
      const fw::PacketData& want = estimates[e++];
      EXPECT_TRUE(same_q(out[i].data, want)) << "packet " << i;
      if (out[i].format == PacketFormat::kPose) {
        EXPECT_TRUE(same_pose(out[i].data, want));
      }
    }
  }
}

TEST(ParserPose, PoseSelectionAcceptsPoseAndClockOnly) {
  std::mt19937 rng(5);
  std::vector<uint8_t> s;
  const auto add = [&s](const std::vector<uint8_t>& b) { s.insert(s.end(), b.begin(), b.end()); };
  add(make_pose_packet(rng, 0).bytes);
  add(make_clock_packet(rng, 1).bytes);
  add(make_packet(rng, false, 0).bytes);  // paper: resync bytes
  add(make_pose_packet(rng, 2).bytes);
  StreamParser p(PacketFormat::kPose);
  std::vector<ParsedPacket> out;
  p.feed(s.data(), s.size(), 0.0, &out);
  EXPECT_EQ(p.counters().good_pose, 2u);
  EXPECT_EQ(p.counters().good_clock, 1u);
  EXPECT_EQ(p.counters().resync_bytes, 36u);
  EXPECT_EQ(p.counters().lost, 0u);
  StreamParser paper(PacketFormat::kPaper);
  out.clear();
  paper.feed(s.data(), s.size(), 0.0, &out);
  EXPECT_EQ(paper.counters().good_pose + paper.counters().good_clock, 0u);
  EXPECT_EQ(paper.counters().good_paper, 1u);
}

// Clock packets share the sequence counter: a lost clock packet is a lost packet, and a clock
// packet is counted in good_clock, never in good.
TEST(ParserPose, ClockPacketsShareTheSequenceCounter) {
  std::mt19937 rng(8);
  std::vector<uint8_t> s;
  const auto add = [&s](const std::vector<uint8_t>& b) { s.insert(s.end(), b.begin(), b.end()); };
  add(make_pose_packet(rng, 10).bytes);
  add(make_clock_packet(rng, 11).bytes);
  add(make_pose_packet(rng, 12).bytes);
  // seq 13 (a clock packet) lost on the wire
  add(make_pose_packet(rng, 14).bytes);
  add(make_clock_packet(rng, 14).bytes);  // duplicate number: rejected
  StreamParser p(PacketFormat::kAuto);
  std::vector<ParsedPacket> out;
  p.feed(s.data(), s.size(), 0.0, &out);
  EXPECT_EQ(p.counters().good, 3u);
  EXPECT_EQ(p.counters().good_clock, 1u);
  EXPECT_EQ(p.counters().lost, 1u);
  EXPECT_EQ(p.counters().rejected_sequence, 1u);
}

TEST(ParserPose, NonFiniteTranslationOrRateIsImplausible) {
  fw::PacketData d = golden_pose_data();
  d.q_wxyz[0] = 1.0f;
  d.q_wxyz[1] = d.q_wxyz[2] = d.q_wxyz[3] = 0.0f;
  d.rate_rad_s[1] = std::nanf("");
  uint8_t b[2 * fw::kPosePacketBytes];
  fw::encode_pose(d, b);
  d.rate_rad_s[1] = 0.0f;
  d.t_mm[2] = INFINITY;
  d.seq = static_cast<uint16_t>(d.seq + 1);
  fw::encode_pose(d, b + fw::kPosePacketBytes);
  StreamParser p;
  std::vector<ParsedPacket> out;
  p.feed(b, sizeof b, 0.0, &out);
  EXPECT_TRUE(out.empty());
  EXPECT_EQ(p.counters().rejected_implausible, 2u);
}

TEST(StorePose, KeepsTranslationRateAndFlagsBitIdentically) {
  EstimateStore store(0.05);
  fw::PacketData d = golden_pose_data();
  const float odd[3] = {-0.0f, 1e-38f, -3.4e38f};  // −0, a tiny and a huge value
  std::memcpy(d.t_mm, odd, sizeof odd);
  d.q_wxyz[0] = 1.0f;
  d.q_wxyz[1] = d.q_wxyz[2] = d.q_wxyz[3] = 0.0f;
  store.update(ParsedPacket{d, PacketFormat::kPose, 2.0});
  const Snapshot s = store.snapshot(2.01);
  ASSERT_EQ(s.status, EstimateStatus::kOk);
  EXPECT_TRUE(s.estimate.has_pose());
  EXPECT_TRUE(s.estimate.has_device_time);
  EXPECT_TRUE(same_pose(s.estimate.data, d));
}

// A clock packet is not an estimate: the newest estimate, its age, status and count stay.
TEST(StorePose, ClockPacketLeavesTheEstimateItsAgeAndStatus) {
  EstimateStore store(0.05);
  fw::PacketData d = golden_pose_data();
  store.update(ParsedPacket{d, PacketFormat::kPose, 1.0});
  ParsedPacket c{fw::PacketData{}, PacketFormat::kClock, 1.03};
  c.clock = fw::ClockData{0x0103, 2000000u, 1000000u, fw::kClockFlagScan0Valid};
  store.update(c);
  Snapshot s = store.snapshot(1.04);
  EXPECT_EQ(s.status, EstimateStatus::kOk);
  EXPECT_EQ(s.estimate.receive_time_s, 1.0);
  EXPECT_EQ(s.estimate.packet_count, 1u);
  EXPECT_TRUE(same_pose(s.estimate.data, d));
  EXPECT_EQ(s.clock.clock_packets, 1u);
  EXPECT_TRUE(s.clock.scan0_valid);
  EXPECT_EQ(s.clock.scan0_device_time_us, 1000000u);
  s = store.snapshot(1.06);  // 60 ms after the estimate, 30 ms after the clock packet
  EXPECT_EQ(s.status, EstimateStatus::kStale);
  EstimateStore only_clock(0.05);
  only_clock.update(c);
  EXPECT_EQ(only_clock.snapshot(1.03).status, EstimateStatus::kNoData);
  EXPECT_EQ(only_clock.packet_count(), 0u);
  EXPECT_TRUE(only_clock.snapshot(1.03).clock.host_scan0_valid);
}

TEST(ClockEstimate, ReceiptMinusDeviceTimeSinceScan0MinusWireTime) {
  // 16 bytes at 460800 baud 8N1: 160 bits.
  EXPECT_DOUBLE_EQ(host_scan0_estimate_s(100.0, 7000000u, 5000000u, 16),
                   100.0 - 2.0 - 160.0 / 460800.0);
  // Before scan time 0 (pre-roll): a negative difference.
  EXPECT_DOUBLE_EQ(host_scan0_estimate_s(10.0, 4000000u, 5000000u, 52),
                   10.0 + 1.0 - 520.0 / 460800.0);
  // Across the wrap of the 32-bit device clock.
  EXPECT_DOUBLE_EQ(host_scan0_estimate_s(3.0, 0x00000100u, 0xFFFFFF00u, 0), 3.0 - 512e-6);
}

// The store times scan 0 from clock packets only (an estimate packet's device time is its sample's,
// not its send time), with the device clock's rate fitted from the run's first clock packet to the
// newest: a device clock 2000 ppm fast, read 1.2 s before scan time 0, is 2.4 ms off at rate 1 and
// exact once a second clock packet gives the rate.
TEST(ClockEstimate, StoreTimesScanZeroFromClockPacketsAndTheDeviceClocksRate) {
  const double wire = 160.0 / 460800.0, host_scan0 = 49.0, ppm = 2000;
  auto device_at = [&](double host_s) {  // the device clock, fast by ppm, 5 s at scan time 0
    return std::uint32_t(std::llround(5e6 + (host_s - host_scan0) * (1 + ppm * 1e-6) * 1e6));
  };
  EstimateStore store(0.05);
  fw::PacketData d = golden_pose_data();
  d.device_time_us = device_at(47.5);
  store.update(ParsedPacket{d, PacketFormat::kPose, 47.5});
  EXPECT_FALSE(store.clock().host_scan0_valid);  // no epoch known yet
  ParsedPacket c{fw::PacketData{}, PacketFormat::kClock, 47.8 + wire};
  c.clock = fw::ClockData{1, device_at(47.8), 5000000u, fw::kClockFlagScan0Valid};
  store.update(c);
  ASSERT_TRUE(store.clock().host_scan0_valid);
  EXPECT_EQ(store.clock().device_rate, 1.0);
  const double at_rate_one = store.clock().host_scan0_s;
  EXPECT_NEAR(at_rate_one, 47.8 + wire - wire - (double(device_at(47.8)) - 5e6) * 1e-6, 1e-9);
  EXPECT_GT(std::abs(at_rate_one - host_scan0), 2e-3);
  d.device_time_us = device_at(48.0);
  store.update(ParsedPacket{d, PacketFormat::kPose, 48.0});  // an estimate: no new timing
  EXPECT_EQ(store.clock().host_scan0_s, at_rate_one);
  c.host_time_s = 48.8 + wire;
  c.clock = fw::ClockData{3, device_at(48.8), 5000000u, fw::kClockFlagScan0Valid};
  store.update(c);
  EXPECT_NEAR(store.clock().device_rate, 1 + ppm * 1e-6, 2e-6);
  EXPECT_NEAR(store.clock().host_scan0_s, host_scan0, 5e-6);
  const double fitted = store.clock().host_scan0_s;
  store.update(ParsedPacket{d, PacketFormat::kPaper, 60.0});  // no device time: no new estimate
  EXPECT_EQ(store.clock().host_scan0_s, fitted);
  // A device restart (its clock went back): a new run, rate 1 until it has a span again.
  c.host_time_s = 70.0 + wire;
  c.clock = fw::ClockData{4, 1000000u, 5000000u, fw::kClockFlagScan0Valid};
  store.update(c);
  EXPECT_EQ(store.clock().device_rate, 1.0);
  EXPECT_NEAR(store.clock().host_scan0_s, 74.0, 1e-9);
  c.clock.flags = 0;  // the device no longer knows its scan time 0
  c.clock.seq = 5;
  store.update(c);
  EXPECT_FALSE(store.clock().scan0_valid);
  EXPECT_FALSE(store.clock().host_scan0_valid);
}
