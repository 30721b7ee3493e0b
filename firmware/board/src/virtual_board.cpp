#include "pmc/board/virtual_board.hpp"

#include <algorithm>
#include <cmath>

#include "pmc/firmware/filter.hpp"
#include "pmc/firmware/packet.hpp"

namespace pmc::board {
namespace {

constexpr double kDeg = 3.14159265358979323846 / 180.0;
constexpr double kGravity = 9.80665;

Eigen::Matrix3d rot(const Eigen::Vector3d& rotvec_deg) {
  const double a = rotvec_deg.norm() * kDeg;
  if (a < 1e-15) return Eigen::Matrix3d::Identity();
  return Eigen::AngleAxisd(a, rotvec_deg.normalized()).toRotationMatrix();
}

// I + diag(scale) + symmetric cross terms, then the non-symmetric (rotation) part on the left.
Eigen::Matrix3d affine(const Eigen::Vector3d& scale, const Eigen::Vector3d& sym,
                       const Eigen::Vector3d& rot_deg) {
  Eigen::Matrix3d s = Eigen::Matrix3d::Identity();
  s.diagonal() += scale;
  s(0, 1) = s(1, 0) = sym(0);
  s(0, 2) = s(2, 0) = sym(1);
  s(1, 2) = s(2, 1) = sym(2);
  return rot(rot_deg) * s;
}

int16_t to_counts(double value, double per_count) {
  const double c = std::round(value / per_count);
  return static_cast<int16_t>(std::clamp(c, -32768.0, 32767.0));
}

Eigen::Vector3d clip(Eigen::Vector3d v, double full_scale, bool enabled) {
  if (!enabled) return v;
  for (int i = 0; i < 3; ++i) v(i) = std::clamp(v(i), -full_scale, full_scale * 32767.0 / 32768.0);
  return v;
}

}  // namespace

firmware::SensorScales board_scales() { return firmware::kDefaultFilterSettings.scales; }

SensorTransforms make_sensor_transforms(const BoardConfig& c) {
  SensorTransforms t;
  if (c.accel.affine) {
    t.accel_T = affine(c.accel.scale_error, c.accel.cross_axis_sym, c.accel.nonsym_rotation_deg);
    t.accel_offset_mps2 = c.accel.offset_mps2;
  }
  if (c.gyro.scale_cross) {
    const Eigen::Vector3d& x = c.gyro.cross_axis;
    t.gyro_T.diagonal() += c.gyro.scale_error;
    t.gyro_T(0, 1) = x(0);
    t.gyro_T(1, 0) = -0.5 * x(0);
    t.gyro_T(0, 2) = x(1);
    t.gyro_T(2, 0) = 0.7 * x(1);
    t.gyro_T(1, 2) = x(2);
    t.gyro_T(2, 1) = -0.4 * x(2);
  }
  if (c.mag.affine) {
    t.mag_T = affine(c.mag.scale_error, c.mag.cross_axis_sym, c.mag.nonsym_rotation_deg);
    t.mag_offset_T = c.mag.offset_mT * 1e-3;
  }
  if (c.mech.misalignment) {
    t.gyro_from_device = rot(c.mech.gyro_misalignment_deg).transpose();
    t.mag_from_device = rot(c.mech.mag_misalignment_deg).transpose();
  }
  return t;
}

VirtualBoard::VirtualBoard(const BoardConfig& config)
    : config_(config),
      tf_(make_sensor_transforms(config)),
      rng_(config.seed * 0x9E3779B97F4A7C15ull + 17) {}

Eigen::Vector3d VirtualBoard::noise(double sigma) {
  return Eigen::Vector3d(normal_(rng_), normal_(rng_), normal_(rng_)) * sigma;
}

Eigen::Vector3d VirtualBoard::accel(const WorldState& w) {
  const AccelPhysics& p = config_.accel;
  Eigen::Vector3d f = w.q_scanner_from_device.conjugate() * w.specific_force_scanner_mps2;
  if (p.noise)
    f += noise(p.noise_density_ug_per_sqrt_hz * 1e-6 * kGravity *
               std::sqrt(config_.sample_rate_hz / 2));
  return clip(tf_.accel_T * f + tf_.accel_offset_mps2,
              double(firmware::kAccelFullScale_g) * kGravity, p.range);
}

Eigen::Vector3d VirtualBoard::gyro(const WorldState& w, double dt_s) {
  const GyroPhysics& p = config_.gyro;
  const Eigen::Vector3d omega = tf_.gyro_from_device * w.omega_device_rad_s;
  Eigen::Vector3d bias = Eigen::Vector3d::Zero();
  if (p.turn_on_bias) bias += p.turn_on_bias_dps * kDeg;
  if (p.bias_instability) {  // first-order Gauss–Markov with stationary SD bias_instability_dps
    const double a = std::exp(-dt_s / p.bias_instability_tau_s);
    drift_rad_s_ = a * drift_rad_s_ + noise(p.bias_instability_dps * kDeg * std::sqrt(1 - a * a));
    bias += drift_rad_s_;
  }
  if (p.orientation_bias) {
    const Eigen::Vector3d b0 =
        tf_.gyro_from_device * (w.q_scanner_from_device.conjugate() * w.b0_scanner);
    const Eigen::Vector3d axis = p.orientation_bias_axis.normalized();
    bias += (p.orientation_bias_perp_dps * axis.cross(b0) +
             p.orientation_bias_along_dps * axis.dot(b0) * b0) *
            kDeg;
  }
  last_bias_ = bias;
  Eigen::Vector3d g = tf_.gyro_T * omega + bias;
  if (p.noise)
    g += noise(p.noise_density_dps_per_sqrt_hz * kDeg * std::sqrt(config_.sample_rate_hz / 2));
  return clip(g, double(firmware::kGyroFullScale_dps) * kDeg, p.range);
}

Eigen::Vector3d VirtualBoard::mag(const WorldState& w) {
  const MagPhysics& p = config_.mag;
  const Eigen::Vector3d b =
      tf_.mag_from_device * (w.q_scanner_from_device.conjugate() * w.b0_scanner) * w.b_magnitude_T;
  Eigen::Vector3d m = tf_.mag_T * b + tf_.mag_offset_T;
  if (p.noise) m += noise(p.noise_mT * 1e-3);
  return clip(m, double(firmware::kMagFullScale_T), p.range);
}

BoardSample VirtualBoard::sample(const WorldFn& world_at, double t, double dt_s) {
  const double accel_delay_s = config_.accel.lpf_delay ? config_.accel.lpf_delay_ms * 1e-3 : 0.0;
  const double gyro_delay_s = config_.gyro.lpf_delay ? config_.gyro.lpf_delay_ms * 1e-3 : 0.0;
  const WorldState now = world_at(t);
  BoardSample s;
  s.accel_mps2 = accel(accel_delay_s > 0 ? world_at(t - accel_delay_s) : now);
  s.gyro_rad_s = gyro(gyro_delay_s > 0 ? world_at(t - gyro_delay_s) : now, dt_s);
  s.mag_T = mag(now);
  const firmware::SensorScales sc = board_scales();
  for (int i = 0; i < 3; ++i) {
    s.counts.raw[i] = to_counts(s.accel_mps2(i), sc.accel_mps2_per_count);
    s.counts.raw[3 + i] = to_counts(s.gyro_rad_s(i), sc.gyro_rad_s_per_count);
    s.counts.raw[6 + i] = to_counts(s.mag_T(i), sc.mag_tesla_per_count);
  }
  return s;
}

}  // namespace pmc::board
