// Packet codecs: golden bytes written out by hand, round trips, CRC detects every single-bit flip.
#include <gtest/gtest.h>

#include <array>
#include <cstring>
#include <random>

#include "pmc/firmware/packet.hpp"

namespace fw = pmc::firmware;

namespace {

// q = (1.0, -0.5, 0.25, -2.0): 0x3F800000, 0xBF000000, 0x3E800000, 0xC0000000.
fw::PacketData golden_data() {
  fw::PacketData d{};
  const float q[4] = {1.0f, -0.5f, 0.25f, -2.0f};
  const int16_t raw[9] = {1, -1, 0x1234, -32768, 32767, 0, 256, -2, 0x0102};
  std::memcpy(d.q_wxyz, q, sizeof q);
  std::memcpy(d.raw, raw, sizeof raw);
  d.seq = 0x0102;
  d.device_time_us = 0x12345678u;
  return d;
}

constexpr std::array<uint8_t, 36> kGoldenPaper = {
    0x00, 0x00, 0x80, 0x3F, 0x00, 0x00, 0x00, 0xBF, 0x00, 0x00, 0x80, 0x3E,
    0x00, 0x00, 0x00, 0xC0, 0x01, 0x00, 0xFF, 0xFF, 0x34, 0x12, 0x00, 0x80,
    0xFF, 0x7F, 0x00, 0x00, 0x00, 0x01, 0xFE, 0xFF, 0x02, 0x01, 0x0A, 0x0D};

// CRC 0xE56D over bytes 2..42 (computed independently with Python's binascii.crc_hqx(b, 0xFFFF)).
constexpr std::array<uint8_t, 45> kGoldenExtended = {
    0xA5, 0x5A, 0x01, 0x02, 0x01, 0x78, 0x56, 0x34, 0x12, 0x00, 0x00, 0x80, 0x3F, 0x00, 0x00,
    0x00, 0xBF, 0x00, 0x00, 0x80, 0x3E, 0x00, 0x00, 0x00, 0xC0, 0x01, 0x00, 0xFF, 0xFF, 0x34,
    0x12, 0x00, 0x80, 0xFF, 0x7F, 0x00, 0x00, 0x00, 0x01, 0xFE, 0xFF, 0x02, 0x01, 0x6D, 0xE5};

bool same_bits(const fw::PacketData& a, const fw::PacketData& b) {
  return std::memcmp(a.q_wxyz, b.q_wxyz, sizeof a.q_wxyz) == 0 &&
         std::memcmp(a.raw, b.raw, sizeof a.raw) == 0;
}

}  // namespace

TEST(Crc16, CheckValue) {
  const char* s = "123456789";
  EXPECT_EQ(fw::crc16_ccitt_false(reinterpret_cast<const uint8_t*>(s), 9), 0x29B1);
  EXPECT_EQ(fw::crc16_ccitt_false(nullptr, 0), 0xFFFF);
}

TEST(PaperPacket, GoldenBytes) {
  std::array<uint8_t, 36> out{};
  EXPECT_EQ(fw::encode_paper(golden_data(), out.data()), 36u);
  EXPECT_EQ(out, kGoldenPaper);
  fw::PacketData back{};
  ASSERT_TRUE(fw::decode_paper(kGoldenPaper.data(), &back));
  EXPECT_TRUE(same_bits(back, golden_data()));
  EXPECT_EQ(back.seq, 0);
  EXPECT_EQ(back.device_time_us, 0u);
}

TEST(PaperPacket, BadTerminatorRejected) {
  for (int pos : {34, 35}) {
    auto bytes = kGoldenPaper;
    bytes[static_cast<size_t>(pos)] ^= 0x01;
    fw::PacketData back{};
    EXPECT_FALSE(fw::decode_paper(bytes.data(), &back));
  }
}

TEST(ExtendedPacket, GoldenBytes) {
  std::array<uint8_t, 45> out{};
  EXPECT_EQ(fw::encode_extended(golden_data(), out.data()), 45u);
  EXPECT_EQ(out, kGoldenExtended);
  fw::PacketData back{};
  ASSERT_TRUE(fw::decode_extended(kGoldenExtended.data(), &back));
  EXPECT_TRUE(same_bits(back, golden_data()));
  EXPECT_EQ(back.seq, 0x0102);
  EXPECT_EQ(back.device_time_us, 0x12345678u);
}

TEST(ExtendedPacket, EverySingleBitFlipRejected) {
  for (size_t byte = 0; byte < 45; ++byte) {
    for (int bit = 0; bit < 8; ++bit) {
      auto bytes = kGoldenExtended;
      bytes[byte] = static_cast<uint8_t>(bytes[byte] ^ (1u << bit));
      fw::PacketData back{};
      EXPECT_FALSE(fw::decode_extended(bytes.data(), &back)) << "byte " << byte << " bit " << bit;
    }
  }
}

TEST(ExtendedPacket, WrongVersionRejectedEvenWithValidCrc) {
  auto bytes = kGoldenExtended;
  bytes[2] = 0x02;
  const uint16_t crc = fw::crc16_ccitt_false(bytes.data() + 2, 41);
  bytes[43] = static_cast<uint8_t>(crc & 0xFF);
  bytes[44] = static_cast<uint8_t>(crc >> 8);
  fw::PacketData back{};
  EXPECT_FALSE(fw::decode_extended(bytes.data(), &back));
}

TEST(Packets, RandomRoundTripsAreBitExact) {
  std::mt19937 rng(7);
  for (int i = 0; i < 2000; ++i) {
    fw::PacketData d{};
    for (auto& q : d.q_wxyz) {
      const uint32_t bits = rng();  // any bit pattern, NaN included: the codec is transparent
      std::memcpy(&q, &bits, sizeof q);
    }
    for (auto& r : d.raw) r = static_cast<int16_t>(rng() & 0xFFFF);
    d.seq = static_cast<uint16_t>(rng() & 0xFFFF);
    d.device_time_us = static_cast<uint32_t>(rng());
    uint8_t p[36];
    uint8_t e[45];
    fw::encode_paper(d, p);
    fw::encode_extended(d, e);
    fw::PacketData bp{};
    fw::PacketData be{};
    ASSERT_TRUE(fw::decode_paper(p, &bp));
    ASSERT_TRUE(fw::decode_extended(e, &be));
    EXPECT_TRUE(same_bits(bp, d));
    EXPECT_TRUE(same_bits(be, d));
    EXPECT_EQ(be.seq, d.seq);
    EXPECT_EQ(be.device_time_us, d.device_time_us);
  }
}
