#pragma once
// Ideal sensors for filter-only tests: exact gyro (plus an optional bias), accelerometer reading
// up (−g) plus a specific force, magnetometer reading B0 — no board physics.
#include <Eigen/Geometry>

#include "pmc/firmware/filter.hpp"
#include "test_util.hpp"

namespace pmc::firmware::test {

struct Synthetic {
  Eigen::Vector3d b0_s{0, 0, 1};
  Eigen::Vector3d up_s{0, 1, 0};
  Eigen::Vector3d bias_rad_s = Eigen::Vector3d::Zero();

  SensorVectors at(const Eigen::Quaterniond& q, const Eigen::Vector3d& omega_d,
                   const Eigen::Vector3d& extra_accel_s_g = Eigen::Vector3d::Zero()) const {
    SensorVectors v{};
    v.gyro_rad_s = from_eigen(Eigen::Vector3d(omega_d + bias_rad_s));
    v.accel = from_eigen(Eigen::Vector3d(q.conjugate() * (up_s + extra_accel_s_g)));
    v.mag = from_eigen(Eigen::Vector3d(q.conjugate() * b0_s));
    return v;
  }
};

}  // namespace pmc::firmware::test
