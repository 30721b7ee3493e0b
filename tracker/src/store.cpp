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
                             uint32_t scan0_device_time_us, std::size_t wire_bytes,
                             double device_rate) {
  const auto since_scan0_us = static_cast<int32_t>(device_time_us - scan0_device_time_us);
  return receipt_s - static_cast<double>(wire_bytes) * kLinkBitsPerByte / kLinkBaud -
         static_cast<double>(since_scan0_us) * 1e-6 / device_rate;
}

// Only clock packets time the estimate: their device time is their send time, an estimate packet's
// is its sample's (a filter time or a tracker's latency earlier).
void EstimateStore::clock_packet(const ParsedPacket& packet, std::size_t wire_bytes) {
  const firmware::ClockData& c = packet.clock;
  const double sent_s =
      packet.host_time_s - static_cast<double>(wire_bytes) * kLinkBitsPerByte / kLinkBaud;
  const bool new_run = !have_first_clock_ || !clock_.scan0_valid ||
                       c.scan0_device_time_us != clock_.scan0_device_time_us ||
                       static_cast<int32_t>(c.device_time_us - first_clock_device_us_) < 0;
  ++clock_.clock_packets;
  clock_.newest = c;
  clock_.scan0_valid = (c.flags & firmware::kClockFlagScan0Valid) != 0;
  clock_.scan0_device_time_us = clock_.scan0_valid ? c.scan0_device_time_us : 0;
  clock_.host_scan0_valid = clock_.scan0_valid;
  if (!clock_.scan0_valid) {
    have_first_clock_ = false;
    clock_.device_rate = 1.0;
    return;
  }
  if (new_run) {
    have_first_clock_ = true;
    first_clock_sent_s_ = sent_s;
    first_clock_device_us_ = c.device_time_us;
    clock_.device_rate = 1.0;
  }
  const double span_device_s =
      static_cast<double>(static_cast<int32_t>(c.device_time_us - first_clock_device_us_)) * 1e-6;
  const double span_s = sent_s - first_clock_sent_s_;
  // A rate from a span too short, or implausible (> 1 % off: a stalled reader), is not taken.
  const double rate = span_s > 0 ? span_device_s / span_s : 1.0;
  if (span_device_s >= 0.5 && std::abs(rate - 1.0) <= 0.01) clock_.device_rate = rate;
  clock_.host_scan0_s =
      host_scan0_estimate_s(packet.host_time_s, c.device_time_us, clock_.scan0_device_time_us,
                            wire_bytes, clock_.device_rate);
}

void EstimateStore::update(const ParsedPacket& packet) {
  const std::size_t bytes = packet_wire_bytes(packet.format);
  if (packet.format == PacketFormat::kClock) {
    clock_packet(packet, bytes);
    return;
  }
  newest_.data = packet.data;
  newest_.format = packet.format;
  newest_.receive_time_s = packet.host_time_s;
  newest_.has_device_time =
      packet.format == PacketFormat::kExtended || packet.format == PacketFormat::kPose;
  ++newest_.packet_count;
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
