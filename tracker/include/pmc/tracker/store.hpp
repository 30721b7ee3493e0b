#pragma once
// Newest-estimate store. Times are passed in (seconds on the caller's clock: steady clock in the
// server, the simulated clock in the virtual loop), so the same code runs in both.
// Not synchronised: the server touches it from its single I/O thread only.
#include <cstddef>
#include <cstdint>

#include "pmc/tracker/parser.hpp"

namespace pmc::tracker {

enum class EstimateStatus : uint8_t { kNoData = 0, kOk = 1, kStale = 2 };
const char* estimate_status_name(EstimateStatus status);  // "NO_DATA", "OK", "STALE"

inline constexpr double kDefaultStaleTimeout_s = 0.050;
// The device link the clock estimate assumes: 460800 baud, 8N1 (10 bits per byte).
inline constexpr double kLinkBaud = 460800.0;
inline constexpr double kLinkBitsPerByte = 10.0;

struct Estimate {
  firmware::PacketData data{};  // q bit-identical to the newest accepted packet
  PacketFormat format = PacketFormat::kAuto;
  double receive_time_s = 0.0;   // host receipt, caller's clock
  bool has_device_time = false;  // extended and pose packets carry device_time_us and seq
  uint64_t packet_count = 0;     // accepted estimates so far, this one included (no clock packets)
  // Pose packets carry translation, rate and flags (data.t_mm, rate_rad_s, pose_flags).
  bool has_pose() const { return format == PacketFormat::kPose; }
};

// The newest clock information: what the newest clock packet said, and the receiver's estimate of
// scan time 0 on its own clock from the clock packets (docs/packets.md, "The receiver's clock
// estimate").
struct ClockInfo {
  uint64_t clock_packets = 0;         // accepted clock packets so far
  firmware::ClockData newest{};       // the newest clock packet
  bool scan0_valid = false;           // the newest clock packet carried a device time of scan 0
  uint32_t scan0_device_time_us = 0;  // device time of scan time 0
  // The device clock's rate against the receiver's (device s per receiver s), fitted from the
  // first clock packet of this device run to the newest once they are ≥ 0.5 s of device time
  // apart; 1 before.
  double device_rate = 1.0;
  // receipt − wire time − (device time − scan0 device time) / device_rate of the newest clock
  // packet; valid once a clock packet with a valid scan time 0 has arrived.
  bool host_scan0_valid = false;
  double host_scan0_s = 0.0;  // caller's clock
};

// Scan time 0 on the receiver's clock: receipt_s − bytes·10/460800 − (device_time_us −
// scan0_device_time_us)·1e-6 / device_rate. The device-time difference is taken modulo 2³² as a
// signed 32-bit value, so it holds within ±35.7 min of scan time 0 across one wrap of the device
// clock.
double host_scan0_estimate_s(double receipt_s, uint32_t device_time_us,
                             uint32_t scan0_device_time_us, std::size_t wire_bytes,
                             double device_rate = 1.0);

struct Snapshot {
  EstimateStatus status = EstimateStatus::kNoData;
  Estimate estimate;   // meaningless when status == kNoData
  double age_s = 0.0;  // now - receive_time_s (0 with kNoData)
  ClockInfo clock;     // with every status
};

class EstimateStore {
 public:
  // Throws pmc::Error (bad input) unless stale_timeout_s > 0 and finite.
  explicit EstimateStore(double stale_timeout_s = kDefaultStaleTimeout_s);

  // An estimate replaces the newest one; a clock packet only updates the clock information (the
  // newest estimate, its age and status are untouched).
  void update(const ParsedPacket& packet);
  // OK while now - receive_time <= stale timeout, STALE after, NO_DATA before the first packet.
  Snapshot snapshot(double now_s) const;

  double stale_timeout_s() const { return stale_timeout_s_; }
  uint64_t packet_count() const { return newest_.packet_count; }
  const ClockInfo& clock() const { return clock_; }

 private:
  void clock_packet(const ParsedPacket& packet, std::size_t wire_bytes);

  double stale_timeout_s_;
  Estimate newest_;
  ClockInfo clock_;
  // The first clock packet of this device run: its send time on our clock and its device time.
  bool have_first_clock_ = false;
  double first_clock_sent_s_ = 0;
  uint32_t first_clock_device_us_ = 0;
};

}  // namespace pmc::tracker
