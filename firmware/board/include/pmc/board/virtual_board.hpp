#pragma once
// The sensors of the virtual board: accelerometer (Eq. 5), gyro (Eq. 2) and magnetometer (Eq. 6)
// with the imperfections of BoardConfig. Deterministic for the config's seed.
#include <Eigen/Core>
#include <Eigen/Geometry>
#include <functional>
#include <random>

#include "pmc/board/board_config.hpp"
#include "pmc/board/world.hpp"
#include "pmc/firmware/calibration.hpp"

namespace pmc::board {

struct BoardSample {
  firmware::RawSample counts;  // what the firmware reads and the packets carry
  Eigen::Vector3d accel_mps2;  // the same values before quantisation (range clipping applied)
  Eigen::Vector3d gyro_rad_s;
  Eigen::Vector3d mag_T;
};

// The fixed transforms of one sensor: raw = T·(true in its own frame) + offset, and the rotation
// from the device (accelerometer) frame to the sensor's frame.
struct SensorTransforms {
  Eigen::Matrix3d accel_T = Eigen::Matrix3d::Identity();
  Eigen::Vector3d accel_offset_mps2 = Eigen::Vector3d::Zero();
  Eigen::Matrix3d gyro_T = Eigen::Matrix3d::Identity();
  Eigen::Matrix3d mag_T = Eigen::Matrix3d::Identity();
  Eigen::Vector3d mag_offset_T = Eigen::Vector3d::Zero();
  Eigen::Matrix3d gyro_from_device = Eigen::Matrix3d::Identity();
  Eigen::Matrix3d mag_from_device = Eigen::Matrix3d::Identity();
};
SensorTransforms make_sensor_transforms(const BoardConfig& config);

firmware::SensorScales board_scales();

using WorldFn = std::function<WorldState(double t_scan_s)>;

class VirtualBoard {
 public:
  explicit VirtualBoard(const BoardConfig& config);
  // One output sample at scan time t (the IMU's low-pass delays look back in time); dt_s is the
  // true time since the previous sample (drives the bias random process).
  BoardSample sample(const WorldFn& world_at, double t_scan_s, double dt_s);
  const BoardConfig& config() const { return config_; }
  const SensorTransforms& transforms() const { return tf_; }
  // The gyro bias the board applied at the last sample, in the gyro frame (rad/s).
  const Eigen::Vector3d& last_gyro_bias_rad_s() const { return last_bias_; }

 private:
  Eigen::Vector3d accel(const WorldState& w);
  Eigen::Vector3d gyro(const WorldState& w, double dt_s);
  Eigen::Vector3d mag(const WorldState& w);
  Eigen::Vector3d noise(double sigma);

  BoardConfig config_;
  SensorTransforms tf_;
  std::mt19937_64 rng_;
  std::normal_distribution<double> normal_{0.0, 1.0};
  Eigen::Vector3d drift_rad_s_ = Eigen::Vector3d::Zero();
  Eigen::Vector3d last_bias_ = Eigen::Vector3d::Zero();
};

}  // namespace pmc::board
