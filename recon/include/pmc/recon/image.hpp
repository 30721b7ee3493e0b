#pragma once
// A 3D scalar image in the SCANNER frame S (mm). Voxel (i,j,k) centre =
// origin_mm + direction * (spacing_mm .* (i,j,k)); memory order i fastest.
// NIfTI files store exactly this geometry (NIfTI world = RAS = S). ITK's physical space is LPS:
// convert only through lps_from_scanner / scanner_from_lps.
#include <Eigen/Core>
#include <array>
#include <cstddef>
#include <vector>

namespace pmc::recon {

struct Image3 {
  std::array<int, 3> n{0, 0, 0};
  Eigen::Vector3d spacing_mm{1, 1, 1};
  Eigen::Vector3d origin_mm{0, 0, 0};
  Eigen::Matrix3d direction = Eigen::Matrix3d::Identity();
  std::vector<float> data;

  std::size_t size() const { return std::size_t(n[0]) * n[1] * n[2]; }
  std::size_t index(int i, int j, int k) const {
    return std::size_t(i) + std::size_t(n[0]) * (std::size_t(j) + std::size_t(n[1]) * k);
  }
  float& at(int i, int j, int k) { return data[index(i, j, k)]; }
  float at(int i, int j, int k) const { return data[index(i, j, k)]; }
  Eigen::Vector3d position_mm(double i, double j, double k) const {
    return origin_mm +
           direction * Eigen::Vector3d(i * spacing_mm.x(), j * spacing_mm.y(), k * spacing_mm.z());
  }
};

inline Eigen::Vector3d lps_from_scanner(const Eigen::Vector3d& v) {
  return {-v.x(), -v.y(), v.z()};
}
inline Eigen::Vector3d scanner_from_lps(const Eigen::Vector3d& v) {
  return {-v.x(), -v.y(), v.z()};
}
inline Eigen::Matrix3d lps_from_scanner_matrix() { return Eigen::Vector3d(-1, -1, 1).asDiagonal(); }

}  // namespace pmc::recon
