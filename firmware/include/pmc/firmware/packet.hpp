#pragma once
// Wire codecs for the device's two packet formats (docs/packets.md has them byte by byte).
// Firmware code: C++17, no heap, no exceptions, no RTTI; every multi-byte field little-endian
// regardless of the host, written and read byte by byte so the codec is alignment-free.
#include <cstddef>
#include <cstdint>

namespace pmc::firmware {

// What both formats carry. q is the absolute q_scanner_from_device, w first, exactly as the
// filter computed it (sign untouched). raw: accelerometer xyz, gyro xyz, magnetometer xyz counts.
// seq and device_time_us exist only in the extended format (zero after decoding a paper packet).
struct PacketData {
  float q_wxyz[4];
  int16_t raw[9];
  uint16_t seq;
  uint32_t device_time_us;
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

// The largest packet of either format: a buffer of this size holds any packet.
inline constexpr std::size_t kMaxPacketBytes = kExtendedPacketBytes;

// CRC-16/CCITT-FALSE: poly 0x1021, init 0xFFFF, no reflection, no final xor ("123456789" ->
// 0x29B1).
uint16_t crc16_ccitt_false(const uint8_t* data, std::size_t size);

// Encoders write exactly k*PacketBytes bytes to out and return that count.
std::size_t encode_paper(const PacketData& data, uint8_t out[kPaperPacketBytes]);
std::size_t encode_extended(const PacketData& data, uint8_t out[kExtendedPacketBytes]);

// Decoders check framing only (paper: terminator; extended: sync, version, CRC) and return false
// without touching *data when it fails. Plausibility (finite values, unit norm, sequence gaps) is
// the receiver's business. `in` must hold at least k*PacketBytes bytes.
bool decode_paper(const uint8_t* in, PacketData* data);
bool decode_extended(const uint8_t* in, PacketData* data);

}  // namespace pmc::firmware
