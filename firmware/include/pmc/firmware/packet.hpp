#pragma once
// Wire codecs for the device's packet formats (docs/packets.md has them byte by byte).
// Firmware code: C++17, no heap, no exceptions, no RTTI; every multi-byte field little-endian
// regardless of the host, written and read byte by byte so the codec is alignment-free.
#include <cstddef>
#include <cstdint>

namespace pmc::firmware {

// What the estimate formats carry. q is the absolute q_scanner_from_device, w first, exactly as
// the filter computed it (sign untouched). raw: accelerometer xyz, gyro xyz, magnetometer xyz
// counts (paper and extended only; zero after decoding a pose packet). seq and device_time_us
// exist in the extended and pose formats (zero after decoding a paper packet). t_mm, rate_rad_s
// and pose_flags exist only in the pose format (zero after decoding the others).
struct PacketData {
  float q_wxyz[4];
  int16_t raw[9];
  uint16_t seq;
  uint32_t device_time_us;
  float t_mm[3] = {0.0f, 0.0f, 0.0f};  // scanner frame, x_S = R·x_ref + t about the isocentre
  float rate_rad_s[3] = {0.0f, 0.0f, 0.0f};  // angular rate, scanner frame
  uint8_t pose_flags = 0;                    // kPoseFlag*
};

// The clock packet's content: the device clock now and the device time of scan time 0.
struct ClockData {
  uint16_t seq = 0;                   // the device's one sequence counter (shared with poses)
  uint32_t device_time_us = 0;        // device clock when the packet's first byte goes out
  uint32_t scan0_device_time_us = 0;  // device time of scan time 0 (kClockFlagScan0Valid)
  uint8_t flags = 0;                  // kClockFlag*
};

// Full-scale ranges of the raw counts: value = counts / 32768 * full_scale.
inline constexpr float kAccelFullScale_g = 4.0f;     // IMU set to +-4 g (gravity + motion, margin)
inline constexpr float kGyroFullScale_dps = 500.0f;  // +-500 dps (head motion peaks ~20 dps)
inline constexpr float kMagFullScale_T = 4.0f;       // Hall sensor, +-4 T (3 T bore + gradients)

// --- The paper's 36-byte packet: q (4 x float32), raw (9 x int16), 0x0A 0x0D. ---
inline constexpr std::size_t kPaperPacketBytes = 36;
namespace paper_offset {
inline constexpr std::size_t kQuat = 0;         // 4 x float32: w, x, y, z
inline constexpr std::size_t kRaw = 16;         // 9 x int16: ax ay az gx gy gz mx my mz
inline constexpr std::size_t kTerminator = 34;  // 0x0A (line feed), 0x0D (carriage return)
}  // namespace paper_offset
inline constexpr uint8_t kPaperTerminator[2] = {0x0A, 0x0D};

// --- The extended 45-byte packet: detects corruption (CRC) and loss (sequence). ---
inline constexpr std::size_t kExtendedPacketBytes = 45;
namespace extended_offset {
inline constexpr std::size_t kSync = 0;     // 0xA5 0x5A
inline constexpr std::size_t kVersion = 2;  // uint8, kExtendedVersion
inline constexpr std::size_t kSeq = 3;      // uint16, wraps
inline constexpr std::size_t kTime = 5;     // uint32 device time, us, wraps after ~71.6 min
inline constexpr std::size_t kQuat = 9;     // 4 x float32: w, x, y, z
inline constexpr std::size_t kRaw = 25;     // 9 x int16
inline constexpr std::size_t kCrc = 43;     // uint16 CRC-16/CCITT-FALSE over bytes [2, 43)
}  // namespace extended_offset
inline constexpr uint8_t kExtendedSync[2] = {0xA5, 0x5A};
inline constexpr uint8_t kExtendedVersion = 0x01;
inline constexpr std::size_t kExtendedCrcBegin = extended_offset::kVersion;
inline constexpr std::size_t kExtendedCrcBytes = extended_offset::kCrc - kExtendedCrcBegin;  // 41

// --- The pose 52-byte packet: q, translation and angular rate, with the extended framing. ---
inline constexpr std::size_t kPosePacketBytes = 52;
namespace pose_offset {
inline constexpr std::size_t kSync = 0;          // 0xA5 0x5A
inline constexpr std::size_t kVersion = 2;       // uint8, kPoseVersion
inline constexpr std::size_t kSeq = 3;           // uint16, wraps
inline constexpr std::size_t kTime = 5;          // uint32 device time, us since power-up
inline constexpr std::size_t kQuat = 9;          // 4 x float32: w, x, y, z
inline constexpr std::size_t kTranslation = 25;  // 3 x float32, mm, scanner frame
inline constexpr std::size_t kRate = 37;         // 3 x float32, rad/s, scanner frame
inline constexpr std::size_t kFlags = 49;        // uint8, kPoseFlag*
inline constexpr std::size_t kCrc = 50;          // uint16 CRC-16/CCITT-FALSE over bytes [2, 50)
}  // namespace pose_offset
inline constexpr uint8_t kPoseVersion = 0x02;
inline constexpr uint8_t kPoseFlagTranslationValid = 0x01;  // rotation-only devices leave it clear
inline constexpr std::size_t kPoseCrcBegin = pose_offset::kVersion;
inline constexpr std::size_t kPoseCrcBytes = pose_offset::kCrc - kPoseCrcBegin;  // 48

// --- The clock 16-byte packet: the device clock and its scan-time epoch, at 1 Hz. ---
inline constexpr std::size_t kClockPacketBytes = 16;
namespace clock_offset {
inline constexpr std::size_t kSync = 0;       // 0xA5 0x5A
inline constexpr std::size_t kVersion = 2;    // uint8, kClockVersion
inline constexpr std::size_t kSeq = 3;        // uint16, the same counter as the pose packets
inline constexpr std::size_t kTime = 5;       // uint32 device time now, us since power-up
inline constexpr std::size_t kScan0Time = 9;  // uint32 device time of scan time 0, us
inline constexpr std::size_t kFlags = 13;     // uint8, kClockFlag*
inline constexpr std::size_t kCrc = 14;       // uint16 CRC-16/CCITT-FALSE over bytes [2, 14)
}  // namespace clock_offset
inline constexpr uint8_t kClockVersion = 0x03;
inline constexpr uint8_t kClockFlagScan0Valid = 0x01;  // the device knows its scan time 0
inline constexpr std::size_t kClockCrcBegin = clock_offset::kVersion;
inline constexpr std::size_t kClockCrcBytes = clock_offset::kCrc - kClockCrcBegin;  // 12

// The largest packet of any format: a buffer of this size holds any packet.
inline constexpr std::size_t kMaxPacketBytes = kPosePacketBytes;

// CRC-16/CCITT-FALSE: poly 0x1021, init 0xFFFF, no reflection, no final xor ("123456789" ->
// 0x29B1).
uint16_t crc16_ccitt_false(const uint8_t* data, std::size_t size);

// Encoders write exactly k*PacketBytes bytes to out and return that count.
std::size_t encode_paper(const PacketData& data, uint8_t out[kPaperPacketBytes]);
std::size_t encode_extended(const PacketData& data, uint8_t out[kExtendedPacketBytes]);
// Pose: seq, device_time_us, q, t_mm, rate_rad_s and pose_flags of data (raw is not sent).
std::size_t encode_pose(const PacketData& data, uint8_t out[kPosePacketBytes]);
// The same from its fields, for any pose source (IMU, optical, navigator).
std::size_t encode_pose(uint16_t seq, uint32_t device_time_us, const float q_wxyz[4],
                        const float t_mm[3], const float rate_rad_s[3], uint8_t flags,
                        uint8_t out[kPosePacketBytes]);
std::size_t encode_clock(const ClockData& data, uint8_t out[kClockPacketBytes]);

// Decoders check framing only (paper: terminator; the others: sync, version, CRC) and return false
// without touching *data when it fails. Plausibility (finite values, unit norm, sequence gaps) is
// the receiver's business. `in` must hold at least k*PacketBytes bytes.
bool decode_paper(const uint8_t* in, PacketData* data);
bool decode_extended(const uint8_t* in, PacketData* data);
bool decode_pose(const uint8_t* in, PacketData* data);
bool decode_clock(const uint8_t* in, ClockData* data);

}  // namespace pmc::firmware
