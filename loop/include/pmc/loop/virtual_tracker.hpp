#pragma once
// The closed loop on one simulated clock (docs/realtime.md): device packets cross a 460800-baud
// link, the REAL tracker parser and store ingest them at their arrival times, and the sequence
// queries the store through the REAL query protocol (version 2: encode → answer → decode) with
// modelled network delays. G(t) = R̂(t)·R̂(t₀)ᵀ, R̂(t₀) the estimate applied to the first TR; a 6-DOF
// source (the device's packets carry a translation) also gives the FOV shift Δ = t̂ − G·t̂₀.
#include <Eigen/Geometry>
#include <array>
#include <cstdint>
#include <deque>
#include <functional>
#include <memory>
#include <random>
#include <string>
#include <vector>

#include "pmc/loop/prediction.hpp"
#include "pmc/seqsim/orientation.hpp"
#include "pmc/tracker/parser.hpp"
#include "pmc/tracker/store.hpp"

namespace pmc::loop {

// One packet as the device put it on the wire.
struct WirePacket {
  double t_sample_s = 0;  // scan time of the sensor sample the estimate is based on
  double t_sent_s = 0;    // scan time the packet's last byte left the UART
  std::array<uint8_t, 2 * firmware::kMaxPacketBytes> bytes{};  // a pose packet + a clock packet
  std::size_t n_bytes = 0;
  std::array<float, 4> q_wxyz{1, 0, 0, 0};  // the q̂ encoded in bytes (for the sent-packet record)
};
// Produces the device's packets in time order (the device emulator, or a test double).
using PacketProducer = std::function<WirePacket()>;

// Round trips recorded on a real socket, in µs, one per query (`pmcsim query --record-delays`).
using DelaySamples = std::shared_ptr<const std::vector<double>>;
// The distribution kept in the repository (data/query_delay_us.csv, compiled in; docs/realtime.md
// says how it was recorded and how to re-record it).
DelaySamples recorded_query_delays();
// A file in that format (`#` comments, an `rtt_us` header, one value ≥ 0 per row); bad input names
// the file and the row.
DelaySamples read_query_delays(const std::string& path);

// Scanner ↔ tracker round trip. By default each query draws one recorded round trip (uniformly,
// from the scan's seeded generator); with `recorded` empty, the parametric model below. The server
// reads its store at server_fraction of the round trip.
struct QueryDelayModel {
  DelaySamples recorded = recorded_query_delays();
  // Parametric model (tests; used only when `recorded` is empty).
  double base_ms = 0.20;         // fixed part of the round trip
  double jitter_mean_ms = 0.10;  // exponential tail on top of base_ms
  double long_probability = 0;   // rare long delays, uniform in [long_min_ms, long_max_ms]
  double long_min_ms = 8, long_max_ms = 20;
  double server_fraction = 0.5;
  double sample_ms(std::mt19937_64& rng) const;
  double mean_ms() const;  // of the distribution sample_ms draws from
  // The parametric model with the given constants and no recorded distribution.
  static QueryDelayModel parametric(double base_ms, double jitter_mean_ms,
                                    double long_probability = 0);
};

struct LinkModel {
  double host_latency_ms = 0.0;  // serial driver / USB latency after the last byte
  double byte_error_rate = 0.0;  // probability that a byte is corrupted on the wire (bit flip)
};

enum class MissPolicy { kHold, kReference, kAbort };
MissPolicy parse_miss_policy(const std::string& text);

struct VirtualTrackerSettings {
  QueryDelayModel delay;
  LinkModel link;
  MissPolicy policy = MissPolicy::kHold;
  double query_offset_ms = 0.0;  // when the next query leaves, after this TR's update
  double tr_s = 0.0075;          // the first query leaves one TR before the first update
  tracker::PacketFormat format = tracker::PacketFormat::kAuto;
  double stale_timeout_s = tracker::kDefaultStaleTimeout_s;
  std::uint64_t seed = 1;
  // The device measures translation (an optical or navigator kind): six_dof() is true.
  bool six_dof = false;
  // Latency prediction and the rejection gate (prediction.hpp). device_latency_s: the device's
  // nominal sample → receipt latency, by which an estimate's sample time is placed before its
  // receipt (make_virtual_tracker sets it from the device's kind and packet format).
  Prediction predict = Prediction::kNone;
  RejectionGate gate;
  double device_latency_s = 0;
};

// What the sequence did at one TR's update.
struct TrRecord {
  int tr = 0;
  double t_update_s = 0;
  bool miss = false;  // the reply was not back by this update
  tracker::EstimateStatus status = tracker::EstimateStatus::kNoData;
  std::array<float, 4> q_wxyz{1, 0, 0, 0};  // the absolute q̂ applied (float32 as sent)
  double t_sample_s = 0;                    // sensor sample behind the applied estimate
  double age_ms = 0;                        // sample → gradient update
  Eigen::Quaterniond g = Eigen::Quaterniond::Identity();
  Eigen::Quaterniond g_unpredicted = Eigen::Quaterniond::Identity();  // G without the prediction
  bool rejected = false;     // the reply's pose was held back by the gate (G and Δ held)
  bool translation = false;  // the applied reply carried one
  Eigen::Vector3d t_mm = Eigen::Vector3d::Zero();      // the absolute t̂ applied
  Eigen::Vector3d shift_mm = Eigen::Vector3d::Zero();  // Δ = t̂ − G·t̂₀ (held when none)
};

class VirtualTrackerSource : public seqsim::OrientationSource {
 public:
  VirtualTrackerSource(PacketProducer producer, VirtualTrackerSettings settings);
  Eigen::Quaterniond rotation(const seqsim::TrTiming& timing) override;
  std::string name() const override { return "tracker(virtual)"; }
  bool six_dof() const override { return settings_.six_dof; }
  Eigen::Vector3d shift_mm() const override { return last_.shift_mm; }

  const std::vector<TrRecord>& records() const { return records_; }
  const tracker::ParserCounters& parser_counters() const { return parser_.counters(); }
  int rejected() const { return filter_.rejected(); }
  // Every packet's decoded payload in send order (tests check applied q's were really sent).
  const std::vector<std::array<float, 4>>& sent_quaternions() const { return sent_q_; }

 private:
  struct Reply {
    double t_arrive_s = 0;
    tracker::EstimateStatus status = tracker::EstimateStatus::kNoData;
    std::array<float, 4> q_wxyz{1, 0, 0, 0};
    double t_sample_s = 0;
    bool translation = false;
    Eigen::Vector3d t_mm = Eigen::Vector3d::Zero();
    bool rate = false;
    Eigen::Vector3d rate_rad_s = Eigen::Vector3d::Zero();
    double t_receipt_s = 0;  // the server's receipt of the newest packet, scan time
  };
  void ingest_until(double t_s);
  Reply query_at(double t_send_s);
  void corrupt(WirePacket& p);

  PacketProducer producer_;
  VirtualTrackerSettings settings_;
  tracker::StreamParser parser_;
  tracker::EstimateStore store_;
  std::mt19937_64 rng_;
  WirePacket next_{};
  bool have_next_ = false;
  std::deque<double> sample_time_by_count_;  // index = accepted packet count - 1 - offset
  std::uint64_t count_offset_ = 0;
  bool pending_ = false;
  Reply pending_reply_;
  CorrectionFilter filter_;  // gate, prediction, R̂(t₀), t̂₀
  TrRecord last_;
  std::vector<TrRecord> records_;
  std::vector<std::array<float, 4>> sent_q_;
  std::uint32_t request_id_ = 0;
};

}  // namespace pmc::loop
