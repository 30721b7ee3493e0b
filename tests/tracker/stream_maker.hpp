#pragma once
// Test helper: builds packet byte streams whose payloads contain no accidental framing bytes
// (0x0A, 0x0D, 0xA5 appear only where the format puts them), so counter predictions are exact.
// Extended sequence bytes are not checked: keep seq < 3000 so that they never form 0A 0D or A5 5A.
#include <cmath>
#include <cstring>
#include <random>
#include <vector>

#include "pmc/firmware/packet.hpp"

namespace pmc::tracker::test_support {

inline bool framing_byte(uint8_t b) { return b == 0x0A || b == 0x0D || b == 0xA5; }

inline firmware::PacketData random_packet_data(std::mt19937& rng, uint16_t seq) {
  std::normal_distribution<float> n(0.0f, 1.0f);
  firmware::PacketData d{};
  float norm = 0.0f;
  for (auto& c : d.q_wxyz) {
    c = n(rng);
    norm += c * c;
  }
  norm = std::sqrt(norm);
  for (auto& c : d.q_wxyz) c /= norm;
  for (auto& r : d.raw) r = static_cast<int16_t>(rng() & 0xFFFF);
  d.seq = seq;
  d.device_time_us = static_cast<uint32_t>(rng());
  return d;
}

inline bool clean(const uint8_t* p, std::size_t n, std::size_t begin, std::size_t end) {
  for (std::size_t i = begin; i < end && i < n; ++i) {
    if (framing_byte(p[i])) return false;
  }
  return true;
}

// A packet (paper or extended) whose only framing bytes are the format's own.
struct MadePacket {
  firmware::PacketData data;
  std::vector<uint8_t> bytes;
};

inline MadePacket make_packet(std::mt19937& rng, bool extended, uint16_t seq) {
  for (;;) {
    MadePacket m{random_packet_data(rng, seq), {}};
    uint8_t buf[firmware::kMaxPacketBytes];
    if (extended) {
      firmware::encode_extended(m.data, buf);
      if (!clean(buf, 45, 5, 45)) continue;
      m.bytes.assign(buf, buf + 45);
    } else {
      firmware::encode_paper(m.data, buf);
      if (!clean(buf, 36, 0, 34)) continue;
      m.bytes.assign(buf, buf + 36);
    }
    return m;
  }
}

// A pose packet (random q, translation, rate and flags) whose only framing bytes are its own.
inline MadePacket make_pose_packet(std::mt19937& rng, uint16_t seq) {
  std::normal_distribution<float> n(0.0f, 10.0f);
  for (;;) {
    MadePacket m{random_packet_data(rng, seq), {}};
    for (auto& r : m.data.raw) r = 0;  // not carried by the pose format
    for (int i = 0; i < 3; ++i) {
      m.data.t_mm[i] = n(rng);
      m.data.rate_rad_s[i] = n(rng) * 0.01f;
    }
    m.data.pose_flags = static_cast<uint8_t>(rng() & 1u);
    uint8_t buf[firmware::kPosePacketBytes];
    firmware::encode_pose(m.data, buf);
    if (!clean(buf, sizeof buf, 5, sizeof buf)) continue;
    m.bytes.assign(buf, buf + sizeof buf);
    return m;
  }
}

struct MadeClock {
  firmware::ClockData data;
  std::vector<uint8_t> bytes;
};

// A clock packet whose only framing bytes are its own.
inline MadeClock make_clock_packet(std::mt19937& rng, uint16_t seq) {
  for (;;) {
    MadeClock m{firmware::ClockData{seq, static_cast<uint32_t>(rng()), static_cast<uint32_t>(rng()),
                                    static_cast<uint8_t>(rng() & 1u)},
                {}};
    uint8_t buf[firmware::kClockPacketBytes];
    firmware::encode_clock(m.data, buf);
    if (!clean(buf, sizeof buf, 5, sizeof buf)) continue;
    m.bytes.assign(buf, buf + sizeof buf);
    return m;
  }
}

inline bool same_pose(const firmware::PacketData& a, const firmware::PacketData& b) {
  return std::memcmp(a.q_wxyz, b.q_wxyz, sizeof a.q_wxyz) == 0 &&
         std::memcmp(a.t_mm, b.t_mm, sizeof a.t_mm) == 0 &&
         std::memcmp(a.rate_rad_s, b.rate_rad_s, sizeof a.rate_rad_s) == 0 &&
         a.pose_flags == b.pose_flags && a.seq == b.seq && a.device_time_us == b.device_time_us;
}

inline std::vector<uint8_t> clean_garbage(std::mt19937& rng, std::size_t n) {
  std::vector<uint8_t> g;
  while (g.size() < n) {
    const auto b = static_cast<uint8_t>(rng() & 0xFF);
    if (!framing_byte(b)) g.push_back(b);
  }
  return g;
}

inline bool same_q(const firmware::PacketData& a, const firmware::PacketData& b) {
  return std::memcmp(a.q_wxyz, b.q_wxyz, sizeof a.q_wxyz) == 0 &&
         std::memcmp(a.raw, b.raw, sizeof a.raw) == 0;
}

}  // namespace pmc::tracker::test_support
