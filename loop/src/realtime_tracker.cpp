// Real-time loop. Age is the host-receipt lower bound: the tracker's receipt of the newest packet
// (its server_time_us − age_us, on the same CLOCK_MONOTONIC when the tracker runs on this host) to
// the gradient update; the serial link and the device's filter time are not visible here.
#include "pmc/loop/realtime_tracker.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <limits>
#include <thread>

#include "pmc/core/error.hpp"
#include "pmc/loop/closed_loop.hpp"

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
    : client_endpoint_(server.host + ":" + std::to_string(server.port)),
      client_(std::move(server)),
      settings_(settings),
      filter_(settings.predict, settings.gate) {
  for (const board::PacketFormat f :
       {board::PacketFormat::kPaper, board::PacketFormat::kExtended, board::PacketFormat::kPose}) {
    board::DeviceConfig device = board::DeviceConfig::defaults(board::Imperfections::kAll);
    device.packet = f;
    vectorient_latency_s_[std::size_t(f)] = vectorient_latency_s(device);
  }
  settings_.gate.validate();
  if (settings_.device_latency_ms &&
      !(std::isfinite(*settings_.device_latency_ms) && *settings_.device_latency_ms >= 0 &&
        *settings_.device_latency_ms <= 10000))
    throw bad_input("--device-latency-ms=" + std::to_string(*settings_.device_latency_ms) +
                    " must be in [0, 10000]");
  if (!(settings_.tr_s > 0)) throw bad_input("realtime tracker: tr_s must be > 0");
  if (!(settings_.epoch_wait_s >= 0 && settings_.epoch_wait_s <= 600))
    throw bad_input("realtime tracker: epoch_wait_s must be in [0, 600]");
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

std::string RealtimeEpoch::line() const {
  char buf[320];
  switch (source) {
    case Source::kEpochUnix:
      std::snprintf(buf, sizeof buf, "epoch: source=--epoch-unix-s ahead_s=%.3f", ahead_s);
      break;
    case Source::kTracker:
      std::snprintf(buf, sizeof buf,
                    "epoch: source=tracker scan0_server_time_us=%llu scan0_device_time_us=%u "
                    "ahead_s=%.3f clock=%s offset_us=%.1f rtt_us=%.1f refined_us=%.1f",
                    (unsigned long long)scan0_server_time_us, scan0_device_time_us, ahead_s,
                    same_clock ? "same" : "offset", offset_us, rtt_us, refined_us);
      break;
    case Source::kStart:
      std::snprintf(buf, sizeof buf, "epoch: source=start ahead_s=%.3f", ahead_s);
      break;
  }
  return buf;
}

std::optional<RealtimeTrackerSource::EpochReading> RealtimeTrackerSource::read_epoch(
    double timeout_s, bool* answered) {
  EpochReading r;
  r.sent_s = tracker::host_now_s();
  const auto reply = client_.query(timeout_s, proto::kVersion2);
  r.received_s = tracker::host_now_s();
  if (reply && answered) *answered = true;
  if (!reply || !reply->scan0_valid()) return std::nullopt;
  r.reply = *reply;
  return r;
}

double RealtimeTrackerSource::steady_scan0_of(const EpochReading& r, RealtimeEpoch* out) {
  // On one host the tracker's CLOCK_MONOTONIC is our steady_clock: its server_time_us lies within
  // our round trip. Otherwise its clock's offset from ours is estimated from the round trip,
  // offset = server_time − (send + receive)/2 (within ± half the round trip).
  const double server_s = double(r.reply.server_time_us) * 1e-6;
  const bool same = server_s >= r.sent_s - 1e-3 && server_s <= r.received_s + 1e-3;
  const double offset_s = same ? 0.0 : server_s - 0.5 * (r.sent_s + r.received_s);
  if (out) {
    out->scan0_server_time_us = r.reply.scan0_server_time_us;
    out->scan0_device_time_us = r.reply.scan0_device_time_us;
    out->same_clock = same;
    out->offset_us = offset_s * 1e6;
    out->rtt_us = (r.received_s - r.sent_s) * 1e6;
  }
  return double(r.reply.scan0_server_time_us) * 1e-6 - offset_s;
}

void RealtimeTrackerSource::take_tracker_epoch(double first_query_scan_s) {
  // Ask until the tracker has a device epoch (a clock packet has arrived; the device sends one a
  // second from power-up) or epoch_wait_s passes; each attempt is bounded.
  const double deadline = tracker::host_now_s() + settings_.epoch_wait_s;
  std::optional<EpochReading> best;
  bool answered = false;
  for (;;) {
    if (cancelled()) return;
    const double left = deadline - tracker::host_now_s();
    if (left <= 0) break;
    best = read_epoch(std::clamp(left, 1e-3, 0.5), &answered);
    if (best) break;
    std::this_thread::sleep_for(std::chrono::duration<double>(std::clamp(left, 0.0, 0.1)));
  }
  if (!best) {
    if (cancelled()) return;
    char wait[32];
    std::snprintf(wait, sizeof wait, "%.1f s", settings_.epoch_wait_s);
    throw bad_input("scan: no --epoch-unix-s and the tracker at " + client_endpoint_ +
                    (answered ? " has no device epoch within " + std::string(wait) +
                                    " (is the device sending --packet pose?)"
                              : " did not answer within " + std::string(wait)));
  }
  // The reading with the shortest round trip of a few places the remote clock best.
  for (int i = 0; i < 4; ++i) {
    auto r = read_epoch(0.05);
    if (r && r->reply.scan0_device_time_us == best->reply.scan0_device_time_us &&
        r->received_s - r->sent_s < best->received_s - best->sent_s)
      best = r;
  }
  client_.disconnect();  // start() connects again just ahead of the first query
  epoch_.source = RealtimeEpoch::Source::kTracker;
  const double scan0 = steady_scan0_of(*best, &epoch_);
  const double now = tracker::host_now_s();
  epoch_.ahead_s = scan0 - now;
  if (epoch_.ahead_s + first_query_scan_s < 0)
    throw bad_input("scan: the tracker at " + client_endpoint_ +
                    "'s device epoch (scan time 0) is " + std::to_string(-epoch_.ahead_s) +
                    " s in the past (the first query leaves " +
                    std::to_string(-first_query_scan_s) +
                    " s before scan time 0): start the scan before the device's pre-roll ends");
  steady_at_scan_zero_ = scan0;
}

void RealtimeTrackerSource::set_epoch(const seqsim::TrTiming& first) {
  if (epoch_set_) return;
  epoch_set_ = true;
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
    epoch_.source = RealtimeEpoch::Source::kEpochUnix;
    epoch_.ahead_s = ahead_s;
  } else if (settings_.epoch_from_tracker) {
    take_tracker_epoch(first_query_scan_s);
  } else {
    steady_at_scan_zero_ = steady_now - first_query_scan_s;  // the first query leaves now
    epoch_.ahead_s = -first_query_scan_s;
  }
}

void RealtimeTrackerSource::start(const seqsim::TrTiming& first) {
  set_epoch(first);
  const double first_query_scan_s =
      first.t_update_s - settings_.tr_s + settings_.query_offset_ms * 1e-3;
  started_ = true;
  // Connect just ahead of the first query (not earlier: the tracker closes connections idle for its
  // idle timeout, 2 s by default), within the time left before it (at least one attempt).
  constexpr double kConnectAhead_s = 0.2;
  if (!sleep_until_scan_time(first_query_scan_s - kConnectAhead_s)) return;
  const double left_s = steady_of_scan_time(first_query_scan_s) - tracker::host_now_s();
  client_.connect(std::clamp(left_s, settings_.connect_timeout_s, kConnectAhead_s));
  if (epoch_.source == RealtimeEpoch::Source::kTracker) {
    // The tracker's estimate of scan time 0 improves with every clock packet (the device clock's
    // rate is fitted once they span 0.5 s): read it once more, just before the grid starts.
    const auto r = read_epoch(std::clamp(0.5 * left_s, 1e-3, 0.05));
    if (r && r->reply.scan0_device_time_us == epoch_.scan0_device_time_us) {
      RealtimeEpoch e = epoch_;
      const double scan0 = steady_scan0_of(*r, &e);
      e.refined_us = (scan0 - steady_at_scan_zero_) * 1e6;
      e.ahead_s = epoch_.ahead_s;
      epoch_ = e;
      steady_at_scan_zero_ = scan0;
    }
  }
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
  pending_id_ = client_.send_query(proto::kVersion2);
  if (pending_id_) ++unanswered_;
}

std::optional<proto::Response> RealtimeTrackerSource::collect_reply() {
  // Only when every reply still owed is whole in the socket buffer: receive() then reads them,
  // skipping the late ones, without waiting. Otherwise this TR misses and the connection is kept,
  // so a late reply costs one miss, not a reconnect.
  if (!pending_id_ || client_.bytes_available() < unanswered_ * proto::kResponseV2Bytes)
    return std::nullopt;
  auto reply = client_.receive(*pending_id_, 0.0);
  unanswered_ = 0;
  return reply;
}

void RealtimeTrackerSource::apply_reply(const proto::Response& reply, double now_steady_s,
                                        double t_echo_s, TrRecord& rec) {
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
  const Eigen::Vector3d t_mm =
      Eigen::Vector3f(reply.t_mm[0], reply.t_mm[1], reply.t_mm[2]).cast<double>();
  const Eigen::Vector3d rate =
      Eigen::Vector3f(reply.rate_rad_s[0], reply.rate_rad_s[1], reply.rate_rad_s[2]).cast<double>();
  // The estimate's sample time: its receipt on the scan's clock less the device's latency.
  const board::PacketFormat format =
      (reply.flags & proto::kFlagPose) != 0       ? board::PacketFormat::kPose
      : (reply.flags & proto::kFlagExtended) != 0 ? board::PacketFormat::kExtended
                                                  : board::PacketFormat::kPaper;
  const double latency_s = settings_.device_latency_ms ? *settings_.device_latency_ms * 1e-3
                                                       : vectorient_latency_s_[std::size_t(format)];
  if (reply.translation_valid()) ++stats_.translations;
  const std::optional<Applied> a =
      filter_.apply({to_quat(reply.q_wxyz), reply.rate_valid(), rate, reply.translation_valid(),
                     t_mm, last_receipt_steady_s_ - steady_at_scan_zero_ - latency_s},
                    t_echo_s);
  rec.rejected = !a;  // rejected: G and Δ held
  if (!a) return;
  rec.g = a->g;
  rec.g_unpredicted = a->g_unpredicted;
  if (a->translation) rec.translation = true, rec.t_mm = a->t_mm, rec.shift_mm = a->shift_mm;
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
  rec.rejected = false;
  filter_.next_update();
  if (reply) {
    apply_reply(*reply, now, timing.t_echo_s, rec);
  } else if (settings_.policy == MissPolicy::kAbort && filter_.have_reference()) {
    throw runtime_failure("scan: tracker reply for TR " + std::to_string(timing.tr) +
                          " missed its update (--miss-policy abort)");
  } else if (settings_.policy == MissPolicy::kReference) {
    rec.g = Eigen::Quaterniond::Identity();
    rec.shift_mm = Eigen::Vector3d::Zero();
  }
  rec.age_ms = filter_.have_reference() ? (now - last_receipt_steady_s_) * 1e3
                                        : std::numeric_limits<double>::quiet_NaN();
  rec.t_sample_s = timing.t_update_s - rec.age_ms * 1e-3;
  record(rec, (now - steady_of_scan_time(timing.t_update_s)) * 1e3);
  send_query_at(timing.t_update_s + settings_.query_offset_ms * 1e-3);
  return rec.g;
}

}  // namespace pmc::loop
