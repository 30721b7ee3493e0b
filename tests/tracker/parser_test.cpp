// Streaming parser under abuse: chunking, garbage, truncation, missing terminators, bit flips,
// mixed formats, sequence errors. Counters are predicted exactly from how the stream was built.
#include <gtest/gtest.h>

#include <random>
#include <set>
#include <string>

#include "pmc/core/error.hpp"
#include "pmc/tracker/parser.hpp"
#include "stream_maker.hpp"

using namespace pmc::tracker;
using namespace pmc::tracker::test_support;
namespace fw = pmc::firmware;

namespace {

std::vector<ParsedPacket> feed_chunked(StreamParser& p, const std::vector<uint8_t>& s,
                                       std::mt19937& rng) {
  std::vector<ParsedPacket> out;
  std::size_t i = 0;
  while (i < s.size()) {
    const std::size_t n = std::min<std::size_t>(s.size() - i, 1 + rng() % 100);
    p.feed(s.data() + i, n, static_cast<double>(i), &out);
    i += n;
  }
  return out;
}

void append(std::vector<uint8_t>* s, const std::vector<uint8_t>& b) {
  s->insert(s->end(), b.begin(), b.end());
}

void expect_balanced(const StreamParser& p) {
  const auto& c = p.counters();
  EXPECT_EQ(c.bytes, 36 * c.good_paper + 45 * c.good_extended + c.resync_bytes + p.pending());
  EXPECT_EQ(c.good, c.good_paper + c.good_extended);
  EXPECT_EQ(c.rejected, c.rejected_crc + c.rejected_implausible + c.rejected_sequence);
}

}  // namespace

TEST(Parser, FormatNames) {
  EXPECT_EQ(parse_packet_format("auto"), PacketFormat::kAuto);
  EXPECT_EQ(parse_packet_format("paper"), PacketFormat::kPaper);
  EXPECT_EQ(parse_packet_format("extended"), PacketFormat::kExtended);
  try {
    parse_packet_format("json");
    FAIL();
  } catch (const pmc::Error& e) {
    EXPECT_NE(std::string(e.what()).find("'json'"), std::string::npos);
  }
}

class CleanStream : public ::testing::TestWithParam<std::tuple<PacketFormat, int>> {};

// mode 0: all paper, 1: all extended, 2: mixed (auto only)
TEST_P(CleanStream, EveryPacketAcceptedBitExactInAnyChunking) {
  const auto [format, mode] = GetParam();
  std::mt19937 rng(11);
  std::vector<fw::PacketData> sent;
  std::vector<uint8_t> s;
  int n_ext = 0;
  for (uint16_t i = 0; i < 500; ++i) {
    const bool ext = mode == 1 || (mode == 2 && rng() % 2);
    auto m = make_packet(rng, ext, static_cast<uint16_t>(n_ext));  // seq counts extended only
    n_ext += ext;
    sent.push_back(m.data);
    append(&s, m.bytes);
  }
  StreamParser p(format);
  const auto out = feed_chunked(p, s, rng);
  ASSERT_EQ(out.size(), sent.size());
  for (std::size_t i = 0; i < out.size(); ++i) EXPECT_TRUE(same_q(out[i].data, sent[i])) << i;
  EXPECT_EQ(p.counters().good_extended, static_cast<uint64_t>(n_ext));
  EXPECT_EQ(p.counters().rejected, 0u);
  EXPECT_EQ(p.counters().resync_bytes, 0u);
  EXPECT_EQ(p.counters().lost, 0u);
  EXPECT_EQ(p.pending(), 0u);
  expect_balanced(p);
}

INSTANTIATE_TEST_SUITE_P(Formats, CleanStream,
                         ::testing::Values(std::make_tuple(PacketFormat::kAuto, 0),
                                           std::make_tuple(PacketFormat::kAuto, 1),
                                           std::make_tuple(PacketFormat::kAuto, 2),
                                           std::make_tuple(PacketFormat::kPaper, 0),
                                           std::make_tuple(PacketFormat::kExtended, 1)));

TEST(Parser, GarbageBetweenPacketsCountedExactly) {
  std::mt19937 rng(3);
  std::vector<uint8_t> s;
  uint64_t garbage = 0;
  for (uint16_t i = 0; i < 300; ++i) {
    const auto g = clean_garbage(rng, rng() % 120);
    garbage += g.size();
    append(&s, g);
    append(&s, make_packet(rng, i % 3 == 0, i).bytes);
  }
  StreamParser p(PacketFormat::kAuto);
  const auto out = feed_chunked(p, s, rng);
  EXPECT_EQ(out.size(), 300u);
  EXPECT_EQ(p.counters().resync_bytes, garbage);
  EXPECT_EQ(p.counters().rejected, 0u);
  expect_balanced(p);
}

// A packet right after garbage or a fragment is emitted on its own last byte: resync costs
// at most the garbage itself plus one packet length, within the two-packet bound.
TEST(Parser, ResyncsOnTheLastByteOfTheFirstWholePacket) {
  std::mt19937 rng(5);
  for (int trial = 0; trial < 200; ++trial) {
    const bool ext = trial % 2;
    const auto frag = make_packet(rng, ext, 1).bytes;
    const std::size_t cut = 1 + rng() % (frag.size() - 1);
    std::vector<uint8_t> s(frag.begin(), frag.begin() + static_cast<long>(cut));
    append(&s, clean_garbage(rng, rng() % 50));
    const std::size_t start = s.size();
    const auto good = make_packet(rng, ext, 2);
    append(&s, good.bytes);
    StreamParser p(trial % 4 < 2 ? PacketFormat::kAuto
                                 : (ext ? PacketFormat::kExtended : PacketFormat::kPaper));
    std::vector<ParsedPacket> out;
    for (std::size_t i = 0; i < s.size(); ++i) {
      p.feed(&s[i], 1, static_cast<double>(i), &out);
      if (i + 1 < s.size()) {
        ASSERT_TRUE(out.empty()) << "trial " << trial << " byte " << i;
      }
    }
    ASSERT_EQ(out.size(), 1u) << "trial " << trial;
    EXPECT_TRUE(same_q(out[0].data, good.data));
    EXPECT_EQ(p.counters().resync_bytes, start);
    EXPECT_EQ(p.counters().rejected_crc, (ext && cut >= 3) ? 1u : 0u) << "cut " << cut;
    expect_balanced(p);
  }
}

TEST(Parser, MissingTerminatorLosesOnlyThatPacket) {
  std::mt19937 rng(8);
  std::vector<uint8_t> s;
  for (uint16_t i = 0; i < 100; ++i) {
    auto b = make_packet(rng, false, i).bytes;
    if (i % 10 == 5) b.resize(34);  // terminator missing
    append(&s, b);
  }
  StreamParser p(PacketFormat::kPaper);
  const auto out = feed_chunked(p, s, rng);
  EXPECT_EQ(out.size(), 90u);
  EXPECT_EQ(p.counters().resync_bytes, 10u * 34u);
  expect_balanced(p);
}

TEST(Parser, NoBitFlippedExtendedPacketIsAccepted) {
  std::mt19937 rng(13);
  std::vector<uint8_t> s;
  std::vector<bool> flipped;
  uint64_t expect_crc_rejects = 0;
  for (uint16_t i = 0; i < 1000; ++i) {
    auto b = make_packet(rng, true, i).bytes;
    const bool flip = i % 4 == 1;
    if (flip) {
      for (;;) {
        const std::size_t byte = rng() % 45;
        const auto v = static_cast<uint8_t>(b[byte] ^ (1u << (rng() % 8)));
        if (byte >= 3 && framing_byte(v)) continue;  // keep the prediction exact
        b[byte] = v;
        expect_crc_rejects += byte >= 3;
        break;
      }
    }
    flipped.push_back(flip);
    append(&s, b);
  }
  StreamParser p(PacketFormat::kExtended);
  const auto out = feed_chunked(p, s, rng);
  EXPECT_EQ(out.size(), 750u);
  for (const auto& o : out) EXPECT_FALSE(flipped[o.data.seq]) << o.data.seq;
  EXPECT_EQ(p.counters().lost, 250u);
  EXPECT_EQ(p.counters().rejected_crc, expect_crc_rejects);
  EXPECT_EQ(p.counters().resync_bytes, 250u * 45u);
  expect_balanced(p);
}

TEST(Parser, ImplausibleQuaternionsRejected) {
  std::mt19937 rng(17);
  fw::PacketData d = random_packet_data(rng, 0);
  uint8_t b[45];
  StreamParser p(PacketFormat::kAuto);
  std::vector<ParsedPacket> out;
  for (float scale : {1.01f, 0.5f, 0.0f}) {
    fw::PacketData bad = d;
    for (auto& c : bad.q_wxyz) c *= scale;
    fw::encode_paper(bad, b);
    p.feed(b, 36, 0.0, &out);
  }
  fw::PacketData nan = d;
  nan.q_wxyz[2] = std::numeric_limits<float>::quiet_NaN();
  fw::encode_extended(nan, b);
  p.feed(b, 45, 0.0, &out);
  nan.q_wxyz[2] = std::numeric_limits<float>::infinity();
  nan.seq = 1;
  fw::encode_extended(nan, b);
  p.feed(b, 45, 0.0, &out);
  EXPECT_TRUE(out.empty());
  EXPECT_EQ(p.counters().rejected_implausible, 5u);
  // A norm error just inside the 1e-3 tolerance is accepted.
  fw::PacketData near = d;
  for (auto& c : near.q_wxyz) c *= 1.0009f;
  near.seq = 2;
  fw::encode_extended(near, b);
  p.feed(b, 45, 0.0, &out);
  EXPECT_EQ(out.size(), 1u);
  expect_balanced(p);
}

TEST(Parser, SequenceGapsDuplicatesAndRestarts) {
  std::mt19937 rng(19);
  StreamParser p(PacketFormat::kExtended);
  std::vector<ParsedPacket> out;
  // 10, 11, 14 (2 lost), 14 (duplicate), 3 (backwards: rejected, then followed), 4, 65535 -> 0 wrap
  for (uint16_t seq : {10, 11, 14, 14, 3, 4, 5}) {
    const auto b = make_packet(rng, true, seq).bytes;
    p.feed(b.data(), b.size(), 0.0, &out);
  }
  EXPECT_EQ(out.size(), 5u);
  EXPECT_EQ(p.counters().lost, 2u);
  EXPECT_EQ(p.counters().rejected_sequence, 2u);
  StreamParser w(PacketFormat::kExtended);
  out.clear();
  for (uint16_t seq : {65534, 65535, 0, 2}) {
    fw::PacketData d = random_packet_data(rng, seq);
    uint8_t b[45];
    fw::encode_extended(d, b);
    w.feed(b, 45, 0.0, &out);
  }
  EXPECT_EQ(out.size(), 4u);
  EXPECT_EQ(w.counters().lost, 1u);
}

TEST(Parser, StreamCutMidPacketStaysPendingUntilDiscarded) {
  std::mt19937 rng(23);
  const auto b = make_packet(rng, true, 0).bytes;
  StreamParser p;
  std::vector<ParsedPacket> out;
  p.feed(b.data(), 30, 0.0, &out);
  EXPECT_TRUE(out.empty());
  EXPECT_EQ(p.pending(), 30u);
  p.discard_pending();
  EXPECT_EQ(p.counters().resync_bytes, 30u);
  p.feed(b.data(), b.size(), 1.0, &out);
  ASSERT_EQ(out.size(), 1u);
  EXPECT_EQ(out[0].host_time_s, 1.0);
  EXPECT_EQ(out[0].format, PacketFormat::kExtended);
  expect_balanced(p);
}

// Fully random garbage and random corruption of a mixed stream: nothing crashes, every byte is
// accounted for, and every accepted extended packet is one that was sent, bit for bit.
TEST(Parser, RandomAbuseNeverAcceptsACorruptExtendedPacket) {
  std::mt19937 rng(29);
  for (int round = 0; round < 20; ++round) {
    std::vector<uint8_t> s;
    std::set<std::vector<uint8_t>> sent_ext;
    for (uint16_t i = 0; i < 200; ++i) {
      if (rng() % 3 == 0) {
        const std::size_t n = rng() % 200;
        for (std::size_t k = 0; k < n; ++k) s.push_back(static_cast<uint8_t>(rng()));
      }
      const bool ext = rng() % 2;
      fw::PacketData d = random_packet_data(rng, static_cast<uint16_t>(round * 200 + i));
      uint8_t b[45];
      const std::size_t len = ext ? fw::encode_extended(d, b) : fw::encode_paper(d, b);
      if (ext) sent_ext.insert(std::vector<uint8_t>(b + 9, b + 43));
      std::vector<uint8_t> bytes(b, b + len);
      if (rng() % 4 == 0) bytes[rng() % len] ^= static_cast<uint8_t>(1u << (rng() % 8));
      if (rng() % 8 == 0) bytes.resize(rng() % len);
      append(&s, bytes);
    }
    StreamParser p(round % 3 == 0 ? PacketFormat::kExtended : PacketFormat::kAuto);
    const auto out = feed_chunked(p, s, rng);
    for (const auto& o : out) {
      if (o.format != PacketFormat::kExtended) continue;
      uint8_t b[45];
      fw::encode_extended(o.data, b);
      EXPECT_EQ(sent_ext.count(std::vector<uint8_t>(b + 9, b + 43)), 1u);
    }
    EXPECT_GT(p.counters().good, 0u);
    expect_balanced(p);
  }
}
