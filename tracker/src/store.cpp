#include "pmc/tracker/store.hpp"

#include <cmath>
#include <string>

#include "pmc/core/error.hpp"

namespace pmc::tracker {

const char* estimate_status_name(EstimateStatus status) {
  switch (status) {
    case EstimateStatus::kOk:
      return "OK";
    case EstimateStatus::kStale:
      return "STALE";
    case EstimateStatus::kNoData:
      break;
  }
  return "NO_DATA";
}

EstimateStore::EstimateStore(double stale_timeout_s) : stale_timeout_s_(stale_timeout_s) {
  if (!std::isfinite(stale_timeout_s) || stale_timeout_s <= 0.0) {
    throw bad_input("tracker: stale_timeout_s=" + std::to_string(stale_timeout_s) + " must be > 0");
  }
}

double host_scan0_estimate_s(double receipt_s, uint32_t device_time_us,
                             uint32_t scan0_device_time_us, std::size_t wire_bytes) {
  const auto since_scan0_us = static_cast<int32_t>(device_time_us - scan0_device_time_us);
  return receipt_s - static_cast<double>(since_scan0_us) * 1e-6 -
         static_cast<double>(wire_bytes) * kLinkBitsPerByte / kLinkBaud;
}

void EstimateStore::timed(double receipt_s, uint32_t device_time_us, std::size_t wire_bytes) {
  clock_.host_scan0_valid = clock_.scan0_valid;
  if (clock_.scan0_valid) {
    clock_.host_scan0_s =
        host_scan0_estimate_s(receipt_s, device_time_us, clock_.scan0_device_time_us, wire_bytes);
  }
}

void EstimateStore::update(const ParsedPacket& packet) {
  const std::size_t bytes = packet_wire_bytes(packet.format);
  if (packet.format == PacketFormat::kClock) {
    ++clock_.clock_packets;
    clock_.newest = packet.clock;
    clock_.scan0_valid = (packet.clock.flags & firmware::kClockFlagScan0Valid) != 0;
    clock_.scan0_device_time_us = clock_.scan0_valid ? packet.clock.scan0_device_time_us : 0;
    timed(packet.host_time_s, packet.clock.device_time_us, bytes);
    return;
  }
  newest_.data = packet.data;
  newest_.format = packet.format;
  newest_.receive_time_s = packet.host_time_s;
  newest_.has_device_time =
      packet.format == PacketFormat::kExtended || packet.format == PacketFormat::kPose;
  ++newest_.packet_count;
  if (newest_.has_device_time) timed(packet.host_time_s, packet.data.device_time_us, bytes);
}

Snapshot EstimateStore::snapshot(double now_s) const {
  Snapshot s;
  s.clock = clock_;
  if (newest_.packet_count == 0) return s;
  s.estimate = newest_;
  s.age_s = now_s - newest_.receive_time_s;
  s.status = s.age_s > stale_timeout_s_ ? EstimateStatus::kStale : EstimateStatus::kOk;
  return s;
}

}  // namespace pmc::tracker
