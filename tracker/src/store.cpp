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

void EstimateStore::update(const ParsedPacket& packet) {
  newest_.data = packet.data;
  newest_.format = packet.format;
  newest_.receive_time_s = packet.host_time_s;
  newest_.has_device_time = packet.format == PacketFormat::kExtended;
  ++newest_.packet_count;
}

Snapshot EstimateStore::snapshot(double now_s) const {
  Snapshot s;
  if (newest_.packet_count == 0) return s;
  s.estimate = newest_;
  s.age_s = now_s - newest_.receive_time_s;
  s.status = s.age_s > stale_timeout_s_ ? EstimateStatus::kStale : EstimateStatus::kOk;
  return s;
}

}  // namespace pmc::tracker
