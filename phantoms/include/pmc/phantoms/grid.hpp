#pragma once
// A regular 3D grid in a named frame. Voxel (i,j,k) centre = origin_mm + direction * (spacing_mm .*
// (i,j,k)). Index order in memory: i fastest (x), then j, then k.
#include <Eigen/Core>
#include <array>
#include <cstddef>

namespace pmc::phantoms {

struct Grid3 {
  std::array<int, 3> n{1, 1, 1};
  Eigen::Vector3d spacing_mm{1, 1, 1};
  Eigen::Vector3d origin_mm{0, 0, 0};                       // centre of voxel (0,0,0)
  Eigen::Matrix3d direction = Eigen::Matrix3d::Identity();  // columns: axis unit vectors

  std::size_t size() const { return std::size_t(n[0]) * n[1] * n[2]; }
  std::size_t index(int i, int j, int k) const {
    return std::size_t(i) + std::size_t(n[0]) * (std::size_t(j) + std::size_t(n[1]) * k);
  }
  Eigen::Vector3d position_mm(double i, double j, double k) const {
    return origin_mm +
           direction * Eigen::Vector3d(i * spacing_mm.x(), j * spacing_mm.y(), k * spacing_mm.z());
  }
  // The centre voxel of the centred index convention: (n/2, n/2, n/2), integer halves.
  std::array<int, 3> centre_index() const { return {n[0] / 2, n[1] / 2, n[2] / 2}; }
  Eigen::Vector3d centre_voxel_mm() const {
    const std::array<int, 3> c = centre_index();
    return position_mm(c[0], c[1], c[2]);
  }
  // Grid of n voxels of spacing_mm centred on centre_mm (voxel n/2 at the centre, FFT convention).
  static Grid3 centred(std::array<int, 3> n, const Eigen::Vector3d& spacing_mm,
                       const Eigen::Vector3d& centre_mm = Eigen::Vector3d::Zero());
};

}  // namespace pmc::phantoms
