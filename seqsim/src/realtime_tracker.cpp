// Real-time loop. Age is the host-receipt lower bound: the reply's age_us (receipt → reply) plus
// the time from the reply to the gradient update; sensor-side delays are not visible here.
#include "pmc/seqsim/realtime_tracker.hpp"

#include <chrono>
#include <cmath>
#include <limits>
#include <thread>

#include "pmc/error.hpp"

namespace pmc::seqsim {

namespace {
double system_now_s() {
  return std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count();
}
void sleep_until_steady(double t_steady_s) {
  for (;;) {
    const double now = tracker::host_now_s();
    const double left = t_steady_s - now;
    if (left <= 0) return;
    // Sleep most of the way, then spin the last 200 µs: the TR grid needs sub-ms accuracy.
    if (left > 3e-4) std::this_thread::sleep_for(std::chrono::duration<double>(left - 2e-4));
  }
}
Eigen::Quaterniond to_quat(const float q[4]) {
  return Eigen::Quaterniond{static_cast<double>(q[0]), static_cast<double>(q[1]), static_cast<double>(q[2]),
                            static_cast<double>(q[3])}
      .normalized();
}
}  // namespace

RealtimeTrackerSource::RealtimeTrackerSource(tracker::Endpoint server, RealtimeSettings settings)
    : client_(std::move(server)), settings_(settings) {}

double RealtimeTrackerSource::wall_of_scan_time(double t_scan_s) const { return steady_at_scan_zero_ + t_scan_s; }

void RealtimeTrackerSource::send_next(double t_scan_send_s) {
  sleep_until_steady(wall_of_scan_time(t_scan_send_s));
  if (!client_.connected()) {
    if (client_.connect(settings_.connect_timeout_s)) ++stats_.reconnects;
  }
  pending_id_ = client_.connected() ? client_.send_query() : std::nullopt;
}

Eigen::Quaterniond RealtimeTrackerSource::rotation(const TrTiming& timing) {
  if (!started_) {
    const double steady_now = tracker::host_now_s();
    steady_at_scan_zero_ =
        settings_.epoch_unix_s ? steady_now + (*settings_.epoch_unix_s - system_now_s()) : steady_now + settings_.tr_s;
    started_ = true;
    client_.connect(0.5);
    send_next(timing.t_update_s - settings_.tr_s + settings_.query_offset_ms * 1e-3);
  }
  sleep_until_steady(wall_of_scan_time(timing.t_update_s));
  const double now = tracker::host_now_s();
  const double drift_ms = (now - wall_of_scan_time(timing.t_update_s)) * 1e3;
  stats_.max_drift_ms = std::max(stats_.max_drift_ms, drift_ms);
  drift_sum_ms_ += drift_ms;
  TrRecord rec = last_;
  rec.tr = timing.tr;
  rec.t_update_s = timing.t_update_s;
  std::optional<tracker::protocol::Response> reply;
  if (pending_id_) reply = client_.receive(*pending_id_, 0.0);
  rec.miss = !reply.has_value();
  if (reply && (reply->status == tracker::protocol::ResponseStatus::kOk ||
                reply->status == tracker::protocol::ResponseStatus::kStale)) {
    rec.status = reply->status == tracker::protocol::ResponseStatus::kOk ? tracker::EstimateStatus::kOk
                                                                         : tracker::EstimateStatus::kStale;
    for (int i = 0; i < 4; ++i) rec.q_wxyz[size_t(i)] = reply->q_wxyz[i];
    last_receipt_steady_ = now - reply->age_us * 1e-6;
    if (!have_reference_) {
      q_scanner_from_device_t0_ = to_quat(reply->q_wxyz);
      have_reference_ = true;
    }
    rec.g = (to_quat(reply->q_wxyz) * q_scanner_from_device_t0_.conjugate()).normalized();
  } else if (reply) {
    rec.status = tracker::EstimateStatus::kNoData;
    ++stats_.no_data;
  } else if (settings_.policy == MissPolicy::kAbort && have_reference_) {
    throw runtime_failure("scan: tracker reply for TR " + std::to_string(timing.tr) +
                          " missed its update (--miss-policy abort)");
  } else if (settings_.policy == MissPolicy::kReference) {
    rec.g = Eigen::Quaterniond::Identity();
  }
  rec.age_ms = have_reference_ ? (now - last_receipt_steady_) * 1e3 : std::numeric_limits<double>::quiet_NaN();
  rec.t_sample_s = timing.t_update_s - rec.age_ms * 1e-3;
  last_ = rec;
  records_.push_back(rec);
  stats_.mean_drift_ms = drift_sum_ms_ / double(records_.size());
  // A reply still in flight is abandoned: the next query supersedes it (receive() skips old ids).
  send_next(timing.t_update_s + settings_.query_offset_ms * 1e-3);
  return rec.g;
}

}  // namespace pmc::seqsim
