#pragma once
// Helpers for the board tests: simple trajectories and a recorded emulator run.
#include <Eigen/Geometry>
#include <cmath>
#include <functional>
#include <vector>

#include "pmc/board/emulator.hpp"

namespace pmc::board::test {

constexpr double kDeg = M_PI / 180.0;

// Orientation (and translation) sampled every 2 ms from a function of scan time.
inline phantoms::Trajectory sampled(double t_end_s,
                                    const std::function<phantoms::Pose(double)>& f) {
  std::vector<phantoms::PoseSample> s;
  for (double t = -6.0; t <= t_end_s + 1e-9; t += 0.002) s.push_back({t, f(t)});
  return phantoms::Trajectory(std::move(s));
}

inline Eigen::Quaterniond about(const Eigen::Vector3d& axis, double angle_deg) {
  return Eigen::Quaterniond(Eigen::AngleAxisd(angle_deg * kDeg, axis.normalized()));
}

// Minimum-jerk step from identity to `angle_deg` about `axis`, moving in [t0, t0 + T].
inline phantoms::Trajectory step(const Eigen::Vector3d& axis, double angle_deg, double t0_s,
                                 double move_s, double t_end_s) {
  return sampled(t_end_s, [=](double t) {
    const double u = std::clamp((t - t0_s) / move_s, 0.0, 1.0);
    const double s = u * u * u * (10 + u * (-15 + 6 * u));
    return phantoms::Pose{about(axis, angle_deg * s), Eigen::Vector3d::Zero()};
  });
}

struct Record {
  std::vector<EmittedPacket> packets;
  std::size_t i0 = 0;  // first packet at scan time >= 0
  Eigen::Quaterniond est(std::size_t i) const { return to_eigen_wxyz(packets[i].data.q_wxyz); }
  const Eigen::Quaterniond& truth(std::size_t i) const {
    return packets[i].true_q_scanner_from_device;
  }
  std::size_t index_at(double t_s) const {
    std::size_t i = 0;
    while (i + 1 < packets.size() && packets[i].sample_time_s < t_s) ++i;
    return i;
  }
  // Error rotation of the relative estimate against the relative truth, as a scanner-frame
  // rotation vector (rad): z is about B0.
  Eigen::Vector3d rel_error(std::size_t i) const {
    const Eigen::Quaterniond e =
        (est(i) * est(i0).conjugate()) * (truth(i) * truth(i0).conjugate()).conjugate();
    const Eigen::AngleAxisd aa(e.w() < 0 ? Eigen::Quaterniond(-e.coeffs()) : e);
    return aa.axis() * aa.angle();
  }
};

inline Record run(
    const DeviceConfig& cfg, const phantoms::Trajectory& traj, double t_end_s,
    const phantoms::ScannerGeometry& scanner = phantoms::ScannerGeometry::defaults()) {
  DeviceEmulator dev(cfg, traj, scanner_for_board(scanner, cfg.board.mech));
  Record r;
  while (dev.next_sample_time_s() < t_end_s) r.packets.push_back(dev.next());
  r.i0 = r.index_at(0.0);
  return r;
}

inline DeviceConfig calibratable(std::uint64_t seed = 1) {
  DeviceConfig c = DeviceConfig::defaults(Imperfections::kCalibratable, seed);
  c.scan = {0.0075, 0.0, 1e9};  // gradient activity (vibration, field changes) throughout the scan
  return c;
}

}  // namespace pmc::board::test
