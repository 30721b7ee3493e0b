#include "pmc/board/world.hpp"

#include <algorithm>
#include <cmath>

namespace pmc::board {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kDeg = kPi / 180.0;
constexpr double kDiffStep_s = 0.0025;  // finite-difference step for ω and acceleration

Eigen::Quaterniond from_rotvec(const Eigen::Vector3d& v) {
  const double a = v.norm();
  if (a < 1e-15) return Eigen::Quaterniond::Identity();
  return Eigen::Quaterniond(Eigen::AngleAxisd(a, v / a));
}

Eigen::Vector3d to_rotvec(Eigen::Quaterniond q) {
  if (q.w() < 0) q.coeffs() = -q.coeffs();
  const Eigen::AngleAxisd aa(q);
  return aa.axis() * aa.angle();
}

}  // namespace

phantoms::ScannerGeometry scanner_for_board(phantoms::ScannerGeometry base, const Mechanics& mech) {
  base.b0_tilt_deg = mech.scanner_tilts ? mech.b0_tilt_deg : 0.0;
  base.b0_tilt_azimuth_deg = mech.scanner_tilts ? mech.b0_tilt_azimuth_deg : 0.0;
  base.gravity_tilt_deg = mech.scanner_tilts ? mech.gravity_tilt_deg : 0.0;
  return base;
}

World::World(const phantoms::Trajectory& motion, const phantoms::ScannerGeometry& scanner,
             const BoardConfig& config, const Eigen::Quaterniond& q_object_from_device,
             ScanActivity scan, double t_power_s)
    : motion_(motion),
      config_(config),
      q_object_from_device_(q_object_from_device.normalized()),
      scan_(scan),
      t_power_s_(t_power_s),
      b0_scanner_(scanner.b0_direction().normalized()),
      gravity_mps2_(scanner.gravity_direction().normalized() * scanner.gravity_mps2),
      b0_T_(scanner.b0_tesla),
      creep_axis_(config.mech.creep_axis.normalized()),
      vib_axis_(Eigen::Vector3d(0.3, 0.5, 0.81).normalized()) {}

Eigen::Quaterniond World::true_scanner_from_device(double t_scan_s) const {
  return (motion_.at(t_scan_s).q_scanner_from_object * q_object_from_device_).normalized();
}

Eigen::Quaterniond World::physical_orientation(double t) const {
  Eigen::Quaterniond q = true_scanner_from_device(t);
  const Mechanics& m = config_.mech;
  if (m.creep) {
    const double since_power_s = std::max(0.0, t - t_power_s_);
    const double angle = m.creep_deg * kDeg * (1.0 - std::exp(-since_power_s / m.creep_tau_s));
    q = q * from_rotvec(creep_axis_ * angle);
  }
  if (m.compliance) {  // scanner-frame rotation: a fraction of the object's turn since power-up,
                       // undone
    const Eigen::Quaterniond turned = motion_.at(t).q_scanner_from_object *
                                      motion_.at(t_power_s_).q_scanner_from_object.conjugate();
    q = from_rotvec(-m.compliance_fraction * to_rotvec(turned)) * q;
  }
  if (m.vibration && scanning(t)) {
    const double ph = 2 * kPi * (t - scan_.start_s) / scan_.tr_s;
    q = q * from_rotvec(vib_axis_ * (m.vibration_angle_deg * kDeg * std::sin(ph + 0.4)));
  }
  return q.normalized();
}

Eigen::Vector3d World::device_position_m(double t) const {
  return motion_.to_scanner(config_.mech.device_position_object_mm, t) * 1e-3;
}

WorldState World::at(double t) const {
  WorldState w;
  const double h = kDiffStep_s;
  w.q_scanner_from_device = physical_orientation(t);
  const Eigen::Quaterniond qa = physical_orientation(t - h), qb = physical_orientation(t + h);
  w.omega_device_rad_s = to_rotvec(qa.conjugate() * qb) / (2 * h);
  Eigen::Vector3d accel = Eigen::Vector3d::Zero();
  if (config_.accel.kinematic)
    accel =
        (device_position_m(t + h) - 2 * device_position_m(t) + device_position_m(t - h)) / (h * h);
  const Mechanics& m = config_.mech;
  const bool active = scanning(t);
  if (m.vibration && active) {
    const double ph = 2 * kPi * (t - scan_.start_s) / scan_.tr_s;
    accel += m.vibration_mps2 * (std::sin(ph) + 0.5 * std::sin(2 * ph + 1.1));
  }
  w.specific_force_scanner_mps2 = accel - gravity_mps2_;
  w.b0_scanner = b0_scanner_;
  w.b_magnitude_T = b0_T_;
  if (config_.mag.gradient_field && active) {
    const double ph = std::fmod((t - scan_.start_s) / scan_.tr_s, 1.0);
    w.b_magnitude_T += config_.mag.gradient_field_mT * 1e-3 * (ph < 0.5 ? 1.0 : -1.0);
  }
  return w;
}

}  // namespace pmc::board
