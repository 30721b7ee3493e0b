#pragma once
// Tracker kinds other than the VectOrient device (docs/trackers.md): an optical (camera) tracker
// and a navigator, each a 6-DOF pose source that streams pose packets (translation valid) and a
// clock packet at 1 Hz, as PacketSource, so `pmcsim device --kind` and the virtual loop of `pmcsim
// scan
// --correction tracker --kind` run them exactly as the VectOrient emulator.
//
// What they report: the pose of their marker (optical) or of the imaged object's reference
// (navigator) in the scanner frame, x_S = R̂·x_m + t̂ about the isocentre, through a cross-
// calibration that is off by a fixed rotation and translation, with white per-axis noise, at their
// rate and latency. Deterministic for a seed. Time: scan time (s), 0 the end of the pre-roll,
// power-up at −pre_roll_s, as the emulator.
#include <Eigen/Geometry>
#include <cstdint>
#include <optional>
#include <random>
#include <string>

#include "pmc/board/emulator.hpp"
#include "pmc/phantoms/motion.hpp"

namespace pmc::board {

enum class TrackerKind { kVectorient, kOptical, kNavigator };
// "vectorient" | "optical" | "navigator"; anything else throws pmc::Error naming --kind.
TrackerKind parse_tracker_kind(const std::string& text);
const char* tracker_kind_name(TrackerKind kind);

struct PoseTrackerConfig {
  TrackerKind kind = TrackerKind::kOptical;
  double rate_hz = 80;       // poses per second (navigator: 1 / interval)
  double latency_s = 0.015;  // the pose's sample time → its packet's first byte out
  double noise_mm = 0.02;    // white, per axis (SD)
  double noise_deg = 0.02;   // white, per axis of the rotation vector (SD)
  // Marker occlusion (optical): episodes begin as a Poisson process of this rate and last an
  // exponential time of this mean; no pose is sent during one. 0: never.
  double occlusion_rate_hz = 0.05;
  double occlusion_mean_s = 0.3;
  // The cross-calibration's residual: reported = (cal_rotation, cal_translation_mm) ∘ true.
  Eigen::Quaterniond cal_rotation = Eigen::Quaterniond::Identity();
  Eigen::Vector3d cal_translation_mm = Eigen::Vector3d::Zero();
  // Where the marker sits on the object: x_O = R_om·x_m + marker_offset_mm (object frame).
  Eigen::Quaterniond q_object_from_marker = Eigen::Quaterniond::Identity();
  Eigen::Vector3d marker_offset_mm = Eigen::Vector3d::Zero();
  double pre_roll_s = 5.0;
  double baud = 460800;  // the link's byte time (8N1), as the device's
  std::uint64_t seed = 1;

  // The kind's documented defaults (docs/trackers.md); the cross-calibration error is drawn from
  // the seed within its stated bound. kVectorient is not a pose tracker (throws).
  static PoseTrackerConfig defaults(TrackerKind kind, std::uint64_t seed = 1);
  // Throws pmc::Error naming the flag when a value is out of range.
  void validate() const;
};

// The kind and its flags as `pmcsim device` and `pmcsim scan` take them (--kind, --rate-hz,
// --latency-ms, --noise-mm, --noise-deg, --interval-s); unset options keep the kind's defaults.
struct TrackerKindOptions {
  TrackerKind kind = TrackerKind::kVectorient;
  std::optional<double> rate_hz, latency_ms, noise_mm, noise_deg, interval_s;
  bool pose_kind() const { return kind != TrackerKind::kVectorient; }
  // Throws pmc::Error naming the flag for an option the kind does not have (any of them for
  // vectorient, --interval-s for optical, --rate-hz for navigator) or a value out of range.
  void check() const;
  // The pose kind's config: its defaults for the seed with the options given; check()s first.
  PoseTrackerConfig pose_config(std::uint64_t seed, double pre_roll_s) const;
};

class PoseTracker final : public PacketSource {
 public:
  PoseTracker(const PoseTrackerConfig& config, const phantoms::Trajectory& motion);
  EmittedPacket next() override;
  double next_sample_time_s() const override;
  const PoseTrackerConfig& config() const { return config_; }
  // The true pose of the marker in the scanner frame at a scan time (no calibration error, no
  // noise): R = A·R_om, t = A·(b − c) + c + d.
  void true_pose(double t_s, Eigen::Quaterniond& q, Eigen::Vector3d& t_mm) const;
  std::uint32_t device_time_us_at(double scan_time_s) const;
  std::uint64_t occluded_samples() const { return occluded_; }

 private:
  double sample_time(std::uint64_t k) const;
  bool occluded_at(double t_s);

  PoseTrackerConfig config_;
  phantoms::Trajectory motion_;
  std::mt19937_64 rng_;
  std::uint64_t k_ = 0;
  std::uint16_t seq_ = 0;
  double uart_free_s_ = -1e300;
  double occluded_until_s_ = -1e300;
  std::uint64_t occluded_ = 0;
  double last_clock_s_ = -1e300;
  Eigen::Quaterniond last_q_ = Eigen::Quaterniond::Identity();  // the previous reported rotation
  double last_sample_s_ = -1e300;
};

}  // namespace pmc::board
