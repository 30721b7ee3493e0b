// libFuzzer: the stream parser on arbitrary bytes in arbitrary chunks. Checks, beyond memory
// safety: every byte is accounted for, and every accepted packet is plausible and re-encodes to a
// packet that decodes (an accepted extended packet has a valid CRC).
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <vector>

#include "pmc/tracker/parser.hpp"

namespace fw = pmc::firmware;
using pmc::tracker::PacketFormat;
using pmc::tracker::ParsedPacket;
using pmc::tracker::StreamParser;

namespace {
void check(bool ok) {
  if (!ok) std::abort();
}
}  // namespace

// Valid packets of all four formats with the fuzz input XOR-ed over them: random bytes alone seldom
// form a packet, so this drives the accept, reject and sequence paths too.
std::vector<uint8_t> corrupted_stream(const uint8_t* data, std::size_t size) {
  std::vector<uint8_t> s;
  for (uint16_t i = 0; i < 12; ++i) {
    fw::PacketData d{};
    d.q_wxyz[i % 4] = (i & 1) ? -1.0f : 1.0f;
    d.seq = static_cast<uint16_t>(i < 6 ? i : i + (size > 0 ? data[0] & 3 : 0));
    d.t_mm[i % 3] = static_cast<float>(i);
    d.rate_rad_s[i % 3] = -0.5f;
    d.pose_flags = static_cast<uint8_t>(i & 1);
    uint8_t b[fw::kMaxPacketBytes];
    std::size_t n = 0;
    switch (i % 5) {
      case 0:
        n = fw::encode_paper(d, b);
        break;
      case 1:
      case 2:
        n = fw::encode_extended(d, b);
        break;
      case 3:
        n = fw::encode_pose(d, b);
        break;
      default:
        n = fw::encode_clock(fw::ClockData{d.seq, 1000u * i, 500u, 1}, b);
        break;
    }
    s.insert(s.end(), b, b + n);
  }
  for (std::size_t i = 0; i < size && i < s.size(); ++i) s[i] ^= data[i];
  return s;
}

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* raw, size_t raw_size) {
  if (raw_size < 2) return 0;
  const auto format = static_cast<PacketFormat>(raw[0] % 4);  // auto, paper, extended, pose
  const std::size_t chunk = 1 + raw[1] % 64;
  std::vector<uint8_t> bytes = (raw[0] & 0x80) ? corrupted_stream(raw + 2, raw_size - 2)
                                               : std::vector<uint8_t>(raw + 2, raw + raw_size);
  const uint8_t* data = bytes.data();
  const std::size_t size = bytes.size();
  StreamParser parser(format);
  std::vector<ParsedPacket> out;
  for (std::size_t i = 0; i < size; i += chunk)
    parser.feed(data + i, std::min(chunk, size - i), 0.0, &out);
  const auto& c = parser.counters();
  check(c.bytes == size);
  check(c.bytes == 36 * c.good_paper + 45 * c.good_extended + 52 * c.good_pose + 16 * c.good_clock +
                       c.resync_bytes + parser.pending());
  check(c.good == c.good_paper + c.good_extended + c.good_pose);
  check(c.good + c.good_clock == out.size());
  for (const auto& p : out) {
    uint8_t b[fw::kMaxPacketBytes];
    if (p.format == PacketFormat::kClock) {
      check(format != PacketFormat::kPaper);
      fw::ClockData back{};
      fw::encode_clock(p.clock, b);
      check(fw::decode_clock(b, &back) && back.seq == p.data.seq);
      continue;
    }
    double n2 = 0.0;
    for (float q : p.data.q_wxyz) {
      check(std::isfinite(q));
      n2 += static_cast<double>(q) * static_cast<double>(q);
    }
    check(std::fabs(std::sqrt(n2) - 1.0) <= 1e-3);
    fw::PacketData back{};
    if (p.format == PacketFormat::kPose) {
      check(format == PacketFormat::kAuto || format == PacketFormat::kPose);
      for (int i = 0; i < 3; ++i)
        check(std::isfinite(p.data.t_mm[i]) && std::isfinite(p.data.rate_rad_s[i]));
      fw::encode_pose(p.data, b);
      check(fw::decode_pose(b, &back));
    } else if (p.format == PacketFormat::kExtended) {
      check(format == PacketFormat::kAuto || format == PacketFormat::kExtended);
      fw::encode_extended(p.data, b);
      check(fw::decode_extended(b, &back));
    } else {
      check(format == PacketFormat::kAuto || format == PacketFormat::kPaper);
      fw::encode_paper(p.data, b);
      check(fw::decode_paper(b, &back));
    }
  }
  parser.discard_pending();
  check(parser.pending() == 0);
  return 0;
}
