#include "pmc/board/pose_tracker.hpp"

#include <cmath>

#include "pmc/core/error.hpp"

namespace pmc::board {
namespace {

constexpr double kDeg = M_PI / 180;

using phantoms::from_rotation_vector;
using phantoms::rotation_vector;

// A unit vector from the generator (a fixed direction for a seed).
Eigen::Vector3d unit(std::mt19937_64& rng) {
  std::normal_distribution<double> n(0, 1);
  Eigen::Vector3d v(n(rng), n(rng), n(rng));
  return v.norm() > 0 ? Eigen::Vector3d(v.normalized()) : Eigen::Vector3d::UnitX();
}

void require(bool ok, const char* flag, double value, const char* expected) {
  if (!ok)
    throw bad_input(std::string(flag) + "=" + std::to_string(value) + " must be " + expected);
}

}  // namespace

TrackerKind parse_tracker_kind(const std::string& text) {
  if (text == "vectorient") return TrackerKind::kVectorient;
  if (text == "optical") return TrackerKind::kOptical;
  if (text == "navigator") return TrackerKind::kNavigator;
  throw bad_input("--kind: '" + text +
                  "' is not a tracker kind (expected vectorient, optical or "
                  "navigator)");
}

const char* tracker_kind_name(TrackerKind kind) {
  switch (kind) {
    case TrackerKind::kVectorient:
      return "vectorient";
    case TrackerKind::kOptical:
      return "optical";
    case TrackerKind::kNavigator:
      break;
  }
  return "navigator";
}

PoseTrackerConfig PoseTrackerConfig::defaults(TrackerKind kind, std::uint64_t seed) {
  PoseTrackerConfig c;
  c.kind = kind;
  c.seed = seed;
  std::mt19937_64 rng(seed * 0x2545F4914F6CDD1Dull + 0x51);
  switch (kind) {
    case TrackerKind::kVectorient:
      throw internal_error("pose tracker: vectorient is the device emulator, not a pose tracker");
    case TrackerKind::kOptical:
      // An in-bore camera and a marker on the object (docs/trackers.md: every value a model input).
      c.rate_hz = 80;
      c.latency_s = 0.015;
      c.noise_mm = 0.02;
      c.noise_deg = 0.02;
      c.occlusion_rate_hz = 0.05;
      c.occlusion_mean_s = 0.3;
      c.cal_rotation = from_rotation_vector(0.08 * kDeg * unit(rng));
      c.cal_translation_mm = 0.15 * unit(rng);
      c.q_object_from_marker =
          Eigen::Quaterniond(Eigen::AngleAxisd(0.6, Eigen::Vector3d(1, -0.5, 0.3).normalized()));
      c.marker_offset_mm = Eigen::Vector3d(10, 40, 55);
      break;
    case TrackerKind::kNavigator:
      // An image-based navigator: in the scanner's own frame (no cross-calibration), of the object.
      c.rate_hz = 2;
      c.latency_s = 0.1;
      c.noise_mm = 0.15;
      c.noise_deg = 0.15;
      c.occlusion_rate_hz = 0;
      break;
  }
  return c;
}

void PoseTrackerConfig::validate() const {
  require(std::isfinite(rate_hz) && rate_hz > 0 && rate_hz <= 10000, "--rate-hz", rate_hz,
          "in (0, 10000]");
  require(std::isfinite(latency_s) && latency_s >= 0 && latency_s <= 10, "--latency-ms",
          latency_s * 1e3, "in [0, 10000]");
  require(std::isfinite(noise_mm) && noise_mm >= 0 && noise_mm <= 100, "--noise-mm", noise_mm,
          "in [0, 100]");
  require(std::isfinite(noise_deg) && noise_deg >= 0 && noise_deg <= 30, "--noise-deg", noise_deg,
          "in [0, 30]");
  require(std::isfinite(occlusion_rate_hz) && occlusion_rate_hz >= 0, "occlusion_rate_hz",
          occlusion_rate_hz, ">= 0");
  require(std::isfinite(occlusion_mean_s) && occlusion_mean_s >= 0, "occlusion_mean_s",
          occlusion_mean_s, ">= 0");
  require(std::isfinite(pre_roll_s) && pre_roll_s >= 0, "--pre-roll-s", pre_roll_s, ">= 0");
  require(std::isfinite(baud) && baud > 0, "baud", baud, "> 0");
}

void TrackerKindOptions::check() const {
  const char* name = tracker_kind_name(kind);
  auto refuse = [&](const std::optional<double>& v, const char* flag) {
    if (v)
      throw bad_input(std::string(flag) + " does not apply to --kind " + name +
                      (kind == TrackerKind::kVectorient
                           ? " (its rate, latency and noise are the device's own: docs/board.md)"
                           : ""));
  };
  if (kind == TrackerKind::kVectorient) {
    refuse(rate_hz, "--rate-hz");
    refuse(latency_ms, "--latency-ms");
    refuse(noise_mm, "--noise-mm");
    refuse(noise_deg, "--noise-deg");
  }
  if (kind != TrackerKind::kNavigator) refuse(interval_s, "--interval-s");
  if (kind == TrackerKind::kNavigator) refuse(rate_hz, "--rate-hz");
  if (interval_s)
    require(std::isfinite(*interval_s) && *interval_s >= 1e-3 && *interval_s <= 60, "--interval-s",
            *interval_s, "in [0.001, 60]");
}

PoseTrackerConfig TrackerKindOptions::pose_config(std::uint64_t seed, double pre_roll_s) const {
  check();
  PoseTrackerConfig c = PoseTrackerConfig::defaults(kind, seed);
  if (rate_hz) c.rate_hz = *rate_hz;
  if (interval_s) c.rate_hz = 1.0 / *interval_s;
  if (latency_ms) c.latency_s = *latency_ms * 1e-3;
  if (noise_mm) c.noise_mm = *noise_mm;
  if (noise_deg) c.noise_deg = *noise_deg;
  c.pre_roll_s = pre_roll_s;
  c.validate();
  return c;
}

PoseTracker::PoseTracker(const PoseTrackerConfig& config, const phantoms::Trajectory& motion)
    : config_(config), motion_(motion), rng_(config.seed * 0x9E3779B97F4A7C15ull + 0x7A) {
  config_.validate();
  if (config_.kind == TrackerKind::kVectorient)
    throw internal_error("pose tracker: vectorient is the device emulator");
}

double PoseTracker::sample_time(std::uint64_t k) const {
  return double(k) / config_.rate_hz - config_.pre_roll_s;
}

double PoseTracker::next_sample_time_s() const { return sample_time(k_); }

std::uint32_t PoseTracker::device_time_us_at(double scan_time_s) const {
  const double us = (scan_time_s + config_.pre_roll_s) * 1e6;
  return std::uint32_t(std::uint64_t(std::llround(std::max(0.0, us))) & 0xFFFFFFFFu);
}

void PoseTracker::true_pose(double t_s, Eigen::Quaterniond& q, Eigen::Vector3d& t_mm) const {
  const phantoms::Pose p = motion_.at(std::max(0.0, t_s));  // held at the first pose before 0
  const Eigen::Quaterniond a = p.q_scanner_from_object.normalized();
  const Eigen::Matrix3d A = a.toRotationMatrix();
  const Eigen::Vector3d& c = motion_.centre_mm();
  q = (a * config_.q_object_from_marker).normalized();
  t_mm = A * (config_.marker_offset_mm - c) + c + p.d_mm;
}

bool PoseTracker::occluded_at(double t_s) {
  if (t_s < occluded_until_s_) return true;
  if (config_.occlusion_rate_hz <= 0 || config_.occlusion_mean_s <= 0) return false;
  std::uniform_real_distribution<double> u(0.0, 1.0);
  if (u(rng_) >= config_.occlusion_rate_hz / config_.rate_hz) return false;
  std::exponential_distribution<double> length(1.0 / config_.occlusion_mean_s);
  occluded_until_s_ = t_s + length(rng_);
  return true;
}

EmittedPacket PoseTracker::next() {
  // Occluded samples send nothing: the next packet is the next visible sample's.
  while (occluded_at(sample_time(k_))) {
    ++occluded_;
    ++k_;
  }
  EmittedPacket p;
  p.index = k_;
  p.sample_time_s = sample_time(k_);
  Eigen::Quaterniond q;
  Eigen::Vector3d t;
  true_pose(p.sample_time_s, q, t);
  p.true_q_scanner_from_device = q;
  std::normal_distribution<double> n(0, 1);
  const Eigen::Vector3d noise_r(n(rng_), n(rng_), n(rng_)), noise_t(n(rng_), n(rng_), n(rng_));
  const Eigen::Quaterniond q_est =
      (config_.cal_rotation * from_rotation_vector(config_.noise_deg * kDeg * noise_r) * q)
          .normalized();
  const Eigen::Vector3d t_est =
      config_.cal_rotation * t + config_.cal_translation_mm + config_.noise_mm * noise_t;
  // Angular rate in the scanner frame, as a camera system derives it: the backward difference of
  // its own reported rotations (0 for the first pose and after an occlusion).
  const double dt = p.sample_time_s - last_sample_s_;
  const Eigen::Vector3d rate =
      dt > 0 && dt <= 1.5 / config_.rate_hz
          ? Eigen::Vector3d(rotation_vector(q_est * last_q_.conjugate()) / dt)
          : Eigen::Vector3d::Zero();
  last_q_ = q_est;
  last_sample_s_ = p.sample_time_s;
  const float qf[4] = {float(q_est.w()), float(q_est.x()), float(q_est.y()), float(q_est.z())};
  const float tf[3] = {float(t_est.x()), float(t_est.y()), float(t_est.z())};
  const float rf[3] = {float(rate.x()), float(rate.y()), float(rate.z())};
  p.data = {{qf[0], qf[1], qf[2], qf[3]}, {}, seq_++, device_time_us_at(p.sample_time_s)};
  for (int i = 0; i < 3; ++i) p.data.t_mm[i] = tf[i], p.data.rate_rad_s[i] = rf[i];
  p.data.pose_flags = firmware::kPoseFlagTranslationValid;
  p.size = firmware::encode_pose(p.data, p.bytes.data());
  const double start = std::max(p.sample_time_s + config_.latency_s, uart_free_s_);
  uart_free_s_ = start + double(p.size) * 10.0 / config_.baud;
  // A clock packet once a second, right behind the pose it follows (the emulator's rule).
  if (p.sample_time_s - last_clock_s_ >= 1.0 - 1e-9) {
    last_clock_s_ = p.sample_time_s;
    p.has_clock = true;
    p.clock.seq = seq_++;
    p.clock.device_time_us = device_time_us_at(uart_free_s_);
    p.clock.scan0_device_time_us = device_time_us_at(0.0);
    p.clock.flags = firmware::kClockFlagScan0Valid;
    const std::size_t nb = firmware::encode_clock(p.clock, p.bytes.data() + p.size);
    p.size += nb;
    uart_free_s_ += double(nb) * 10.0 / config_.baud;
  }
  p.send_end_time_s = uart_free_s_;
  ++k_;
  return p;
}

}  // namespace pmc::board
