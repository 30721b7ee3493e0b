#pragma once
// The closed loop in real time: the TR grid on the monotonic clock (steady_clock), one query per TR
// to a separately started `pmcsim tracker` over TCP, a reply not back by the next update counted as
// a miss (the previous orientation kept, or the policy's choice), reconnects (each attempt bounded,
// so a dead tracker never stalls the grid) when the tracker comes back.
// G(t) = R̂(t)·R̂(t₀)ᵀ (ĝ = q̂(t) ⊗ q̂(t₀)*), R̂(t₀) the first estimate applied, as the virtual source;
// queries are protocol version 2, so a 6-DOF device's translation gives the FOV shift
// Δ = t̂ − G·t̂₀ as the virtual source gives it.
#include <array>
#include <atomic>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>

#include "pmc/loop/virtual_tracker.hpp"
#include "pmc/tracker/client.hpp"
#include "pmc/tracker/endpoint.hpp"

namespace pmc::loop {

struct RealtimeSettings {
  MissPolicy policy = MissPolicy::kHold;
  double query_offset_ms = 0.0;        // when the next query leaves, after this TR's update
  double tr_s = 0.0075;                // the first query leaves one TR before the first update
  std::optional<double> epoch_unix_s;  // the device's printed scan time 0 (wins when set)
  // Without epoch_unix_s: scan time 0 is the tracker's device epoch (the version-2 reply's
  // scan0_server_time_us), waited for up to epoch_wait_s; none by then is bad input. false: the
  // first query leaves at once (the scan's start + 1 TR is scan time 0).
  bool epoch_from_tracker = false;
  double epoch_wait_s = 3.0;
  double connect_timeout_s = 0.002;  // per attempt: never stalls the TR grid for long
  // Set (e.g. by a SIGINT handler) to stop the TR loop: later TRs are not played (not recorded).
  const std::atomic<bool>* cancel = nullptr;
  // Latency prediction and the rejection gate (prediction.hpp). device_latency_ms: the device's
  // nominal sample → receipt latency; unset: the default VectOrient device's for the reply's packet
  // format (vectorient_latency_s, closed_loop.hpp).
  Prediction predict = Prediction::kNone;
  RejectionGate gate;
  std::optional<double> device_latency_ms;
};

struct RealtimeStats {
  double max_drift_ms = 0;  // max over TRs of (update instant − its TR-grid time)
  double mean_drift_ms = 0;
  double last_drift_ms = 0;  // of the last TR played: the grid's drift over the whole scan
  int reconnects = 0;        // successful connects after the first
  int no_data = 0;           // NO_DATA replies
  int translations = 0;      // applied replies that carried a valid translation
};

// Where scan time 0 came from and how it was placed on steady_clock.
struct RealtimeEpoch {
  enum class Source { kStart, kEpochUnix, kTracker } source = Source::kStart;
  double ahead_s = 0;  // scan time 0 − the moment it was set, s
  // kTracker: the reply the grid was set from, and how the tracker's clock was mapped onto ours.
  uint64_t scan0_server_time_us = 0;
  uint32_t scan0_device_time_us = 0;
  bool same_clock = true;  // the tracker's server_time_us lay within our round trip
  double offset_us = 0;    // server_time_us − our steady clock (0 on one host)
  double rtt_us = 0;       // round trip of that reply
  double refined_us = 0;   // change of scan time 0 at the read just before the first query
  // The one stdout line: "epoch: source=… …".
  std::string line() const;
};

class RealtimeTrackerSource : public seqsim::OrientationSource {
 public:
  RealtimeTrackerSource(tracker::Endpoint server, RealtimeSettings settings);
  Eigen::Quaterniond rotation(const seqsim::TrTiming& timing) override;
  std::string name() const override { return "tracker(realtime)"; }
  // The tracker may serve a translation (a 6-DOF device): Δ = t̂ − G·t̂₀ from replies that carry
  // one, t̂₀ from the reply that gave R̂(t₀); a reply without one holds Δ; `reference` resets it.
  bool six_dof() const override { return true; }
  Eigen::Vector3d shift_mm() const override { return last_.shift_mm; }
  // Sets the TR grid (scan time 0 on steady_clock) for a scan whose first TR is `first`: from
  // epoch_unix_s, else from the tracker's device epoch (epoch_from_tracker), else now. Throws
  // bad_input for an epoch already past the first query's time, or with no epoch from the
  // tracker. Called by the first rotation() if not before; calling it first makes those errors
  // come before any other output.
  void set_epoch(const seqsim::TrTiming& first);
  const RealtimeEpoch& epoch() const { return epoch_; }
  // One record per TR played, in TR order; fewer than the protocol's lines when cancelled.
  const std::vector<TrRecord>& records() const { return records_; }
  const RealtimeStats& stats() const { return stats_; }
  bool stopped() const { return stopped_; }

 private:
  double steady_of_scan_time(double t_scan_s) const { return steady_at_scan_zero_ + t_scan_s; }
  void start(const seqsim::TrTiming& first);
  void take_tracker_epoch(double first_query_scan_s);
  // One version-2 query for the epoch: the reply, its send and receipt times (steady, s).
  struct EpochReading {
    tracker::protocol::Response reply;
    double sent_s = 0, received_s = 0;
  };
  std::optional<EpochReading> read_epoch(double timeout_s, bool* answered = nullptr);
  static double steady_scan0_of(const EpochReading& r, RealtimeEpoch* out);
  bool sleep_until_scan_time(double t_scan_s);  // false when cancelled
  bool cancelled() const {
    return settings_.cancel && settings_.cancel->load(std::memory_order_relaxed);
  }
  void send_query_at(double t_scan_send_s);
  std::optional<tracker::protocol::Response> collect_reply();
  void apply_reply(const tracker::protocol::Response& reply, double now_steady_s, double t_echo_s,
                   TrRecord& rec);
  void record(const TrRecord& rec, double drift_ms);

  std::string client_endpoint_;  // ADDR:PORT, for messages
  tracker::QueryClient client_;
  RealtimeSettings settings_;
  double steady_at_scan_zero_ = 0;
  bool epoch_set_ = false;
  bool started_ = false;
  RealtimeEpoch epoch_;
  bool stopped_ = false;
  static constexpr std::size_t kMaxUnanswered = 8;  // 60 ms at TR 7.5 ms
  std::optional<uint32_t> pending_id_;
  std::size_t unanswered_ = 0;  // queries sent on this connection whose replies are not read yet
  double pending_sent_steady_s_ = 0;
  CorrectionFilter filter_;  // gate, prediction, R̂(t₀), t̂₀
  // The default VectOrient device's latency for paper, extended and pose packets (set once).
  std::array<double, 3> vectorient_latency_s_{};
  TrRecord last_;
  double last_receipt_steady_s_ = 0;  // tracker's receipt of the applied estimate (steady clock)
  std::vector<TrRecord> records_;
  RealtimeStats stats_;
  double drift_sum_ms_ = 0;
};

}  // namespace pmc::loop
