// Real-time loop. Age is the host-receipt lower bound: the tracker's receipt of the newest packet
// (its server_time_us − age_us, on the same CLOCK_MONOTONIC when the tracker runs on this host) to
// the gradient update; the serial link and the device's filter time are not visible here.
#include "pmc/loop/realtime_tracker.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <thread>

#include "pmc/core/error.hpp"

namespace pmc::loop {

namespace {

namespace proto = tracker::protocol;

double system_now_s() {
  return std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count();
}

Eigen::Quaterniond to_quat(const float q[4]) {
  return Eigen::Quaterniond{static_cast<double>(q[0]), static_cast<double>(q[1]),
                            static_cast<double>(q[2]), static_cast<double>(q[3])}
      .normalized();
}

}  // namespace

RealtimeTrackerSource::RealtimeTrackerSource(tracker::Endpoint server, RealtimeSettings settings)
    : client_(std::move(server)), settings_(settings) {
  if (!(settings_.tr_s > 0)) throw bad_input("realtime tracker: tr_s must be > 0");
}

bool RealtimeTrackerSource::sleep_until_scan_time(double t_scan_s) {
  const double target = steady_of_scan_time(t_scan_s);
  for (;;) {
    if (cancelled()) return false;
    const double left = target - tracker::host_now_s();
    if (left <= 0) return true;
    // Sleep most of the way (in slices, so a cancel is seen within 10 ms), then spin the last
    // 200 µs: the TR grid needs sub-ms accuracy and sleep_for overshoots by ~50–100 µs.
    if (left > 3e-4)
      std::this_thread::sleep_for(std::chrono::duration<double>(std::min(left - 2e-4, 0.01)));
  }
}

void RealtimeTrackerSource::start(const seqsim::TrTiming& first) {
  const double first_query_scan_s =
      first.t_update_s - settings_.tr_s + settings_.query_offset_ms * 1e-3;
  const double steady_now = tracker::host_now_s();
  if (settings_.epoch_unix_s) {
    const double ahead_s = *settings_.epoch_unix_s - system_now_s();
    if (ahead_s + first_query_scan_s < 0)
      throw bad_input("scan: --epoch-unix-s=" + std::to_string(*settings_.epoch_unix_s) + " is " +
                      std::to_string(-ahead_s) + " s in the past (the first query leaves " +
                      std::to_string(-first_query_scan_s) +
                      " s before scan time 0): start the scan earlier");
    if (ahead_s > 3600)
      throw bad_input("scan: --epoch-unix-s=" + std::to_string(*settings_.epoch_unix_s) + " is " +
                      std::to_string(ahead_s) +
                      " s ahead (more than an hour): not the device's epoch?");
    steady_at_scan_zero_ = steady_now + ahead_s;
  } else {
    steady_at_scan_zero_ = steady_now - first_query_scan_s;  // the first query leaves now
  }
  started_ = true;
  // Connect just ahead of the first query (not earlier: the tracker closes connections idle for its
  // idle timeout, 2 s by default), within the time left before it (at least one attempt).
  constexpr double kConnectAhead_s = 0.2;
  if (!sleep_until_scan_time(first_query_scan_s - kConnectAhead_s)) return;
  const double left_s = steady_of_scan_time(first_query_scan_s) - tracker::host_now_s();
  client_.connect(std::clamp(left_s, settings_.connect_timeout_s, kConnectAhead_s));
  send_query_at(first_query_scan_s);
}

void RealtimeTrackerSource::send_query_at(double t_scan_send_s) {
  pending_id_.reset();
  if (!sleep_until_scan_time(t_scan_send_s)) return;
  // A tracker that has not answered kMaxUnanswered queries is taken for dead (a SIGSTOPped or
  // wedged server never closes the socket); one whose socket closed fails at send.
  if (unanswered_ >= kMaxUnanswered) client_.disconnect();
  if (!client_.connected()) {
    unanswered_ = 0;
    if (client_.connect(settings_.connect_timeout_s) && client_.connects() > 1) ++stats_.reconnects;
  }
  pending_sent_steady_s_ = tracker::host_now_s();
  pending_id_ = client_.send_query();
  if (pending_id_) ++unanswered_;
}

std::optional<proto::Response> RealtimeTrackerSource::collect_reply() {
  // Only when every reply still owed is whole in the socket buffer: receive() then reads them,
  // skipping the late ones, without waiting. Otherwise this TR misses and the connection is kept,
  // so a late reply costs one miss, not a reconnect.
  if (!pending_id_ || client_.bytes_available() < unanswered_ * proto::kResponseBytes)
    return std::nullopt;
  auto reply = client_.receive(*pending_id_, 0.0);
  unanswered_ = 0;
  return reply;
}

void RealtimeTrackerSource::apply_reply(const proto::Response& reply, double now_steady_s,
                                        TrRecord& rec) {
  if (reply.status != proto::ResponseStatus::kOk && reply.status != proto::ResponseStatus::kStale) {
    rec.status = tracker::EstimateStatus::kNoData;  // nothing to apply: G held
    ++stats_.no_data;
    return;
  }
  rec.status = reply.status == proto::ResponseStatus::kOk ? tracker::EstimateStatus::kOk
                                                          : tracker::EstimateStatus::kStale;
  for (std::size_t i = 0; i < 4; ++i) rec.q_wxyz[i] = reply.q_wxyz[i];
  // The tracker's clock is ours when it runs on this host (its reply lies between our send and
  // now); otherwise its receipt is placed at our send time, which makes the age a lower bound
  // still.
  const double server_s = double(reply.server_time_us) * 1e-6;
  const bool same_clock =
      server_s >= pending_sent_steady_s_ - 1e-3 && server_s <= now_steady_s + 1e-3;
  last_receipt_steady_s_ =
      (same_clock ? server_s : pending_sent_steady_s_) - double(reply.age_us) * 1e-6;
  const Eigen::Quaterniond q_scanner_from_device = to_quat(reply.q_wxyz);
  if (!have_reference_) {
    q_scanner_from_device_t0_ = q_scanner_from_device;
    have_reference_ = true;
  }
  rec.g = (q_scanner_from_device * q_scanner_from_device_t0_.conjugate()).normalized();
}

void RealtimeTrackerSource::record(const TrRecord& rec, double drift_ms) {
  stats_.max_drift_ms = std::max(stats_.max_drift_ms, drift_ms);
  stats_.last_drift_ms = drift_ms;
  drift_sum_ms_ += drift_ms;
  last_ = rec;
  records_.push_back(rec);
  stats_.mean_drift_ms = drift_sum_ms_ / double(records_.size());
}

Eigen::Quaterniond RealtimeTrackerSource::rotation(const seqsim::TrTiming& timing) {
  if (!stopped_ && !started_) start(timing);
  if (stopped_ || !sleep_until_scan_time(timing.t_update_s)) {
    stopped_ = true;  // cancelled: this and later TRs are not played
    return last_.g;
  }
  const double now = tracker::host_now_s();
  TrRecord rec = last_;
  rec.tr = timing.tr;
  rec.t_update_s = timing.t_update_s;
  // Whatever is not in our socket buffer at the update is a miss; a late reply is skipped later by
  // its request id, so it can never be taken for a later query's.
  const std::optional<proto::Response> reply = collect_reply();
  rec.miss = !reply.has_value();
  if (reply) {
    apply_reply(*reply, now, rec);
  } else if (settings_.policy == MissPolicy::kAbort && have_reference_) {
    throw runtime_failure("scan: tracker reply for TR " + std::to_string(timing.tr) +
                          " missed its update (--miss-policy abort)");
  } else if (settings_.policy == MissPolicy::kReference) {
    rec.g = Eigen::Quaterniond::Identity();
  }
  rec.age_ms = have_reference_ ? (now - last_receipt_steady_s_) * 1e3
                               : std::numeric_limits<double>::quiet_NaN();
  rec.t_sample_s = timing.t_update_s - rec.age_ms * 1e-3;
  record(rec, (now - steady_of_scan_time(timing.t_update_s)) * 1e3);
  send_query_at(timing.t_update_s + settings_.query_offset_ms * 1e-3);
  return rec.g;
}

}  // namespace pmc::loop
