#pragma once
// The closed loop in real time: the TR grid on the monotonic clock, one query per TR to a separately
// started `pmcsim tracker` over TCP, a reply not back by the next update counted as a miss (the
// previous orientation kept, or the policy's choice), reconnects when the tracker comes back.
#include <memory>
#include <optional>

#include "pmc/seqsim/virtual_tracker.hpp"
#include "pmc/tracker/client.hpp"
#include "pmc/tracker/endpoint.hpp"

namespace pmc::seqsim {

struct RealtimeSettings {
  MissPolicy policy = MissPolicy::kHold;
  double query_offset_ms = 0.0;
  double tr_s = 0.0075;
  std::optional<double> epoch_unix_s;  // the device's printed scan time 0; else the scan's start
  double connect_timeout_s = 0.002;    // per attempt: never stalls the TR grid for long
};

struct RealtimeStats {
  double max_drift_ms = 0;   // latest update minus its TR-grid time
  double mean_drift_ms = 0;
  int reconnects = 0;
  int no_data = 0;
};

class RealtimeTrackerSource : public OrientationSource {
 public:
  RealtimeTrackerSource(tracker::Endpoint server, RealtimeSettings settings);
  Eigen::Quaterniond rotation(const TrTiming& timing) override;
  std::string name() const override { return "tracker(realtime)"; }
  const std::vector<TrRecord>& records() const { return records_; }
  const RealtimeStats& stats() const { return stats_; }

 private:
  double wall_of_scan_time(double t_scan_s) const;  // steady-clock seconds
  void send_next(double t_scan_send_s);

  tracker::QueryClient client_;
  RealtimeSettings settings_;
  double steady_at_scan_zero_ = 0;
  bool started_ = false;
  std::optional<uint32_t> pending_id_;
  bool have_reference_ = false;
  Eigen::Quaterniond q_scanner_from_device_t0_ = Eigen::Quaterniond::Identity();  // R̂(t₀)
  TrRecord last_;
  double last_receipt_steady_ = 0;  // host receipt time of the applied estimate (lower bound)
  std::vector<TrRecord> records_;
  RealtimeStats stats_;
  double drift_sum_ms_ = 0;
};

}  // namespace pmc::seqsim
