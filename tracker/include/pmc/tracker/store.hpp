#pragma once
// Newest-estimate store. Times are passed in (seconds on the caller's clock: steady clock in the
// server, the simulated clock in the virtual loop), so the same code runs in both.
// Not synchronised: the server touches it from its single I/O thread only.
#include <cstdint>

#include "pmc/tracker/parser.hpp"

namespace pmc::tracker {

enum class EstimateStatus : uint8_t { kNoData = 0, kOk = 1, kStale = 2 };
const char* estimate_status_name(EstimateStatus status);  // "NO_DATA", "OK", "STALE"

inline constexpr double kDefaultStaleTimeout_s = 0.050;

struct Estimate {
  firmware::PacketData data{};  // q bit-identical to the newest accepted packet
  PacketFormat format = PacketFormat::kAuto;
  double receive_time_s = 0.0;   // host receipt, caller's clock
  bool has_device_time = false;  // extended packets carry device_time_us and seq
  uint64_t packet_count = 0;     // accepted packets so far, this one included
};

struct Snapshot {
  EstimateStatus status = EstimateStatus::kNoData;
  Estimate estimate;   // meaningless when status == kNoData
  double age_s = 0.0;  // now - receive_time_s (0 with kNoData)
};

class EstimateStore {
 public:
  // Throws pmc::Error (bad input) unless stale_timeout_s > 0 and finite.
  explicit EstimateStore(double stale_timeout_s = kDefaultStaleTimeout_s);

  void update(const ParsedPacket& packet);
  // OK while now - receive_time <= stale timeout, STALE after, NO_DATA before the first packet.
  Snapshot snapshot(double now_s) const;

  double stale_timeout_s() const { return stale_timeout_s_; }
  uint64_t packet_count() const { return newest_.packet_count; }

 private:
  double stale_timeout_s_;
  Estimate newest_;
};

}  // namespace pmc::tracker
