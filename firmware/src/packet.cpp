// Packet codecs. Fields are serialised byte by byte (little-endian) so the result does not
// depend on host byte order or alignment; the packed structs below only pin the layout.
#include "pmc/firmware/packet.hpp"

#include <cstring>
#include <limits>

namespace pmc::firmware {
namespace {

static_assert(std::numeric_limits<float>::is_iec559 && sizeof(float) == 4,
              "packets carry IEEE-754 binary32 floats");

#pragma pack(push, 1)
struct PaperWire {
  float q_wxyz[4];
  int16_t raw[9];
  uint8_t terminator[2];
};
struct ExtendedWire {
  uint8_t sync[2];
  uint8_t version;
  uint16_t seq;
  uint32_t device_time_us;
  float q_wxyz[4];
  int16_t raw[9];
  uint16_t crc;
};
struct PoseWire {
  uint8_t sync[2];
  uint8_t version;
  uint16_t seq;
  uint32_t device_time_us;
  float q_wxyz[4];
  float t_mm[3];
  float rate_rad_s[3];
  uint8_t flags;
  uint16_t crc;
};
struct ClockWire {
  uint8_t sync[2];
  uint8_t version;
  uint16_t seq;
  uint32_t device_time_us;
  uint32_t scan0_device_time_us;
  uint8_t flags;
  uint16_t crc;
};
#pragma pack(pop)

static_assert(sizeof(PaperWire) == kPaperPacketBytes);
static_assert(offsetof(PaperWire, q_wxyz) == paper_offset::kQuat);
static_assert(offsetof(PaperWire, raw) == paper_offset::kRaw);
static_assert(offsetof(PaperWire, terminator) == paper_offset::kTerminator);
static_assert(sizeof(ExtendedWire) == kExtendedPacketBytes);
static_assert(offsetof(ExtendedWire, sync) == extended_offset::kSync);
static_assert(offsetof(ExtendedWire, version) == extended_offset::kVersion);
static_assert(offsetof(ExtendedWire, seq) == extended_offset::kSeq);
static_assert(offsetof(ExtendedWire, device_time_us) == extended_offset::kTime);
static_assert(offsetof(ExtendedWire, q_wxyz) == extended_offset::kQuat);
static_assert(offsetof(ExtendedWire, raw) == extended_offset::kRaw);
static_assert(offsetof(ExtendedWire, crc) == extended_offset::kCrc);
static_assert(kExtendedCrcBytes == 41);
static_assert(sizeof(PoseWire) == kPosePacketBytes);
static_assert(offsetof(PoseWire, sync) == pose_offset::kSync);
static_assert(offsetof(PoseWire, version) == pose_offset::kVersion);
static_assert(offsetof(PoseWire, seq) == pose_offset::kSeq);
static_assert(offsetof(PoseWire, device_time_us) == pose_offset::kTime);
static_assert(offsetof(PoseWire, q_wxyz) == pose_offset::kQuat);
static_assert(offsetof(PoseWire, t_mm) == pose_offset::kTranslation);
static_assert(offsetof(PoseWire, rate_rad_s) == pose_offset::kRate);
static_assert(offsetof(PoseWire, flags) == pose_offset::kFlags);
static_assert(offsetof(PoseWire, crc) == pose_offset::kCrc);
static_assert(kPoseCrcBytes == 48);
static_assert(sizeof(ClockWire) == kClockPacketBytes);
static_assert(offsetof(ClockWire, sync) == clock_offset::kSync);
static_assert(offsetof(ClockWire, version) == clock_offset::kVersion);
static_assert(offsetof(ClockWire, seq) == clock_offset::kSeq);
static_assert(offsetof(ClockWire, device_time_us) == clock_offset::kTime);
static_assert(offsetof(ClockWire, scan0_device_time_us) == clock_offset::kScan0Time);
static_assert(offsetof(ClockWire, flags) == clock_offset::kFlags);
static_assert(offsetof(ClockWire, crc) == clock_offset::kCrc);
static_assert(kClockCrcBytes == 12);
static_assert(kMaxPacketBytes >= kExtendedPacketBytes && kMaxPacketBytes >= kPaperPacketBytes &&
              kMaxPacketBytes >= kClockPacketBytes);

void put_u16(uint8_t* p, uint16_t v) {
  p[0] = static_cast<uint8_t>(v & 0xFFu);
  p[1] = static_cast<uint8_t>(v >> 8);
}
void put_u32(uint8_t* p, uint32_t v) {
  for (int i = 0; i < 4; ++i) p[i] = static_cast<uint8_t>((v >> (8 * i)) & 0xFFu);
}
uint16_t get_u16(const uint8_t* p) { return static_cast<uint16_t>(p[0] | (p[1] << 8)); }
uint32_t get_u32(const uint8_t* p) {
  return static_cast<uint32_t>(p[0]) | (static_cast<uint32_t>(p[1]) << 8) |
         (static_cast<uint32_t>(p[2]) << 16) | (static_cast<uint32_t>(p[3]) << 24);
}

void put_f32s(uint8_t* p, const float* v, int n) {
  for (int i = 0; i < n; ++i) {
    uint32_t bits = 0;
    std::memcpy(&bits, &v[i], sizeof bits);
    put_u32(p + 4L * i, bits);
  }
}
void get_f32s(const uint8_t* p, float* v, int n) {
  for (int i = 0; i < n; ++i) {
    const uint32_t bits = get_u32(p + 4L * i);
    std::memcpy(&v[i], &bits, sizeof bits);
  }
}

// Sync, version and CRC of the sequenced formats (extended, pose, clock).
bool framed(const uint8_t* in, uint8_t version, std::size_t crc_begin, std::size_t crc_bytes) {
  return in[0] == kExtendedSync[0] && in[1] == kExtendedSync[1] && in[2] == version &&
         crc16_ccitt_false(in + crc_begin, crc_bytes) == get_u16(in + crc_begin + crc_bytes);
}

// Bits of q and raw go on the wire unchanged: the receiver must see the float32 values exactly.
void put_payload(const PacketData& d, uint8_t* quat, uint8_t* raw) {
  for (int i = 0; i < 4; ++i) {
    uint32_t bits = 0;
    std::memcpy(&bits, &d.q_wxyz[i], sizeof bits);
    put_u32(quat + 4L * i, bits);
  }
  for (int i = 0; i < 9; ++i) put_u16(raw + 2L * i, static_cast<uint16_t>(d.raw[i]));
}
void get_payload(const uint8_t* quat, const uint8_t* raw, PacketData* d) {
  for (int i = 0; i < 4; ++i) {
    const uint32_t bits = get_u32(quat + 4L * i);
    std::memcpy(&d->q_wxyz[i], &bits, sizeof bits);
  }
  for (int i = 0; i < 9; ++i) d->raw[i] = static_cast<int16_t>(get_u16(raw + 2L * i));
}

}  // namespace

uint16_t crc16_ccitt_false(const uint8_t* data, std::size_t size) {
  uint16_t crc = 0xFFFF;
  for (std::size_t i = 0; i < size; ++i) {
    crc = static_cast<uint16_t>(crc ^ (static_cast<uint16_t>(data[i]) << 8));
    for (int bit = 0; bit < 8; ++bit) {
      crc = (crc & 0x8000u) ? static_cast<uint16_t>((crc << 1) ^ 0x1021u)
                            : static_cast<uint16_t>(crc << 1);
    }
  }
  return crc;
}

std::size_t encode_paper(const PacketData& data, uint8_t out[kPaperPacketBytes]) {
  put_payload(data, out + paper_offset::kQuat, out + paper_offset::kRaw);
  out[paper_offset::kTerminator] = kPaperTerminator[0];
  out[paper_offset::kTerminator + 1] = kPaperTerminator[1];
  return kPaperPacketBytes;
}

bool decode_paper(const uint8_t* in, PacketData* data) {
  if (in[paper_offset::kTerminator] != kPaperTerminator[0] ||
      in[paper_offset::kTerminator + 1] != kPaperTerminator[1]) {
    return false;
  }
  get_payload(in + paper_offset::kQuat, in + paper_offset::kRaw, data);
  data->seq = 0;
  data->device_time_us = 0;
  for (int i = 0; i < 3; ++i) {
    data->t_mm[i] = 0.0f;
    data->rate_rad_s[i] = 0.0f;
  }
  data->pose_flags = 0;
  return true;
}

std::size_t encode_extended(const PacketData& data, uint8_t out[kExtendedPacketBytes]) {
  out[extended_offset::kSync] = kExtendedSync[0];
  out[extended_offset::kSync + 1] = kExtendedSync[1];
  out[extended_offset::kVersion] = kExtendedVersion;
  put_u16(out + extended_offset::kSeq, data.seq);
  put_u32(out + extended_offset::kTime, data.device_time_us);
  put_payload(data, out + extended_offset::kQuat, out + extended_offset::kRaw);
  put_u16(out + extended_offset::kCrc,
          crc16_ccitt_false(out + kExtendedCrcBegin, kExtendedCrcBytes));
  return kExtendedPacketBytes;
}

bool decode_extended(const uint8_t* in, PacketData* data) {
  if (in[extended_offset::kSync] != kExtendedSync[0] ||
      in[extended_offset::kSync + 1] != kExtendedSync[1] ||
      in[extended_offset::kVersion] != kExtendedVersion) {
    return false;
  }
  if (crc16_ccitt_false(in + kExtendedCrcBegin, kExtendedCrcBytes) !=
      get_u16(in + extended_offset::kCrc)) {
    return false;
  }
  get_payload(in + extended_offset::kQuat, in + extended_offset::kRaw, data);
  data->seq = get_u16(in + extended_offset::kSeq);
  data->device_time_us = get_u32(in + extended_offset::kTime);
  for (int i = 0; i < 3; ++i) {
    data->t_mm[i] = 0.0f;
    data->rate_rad_s[i] = 0.0f;
  }
  data->pose_flags = 0;
  return true;
}

std::size_t encode_pose(uint16_t seq, uint32_t device_time_us, const float q_wxyz[4],
                        const float t_mm[3], const float rate_rad_s[3], uint8_t flags,
                        uint8_t out[kPosePacketBytes]) {
  out[pose_offset::kSync] = kExtendedSync[0];
  out[pose_offset::kSync + 1] = kExtendedSync[1];
  out[pose_offset::kVersion] = kPoseVersion;
  put_u16(out + pose_offset::kSeq, seq);
  put_u32(out + pose_offset::kTime, device_time_us);
  put_f32s(out + pose_offset::kQuat, q_wxyz, 4);
  put_f32s(out + pose_offset::kTranslation, t_mm, 3);
  put_f32s(out + pose_offset::kRate, rate_rad_s, 3);
  out[pose_offset::kFlags] = flags;
  put_u16(out + pose_offset::kCrc, crc16_ccitt_false(out + kPoseCrcBegin, kPoseCrcBytes));
  return kPosePacketBytes;
}

std::size_t encode_pose(const PacketData& d, uint8_t out[kPosePacketBytes]) {
  return encode_pose(d.seq, d.device_time_us, d.q_wxyz, d.t_mm, d.rate_rad_s, d.pose_flags, out);
}

bool decode_pose(const uint8_t* in, PacketData* data) {
  if (!framed(in, kPoseVersion, kPoseCrcBegin, kPoseCrcBytes)) return false;
  get_f32s(in + pose_offset::kQuat, data->q_wxyz, 4);
  get_f32s(in + pose_offset::kTranslation, data->t_mm, 3);
  get_f32s(in + pose_offset::kRate, data->rate_rad_s, 3);
  for (int16_t& r : data->raw) r = 0;
  data->seq = get_u16(in + pose_offset::kSeq);
  data->device_time_us = get_u32(in + pose_offset::kTime);
  data->pose_flags = in[pose_offset::kFlags];
  return true;
}

std::size_t encode_clock(const ClockData& d, uint8_t out[kClockPacketBytes]) {
  out[clock_offset::kSync] = kExtendedSync[0];
  out[clock_offset::kSync + 1] = kExtendedSync[1];
  out[clock_offset::kVersion] = kClockVersion;
  put_u16(out + clock_offset::kSeq, d.seq);
  put_u32(out + clock_offset::kTime, d.device_time_us);
  put_u32(out + clock_offset::kScan0Time, d.scan0_device_time_us);
  out[clock_offset::kFlags] = d.flags;
  put_u16(out + clock_offset::kCrc, crc16_ccitt_false(out + kClockCrcBegin, kClockCrcBytes));
  return kClockPacketBytes;
}

bool decode_clock(const uint8_t* in, ClockData* data) {
  if (!framed(in, kClockVersion, kClockCrcBegin, kClockCrcBytes)) return false;
  data->seq = get_u16(in + clock_offset::kSeq);
  data->device_time_us = get_u32(in + clock_offset::kTime);
  data->scan0_device_time_us = get_u32(in + clock_offset::kScan0Time);
  data->flags = in[clock_offset::kFlags];
  return true;
}

}  // namespace pmc::firmware
