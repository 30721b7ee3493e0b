#pragma once
// Shared helpers for the firmware tests: conversions to Eigen (w-first, careful: Eigen stores
// xyzw).
#include <Eigen/Geometry>

#include "pmc/firmware/vector_math.hpp"

namespace pmc::firmware::test {

inline Eigen::Quaterniond to_eigen(Quat q) { return Eigen::Quaterniond(q.w, q.x, q.y, q.z); }
inline Quat from_eigen(const Eigen::Quaterniond& q) {
  return {float(q.w()), float(q.x()), float(q.y()), float(q.z())};
}
inline Vec3 from_eigen(const Eigen::Vector3d& v) {
  return {float(v.x()), float(v.y()), float(v.z())};
}
inline Eigen::Vector3d to_eigen(Vec3 v) { return {v.x, v.y, v.z}; }
inline double angle_between_rad(const Eigen::Quaterniond& a, const Eigen::Quaterniond& b) {
  return a.angularDistance(b);
}

}  // namespace pmc::firmware::test
