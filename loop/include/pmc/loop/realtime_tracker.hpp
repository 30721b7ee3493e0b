#pragma once
// The closed loop in real time: the TR grid on the monotonic clock (steady_clock), one query per TR
// to a separately started `pmcsim tracker` over TCP, a reply not back by the next update counted as
// a miss (the previous orientation kept, or the policy's choice), reconnects (each attempt bounded,
// so a dead tracker never stalls the grid) when the tracker comes back.
// G(t) = R̂(t)·R̂(t₀)ᵀ (ĝ = q̂(t) ⊗ q̂(t₀)*), R̂(t₀) the first estimate applied, as the virtual source.
#include <atomic>
#include <memory>
#include <optional>

#include "pmc/loop/virtual_tracker.hpp"
#include "pmc/tracker/client.hpp"
#include "pmc/tracker/endpoint.hpp"

namespace pmc::loop {

struct RealtimeSettings {
  MissPolicy policy = MissPolicy::kHold;
  double query_offset_ms = 0.0;  // when the next query leaves, after this TR's update
  double tr_s = 0.0075;          // the first query leaves one TR before the first update
  std::optional<double>
      epoch_unix_s;  // the device's printed scan time 0; else the scan's start + 1 TR
  double connect_timeout_s = 0.002;  // per attempt: never stalls the TR grid for long
  // Set (e.g. by a SIGINT handler) to stop the TR loop: later TRs are not played (not recorded).
  const std::atomic<bool>* cancel = nullptr;
};

struct RealtimeStats {
  double max_drift_ms = 0;  // max over TRs of (update instant − its TR-grid time)
  double mean_drift_ms = 0;
  double last_drift_ms = 0;  // of the last TR played: the grid's drift over the whole scan
  int reconnects = 0;        // successful connects after the first
  int no_data = 0;           // NO_DATA replies
};

class RealtimeTrackerSource : public seqsim::OrientationSource {
 public:
  RealtimeTrackerSource(tracker::Endpoint server, RealtimeSettings settings);
  Eigen::Quaterniond rotation(const seqsim::TrTiming& timing) override;
  std::string name() const override { return "tracker(realtime)"; }
  // One record per TR played, in TR order; fewer than the protocol's lines when cancelled.
  const std::vector<TrRecord>& records() const { return records_; }
  const RealtimeStats& stats() const { return stats_; }
  bool stopped() const { return stopped_; }

 private:
  double steady_of_scan_time(double t_scan_s) const { return steady_at_scan_zero_ + t_scan_s; }
  void start(const seqsim::TrTiming& first);
  bool sleep_until_scan_time(double t_scan_s);  // false when cancelled
  bool cancelled() const {
    return settings_.cancel && settings_.cancel->load(std::memory_order_relaxed);
  }
  void send_query_at(double t_scan_send_s);
  std::optional<tracker::protocol::Response> collect_reply();
  void apply_reply(const tracker::protocol::Response& reply, double now_steady_s, TrRecord& rec);
  void record(const TrRecord& rec, double drift_ms);

  tracker::QueryClient client_;
  RealtimeSettings settings_;
  double steady_at_scan_zero_ = 0;
  bool started_ = false;
  bool stopped_ = false;
  static constexpr std::size_t kMaxUnanswered = 8;  // 60 ms at TR 7.5 ms
  std::optional<uint32_t> pending_id_;
  std::size_t unanswered_ = 0;  // queries sent on this connection whose replies are not read yet
  double pending_sent_steady_s_ = 0;
  bool have_reference_ = false;
  Eigen::Quaterniond q_scanner_from_device_t0_ = Eigen::Quaterniond::Identity();  // R̂(t₀)
  TrRecord last_;
  double last_receipt_steady_s_ = 0;  // tracker's receipt of the applied estimate (steady clock)
  std::vector<TrRecord> records_;
  RealtimeStats stats_;
  double drift_sum_ms_ = 0;
};

}  // namespace pmc::loop
