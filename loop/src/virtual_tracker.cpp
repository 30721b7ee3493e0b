// The virtual-clock closed loop. Everything happens in scan time: packets are fed to the parser at
// their arrival time, each query reads the store at the instant the request reaches the server,
// and its reply counts only if it is back before the next gradient update (else: a miss).
#include "pmc/loop/virtual_tracker.hpp"

#include <cmath>
#include <cstdlib>
#include <fstream>
#include <limits>

#include "pmc/core/error.hpp"
#include "pmc/tracker/protocol.hpp"

namespace pmc::loop {

namespace detail {  // generated from data/query_delay_us.csv (loop/CMakeLists.txt)
extern const double kRecordedQueryDelaysUs[];
extern const std::size_t kRecordedQueryDelayCount;
}  // namespace detail

double QueryDelayModel::sample_ms(std::mt19937_64& rng) const {
  if (recorded && !recorded->empty()) {
    std::uniform_int_distribution<std::size_t> pick(0, recorded->size() - 1);
    return (*recorded)[pick(rng)] * 1e-3;
  }
  std::uniform_real_distribution<double> u(0.0, 1.0);
  if (long_probability > 0 && u(rng) < long_probability)
    return long_min_ms + (long_max_ms - long_min_ms) * u(rng);
  double tail = jitter_mean_ms > 0 ? -jitter_mean_ms * std::log(1.0 - u(rng)) : 0.0;
  return base_ms + tail;
}

double QueryDelayModel::mean_ms() const {
  if (recorded && !recorded->empty()) {
    double sum = 0;
    for (double v : *recorded) sum += v;
    return sum / double(recorded->size()) * 1e-3;
  }
  return (1 - long_probability) * (base_ms + jitter_mean_ms) +
         long_probability * 0.5 * (long_min_ms + long_max_ms);
}

QueryDelayModel QueryDelayModel::parametric(double base, double jitter_mean, double long_p) {
  QueryDelayModel m;
  m.recorded = nullptr;
  m.base_ms = base;
  m.jitter_mean_ms = jitter_mean;
  m.long_probability = long_p;
  return m;
}

DelaySamples read_query_delays(const std::string& path) {
  std::ifstream f(path);
  if (!f) throw bad_input("query delays: cannot read " + path);
  auto v = std::make_shared<std::vector<double>>();
  std::string line;
  int row = 0;
  bool header = false;
  while (std::getline(f, line)) {
    ++row;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (line.empty() || line[0] == '#') continue;
    if (!header) {
      if (line != "rtt_us")
        throw bad_input("query delays: " + path + " must start with the header rtt_us");
      header = true;
      continue;
    }
    char* end = nullptr;
    const double x = std::strtod(line.c_str(), &end);
    if (end == line.c_str() || *end != '\0' || !std::isfinite(x) || x < 0 || x > 1e7)
      throw bad_input("query delays: " + path + " row " + std::to_string(row) + " '" + line +
                      "' must be a round trip in [0, 1e7] us");
    v->push_back(x);
  }
  if (v->empty()) throw bad_input("query delays: " + path + " holds no round trips");
  return v;
}

DelaySamples recorded_query_delays() {
  static const DelaySamples kRecorded = [] {
    return std::make_shared<const std::vector<double>>(
        detail::kRecordedQueryDelaysUs,
        detail::kRecordedQueryDelaysUs + detail::kRecordedQueryDelayCount);
  }();
  return kRecorded;
}

MissPolicy parse_miss_policy(const std::string& text) {
  if (text == "hold") return MissPolicy::kHold;
  if (text == "reference") return MissPolicy::kReference;
  if (text == "abort") return MissPolicy::kAbort;
  throw bad_input("scan: --miss-policy=" + text + " must be hold, reference or abort");
}

namespace {
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

Eigen::Quaterniond to_quat(const std::array<float, 4>& q) {
  Eigen::Quaterniond e{static_cast<double>(q[0]), static_cast<double>(q[1]),
                       static_cast<double>(q[2]), static_cast<double>(q[3])};  // (w, x, y, z)
  return e.normalized();
}
}  // namespace

VirtualTrackerSource::VirtualTrackerSource(PacketProducer producer, VirtualTrackerSettings settings)
    : producer_(std::move(producer)),
      settings_(std::move(settings)),
      parser_(settings_.format),
      store_(settings_.stale_timeout_s),
      rng_(settings_.seed * 0x9E3779B97F4A7C15ull + 17),
      filter_(settings_.predict, settings_.gate) {}

void VirtualTrackerSource::corrupt(WirePacket& p) {
  if (settings_.link.byte_error_rate <= 0) return;
  std::uniform_real_distribution<double> u(0.0, 1.0);
  std::uniform_int_distribution<int> bit(0, 7);
  for (std::size_t i = 0; i < p.n_bytes; ++i)
    if (u(rng_) < settings_.link.byte_error_rate) p.bytes[i] ^= uint8_t(1u << bit(rng_));
}

void VirtualTrackerSource::ingest_until(double t_s) {
  const double latency_s = settings_.link.host_latency_ms * 1e-3;
  for (;;) {
    if (!have_next_) {
      next_ = producer_();
      sent_q_.push_back(next_.q_wxyz);
      have_next_ = true;
    }
    const double t_arrive = next_.t_sent_s + latency_s;
    if (t_arrive > t_s) return;
    WirePacket wire = next_;
    corrupt(wire);
    parser_.feed(wire.bytes.data(), wire.n_bytes, t_arrive,
                 [this](const tracker::ParsedPacket& pkt) {
                   store_.update(pkt);
                   if (!tracker::is_estimate(pkt.format)) return;  // a clock packet
                   // A packet completes only when its own last byte arrives, so it is the one just
                   // fed.
                   sample_time_by_count_.push_back(next_.t_sample_s);
                   if (sample_time_by_count_.size() > 4096) {
                     sample_time_by_count_.pop_front();
                     ++count_offset_;
                   }
                 });
    have_next_ = false;
  }
}

VirtualTrackerSource::Reply VirtualTrackerSource::query_at(double t_send_s) {
  namespace proto = tracker::protocol;
  const double delay_s = settings_.delay.sample_ms(rng_) * 1e-3;
  const double t_server = t_send_s + settings_.delay.server_fraction * delay_s;
  ingest_until(t_server);
  uint8_t request[proto::kRequestBytes];
  proto::encode_request(
      proto::Request{proto::kVersion2, proto::RequestType::kOrientation, ++request_id_}, request);
  uint8_t out[proto::kMaxResponseBytes];
  const auto answer =
      proto::answer(request, store_, t_server, uint64_t(std::llround(t_server * 1e6 + 1e9)),
                    proto::StatsCounters{}, out);
  proto::Response resp;
  if (answer.bytes != proto::kResponseV2Bytes || !proto::decode_response_v2(out, &resp) ||
      resp.request_id != request_id_)
    throw internal_error("virtual tracker: the query protocol returned an invalid reply");
  Reply r;
  r.t_arrive_s = t_send_s + delay_s;
  r.status = resp.status == proto::ResponseStatus::kOk      ? tracker::EstimateStatus::kOk
             : resp.status == proto::ResponseStatus::kStale ? tracker::EstimateStatus::kStale
                                                            : tracker::EstimateStatus::kNoData;
  r.q_wxyz = {resp.q_wxyz[0], resp.q_wxyz[1], resp.q_wxyz[2], resp.q_wxyz[3]};
  r.translation = resp.translation_valid();
  r.t_mm = Eigen::Vector3f(resp.t_mm[0], resp.t_mm[1], resp.t_mm[2]).cast<double>();
  r.rate = resp.rate_valid();
  r.rate_rad_s =
      Eigen::Vector3f(resp.rate_rad_s[0], resp.rate_rad_s[1], resp.rate_rad_s[2]).cast<double>();
  // The server clock here is scan time in µs + 1e9 (the request above).
  r.t_receipt_s = (double(resp.server_time_us) - double(resp.age_us)) * 1e-6 - 1e3;
  if (r.status != tracker::EstimateStatus::kNoData) {
    const std::uint64_t count = store_.packet_count();
    r.t_sample_s = count > count_offset_ && count - 1 - count_offset_ < sample_time_by_count_.size()
                       ? sample_time_by_count_[count - 1 - count_offset_]
                       : kNaN;
  }
  return r;
}

Eigen::Quaterniond VirtualTrackerSource::rotation(const seqsim::TrTiming& timing) {
  const double t_u = timing.t_update_s;
  if (!pending_) {
    // Before the first TR the sequence asks once, one TR ahead, as it does in every later TR.
    pending_reply_ = query_at(t_u - settings_.tr_s + settings_.query_offset_ms * 1e-3);
    pending_ = true;
  }
  TrRecord rec = last_;
  rec.tr = timing.tr;
  rec.t_update_s = t_u;
  rec.miss = pending_reply_.t_arrive_s > t_u;
  rec.rejected = false;
  filter_.next_update();
  if (!rec.miss && pending_reply_.status != tracker::EstimateStatus::kNoData) {
    const Reply& rp = pending_reply_;
    rec.status = rp.status;
    const std::optional<Applied> a =
        filter_.apply({to_quat(rp.q_wxyz), rp.rate, rp.rate_rad_s, rp.translation, rp.t_mm,
                       rp.t_receipt_s - settings_.device_latency_s},
                      timing.t_echo_s);
    rec.rejected = !a;  // rejected: G and Δ held (rec is a copy of the last record)
    if (a) {
      rec.q_wxyz = rp.q_wxyz;
      rec.t_sample_s = rp.t_sample_s;
      rec.g = a->g;
      rec.g_unpredicted = a->g_unpredicted;
      if (a->translation) rec.translation = true, rec.t_mm = a->t_mm, rec.shift_mm = a->shift_mm;
    }
  } else if (!rec.miss) {
    rec.status = tracker::EstimateStatus::kNoData;
  } else if (settings_.policy == MissPolicy::kAbort && filter_.have_reference()) {
    throw runtime_failure("scan: tracker reply for TR " + std::to_string(timing.tr) +
                          " missed its update (--miss-policy abort)");
  } else if (settings_.policy == MissPolicy::kReference) {
    rec.g = Eigen::Quaterniond::Identity();
    rec.shift_mm = Eigen::Vector3d::Zero();
  }
  rec.age_ms = filter_.have_reference() ? (t_u - rec.t_sample_s) * 1e3 : kNaN;
  // A reply that missed its update is discarded (as the real-time loop does): the next query
  // supersedes it.
  pending_reply_ = query_at(t_u + settings_.query_offset_ms * 1e-3);
  last_ = rec;
  records_.push_back(rec);
  return rec.g;
}

}  // namespace pmc::loop
